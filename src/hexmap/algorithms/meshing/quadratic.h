#pragma once
/// \file quadratic.h
/// \brief Mid-edge nodes that turn a linear hex mesh into 20-node (serendipity) elements, the
/// ones on the bone's surface put onto it, so that the element faces follow the curved surface.

#include <array>
#include <vector>

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/blocks.h"
#include "hexmap/io/fe_export.h"

namespace hexmap {

/// Options of make_mid_edge_nodes.
struct MidEdgeOptions {
    /// When set, the mid-edge nodes of boundary edges go to the closest point of this surface
    /// (not owned; must outlive the call). Null: every mid-edge node stays at its edge's midpoint.
    const SurfaceIndex* surface = nullptr;
    /// Per node (#N), 1 = on the bone surface (MeshingResult::surface_node); empty: the nodes of
    /// the mesh's boundary faces. A boundary edge is an edge of a boundary face whose two ends are
    /// surface nodes.
    std::vector<char> surface_nodes;
};

/// Outcome of make_mid_edge_nodes.
struct MidEdgeResult {
    io::MidEdgeNodes nodes;     ///< for FeExportOptions::mid_edge
    int boundary_edges = 0;     ///< mid-edge nodes that were candidates for the surface
    int projected = 0;          ///< of them, moved onto the surface
    /// of them, kept at the midpoint: the move would have made the Jacobian determinant of an
    /// element holding the edge non-positive at a sample point (quadratic_hex_min_jacobian)
    int kept_straight = 0;
    double max_move = 0;        ///< largest distance a node moved onto the surface, mm
};

/// One node per distinct mesh edge, numbered deterministically (elements in order, their edges
/// in hex::edges order, the first occurrence of an edge taking the next number), placed at the
/// edge's midpoint; with `options.surface`, boundary mid-edge nodes, in number order, each go to
/// the closest surface point unless that inverts an element (see MidEdgeResult::kept_straight).
/// \throw InvalidInput if an element refers to a node that does not exist or `surface_nodes` has
/// the wrong size.
MidEdgeResult make_mid_edge_nodes(const HexMesh& mesh, const MidEdgeOptions& options = {});

/// Smallest Jacobian determinant of a 20-node serendipity hexahedron over its corners, its 2x2x2
/// Gauss points and the rest of the 3x3x3 lattice (edge and face midpoints, centre: the corners
/// alone miss a mid-edge node pulled across the element), in parametric coordinates [-1, 1]^3
/// (so a cube of side a gives a^3 / 8), mm^3. `x`: the 8 corners in VTK order, then the mid-edge nodes in hex::edges order.
/// Non-positive: the element is inverted somewhere.
double quadratic_hex_min_jacobian(const std::array<Vec3, 20>& x);

} // namespace hexmap
