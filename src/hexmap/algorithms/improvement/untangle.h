#pragma once
/// \file untangle.h
/// \brief Global untangling of hexahedra: all vertices near the inverted elements move at once.
///
/// Per-vertex moves (hex_optimization.h) lock when every move of a vertex would invert one of
/// its neighbours, for instance when several vertices have been folded together. Here the
/// vertices of a region around the inverted elements minimise together the regularised elliptic
/// energy of Garanzha, Kaporin, Kudryavtseva, Protais, Ray and Sokolov ("Foldover-free maps in
/// 50 lines of code", ACM TOG 40(4), 2021):
///
///     E = sum over samples of (1 - theta) |J|^2 / chi(det J, eps)^(2/3)
///                            + theta (1 + det^2 J) / chi(det J, eps),
///     chi(D, eps) = (D + sqrt(eps^2 + D^2)) / 2,
///
/// with J the Jacobian of a sample relative to a cube of the element's size, and eps lowered
/// from one minimisation (L-BFGS) to the next as det J of the worst sample allows, so that
/// the energy becomes a barrier against inversion. It stops once every sample is positive:
/// raising the minimum further is the quality optimiser's work. On a valid region
/// (`barrier_when_valid`, with a `power` above 1) one minimisation smooths it instead: the
/// energy then makes folding very costly from the start and weighs the worst samples most. The samples of
/// a hex are Verdict's nine Jacobian points (its 8 corner tetrahedra and its centre), so a hex
/// whose samples are all positive has a positive scaled Jacobian.
///
/// Vertices on the surface move held near it by a penalty on their squared distance to it, and
/// are put back on it (closest point) after each minimisation; fixed vertices and every vertex outside the region stay
/// where they are.

#include <limits>
#include <vector>

#include "hexmap/algorithms/improvement/hex_optimization.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/types.h"

namespace hexmap {

/// Options of untangle_hexes.
struct UntangleOptions {
    /// Elements whose scaled Jacobian is at most this seed the region that moves, [0, 1).
    double seed_below_sj = 0.0;
    /// Elements whose edge ratio (longest over shortest edge) is above this seed it too, >= 1.
    double seed_above_edge_ratio = std::numeric_limits<double>::infinity();
    /// Layers of elements around the seeds (sharing a vertex) added to the region, >= 1. The
    /// vertices of the region that no element outside it uses are the ones that move.
    int rings = 3;
    /// Elements of at least this scaled Jacobian are their own reference shape (they only move
    /// as far as their neighbours need); the others are asked to become cubes of their mean
    /// edge (at least half the region's median). (seed_below_sj, 1].
    double own_shape_above_sj = 0.3;
    /// An element whose edge ratio (longest over shortest edge) is above this is asked to become
    /// a cube even when its scaled Jacobian is good (a thin slab), >= 1.
    double own_shape_max_edge_ratio = std::numeric_limits<double>::infinity();
    /// Weight of the volume term against the shape term, (0, 1).
    double theta = 0.5;
    /// Weight of the squared distance of a surface vertex to the surface (in units of the
    /// region's median element size) against the energy of one Jacobian sample (about 2.5 for a
    /// cube), > 0.
    double surface_weight = 1;
    /// When every sample of the region is positive at the start (smoothing a valid mesh), eps
    /// starts at 1% of the smallest normalised det instead of at least 0.01, so that folding a
    /// sample costs very much from the first step (a result with more inverted elements is
    /// refused all the same).
    bool barrier_when_valid = false;
    /// Each sample's energy e enters as 2.5 (e / 2.5)^power (2.5: about a cube's), so that with
    /// power > 1 the worst samples weigh most, as when smoothing for the minimum. >= 1.
    double power = 1;
    int max_outer = 20;   ///< minimisations (eps steps) at most; it stops once every sample is positive
    int max_inner = 300;  ///< L-BFGS iterations per minimisation at most
};

/// Outcome of untangle_hexes.
struct UntangleResult {
    int inverted_before = 0; ///< hexes with scaled Jacobian <= 0
    int inverted_after = 0;
    double min_sj_before = 0;
    double min_sj_after = 0;
    int region_elements = 0; ///< elements of the region
    int moving_vertices = 0; ///< vertices that were free to move
    int outer_iterations = 0;
    bool kept_input = false; ///< the result had more inverted hexes, so the input was kept
};

/// Untangles `hexes` (in place on `points`, mm) around its elements of scaled Jacobian at most
/// `options.seed_below_sj` (and of edge ratio above `options.seed_above_edge_ratio`). `roles`
/// as for optimize_hexes (empty: all free); `surface` is needed when a role is on_surface. The input is kept when the result would have more inverted hexes
/// (or as many and a lower minimum). Deterministic.
UntangleResult untangle_hexes(std::vector<Vec3>& points, const std::vector<Hex>& hexes,
                              const std::vector<VertexRole>& roles, const SurfaceIndex* surface,
                              const UntangleOptions& options = {}, const ProgressCallback& progress = {});

} // namespace hexmap
