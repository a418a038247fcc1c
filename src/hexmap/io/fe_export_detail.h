#pragma once
/// \file fe_export_detail.h
/// \brief Internals shared by the finite-element writers of fe_export.h (not part of the API).

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "hexmap/io/fe_export.h"

namespace hexmap::io::fe_detail {

/// Throws IoError("<name>: cannot write: <what>") unless the mesh and options can be written:
/// at least one element, valid indices, finite coordinates, `block_of` and `surface_nodes`
/// empty or of the right size, block ids >= 0, a valid `part_name`.
void check_exportable(const HexMesh& mesh, const FeExportOptions& options, const std::string& name);

/// Per-node surface flags: `options.surface_nodes` if set, else the nodes of boundary faces.
std::vector<char> surface_flags(const HexMesh& mesh, const FeExportOptions& options,
                                const std::vector<std::pair<int, int>>& faces);

/// The distinct block ids of `mesh.block_of`, ascending (empty when it is empty).
std::vector<int> block_ids(const HexMesh& mesh);

/// Appends `v` in the shortest form that reads back to the same double.
void append_real(std::string& out, double v);

/// Appends `v` in at most `width` characters: shortest round-trip form if it fits, else
/// scientific notation with as many digits as fit.
void append_real_within(std::string& out, double v, int width);

/// Writes `text` to `path` (no atomic rename here). \throw IoError naming `name` on failure.
void write_text(const std::filesystem::path& path, std::string_view text, const std::string& name);

/// Checks `mesh` (check_exportable), builds its text with `text` and writes it to `path` through
/// a temporary file: what every FE writer does. \throw IoError naming the file.
void export_text(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options,
                 std::string (*text)(const HexMesh&, const FeExportOptions&));

} // namespace hexmap::io::fe_detail
