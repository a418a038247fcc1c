#pragma once
/// \file mesh_io.h
/// \brief Reading and writing finished hex meshes, format by extension.

#include <filesystem>
#include <vector>

#include "hexmap/core/blocks.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/io.h"

namespace hexmap::io {

/// Reads a hex mesh by extension: `.vtk` (legacy) or `.vtu`, with `block_of` from a cell array
/// named `block_id` (hexmap's) when the file has one; `.inp`, `.msh` or `.feb` (fe_import.h).
/// \throw IoError as read_hex_grid or read_fe_mesh.
HexMesh read_hex_mesh(const std::filesystem::path& path);

/// Options of write_hex_mesh.
struct MeshWriteOptions {
    FeExportOptions fe;                  ///< for .inp, .feb, .msh
    std::vector<CellArray> cell_data;    ///< extra cell arrays for .vtk / .vtu
    std::vector<CellArray> point_data;   ///< point arrays (one tuple per node) for .vtk / .vtu
    bool quality_arrays = true;          ///< .vtk / .vtu: add `scaled_jacobian` per element
};

/// Writes `mesh` by extension: `.vtu`, `.vtk` (legacy 4.2; both with `block_id` and
/// `scaled_jacobian` cell data), `.inp` (Abaqus), `.feb` (FEBio 4.0), `.msh` (Gmsh 2.2).
/// \throw IoError for an unknown extension or a failed write (no partial file is left).
void write_hex_mesh(const std::filesystem::path& path, const HexMesh& mesh, const MeshWriteOptions& options = {});

/// True when write_hex_mesh knows the extension of `path`.
bool is_mesh_format(const std::filesystem::path& path);

} // namespace hexmap::io
