#pragma once
/// \file read_ccx_dat.h
/// \brief Reading the `*NODE PRINT` and `*EL PRINT` tables of a CalculiX `.dat` file.
///
/// A table starts with a header line such as
/// ` displacements (vx,vy,vz) for set LOADED and time  0.1000000E+01`,
/// ` internal energy density (elem, integ.pnt.,energy) for set ALL and time ...` or
/// ` total force (fx,fy,fz) for set FIXED and time ...` (the totals of TOTALS=YES / ONLY) and
/// goes on with rows of numbers until the next line that is not one. Per-node rows start with
/// the node id, per-element rows with the element id and, when the header lists `integ.pnt.`,
/// the integration point; rows of a totals table (header beginning with "total") have no id.
/// Other text of the file (step banners, eigenvalue tables, ...) is passed over.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace hexmap::io {

/// One row of a `.dat` table.
struct DatRow {
    long long id = -1;          ///< node or element id; -1 in a totals table
    int integration_point = 0;  ///< 1-based; 0 when the table has none
    std::vector<double> values; ///< the row's values after its ids
};

/// One table of a `.dat` file.
struct DatBlock {
    std::string quantity;             ///< header text before the parentheses or "for set": "displacements", "total force"
    std::vector<std::string> columns; ///< names in the parentheses without the id names ("vx", "vy", "vz"); may be empty
    std::string set;                  ///< node or element set ("LOADED")
    double time = 0;                  ///< the header's time
    bool totals = false;              ///< the quantity begins with "total"
    std::vector<DatRow> rows;
    int line = 0;                     ///< 1-based line of the header (for messages)
};

/// Reads every table of a CalculiX `.dat` file, in file order.
/// \throw IoError naming the file and line: unreadable file, bytes that are not text, a
/// header whose time is not a number, rows of one table with different numbers of values.
std::vector<DatBlock> read_ccx_dat(const std::filesystem::path& path);
/// As read_ccx_dat, from the file's contents; `name` is used in messages.
std::vector<DatBlock> parse_ccx_dat(std::string_view text, const std::string& name);

/// The last table whose quantity is `quantity` and whose set is `set` (both compared without
/// regard to case), or nullptr.
const DatBlock* last_dat_block(const std::vector<DatBlock>& blocks, std::string_view quantity, std::string_view set);

} // namespace hexmap::io
