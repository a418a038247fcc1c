#pragma once
/// \file improvement.h
/// \brief Mesh improvement with the boundary kept on the bone surface: boundary nodes are put on
/// the surface, then untangling and quality optimisation (hex_optimization.h) move interior
/// nodes freely and slide boundary nodes on the surface.

#include <vector>

#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/improvement/hex_optimization.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/algorithms/improvement/untangle.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"

namespace hexmap {

/// Options of improve_mesh.
struct ImproveOptions {
    double target_min_sj = 0.5; ///< goal for the minimum scaled Jacobian, [0, 1)
    int max_sweeps = 300;       ///< passes over the vertices of elements below the goal
    bool project_boundary = true; ///< first move boundary nodes onto the surface (closest point)
    /// Passes of surface coverage relaxation: each boundary node moves (on the surface) halfway
    /// to the area centroid of the surface points nearer to it than to any other boundary node
    /// (a Lloyd step on the surface), so parts of the bone that no node reached pull nodes in.
    int coverage_passes = 8;
    /// Gap closing, after coverage relaxation: each surface vertex farther than this (mm) from
    /// the mesh boundary pulls one of its nearest boundary nodes onto itself, or else as far
    /// towards it on the surface (3/4, 1/2, 1/4 of the way) as keeps every element around that
    /// node at a scaled Jacobian of at least `gap_min_sj` (a fixed level: a node whose elements
    /// are below it moves only where that lifts them to it); after optimisation once more, those
    /// nodes then staying where they are. This brings nodes onto sharp rims and into pits that
    /// relaxation leaves short. 0: off.
    double gap_distance = 0.5;
    double gap_min_sj = 0.35; ///< see `gap_distance`, (0, 1)
    /// After the boundary went onto the surface, was spread and its gaps closed, the interior
    /// nodes follow the surface nodes' moves as a harmonic field (finite-element Laplacian of
    /// the mesh as the round got it); kept when that leaves fewer elements inverted, or as many
    /// and a higher minimum scaled Jacobian. Left behind, the nodes under a surface node that
    /// slid farther than the layer under it is thick shear that layer's elements flat.
    bool carry_interior = true;
    /// A gap move may not take the largest edge ratio (longest over shortest edge) of the
    /// elements around the node above this, or above what it was if that is more: pulled onto
    /// a surface vertex next to another node, a node leaves a nearly collapsed element whose
    /// scaled Jacobian does not show it. >= 1.
    double gap_max_edge_ratio = 20.0;
    int gap_passes = 6;       ///< passes of gap closing (each rebuilds the mesh boundary)
    /// After the rounds, elements whose edge ratio (longest over shortest edge) is above this
    /// have the ends of their shortest edge moved towards their neighbours' mean (on the surface
    /// for surface nodes), where that lowers the ratio around the node without taking its
    /// worst scaled Jacobian below `target_min_sj` (or the mesh's minimum, if lower). Nearly
    /// collapsed elements have a fine scaled Jacobian and are useless for FE. Up to 10 passes;
    /// no move lowers the input's minimum scaled Jacobian or inverts an element. The optimiser's
    /// moves keep to it too (HexOptimizationOptions::max_edge_ratio). 0 (off) or >= 1.
    double max_edge_ratio = 20.0;
    /// The relief of nearly collapsed elements (see `max_edge_ratio`) also takes elements with
    /// an edge shorter than this fraction of the mesh's median edge, the
    /// verdict's near-collapsed rule (QualityOptions::near_collapsed_edge_fraction): a thin
    /// slab under the surface can have edges of 0.04 mm in a mesh of 0.9 mm with an edge ratio
    /// under 20. Those moves must lengthen that edge, leave no edge at the node shorter than the
    /// shortest there was, and not raise the largest edge ratio around the node above
    /// `max_edge_ratio` (or above what it was). The optimiser's moves keep to it too
    /// (HexOptimizationOptions::min_edge_length, this fraction of the median edge): no edge
    /// gets shorter than that, or than it was if it already is. [0, 1); 0: off.
    double min_edge_fraction = 0.05;
    /// The relief after the rounds (not the one within global smoothing, which keeps to the
    /// goal) may take the elements around a node down to this fraction of `target_min_sj` (not
    /// below the mesh's minimum if that is lower, nor below the input's):
    /// a nearly collapsed element fails the verdict, a minimum of 0.35 instead of 0.5 does not
    /// (its goal is 0.3). Held at the goal, the relief left an element of edge ratio 24.7 (a
    /// 0.05 mm edge on the surface) in a mesh of minimum 0.500. (0, 1].
    double relief_sj_fraction = 0.7;
    /// When elements are still inverted after a round (all of the above), or the minimum scaled
    /// Jacobian is still below `restart_below_sj`, start another from the best mesh so far, at
    /// most this many times: the boundary spread afresh and the optimiser's patience reset often
    /// untangle what a round left. The best round is returned (fewest inverted elements, then
    /// the highest minimum). A round that gains nothing ends the rounds, since the next would
    /// start from the same mesh and repeat it. >= 0.
    int restarts = 3;
    /// Rounds go on (see `restarts`) while the minimum scaled Jacobian is below this, [0, 1);
    /// 0: only while elements are inverted.
    double restart_below_sj = 0.0;
    /// When the rounds end with elements still inverted, one more round from the best mesh in
    /// which the optimiser's polishing also uses linear-programming moves
    /// (HexOptimizationOptions::lp_moves); kept only if it is better (fewer inverted, then a
    /// higher minimum), so no result gets worse.
    bool lp_round = true;
    /// When the rounds leave elements inverted, the vertices around them move together
    /// (untangle_hexes: a foldover-free energy minimised over all of them at once, surface
    /// nodes sliding on the surface), then the optimiser runs again; kept only if better (fewer
    /// inverted, then a higher minimum). Before the linear-programming round.
    bool global_untangling = true;
    /// When no element is inverted but the minimum scaled Jacobian is below 0.98 `target_min_sj`
    /// or the largest edge ratio above `max_edge_ratio` after the relief of nearly collapsed
    /// elements: first the optimiser and the relief once more, every surface node sliding (gap
    /// closing's held nodes too, which may open a gap it closed a little), often all it takes;
    /// then, while still short, the vertices of the elements within 0.2 of the minimum (below
    /// 0.98 `target_min_sj`) or above `max_edge_ratio` (and two rings around) minimise together
    /// the untangler's energy, nearly a barrier, each sample's raised to the 4th power so that
    /// the worst weigh most (untangle_hexes with barrier_when_valid and power 4; elements below
    /// the target and thin slabs are asked to become cubes, the others keep their shape); then
    /// the optimiser and the relief run again, up to 3 times while they gain. A pass is kept only
    /// if nothing inverts, the minimum does not fall and the largest edge ratio does not rise
    /// above `max_edge_ratio` (or above what it was). Per-vertex moves stop where every move
    /// of a vertex lowers one of its elements; moving the vertices together opens them.
    /// Measured with `hexmap blocks`' default template of the TLEM2 MRI right femur on the 14
    /// other femurs (lefts mirrored): every one reaches min SJ 0.500 (before: 2 at 0.50, the
    /// others 0.35-0.498), in about the same time; on phalanges nothing changes.
    bool global_smoothing = true;
    /// When at most this many elements are still inverted after global untangling, the surface
    /// nodes of those elements may leave the surface, and untangling and the optimiser run once
    /// more; kept only if better. Where a corner of an element has all four of its nodes on the
    /// surface and that corner is folded (over a rim or a part thinner than the elements),
    /// sliding on the surface cannot open it; a node a little off the surface can. Then each
    /// released node goes back onto the surface, or as far towards it (3/4, 1/2, 1/4 of the
    /// way) as keeps the elements around at a scaled Jacobian of at least 0.4 x target_min_sj
    /// (or as they are, if lower). The nodes
    /// released, and how far off they end, are reported (ImproveResult::released_nodes,
    /// ImproveResult::released_off_surface); the verdict of `run` names a boundary node off the
    /// surface. 0: never.
    int release_at_most = 20;
    /// Give up after the first round when it leaves at least `give_up_count` elements inverted
    /// and at least this fraction of all of them: the later rounds, the untangling and the
    /// linear-programming round are skipped (ImproveResult::gave_up). The mesh then starts too
    /// far from a valid one; what is wrong is the fit of the template to this bone. Measured: on
    /// 17 cervical vertebrae with a template of another one, every first round left 320-410 of
    /// 32069 elements (1.0-1.3%) inverted and no run became valid in 300 s; on femurs and
    /// phalanges, first rounds left at most 10 inverted. [0, 1); 0: never give up.
    double give_up_fraction = 0.005;
    int give_up_count = 100; ///< see give_up_fraction, >= 1
};

/// Outcome of improve_mesh.
struct ImproveResult {
    double min_sj_input = 0;   ///< as given
    double min_sj_before = 0;  ///< after putting the boundary on the surface, spreading it and gap closing
    double min_sj_after = 0;
    int inverted_input = 0;
    int inverted_after = 0;
    bool goal_reached = false; ///< min_sj_after >= target_min_sj
    bool kept_input = false;   ///< the result was worse than the input, so the input was returned
    int gap_moves = 0;         ///< moves of gap closing (a node may move in several passes)
    int collapse_relief_moves = 0; ///< node moves relieving nearly collapsed elements (max_edge_ratio)
    int rounds = 1;            ///< rounds run (1 + restarts used, + the linear-programming round)
    bool lp_round_kept = false; ///< the linear-programming round was run and was better
    HexOptimizationResult optimization;
    int untangling_runs = 0;   ///< times global untangling ran (ImproveOptions::global_untangling)
    UntangleResult untangling; ///< what it did: before as at its first run, after as at its last
    bool untangling_kept = false; ///< its result was better and was kept
    bool smoothing_kept = false;  ///< global smoothing (ImproveOptions::global_smoothing) was run and kept
    int released_nodes = 0;           ///< surface nodes let off the surface (ImproveOptions::release_at_most)
    double released_off_surface = 0;  ///< mm, the farthest of them from the surface at the end
        /// The first round left so many elements inverted that the rest was skipped
    /// (ImproveOptions::give_up_fraction).
    bool gave_up = false;
    /// mm, how far the surface nodes moved from where they were given (along the surface, as a
    /// straight distance): what improvement did to where mapping put them
    DistanceStats boundary_slide;
    int below_goal_count = 0;    ///< elements still below the goal
    std::vector<int> below_goal; ///< the worst of them (at most 100, worst first)
};

/// Improves `mesh` in place. `surface_nodes` (one flag per node, may be empty) marks the nodes
/// that must stay on the surface; empty means the nodes of the mesh's boundary faces.
/// Never returns a mesh whose minimum scaled Jacobian is below the input's. Deterministic.
ImproveResult improve_mesh(HexMesh& mesh, const SurfaceIndex& surface, const std::vector<char>& surface_nodes,
                           const ImproveOptions& options = {}, const ProgressCallback& progress = {});

} // namespace hexmap
