#pragma once
/// \file meshing.h
/// \brief Hex meshing of a building-block structure (IA-FEMesh's step): a seeded node grid per
/// block by transfinite (Gordon-Hall) interpolation, exterior nodes projected onto the bone
/// surface, interior re-interpolated from the projected boundary, and the nodes that blocks
/// share created once by topology, never merged by a distance tolerance.
///
/// Numbering depends only on the blocks' topology and seeds: the same template with the same
/// seeds gives the same node and element ids on every subject.

#include <vector>

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"

namespace hexmap {

/// How exterior nodes are put on the surface.
enum class Projection {
    /// the closest point of the surface (IA-FEMesh's choice), unless it faces away from the
    /// block face (the far side of a thin plate): then the hit along the normal
    closest_point,
    normal,        ///< along the block face normal, falling back to the closest point
    none,          ///< leave nodes where transfinite interpolation puts them
};

/// How nodes off the surface follow the projected boundary.
enum class InteriorPlacement {
    /// Gordon-Hall transfinite interpolation inside each block from its faces, interior faces
    /// from their (straight) edges: IA-FEMesh's way. Concave bone regions fold thin outer layers.
    transfinite,
    /// The projection displacement of the boundary nodes spread through the whole mesh as a
    /// discrete harmonic field, added to the transfinite positions of the unprojected blocks:
    /// interior faces and edges bend with the surface. The Laplacian is the finite-element one
    /// of the unprojected mesh (hex_laplacian_neighbours), so the field is harmonic in space:
    /// across a thin outer layer the inner nodes follow the surface nodes next to them. (With
    /// uniform weights over the graph, 1.8% of the IA-FEMesh phalanx's elements at its own
    /// seeds fold instead of 0.3%.)
    harmonic,
};

/// Options of mesh_blocks.
struct MeshingOptions {
    Projection projection = Projection::closest_point;
    InteriorPlacement interior = InteriorPlacement::harmonic;
    int harmonic_sweeps = 400; ///< at most; stops earlier when the field settles
    long long max_elements = 5'000'000; ///< refuse seeds asking for more (memory guard)
};

/// Outcome of mesh_blocks.
struct MeshingResult {
    HexMesh mesh;                   ///< elements in block order, then k, j, i inside a block
    std::vector<char> surface_node; ///< per node: 1 on the exterior of the structure
    /// Per element: its (i, j, k) position in its block's grid.
    std::vector<std::array<int, 3>> element_position;
};

/// Meshes `blocks` with their seeds (`blocks.seeds`, consistent along chords). `surface` may be
/// null only with Projection::none.
/// \throw InvalidInput if the seeds are missing or inconsistent (the message names two blocks
/// of the conflicting chord), or the surface is missing.
MeshingResult mesh_blocks(const BlockStructure& blocks, const SurfaceIndex* surface, const MeshingOptions& options = {},
                          const ProgressCallback& progress = {});

} // namespace hexmap
