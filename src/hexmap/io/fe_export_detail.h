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
/// empty or of the right size, block ids >= 0, a valid `part_name`, `mid_edge` of the right size
/// and range for a quadratic type, regions and materials with valid distinct names and ids,
/// every element in exactly one material (when materials are given).
void check_exportable(const HexMesh& mesh, const FeExportOptions& options, const std::string& name);

/// The type written: `element_type`, with `reduced_integration` turning c3d8 into c3d8r and
/// c3d20 into c3d20r.
FeElementType written_type(const FeExportOptions& options);

/// Nodes in the file: the mesh's, plus the mid-edge nodes for a quadratic type.
std::size_t node_count(const HexMesh& mesh, const FeExportOptions& options);

/// Position of node `i` (0-based, < node_count), mm.
const Vec3& node_point(const HexMesh& mesh, const FeExportOptions& options, std::size_t i);

/// 0-based nodes of element `e`: the 8 corners in VTK order, then for a quadratic type the 12
/// mid-edge nodes (N + k) in VTK's quadratic order (the edges 0-1, 1-2, 2-3, 3-0, 4-5, 5-6, 6-7,
/// 7-4, 0-4, 1-5, 2-6, 3-7), which is also Abaqus's C3D20 and FEBio's hex20 order.
std::vector<int> element_nodes(const HexMesh& mesh, const FeExportOptions& options, std::size_t e);

/// 0-based nodes of local face `f` of element `e`, counter-clockwise seen from outside: its 4
/// corners in hex::faces order, then for a quadratic type the mid-edge nodes of its sides
/// (c0-c1, c1-c2, c2-c3, c3-c0): the order of FEBio quad4/quad8 and Gmsh types 3/16.
std::vector<int> face_nodes(const HexMesh& mesh, const FeExportOptions& options, int e, int f);

/// Sorted 0-based ids of the node set whose corner nodes are flagged in `corner` (#N), with the
/// mid-edge nodes of edges whose ends are both flagged for a quadratic type.
std::vector<int> node_set(const HexMesh& mesh, const FeExportOptions& options, const std::vector<char>& corner);

/// `ids` sorted, without repeats.
std::vector<int> sorted_unique(std::vector<int> ids);

/// The faces of a region, sorted, without repeats.
std::vector<std::pair<int, int>> sorted_unique(std::vector<std::pair<int, int>> faces);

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
