#pragma once
/// \file hex_optimization.h
/// \brief Untangling and quality optimisation of hexahedra by local vertex moves, with vertices
/// that must stay on a surface sliding on it.
///
/// Each vertex in turn minimises sum over the 9 Jacobian sample points (8 corners and centre, as
/// Verdict's scaled Jacobian) of its hexes of max(0, target - q)^2, q the scaled Jacobian there
/// (a barrier-free energy in the spirit of Knupp's untangling functions, so it works from
/// inverted elements too). A move is kept only if it lowers that energy and does not lower the
/// worst quality around the vertex, so the minimum scaled Jacobian never gets worse. Then
/// polishing raises the worst quality around each vertex still below the target by direct
/// search, and (with `lp_moves`) where that finds no move for a vertex, by a small linear
/// program on its position (Freitag and Plassmann's local untangling, on the scaled Jacobians
/// linearised there).

#include <vector>

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/types.h"

namespace hexmap {

/// What a vertex may do during optimisation.
enum class VertexRole : char {
    free = 0,       ///< moves anywhere
    on_surface = 1, ///< moves, then is put back on the surface (closest point)
    fixed = 2,      ///< never moves
};

/// Options of optimize_hexes.
struct HexOptimizationOptions {
    double target_quality = 0.3; ///< scaled Jacobian every sample point should reach [0, 1]
    int max_sweeps = 100;        ///< passes over the vertices still below the target
    /// First trial step, as a fraction of the shortest edge at the vertex.
    double initial_step = 0.25;
    /// A stage stops after this many sweeps without the minimum gaining 1e-3 or fewer hexes
    /// inverted (the first stage, with hexes inverted, after three times as many; polishing
    /// after as many).
    int patience = 15;
    /// In polishing, a vertex that direct search cannot move tries the move that a small linear
    /// program finds (Freitag and Plassmann's local untangling). Off by default: on bones it
    /// untangles some meshes and leaves others worse, so improvement uses it in one last round.
    bool lp_moves = false;
    /// When > 0 (dimensionless, >= 1), no move of a vertex none of whose hexes is inverted raises
    /// the largest edge ratio of its hexes above this or above what it was before the move,
    /// whichever is larger: the scaled Jacobian does not see an element flattened into a thin
    /// slab with square corners, which moves that raise the worst corner can make. Around an
    /// inverted hex untangling comes first. 0: no such limit.
    double max_edge_ratio = 0;
    /// Moves may not take an edge below this length (mm), or below the length it had when the
    /// optimisation started if that was shorter: the verdict calls an element with an edge
    /// under a fraction of the mesh's median edge nearly collapsed
    /// (QualityOptions::near_collapsed_edge_fraction), and its scaled Jacobian does not show
    /// it; improvement sets this to ImproveOptions::min_edge_fraction times the median edge.
    /// >= 0; 0: no such limit.
    double min_edge_length = 0;
};

/// Outcome of optimize_hexes.
struct HexOptimizationResult {
    double min_quality_before = 0; ///< minimum scaled Jacobian over the hexes
    double min_quality_after = 0;
    int inverted_before = 0;       ///< hexes with scaled Jacobian <= 0
    int inverted_after = 0;
    int sweeps = 0;
    int moves = 0;                 ///< accepted vertex moves
    bool target_reached = false;   ///< every hex reached `target_quality`
};

/// Moves the vertices of `points` (in place, mm) to raise the scaled Jacobian of `hexes`.
/// `roles` has one entry per point (empty: all free). `surface` is needed when any role is
/// on_surface. Deterministic.
HexOptimizationResult optimize_hexes(std::vector<Vec3>& points, const std::vector<Hex>& hexes,
                                     const std::vector<VertexRole>& roles, const SurfaceIndex* surface,
                                     const HexOptimizationOptions& options = {},
                                     const ProgressCallback& progress = {});

} // namespace hexmap
