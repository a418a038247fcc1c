#pragma once
/// \file fe_export.h
/// \brief Writing a hex mesh as a finite-element model: Abaqus/CalculiX `.inp`, FEBio 4.0 `.feb`,
/// Gmsh 2.2 `.msh`.
///
/// Every format numbers nodes and elements from 1: node i of the HexMesh is node i + 1, element
/// e is element e + 1. A hex's nodes are written in VTK order (hex.h), which is also the node
/// order of Abaqus C3D8/C3D8R, FEBio hex8 and Gmsh element type 5, so a positively oriented hex
/// keeps a positive volume in every file. Coordinates are written as they are, in mm (choose
/// N and MPa for loads and moduli). Like every hexmap writer, these write to a temporary file
/// beside the target and rename it, so a failure leaves no partial file.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "hexmap/core/blocks.h"

namespace hexmap::io {

/// Options shared by the finite-element writers.
struct FeExportOptions {
    bool reduced_integration = false; ///< Abaqus: C3D8R instead of C3D8
    /// Model name: the Abaqus `*HEADING`, a comment in the FEBio file, the Gmsh physical name when
    /// `block_of` is empty. A letter, then letters, digits or '_' (at most 64 characters).
    std::string part_name = "BONE";
    /// Optional per-node flag (#N entries, 1 = on the bone surface); empty: the nodes of the
    /// mesh's boundary faces.
    std::vector<char> surface_nodes;
};

/// Writes a flat Abaqus input deck (no parts or assembly), readable by CalculiX:
/// `*HEADING` (with the units), `*NODE`, `*ELEMENT, TYPE=C3D8` (or C3D8R), `*ELSET, ELSET=ALL`,
/// `*ELSET, ELSET=BLOCK_<id>` per block id when `mesh.block_of` is set, `*NSET, NSET=SURFACE`
/// (the surface nodes) and `*SURFACE, TYPE=ELEMENT, NAME=OUTER` (the boundary faces with their
/// labels S1..S6). No material or step: append them to the file. Data lines hold at most 16
/// entries and 132 characters; a coordinate is written in at most 20 characters (CalculiX reads
/// no more): its shortest exact form when that fits (any mm coordinate from 0.1 to 1e5 in
/// magnitude), else 14 or more significant digits (12 beyond 1e+-99).
/// \throw IoError if the mesh or options are unusable (bad index, non-finite coordinate, wrong
/// array sizes, negative block id, no element) or the file cannot be written.
void write_abaqus(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// Writes an FEBio 4.0 file holding the model's `<Mesh>`: `<Nodes name="AllNodes">`,
/// `<Elements type="hex8" name="Part1">`, `<ElementSet name="BLOCK_<id>">` per block id when
/// `mesh.block_of` is set, `<Surface name="outer">` (the boundary faces as quad4, oriented
/// outward) and `<NodeSet name="surface">`. Materials, domains and steps are left to the caller.
/// \throw IoError as write_abaqus.
void write_febio(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// Writes a Gmsh 2.2 ASCII mesh: the hexes as element type 5 with two tags, physical =
/// elementary = block id + 1 (1 when `mesh.block_of` is empty), and `$PhysicalNames`
/// (`BLOCK_<id>`, or `part_name`).
/// \throw IoError as write_abaqus.
void write_gmsh(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// Writes by extension (case-insensitive): `.inp` (write_abaqus), `.feb` (write_febio),
/// `.msh` (write_gmsh).
/// \throw IoError for another extension, or as the writer chosen.
void write_fe_mesh(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// Boundary faces of a hex mesh (faces that belong to exactly one element) as
/// (element, local face 0..5 in hex::faces order), sorted by element, then local face.
/// \throw InvalidInput if an element refers to a point that does not exist.
std::vector<std::pair<int, int>> boundary_faces(const HexMesh& mesh);

/// Abaqus face label of a C3D8 face: 1..6 for S1..S6, given hexmap's local face 0..5
/// (hex::faces order). \throw InvalidInput if `face` is not in 0..5.
int abaqus_face_label(int face);

} // namespace hexmap::io
