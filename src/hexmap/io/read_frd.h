#pragma once
/// \file read_frd.h
/// \brief Reading CalculiX ASCII result files (`.frd`, the CalculiX GraphiX "Result Format").
///
/// Records read: `    1C` (model header), `    1U` / `    1P` (user and parameter records;
/// `1PSTEP` gives the step and increment of the result block after it), `    2C` (nodes),
/// `    3C` (elements), `  100C` (a nodal result block: a `-4` line naming the dataset, one
/// `-5` line per component, `-1` data lines and `-2` continuation lines, `-3` at the end) and
/// `9999` (end of data). Short (I5 ids) and long (I10 ids) formats read alike; values are taken
/// from fixed 12-character fields, so `-1.23456E+00-4.56789E-01` reads as two numbers.
/// Components flagged as computed by the post-processor (IEXIST = 1, such as the `ALL` entry
/// CalculiX adds to DISP and FORC) have no data in the file and are left out.

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "hexmap/core/types.h"

namespace hexmap::io {

/// An element of the `3C` block as the file gives it.
struct FrdElement {
    long long id = 0;
    int type = 0;     ///< frd element type: 1 he8, 2 pe6, 3 te4, 4 he20, 5 pe15, 6 te10, 7 tr3, ...
    int group = 0;
    int material = 0;
    std::vector<long long> nodes; ///< node ids, in the file's order
};

/// One nodal result block (`100C`).
struct FrdResultSet {
    std::string name;                    ///< dataset of the `-4` line: DISP, STRESS, TOSTRAIN, ENER, FORC, ...
    int step = 0;                        ///< analysis step (`1PSTEP`; the block's own NUMSTP when absent)
    int increment = 0;                   ///< increment within the step (`1PSTEP`; 0 when absent)
    int output = 0;                      ///< NUMSTP of the `100C` line: CalculiX counts its outputs with it
    double value = 0;                    ///< time, frequency or load factor of the `100C` line
    int analysis_type = 0;               ///< ICTYPE: 0 static, 1 time step, 2 frequency, 3 load step, 4 user
    std::vector<std::string> components; ///< names of the `-5` lines that carry data ("D1", "SXX", ...)
    std::vector<long long> node_ids;     ///< in file order
    Eigen::MatrixXd values;              ///< node_ids.size() by components.size()
    std::unordered_map<long long, Eigen::Index> row_of; ///< node id -> row of `values`
    int line = 0;                        ///< 1-based line of the `100C` record (for messages)
};

/// What a `.frd` file holds.
struct FrdResults {
    std::map<long long, Vec3> nodes;   ///< coordinates by node id, mm
    std::vector<FrdElement> elements;  ///< empty when the file has no `3C` block
    std::vector<FrdResultSet> sets;    ///< in file order
};

/// Reads a CalculiX ASCII `.frd` file.
/// \throw IoError naming the file and line: unreadable file, a binary frd (format 2 or 3, or
/// bytes that are not text), an unknown record, a block without its `-3`, a short or
/// non-numeric field, a node count other than the header's, a repeated node id, no `9999`.
FrdResults read_frd(const std::filesystem::path& path);
/// As read_frd, from the file's contents; `name` is used in messages.
FrdResults parse_frd(std::string_view text, const std::string& name);

/// The last result set called `name` (case-sensitive, as CalculiX writes it), or nullptr.
const FrdResultSet* last_frd_set(const FrdResults& results, std::string_view name);

/// Von Mises equivalent stress per row of a STRESS set, MPa:
/// sqrt(((sxx-syy)^2 + (syy-szz)^2 + (szz-sxx)^2) / 2 + 3 (sxy^2 + syz^2 + szx^2)).
/// \throw InvalidInput unless the components are SXX, SYY, SZZ, SXY, SYZ, SZX (CalculiX's order).
Eigen::VectorXd von_mises(const FrdResultSet& stress);

/// The largest displacement of a set and the node where it is.
struct MaxDisplacement {
    double magnitude = 0; ///< |(D1, D2, D3)|, mm
    long long node = 0;   ///< node id; 0 when the set has no node (magnitude 0 then)
};

/// Largest displacement magnitude of a DISP set (its first three components).
/// \throw InvalidInput if the set has fewer than three components.
MaxDisplacement max_displacement(const FrdResultSet& disp);

} // namespace hexmap::io
