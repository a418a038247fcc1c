#pragma once
/// \file fe_export.h
/// \brief Writing a hex mesh as a finite-element model: Abaqus/CalculiX `.inp`, FEBio 4.0 `.feb`,
/// Gmsh 2.2 `.msh`.
///
/// Every format numbers nodes and elements from 1: node i of the HexMesh is node i + 1, element
/// e is element e + 1; for the quadratic types, mid-edge node k (MidEdgeNodes) is node N + k + 1
/// (N: the mesh's nodes). A hex's nodes are written in VTK order (hex.h), which is also the node
/// order of Abaqus C3D8/C3D8R/C3D8I, FEBio hex8 and Gmsh element type 5, so a positively
/// oriented hex keeps a positive volume in every file. A 20-node element lists its corners, then
/// its mid-edge nodes in each format's own order: Abaqus C3D20 and FEBio hex20 (the same as VTK's
/// quadratic hexahedron) take edges 1-2, 2-3, 3-4, 4-1, 5-6, 6-7, 7-8, 8-5, 1-5, 2-6, 3-7, 4-8
/// (1-based corners); Gmsh type 17 takes 1-2, 1-4, 1-5, 2-3, 2-6, 3-4, 3-7, 4-8, 5-6, 5-8, 6-7,
/// 7-8. Coordinates are written as they are, in mm (choose N and MPa for loads and moduli). Like
/// every hexmap writer, these write to a temporary file beside the target and rename it, so a
/// failure leaves no partial file.
///
/// Node sets (the surface nodes, FeRegion::nodes) name corner nodes; for a quadratic type a set
/// also holds the mid-edge node of every mesh edge whose two ends are in it. Ids in sets are
/// written sorted and without repeats.

#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "hexmap/core/blocks.h"

