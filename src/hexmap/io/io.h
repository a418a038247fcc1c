#pragma once
/// \file io.h
/// \brief Reading and writing surfaces, building-block structures and hex meshes.
///
/// Every reader throws hexmap::IoError whose message starts with the file name and says what
/// is wrong (truncated, garbage, unsupported variant, wrong cell type...). Every writer writes
/// to a temporary file beside the target and renames it, so a failure leaves no partial file.
/// Units are whatever the file holds; hexmap treats them as mm.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "hexmap/core/blocks.h"
#include "hexmap/core/surface.h"

namespace hexmap::io {

/// Reads a triangle surface, format chosen by extension (case-insensitive):
/// `.stl` (binary or ASCII, detected from content), `.obj`, `.ply` (ASCII, binary little or
/// big endian), `.vtk` (legacy polydata, ASCII or binary, versions 2.0 to 5.1), `.vtp`.
/// Polygons with more than 3 vertices are fan-triangulated. Points that are exactly equal
/// are welded into one (STL stores every triangle's corners separately).
/// \throw IoError if the file cannot be read or parsed, or holds no triangle.
TriangleSurface read_surface(const std::filesystem::path& path);

/// Parses surface file contents already in memory; `format` is the extension without the dot
/// ("stl", "obj", "ply", "vtk"); `name` is used in error messages. (Used by the fuzz targets.)
/// \throw IoError as read_surface.
TriangleSurface parse_surface(std::string_view bytes, std::string_view format, const std::string& name);

/// Writes a surface as binary STL.
/// \throw IoError on failure (no partial file is left).
void write_stl(const std::filesystem::path& path, const TriangleSurface& surface);

/// A cell-data (or point-data) array of a grid: `components` values per cell (point), row-major.
struct CellArray {
    std::string name;
    int components = 1;
    std::vector<double> values; ///< #cells * components values
};

/// A hexahedral unstructured grid as stored in a file.
struct HexGrid {
    std::vector<Vec3> points;
    std::vector<Hex> cells;             ///< VTK vertex order
    std::vector<CellArray> cell_data;   ///< every cell-data array of the file
    /// Point-data arrays (one tuple per point): written to both formats, read from `.vtu` only.
    std::vector<CellArray> point_data;
    /// Legacy VTK: the title line (read and written; "hexmap" when empty). Not kept in .vtu.
    std::string title;
};

/// Reads a hexahedral unstructured grid: `.vtk` (legacy, versions 2.0 to 5.1, ASCII or binary,
/// including the OFFSETS/CONNECTIVITY layout of 5.1) or `.vtu`.
/// \throw IoError if unreadable, if a cell is not a VTK_HEXAHEDRON (the message names the
/// first offending cell id and its type), or if a coordinate is not finite.
HexGrid read_hex_grid(const std::filesystem::path& path);

/// Parses legacy VTK unstructured-grid contents already in memory (used by the fuzz target).
/// \throw IoError as read_hex_grid.
HexGrid parse_legacy_hex_grid(std::string_view bytes, const std::string& name);

/// Reads a building-block structure (read_hex_grid plus the `Mesh_Seed` array when present:
/// 3 components per block, each an integer >= 2; and, from a legacy title written by
/// write_blocks, BlockStructure::surface_checksum).
/// \throw IoError as read_hex_grid, or if `Mesh_Seed` has the wrong shape or values.
BlockStructure read_blocks(const std::filesystem::path& path);

/// Writes a hex grid by extension: `.vtk` (legacy 4.2 ASCII, double coordinates, cell arrays
/// as FIELD data; readable by IA-FEMesh and ParaView) or `.vtu` (VTK XML).
/// Integer-valued arrays named `Mesh_Seed` or ending in `_id` are written as int.
/// \throw IoError on failure (no partial file is left) or for an unknown extension.
void write_hex_grid(const std::filesystem::path& path, const HexGrid& grid);

/// Writes a building-block structure with its `Mesh_Seed` (when `blocks.seeds` is not empty) and,
/// in a legacy file's title, its surface_checksum ("hexmap template; surface CHECKSUM").
void write_blocks(const std::filesystem::path& path, const BlockStructure& blocks);

/// True when write_hex_grid (and write_blocks) know the extension of `path`.
bool is_hex_grid_format(const std::filesystem::path& path);

} // namespace hexmap::io
