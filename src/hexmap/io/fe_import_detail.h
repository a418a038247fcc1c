#pragma once
/// \file fe_import_detail.h
/// \brief What the finite-element readers share (not part of the public API): nodes and
/// elements as the file numbers them, turned into a HexMesh with every reference checked.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "hexmap/core/blocks.h"

namespace hexmap::io::fe_detail {

/// A mesh with the file's own ids, and the byte offset in the file of each node and element
/// (for messages).
struct IdMesh {
    std::vector<std::int64_t> node_id;
    std::vector<Vec3> points;
    std::vector<std::size_t> node_at;
    std::vector<std::int64_t> element_id;
    std::vector<std::array<std::int64_t, 8>> elements;
    std::vector<std::size_t> element_at;
    /// Element id -> block id, from sets named BLOCK_<id> (or Gmsh's physical names).
    std::unordered_map<std::int64_t, int> block_of_id;
    /// Ranges of element ids (first, last, step > 0) in a block, as Abaqus *ELSET, GENERATE
    /// gives them; resolved against the elements, so a huge range costs nothing.
    struct IdRange {
        std::int64_t first, last, step;
        int block;
    };
    std::vector<IdRange> block_ranges;
};

/// `s` without leading and trailing spaces, tabs and carriage returns.
std::string_view trim(std::string_view s);

/// `s` without one pair of surrounding double quotes, if it has them.
std::string_view unquoted(std::string_view s);

/// Block id of a set named `BLOCK_<id>` (any case), or -1.
int block_of_set_name(const std::string& set_name);

/// The HexMesh of `m`: nodes and elements in file order, references resolved.
/// \throw IoError "<name>: ..." for a repeated node or element id, a reference to a node that
/// is not there, a non-finite coordinate or no element.
HexMesh resolve(const IdMesh& m, std::string_view text, const std::string& name);

/// "line L: " of byte offset `at` of `text`.
std::string line_of(std::string_view text, std::size_t at);

} // namespace hexmap::io::fe_detail
