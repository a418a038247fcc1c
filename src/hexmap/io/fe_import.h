#pragma once
/// \file fe_import.h
/// \brief Reading hex meshes from finite-element input files: Abaqus/CalculiX `.inp` (a flat
/// deck), Gmsh 2.2 ASCII `.msh`, FEBio `.feb` (2.5 to 4.0). The files hexmap writes read back
/// as they were written (fe_export.h); other writers' files of the same kinds read too.
///
/// Nodes and elements are numbered in file order from 0, whatever ids the file gives them.
/// Solid elements must be 8-node hexahedra; a file with another kind of solid element is
/// refused with its type named. Elements of lower dimension (Abaqus shells, membranes, beams;
/// Gmsh points, lines, triangles and quadrangles) are skipped. `block_of` comes from element
/// sets named `BLOCK_<id>` (Abaqus `*ELSET` or the ELSET of `*ELEMENT`, FEBio `<ElementSet>`,
/// Gmsh physical names) when every element is in one; it is left empty otherwise. Coordinates
/// are taken as they are (hexmap works in mm).

#include <filesystem>
#include <string>
#include <string_view>

#include "hexmap/core/blocks.h"

namespace hexmap::io {

/// Reads a flat Abaqus input deck: `*NODE`, `*ELEMENT, TYPE=C3D8...` (C3D8, C3D8R, C3D8I,
/// C3D8H and their combinations), `*ELSET` (with or without GENERATE); keywords are
/// case-insensitive, keyword lines ending in a comma go on on the next line, data lines of an
/// element too, and other keywords' data are skipped. `*PART`, `*INSTANCE`, `*INCLUDE` and the
/// keywords that generate, copy or map nodes or elements (`*NGEN`, `*NFILL`, `*NCOPY`, `*NMAP`,
/// `*ELGEN`, `*ELCOPY`, `*SYSTEM`) are refused: export a flat file that lists every node and
/// element.
/// \throw IoError naming the file and line: unreadable file, another element type, a node
/// reference without a node, a repeated id, a non-finite coordinate, no element.
HexMesh read_abaqus(const std::filesystem::path& path);
HexMesh parse_abaqus(std::string_view text, const std::string& name);

/// Reads a Gmsh 2.x ASCII mesh (`$MeshFormat` 2.0 to 2.2): hexahedra are element type 5;
/// types 1-3, 8-10, 15, 16 and 20-28 (dimension 0 to 2) are skipped, any other type refused.
/// \throw IoError as read_abaqus; also for a binary file or a format version of 3 or more.
HexMesh read_gmsh(const std::filesystem::path& path);
HexMesh parse_gmsh(std::string_view text, const std::string& name);

/// Reads the `<Nodes>` and `<Elements type="hex8">` of an FEBio file (`<node id="">x,y,z`,
/// `<elem id="">n1,...,n8`; before version 2, `<Elements>` without a type and `<hex8 id="">`),
/// and `<ElementSet name="BLOCK_<id>">` as a list of element ids (4.0) or of `<e id="">` (3.0)
/// or `<elem id="">` (2.5).
/// \throw IoError as read_abaqus.
HexMesh read_febio(const std::filesystem::path& path);
HexMesh parse_febio(std::string_view text, const std::string& name);

/// Reads by extension (case-insensitive): `.inp`, `.msh`, `.feb`.
/// \throw IoError for another extension, or as the reader chosen.
HexMesh read_fe_mesh(const std::filesystem::path& path);

} // namespace hexmap::io