namespace hexmap::io {

/// Element formulation written. Linear types use the mesh's 8 nodes; quadratic types add one node
/// per mesh edge (FeExportOptions::mid_edge), numbered after the corner nodes.
enum class FeElementType {
    c3d8,   ///< full integration (Abaqus/CalculiX C3D8, FEBio hex8, Gmsh 5): stiff in bending
    c3d8r,  ///< reduced integration with hourglass control (C3D8R)
    c3d8i,  ///< incompatible modes (C3D8I): bending right with one element through the thickness
    c3d20,  ///< 20-node quadratic (C3D20, FEBio hex20, Gmsh 17)
    c3d20r, ///< 20-node quadratic, reduced integration (C3D20R)
};

/// Whether `t` is a 20-node type.
constexpr bool is_quadratic(FeElementType t) { return t == FeElementType::c3d20 || t == FeElementType::c3d20r; }

/// The nodes added for quadratic elements: one per distinct edge of the mesh.
struct MidEdgeNodes {
    std::vector<Vec3> points;                    ///< mm; node N + k is points[k] (N: mesh nodes)
    std::vector<std::array<int, 12>> of_element; ///< #E: per element, per edge (hex::edges order), an index into points
};

/// A linear-elastic isotropic material and the elements made of it.
struct FeMaterial {
    std::string name;             ///< a letter, then letters, digits or '_' (at most 64 characters)
    double youngs_modulus = 0;    ///< MPa, > 0
    double poisson_ratio = 0.3;   ///< in (-1, 0.5)
    double density = 0;           ///< t/mm^3 (1 g/cm^3 = 1e-9 t/mm^3); 0: not written
    std::vector<int> elements;    ///< 0-based element indices; every element in at most one material
};

/// A named region: node, element and face sets by 0-based ids. Abaqus: `*NSET`, `*ELSET` and
/// `*SURFACE, TYPE=ELEMENT` (labels S1..S6), each named `name`; FEBio: `<NodeSet>`,
/// `<ElementSet>`, `<Surface>` (quad4, or quad8 for the quadratic types, oriented outward); Gmsh:
/// the faces as quadrangles (type 3, or 16) and the nodes as points (type 15), each in a physical
/// group `name` of its own tag, listed after the hexes; element sets are not carried into Gmsh
/// files (a hex has one physical group there, its block).
struct FeRegion {
    std::string name;                          ///< as FeMaterial::name
    std::vector<int> nodes;                    ///< 0-based node indices (corner nodes)
    std::vector<int> elements;                 ///< 0-based element indices
    std::vector<std::pair<int, int>> faces;    ///< (element, local face 0..5 in hex::faces order)
};

/// Options shared by the finite-element writers.
struct FeExportOptions {
    /// Abaqus: C3D8R instead of C3D8 (as element_type = c3d8r), C3D20R instead of C3D20; not
    /// allowed with c3d8i.
    bool reduced_integration = false;
    FeElementType element_type = FeElementType::c3d8;
    /// Required for the quadratic types (make it with make_mid_edge_nodes); ignored otherwise.
    MidEdgeNodes mid_edge;
    /// Named regions, written after the built-in sets. Names (of regions and materials together)
    /// must differ from ALL, SURFACE, OUTER, BLOCK_<n> and from each other, ignoring case (Abaqus
    /// ignores it).
    std::vector<FeRegion> regions;
    /// Materials with their sections (.inp: `*ELSET` named as the material, `*MATERIAL`,
    /// `*ELASTIC`, `*DENSITY` when > 0, `*SOLID SECTION`; .feb: `<Material>` (isotropic elastic),
    /// the elements split into one `<Elements>` part per material (ids kept) and a `<SolidDomain>`
    /// each; .msh: not carried). When given, every element must be in exactly one material.
    /// Empty: none written (the mesh only).
    std::vector<FeMaterial> materials;
    /// Model name: the Abaqus `*HEADING`, a comment in the FEBio file, the Gmsh physical name when
    /// `block_of` is empty. A letter, then letters, digits or '_' (at most 64 characters).
    std::string part_name = "BONE";
    /// Optional per-node flag (#N entries, 1 = on the bone surface); empty: the nodes of the
    /// mesh's boundary faces.
    std::vector<char> surface_nodes;
};

/// Writes a flat Abaqus input deck (no parts or assembly), readable by CalculiX:
/// `*HEADING` (with the units), `*NODE`, `*ELEMENT, TYPE=C3D8` (C3D8R, C3D8I, C3D20, C3D20R),
/// `*ELSET, ELSET=ALL`, `*ELSET, ELSET=BLOCK_<id>` per block id when `mesh.block_of` is set,
/// `*NSET, NSET=SURFACE` (the surface nodes), `*SURFACE, TYPE=ELEMENT, NAME=OUTER` (the boundary
/// faces with their labels S1..S6), the regions, then the materials with their sections. No
/// step: append it to the file. Data lines hold at most 16 entries and 132 characters (a 20-node
/// element goes on over a second line, the first ending in a comma); a coordinate is written in
/// at most 20 characters (CalculiX reads no more): its shortest exact form when that fits (any
/// mm coordinate from 0.1 to 1e5 in magnitude), else 14 or more significant digits (12 beyond
/// 1e+-99).
/// \throw IoError if the mesh or options are unusable (bad index, non-finite coordinate, wrong
/// array sizes, negative block id, no element, missing or ill-sized `mid_edge` for a quadratic
/// type, a bad region or material name or id, an element in no or in two materials) or the file
/// cannot be written.
void write_abaqus(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// The text write_abaqus writes, for a caller that appends a load step and writes the file itself.
/// \throw IoError as write_abaqus (the name in messages is `name`).
std::string abaqus_text(const HexMesh& mesh, const FeExportOptions& options, const std::string& name = "mesh.inp");

/// Writes an FEBio 4.0 file holding the model's `<Mesh>`: `<Nodes name="AllNodes">`,
/// `<Elements type="hex8" name="Part1">` (hex20 for the quadratic types; one part per material,
/// named as it, when materials are given), `<ElementSet name="BLOCK_<id>">` per block id when
/// `mesh.block_of` is set, `<Surface name="outer">` (the boundary faces as quad4, or quad8,
/// oriented outward), `<NodeSet name="surface">` and the regions; with materials also
/// `<Material>` (before the mesh) and `<MeshDomains>` (after it). Boundary conditions, loads and
/// steps are left to the caller. C3D8R and C3D8I are written as plain hex8.
/// \throw IoError as write_abaqus.
void write_febio(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// Writes a Gmsh 2.2 ASCII mesh: the hexes as element type 5 (17 for the quadratic types) with
/// two tags, physical = elementary = block id + 1 (1 when `mesh.block_of` is empty), and
/// `$PhysicalNames` (`BLOCK_<id>`, or `part_name`). Regions follow the hexes as elements of
/// their own (see FeRegion): region r's faces and nodes take physical tag T + r + 1, T being the
/// largest hex tag. Not carried: the surface node set and outer surface, element regions,
/// materials. C3D8R and C3D8I are written as plain type 5.
/// \throw IoError as write_abaqus.
void write_gmsh(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// Writes by extension (case-insensitive): `.inp` (write_abaqus), `.feb` (write_febio),
/// `.msh` (write_gmsh).
/// \throw IoError for another extension, or as the writer chosen.
void write_fe_mesh(const std::filesystem::path& path, const HexMesh& mesh, const FeExportOptions& options = {});

/// The Abaqus keyword of a type: "C3D8", "C3D8R", "C3D8I", "C3D20" or "C3D20R".
const char* abaqus_element_name(FeElementType t);

/// The type named `name` (case-insensitive: c3d8, c3d8r, c3d8i, c3d20, c3d20r).
/// \throw InvalidInput for another name.
FeElementType parse_fe_element_type(const std::string& name);

/// Boundary faces of a hex mesh (faces that belong to exactly one element) as
/// (element, local face 0..5 in hex::faces order), sorted by element, then local face.
/// \throw InvalidInput if an element refers to a point that does not exist.
std::vector<std::pair<int, int>> boundary_faces(const HexMesh& mesh);

/// Abaqus face label of a C3D8 face: 1..6 for S1..S6, given hexmap's local face 0..5
/// (hex::faces order). \throw InvalidInput if `face` is not in 0..5.
int abaqus_face_label(int face);

} // namespace hexmap::io
