#include <algorithm>
#include <iostream>
#include <limits>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/enclose.h"
#include "hexmap/algorithms/improvement/hex_optimization.h"
#include "hexmap/algorithms/improvement/improvement.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"

namespace hexmap {
namespace {

double min_sj(const HexMesh& m)
{
    double q = 1;
    for (const Hex& h : m.elements)
        q = std::min(q, hex_scaled_jacobian(hex::corners_of(m.points, h)));
    return q;
}

HexMesh box_mesh(int n, const Vec3& lo, const Vec3& hi)
{
    const BlockStructure b = test::make_box_blocks(1, 1, 1, lo, hi, {n + 1, n + 1, n + 1});
    return mesh_blocks(b, nullptr, {Projection::none}).mesh;
}

/// The surface of the cube [0, 4]^3, two triangles per side.
TriangleSurface cube_surface() { return test::box_surface(Vec3(0, 0, 0), Vec3(4, 4, 4)); }

/// The 4x4x4 mesh of the cube [0, 4]^3 with its interior nodes scrambled by up to
/// `amplitude` / 2 mm per axis (a fixed pseudo-random sequence from `seed`): many elements
/// inverted, the boundary on the cube's surface.
HexMesh tangled_box(unsigned seed, double amplitude)
{
    HexMesh m = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4));
    test::scramble_interior(m, seed, amplitude);
    return m;
}

/// Elements with scaled Jacobian <= 0.
int inverted_count(const HexMesh& m)
{
    return static_cast<int>(std::count_if(m.elements.begin(), m.elements.end(), [&](const Hex& h) {
        return hex_scaled_jacobian(hex::corners_of(m.points, h)) <= 0;
    }));
}

/// Options too small for one round to untangle tangled_box(777, 1.8): one sweep, no restarts,
/// no global untangling, no global smoothing, no linear-programming round.
ImproveOptions one_sweep_options()
{
    ImproveOptions o;
    o.max_sweeps = 1;
    o.restarts = 0;
    o.lp_round = false;
    o.global_untangling = false;
    o.global_smoothing = false;
    o.release_at_most = 0;
    return o;
}

/// Options under which improvement does little but relieve nearly collapsed elements: no
/// spreading or gap closing, a goal so low that the optimiser has nothing to do, no restarts,
/// no global smoothing.
ImproveOptions relief_only_options()
{
    ImproveOptions o;
    o.coverage_passes = 0;
    o.gap_distance = 0;
    o.target_min_sj = 0.01;
    o.restarts = 0;
    o.global_smoothing = false;
    return o;
}

// Eight hexes around one free vertex, the other 26 fixed: a tangle (5 hexes inverted) that the
// gradient and compass moves alone leave with 4 inverted (minimum -0.047), each of their moves
// lowering some corner, while the vertex's own linear program finds where all are positive.
TEST(ImprovementTest, OptimiserFreesAStuckVertexByLinearProgramming)
{
    // A jittered 3x3x3 grid of nodes, the centre one (13) far off.
    std::vector<Vec3> p = {
        {-0.094, -0.239, -0.335}, {0.954, -0.182, 0.229}, {2.209, -0.254, 0.115}, {-0.234, 1.167, 0.321},
        {0.723, 1.295, 0.248}, {1.846, 1.186, -0.234}, {0.085, 1.769, -0.049}, {0.710, 1.720, 0.172},
        {1.717, 2.034, 0.134}, {-0.056, 0.153, 1.099}, {0.777, -0.332, 1.143}, {2.311, 0.334, 0.724},
        {0.113, 0.686, 0.759}, {1.669, 0.971, 1.104}, {1.780, 1.265, 1.129}, {-0.324, 2.346, 1.057},
        {1.027, 1.761, 0.752}, {2.191, 1.664, 1.290}, {-0.230, -0.334, 2.263}, {1.024, 0.208, 1.964},
        {2.342, -0.155, 2.007}, {-0.304, 1.032, 1.851}, {0.710, 0.971, 1.834}, {1.786, 1.069, 1.879},
        {-0.296, 1.791, 1.852}, {1.266, 2.147, 1.976}, {1.654, 2.205, 1.900},
    };
    auto id = [](int i, int j, int k) { return i + 3 * j + 9 * k; };
    std::vector<Hex> hexes;
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i)
                hexes.push_back({id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k), id(i, j, k + 1),
                                 id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)});
    std::vector<VertexRole> roles(p.size(), VertexRole::fixed);
    roles[id(1, 1, 1)] = VertexRole::free;
    const std::vector<Vec3> start = p;
    std::vector<Vec3> without = p;
    const HexOptimizationResult classic = optimize_hexes(without, hexes, roles, nullptr);
    ASSERT_GT(classic.inverted_after, 0); // 4
    HexOptimizationOptions o;
    o.lp_moves = true;
    const HexOptimizationResult r = optimize_hexes(p, hexes, roles, nullptr, o);
    EXPECT_EQ(r.inverted_before, 5);
    EXPECT_EQ(r.inverted_after, 0);
    EXPECT_GT(r.min_quality_after, 0.1); // 0.134
    for (size_t v = 0; v < p.size(); ++v) {
        if (roles[v] == VertexRole::fixed) {
            EXPECT_EQ(p[v], start[v]) << v;
        }
    }
}

// A tangle that no move opens (one inverted hex whose corners are fixed) beside a jittered
// box that the optimiser goes on improving: the minimum and the inverted count never change,
// so the stages stop after their patience. Polishing used to wait three times its patience
// with a hex inverted (it counted only the minimum) and shuffled the box for nothing.
TEST(ImprovementTest, PolishingStopsAfterItsPatienceWhenNothingGains)
{
    HexMesh box = box_mesh(3, Vec3(0, 0, 0), Vec3(3, 3, 3));
    test::scramble_interior(box, 11, 0.5);
    std::vector<Vec3> p = box.points;
    std::vector<Hex> hexes = box.elements;
    std::vector<VertexRole> roles(p.size(), VertexRole::free);
    // The inverted hex, far from the box: a unit cube with its top face pushed through its bottom.
    const int base = static_cast<int>(p.size());
    for (const Vec3& c : {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0), Vec3(0, 0, -0.5),
                          Vec3(1, 0, -0.5), Vec3(1, 1, -0.5), Vec3(0, 1, -0.5)}) {
        p.push_back(c + Vec3(10, 0, 0));
        roles.push_back(VertexRole::fixed);
    }
    hexes.push_back({base, base + 1, base + 2, base + 3, base + 4, base + 5, base + 6, base + 7});
    ASSERT_LE(hex_scaled_jacobian(hex::corners_of(p, hexes.back())), -0.99);
    HexOptimizationOptions o;
    o.target_quality = 0.999; // the box stays below it: its vertices keep moving
    o.patience = 5;
    o.max_sweeps = 100;
    const std::vector<Vec3> start = p;
    const HexOptimizationResult r = optimize_hexes(p, hexes, roles, nullptr, o);
    EXPECT_EQ(r.inverted_before, 1);
    EXPECT_EQ(r.inverted_after, 1);
    EXPECT_GT(r.moves, 0);
    // The count of `sweeps`: the first stage stops 3 * patience after its first sweep, with a
    // hex inverted; polishing, after patience (before this rule: 25 in all).
    EXPECT_EQ(r.sweeps, 3 * o.patience + o.patience);
    EXPECT_NE(p, start);
}

TEST(ImprovementTest, UntanglesATangledMesh)
{
    // A cube meshed 4x4x4 on the cube's own surface, with interior nodes scrambled: many
    // elements inverted, boundary on the surface.
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    HexMesh m = tangled_box(12345, 1.6);
    const HexTopology t = hex_topology(m.elements, static_cast<int>(m.points.size()));
    ASSERT_LE(min_sj(m), 0.0);
    const ImproveResult r = improve_mesh(m, idx, {}, {});
    EXPECT_EQ(r.inverted_after, 0);
    EXPECT_GT(min_sj(m), 0.3);
    for (int v : t.exterior_vertices)
        EXPECT_LT(idx.closest_point(m.points[v]).distance, 1e-3);
}

// When the rounds leave elements inverted, global untangling moves the vertices around them
// together, with the boundary on the surface; kept because it is better. A valid mesh does not
// get it.
TEST(ImprovementTest, GlobalUntanglingFinishesWhatTheRoundsLeave)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    const HexMesh tangled = tangled_box(777, 1.8);
    ImproveOptions o = one_sweep_options();
    HexMesh without = tangled;
    const ImproveResult r0 = improve_mesh(without, idx, {}, o);
    ASSERT_GT(r0.inverted_after, 0);
    EXPECT_EQ(r0.untangling_runs, 0);
    o.global_untangling = true;
    HexMesh with = tangled;
    const ImproveResult r1 = improve_mesh(with, idx, {}, o);
    EXPECT_GE(r1.untangling_runs, 1);
    EXPECT_TRUE(r1.untangling_kept);
    EXPECT_EQ(r1.untangling.inverted_before, r0.inverted_after);
    EXPECT_EQ(r1.inverted_after, 0);
    EXPECT_EQ(inverted_count(with), 0);
    EXPECT_GT(r1.min_sj_after, 0.2);
    const HexTopology t = hex_topology(with.elements, static_cast<int>(with.points.size()));
    for (int v : t.exterior_vertices)
        EXPECT_LT(idx.closest_point(with.points[v]).distance, 1e-9);
    HexMesh good = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4));
    const ImproveResult g = improve_mesh(good, idx, {}, o);
    EXPECT_EQ(g.untangling_runs, 0);
}

// A valid mesh left below the goal by the per-vertex moves: global smoothing (the vertices of
// its poorest elements minimising a barrier energy together) raises the minimum, the boundary
// staying on the surface and the edge ratio within its limit; without it the minimum stays.
TEST(ImprovementTest, GlobalSmoothingRaisesTheMinimumWhereTheRoundsStopped)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    const HexMesh tangled = tangled_box(777, 1.8);
    ImproveOptions o = one_sweep_options();
    o.global_untangling = true;
    o.target_min_sj = 0.9;
    HexMesh without = tangled;
    const ImproveResult r0 = improve_mesh(without, idx, {}, o);
    ASSERT_EQ(r0.inverted_after, 0);
    ASSERT_LT(r0.min_sj_after, o.target_min_sj);
    o.global_smoothing = true;
    HexMesh with = tangled;
    const ImproveResult r1 = improve_mesh(with, idx, {}, o);
    EXPECT_TRUE(r1.smoothing_kept);
    EXPECT_EQ(inverted_count(with), 0);
    EXPECT_DOUBLE_EQ(r1.min_sj_after, min_sj(with));
    EXPECT_EQ(r1.goal_reached, r1.min_sj_after >= o.target_min_sj);
    const int below = static_cast<int>(std::count_if(with.elements.begin(), with.elements.end(), [&](const Hex& h) {
        return hex_scaled_jacobian(hex::corners_of(with.points, h)) < o.target_min_sj;
    }));
    EXPECT_EQ(r1.below_goal_count, below);
    EXPECT_GT(r1.optimization.sweeps, r0.optimization.sweeps);
    EXPECT_GT(r1.min_sj_after, r0.min_sj_after + 0.05) << r0.min_sj_after << " -> " << r1.min_sj_after;
    double ratio = 1;
    for (const Hex& h : with.elements)
        ratio = std::max(ratio, hex_edge_ratio(hex::corners_of(with.points, h)));
    EXPECT_LE(ratio, o.max_edge_ratio);
    const HexTopology t = hex_topology(with.elements, static_cast<int>(with.points.size()));
    for (int v : t.exterior_vertices)
        EXPECT_LT(idx.closest_point(with.points[v]).distance, 1e-9);
}

// Limits at the ends of their ranges do not make smoothing refuse its own options: a valid slab
// of elements with edge ratio 4, a limit of 1.5 (or a target of 0) sends it to smoothing.
TEST(ImprovementTest, GlobalSmoothingTakesEveryLimitInRange)
{
    const TriangleSurface slab_surface = test::box_surface(Vec3(0, 0, 0), Vec3(4, 4, 1));
    const SurfaceIndex idx(slab_surface);
    for (const auto& [target, ratio] : {std::pair{0.5, 1.5}, std::pair{0.0, 2.0}, std::pair{0.0, 1.0}}) {
        HexMesh slab = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 1));
        ImproveOptions o;
        o.target_min_sj = target;
        o.max_edge_ratio = ratio;
        ImproveResult r;
        EXPECT_NO_THROW(r = improve_mesh(slab, idx, {}, o)) << target << ", " << ratio;
        EXPECT_EQ(r.inverted_after, 0);
        EXPECT_GE(min_sj(slab), 0.99);
    }
    HexMesh slab = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 1));
    ImproveOptions o;
    o.target_min_sj = -0.1;
    EXPECT_THROW(improve_mesh(slab, idx, {}, o), hexmap::InvalidInput);
}

// A first round that leaves many elements inverted (here: at least 1, and 0.1% of them) ends the
// improvement: no further rounds, no untangling, no linear-programming round; without the
// limit they run.
TEST(ImprovementTest, GivesUpWhenTheFirstRoundLeavesTooManyInverted)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    const HexMesh tangled = tangled_box(777, 1.8);
    ImproveOptions o = one_sweep_options();
    o.restarts = 3;
    o.lp_round = true;
    o.global_untangling = true;
    o.give_up_count = 1;
    o.give_up_fraction = 0.001;
    HexMesh given_up = tangled;
    const ImproveResult g = improve_mesh(given_up, idx, {}, o);
    ASSERT_GT(g.inverted_after, 0);
    EXPECT_TRUE(g.gave_up);
    EXPECT_EQ(g.rounds, 1);
    EXPECT_EQ(g.untangling_runs, 0);
    EXPECT_FALSE(g.lp_round_kept);
    o.give_up_fraction = 0;
    HexMesh full = tangled;
    const ImproveResult f = improve_mesh(full, idx, {}, o);
    EXPECT_FALSE(f.gave_up);
    EXPECT_GT(f.rounds + f.untangling_runs, 1);
    EXPECT_LT(f.inverted_after, g.inverted_after);
    o.give_up_fraction = 1.0;
    EXPECT_THROW(improve_mesh(full, idx, {}, o), InvalidInput);
    o.give_up_fraction = 0.5;
    o.give_up_count = 0;
    EXPECT_THROW(improve_mesh(full, idx, {}, o), InvalidInput);
}

// A plate 1 mm thick meshed two elements through; one node of the top face put on the bottom
// face (as closest-point projection does across a part thinner than the elements). Sliding on
// the surface cannot take it back over the rim, so elements stay inverted; released from the
// surface, the node goes back up and the mesh is valid, with that node reported.
TEST(ImprovementTest, SurfaceNodesOfStuckElementsAreReleased)
{
    const Vec3 lo(0, 0, 0), hi(8, 8, 1);
    const SurfaceIndex idx(test::box_surface(lo, hi));
    HexMesh plate = mesh_blocks(test::make_box_blocks(1, 1, 1, lo, hi, {9, 9, 3}), nullptr, {Projection::none}).mesh;
    int top = -1;
    for (int i = 0; i < static_cast<int>(plate.points.size()); ++i)
        if ((plate.points[i] - Vec3(4, 4, 1)).norm() < 1e-9)
            top = i;
    ASSERT_GE(top, 0);
    plate.points[top] = Vec3(4.3, 4.3, 0);
    ASSERT_GT(inverted_count(plate), 0);
    ImproveOptions o;
    o.release_at_most = 0;
    HexMesh held = plate;
    const ImproveResult r0 = improve_mesh(held, idx, {}, o);
    ASSERT_GT(r0.inverted_after, 0) << "sliding freed the node: this test needs another case";
    EXPECT_EQ(r0.released_nodes, 0);
    o.release_at_most = 20;
    HexMesh freed = plate;
    const ImproveResult r1 = improve_mesh(freed, idx, {}, o);
    EXPECT_EQ(r1.inverted_after, 0);
    EXPECT_EQ(inverted_count(freed), 0);
    EXPECT_GE(r1.released_nodes, 1);
    const HexTopology t = hex_topology(freed.elements, static_cast<int>(freed.points.size()));
    double off = 0;
    for (int v : t.exterior_vertices)
        off = std::max(off, idx.closest_point(freed.points[v]).distance);
    EXPECT_NEAR(r1.released_off_surface, off, 1e-9); // only released nodes may be off the surface
    EXPECT_LT(off, 0.5);
    std::printf("plate: %d inverted held on the surface; released %d node(s): %d inverted, %.3f mm off, min SJ %.3f\n",
                r0.inverted_after, r1.released_nodes, r1.inverted_after, off, r1.min_sj_after);
}

// When the rounds leave elements inverted, a last round with the optimiser's linear-programming
// moves runs from the best mesh and is kept only if it is better; a valid mesh does not get it.
TEST(ImprovementTest, LastRoundWithLinearProgrammingIsKeptOnlyWhenBetter)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    const HexMesh tangled = tangled_box(777, 1.8);
    ImproveOptions o = one_sweep_options();
    HexMesh without = tangled;
    const ImproveResult r0 = improve_mesh(without, idx, {}, o);
    ASSERT_GT(r0.inverted_after, 0);
    o.lp_round = true;
    HexMesh with = tangled;
    const ImproveResult r1 = improve_mesh(with, idx, {}, o);
    EXPECT_EQ(r1.rounds, 2);
    EXPECT_TRUE(r1.lp_round_kept);
    EXPECT_LT(r1.inverted_after, r0.inverted_after);
    EXPECT_EQ(r1.inverted_after, inverted_count(with));
    HexMesh good = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4));
    const ImproveResult g = improve_mesh(good, idx, {}, o);
    EXPECT_EQ(g.rounds, 1);
    EXPECT_FALSE(g.lp_round_kept);
}

// With a budget too small for one round, further rounds start from the best mesh so far: they
// never end worse than one round, and they stop once nothing is inverted.
TEST(ImprovementTest, FurtherRoundsKeepTheBestAndStopWhenValid)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    const HexMesh tangled = tangled_box(777, 1.8);
    ImproveOptions o = one_sweep_options(); // the rounds alone (the last round is tested above)
    HexMesh one = tangled;
    const ImproveResult r1 = improve_mesh(one, idx, {}, o);
    ASSERT_GT(r1.inverted_after, 0) << "one sweep should not untangle this mesh";
    EXPECT_EQ(r1.rounds, 1);
    o.restarts = 6;
    HexMesh more = tangled;
    const ImproveResult r2 = improve_mesh(more, idx, {}, o);
    EXPECT_GT(r2.rounds, 1);
    EXPECT_LE(r2.inverted_after, r1.inverted_after);
    EXPECT_EQ(r2.inverted_after, inverted_count(more));
    EXPECT_LE(r2.rounds, 7);
    // Asked to go on while the minimum is below a level this budget cannot reach, rounds go on
    // past validity until one gains nothing; the result is still the best of them.
    o.restart_below_sj = 0.99;
    HexMesh all = tangled;
    const ImproveResult r3 = improve_mesh(all, idx, {}, o);
    EXPECT_GT(r3.rounds, r2.rounds);
    EXPECT_LE(r3.inverted_after, r2.inverted_after);
    EXPECT_GE(r3.min_sj_after, r2.min_sj_after);
    EXPECT_LT(r3.min_sj_after, 0.99);
    // They stopped before the budget ran out, at a round that gained nothing. A further round
    // from the result is that round again: it gains nothing, and it is the same each time.
    ASSERT_LT(r3.rounds, 7);
    o.restarts = 0;
    HexMesh again1 = all, again2 = all;
    const ImproveResult a1 = improve_mesh(again1, idx, {}, o);
    const ImproveResult a2 = improve_mesh(again2, idx, {}, o);
    EXPECT_EQ(again1.points, again2.points);
    EXPECT_FALSE(a1.inverted_after < r3.inverted_after ||
                 (a1.inverted_after == r3.inverted_after && a1.min_sj_after > r3.min_sj_after))
        << "a round after the last would have gained: " << a1.inverted_after << " inverted, min "
        << a1.min_sj_after << " against " << r3.inverted_after << ", " << r3.min_sj_after;
    o.restarts = 6;
    o.restart_below_sj = 1.0;
    HexMesh bad_option = tangled;
    EXPECT_THROW(improve_mesh(bad_option, idx, {}, o), hexmap::InvalidInput);
    o.restart_below_sj = 0.0;
    // A valid mesh needs one round only.
    HexMesh good = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4));
    EXPECT_EQ(improve_mesh(good, idx, {}, o).rounds, 1);
    o.restarts = -1;
    EXPECT_THROW(improve_mesh(good, idx, {}, o), hexmap::InvalidInput);
}

// A node of the top face pushed next to its neighbour: the elements between them have an edge of
// 0.04 mm beside 1.4 mm ones (edge ratio about 35) and a scaled Jacobian that does not show it.
// The relief moves it back towards its neighbours' mean; without it the element stays.
TEST(ImprovementTest, NearlyCollapsedElementsAreRelieved)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    HexMesh squeezed = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4));
    for (Vec3& p : squeezed.points)
        if ((p - Vec3(2, 2, 4)).norm() < 1e-12)
            p = Vec3(2.96, 2, 4);
    auto largest_ratio = [](const HexMesh& m) {
        double r = 0;
        for (const Hex& h : m.elements)
            r = std::max(r, hex_edge_ratio(hex::corners_of(m.points, h)));
        return r;
    };
    ASSERT_GT(largest_ratio(squeezed), 30.0);
    ASSERT_GT(min_sj(squeezed), 0.0);
    ImproveOptions o = relief_only_options();
    o.max_edge_ratio = 0;
    o.min_edge_fraction = 0;
    HexMesh without = squeezed;
    const ImproveResult r0 = improve_mesh(without, idx, {}, o);
    EXPECT_EQ(r0.collapse_relief_moves, 0);
    EXPECT_GT(largest_ratio(without), 30.0);
    o.max_edge_ratio = 20;
    HexMesh with = squeezed;
    const ImproveResult r = improve_mesh(with, idx, {}, o);
    EXPECT_GE(r.collapse_relief_moves, 1);
    EXPECT_LE(largest_ratio(with), 20.0);
    EXPECT_GE(r.min_sj_after, std::min(o.target_min_sj, r.min_sj_input));
    for (const Vec3& p : with.points) { // boundary nodes stay on the cube
        if (p.z() > 3.5) {
            EXPECT_NEAR(p.z(), 4.0, 1e-9);
        }
    }
}

// A mesh of 1 mm graded down to about 0.5 mm around the middle of its top face, where the node
// under that middle is pushed up to 0.06 mm below it: the elements there have an edge of 6% of
// the median beside edges of under 1 mm, an edge ratio under 20 that the ratio rule lets pass,
// and a fine scaled Jacobian. So the lower layer of a thin pillow layer looks on a vertebra
// (0.04 mm in a 0.9 mm mesh, ratio 17-20). The short-edge rule relieves it; the ratio rule
// alone does not.
TEST(ImprovementTest, ShortEdgeUnderTheRatioLimitIsRelieved)
{
    const TriangleSurface box = test::box_surface(Vec3(0, 0, 0), Vec3(8, 8, 8));
    const SurfaceIndex idx(box);
    HexMesh m = box_mesh(8, Vec3(0, 0, 0), Vec3(8, 8, 8));
    const Vec3 c(4, 4, 8);
    for (Vec3& p : m.points) {
        const double r = (p - c).norm();
        p = c + (p - c) * (0.3 + 0.7 * std::min(r / 3, 1.0));
    }
    for (Vec3& p : m.points)
        if ((p - Vec3(4, 4, 8 - 0.3 - 0.7 / 3)).norm() < 1e-9)
            p = Vec3(4, 4, 7.94);
    const auto shortest_and_ratio = [](const HexMesh& x) {
        double shortest = 1e9, ratio = 0;
        for (const Hex& h : x.elements) {
            ratio = std::max(ratio, hex_edge_ratio(hex::corners_of(x.points, h)));
            for (const auto& ed : hex::edges)
                shortest = std::min(shortest, (x.points[h[ed[0]]] - x.points[h[ed[1]]]).norm());
        }
        return std::pair{shortest, ratio};
    };
    const auto [short0, ratio0] = shortest_and_ratio(m);
    ASSERT_NEAR(short0, 0.06, 1e-9);
    ASSERT_LT(ratio0, 20.0);
    ASSERT_GT(min_sj(m), 0.2);
    ImproveOptions o = relief_only_options();
    o.min_edge_fraction = 0; // the ratio rule alone
    HexMesh ratio_only = m;
    EXPECT_EQ(improve_mesh(ratio_only, idx, {}, o).collapse_relief_moves, 0);
    EXPECT_NEAR(shortest_and_ratio(ratio_only).first, 0.06, 1e-9);
    o.min_edge_fraction = 0.1; // 0.1 mm here
    HexMesh relieved = m;
    const ImproveResult r = improve_mesh(relieved, idx, {}, o);
    EXPECT_GE(r.collapse_relief_moves, 1);
    const auto [short1, ratio1] = shortest_and_ratio(relieved);
    EXPECT_GE(short1, 0.1);
    EXPECT_LE(ratio1, 20.0);
    EXPECT_EQ(inverted_count(relieved), 0);
    const HexTopology topo = hex_topology(relieved.elements, static_cast<int>(relieved.points.size()));
    for (int v : topo.exterior_vertices) // boundary nodes stay on the box
        EXPECT_LT(idx.closest_point(relieved.points[v]).distance, 1e-9) << "node " << v;
    o.min_edge_fraction = 1.0;
    EXPECT_THROW(improve_mesh(m, idx, {}, o), InvalidInput);
    o.min_edge_fraction = 0.05;
    o.relief_sj_fraction = 0;
    EXPECT_THROW(improve_mesh(m, idx, {}, o), InvalidInput);
    o.relief_sj_fraction = 1.5;
    EXPECT_THROW(improve_mesh(m, idx, {}, o), InvalidInput);
}

// A mesh whose top face lies 0.5 mm above the cube's and whose top layer is 0.3 mm thick:
// put onto the surface, the top face goes below the layer under it and the layer folds. The
// interior carried along with the surface nodes keeps it as it was before the optimiser
// starts; left behind, it starts folded.
TEST(ImprovementTest, InteriorFollowsTheSurfaceNodes)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    HexMesh m = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4.5));
    std::vector<char> top(m.points.size(), 0);
    for (size_t i = 0; i < m.points.size(); ++i) {
        if (std::abs(m.points[i].z() - 3.375) < 1e-9)
            m.points[i].z() = 4.2;
        top[i] = std::abs(m.points[i].z() - 4.5) < 1e-9;
    }
    ASSERT_GT(min_sj(m), 0.99);
    ImproveOptions o = one_sweep_options();
    o.coverage_passes = 0;
    o.gap_distance = 0;
    o.max_sweeps = 0; // what the round starts the optimiser from
    o.carry_interior = false;
    HexMesh left = m;
    const ImproveResult r0 = improve_mesh(left, idx, top, o);
    EXPECT_LT(r0.min_sj_before, 0.0) << "the top layer folds";
    o.carry_interior = true;
    HexMesh carried = m;
    const ImproveResult r = improve_mesh(carried, idx, top, o);
    EXPECT_GT(r.min_sj_before, 0.99) << "only the top face is held: the rest follows it down whole";
}

// The corner node of a cube mesh slid along the top face, away from the corner: the mesh
// cuts the corner off. Gap closing brings a node back onto the corner; without it the corner
// stays cut.
TEST(ImprovementTest, GapClosingPutsANodeBackOnACutCorner)
{
    const TriangleSurface cube = cube_surface();
    const SurfaceIndex idx(cube);
    const Vec3 corner(4, 4, 4);
    auto distance_to_mesh = [&](const HexMesh& m) {
        const HexTopology t = hex_topology(m.elements, static_cast<int>(m.points.size()));
        return SurfaceIndex(exterior_surface(m.points, t)).closest_point(corner).distance;
    };
    HexMesh cut = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4));
    for (Vec3& p : cut.points)
        if ((p - corner).norm() < 1e-12)
            p = Vec3(3.3, 3.3, 4);
    ASSERT_GT(distance_to_mesh(cut), 0.5);
    ImproveOptions o;
    o.coverage_passes = 0;
    o.target_min_sj = 0.05; // the optimiser has nothing to do
    o.gap_distance = 0;
    HexMesh without = cut;
    improve_mesh(without, idx, {}, o);
    EXPECT_GT(distance_to_mesh(without), 0.5);
    o.gap_distance = 0.5;
    HexMesh with = cut;
    const ImproveResult r = improve_mesh(with, idx, {}, o);
    EXPECT_GE(r.gap_moves, 1);
    EXPECT_LT(distance_to_mesh(with), 1e-9);
    EXPECT_EQ(r.inverted_after, 0);
    EXPECT_GE(r.min_sj_after, r.min_sj_input);
}

// A cube whose top face is a pyramid with its apex 2 mm above the face's centre node: moving
// that node all the way up would leave its elements below the quality gap closing keeps, so
// it goes part of the way, and the apex comes nearer the mesh.
TEST(ImprovementTest, GapClosingGoesPartOfTheWayWhenAllTheWayIsTooFar)
{
    TriangleSurface s = cube_surface();
    const Vec3 apex(2, 2, 6);
    std::vector<Tri> kept;
    std::vector<int> rim;
    for (const Tri& t : s.triangles) {
        const bool top = s.points[t[0]].z() > 3.999 && s.points[t[1]].z() > 3.999 && s.points[t[2]].z() > 3.999;
        if (!top)
            kept.push_back(t);
    }
    s.triangles = kept;
    const int a = static_cast<int>(s.points.size());
    s.points.push_back(apex);
    auto corner = [&](double x, double y) {
        for (int i = 0; i < a; ++i)
            if ((s.points[i] - Vec3(x, y, 4)).norm() < 1e-12)
                return i;
        return -1;
    };
    const int c[4] = {corner(0, 0), corner(4, 0), corner(4, 4), corner(0, 4)};
    for (int k = 0; k < 4; ++k)
        s.triangles.push_back({c[k], c[(k + 1) % 4], a});
    const SurfaceIndex idx(s);
    HexMesh m = box_mesh(4, Vec3(0, 0, 0), Vec3(4, 4, 4));
    const HexTopology t = hex_topology(m.elements, static_cast<int>(m.points.size()));
    int centre = -1;
    for (int v = 0; v < static_cast<int>(m.points.size()); ++v)
        if ((m.points[v] - Vec3(2, 2, 4)).norm() < 1e-12)
            centre = v;
    ASSERT_GE(centre, 0);
    // An interior node pushed off its place, so that the mesh starts below the gap closing's
    // quality and is not given back for being worse than it came.
    for (Vec3& p : m.points)
        if ((p - Vec3(1, 1, 1)).norm() < 1e-12)
            p = Vec3(1.7, 1.7, 1.7);
    ASSERT_LT(min_sj(m), ImproveOptions{}.gap_min_sj);
    auto worst_at_centre = [&](const HexMesh& x) {
        double w = 1;
        for (const Hex& h : x.elements)
            if (std::find(h.begin(), h.end(), centre) != h.end())
                w = std::min(w, hex_scaled_jacobian(hex::corners_of(x.points, h)));
        return w;
    };
    // All the way up is too far for the elements around the node.
    HexMesh up = m;
    up.points[centre] = apex;
    ImproveOptions o;
    ASSERT_LT(worst_at_centre(up), o.gap_min_sj);
    auto apex_to_mesh = [&](const HexMesh& x) {
        return SurfaceIndex(exterior_surface(x.points, t)).closest_point(apex).distance;
    };
    ASSERT_NEAR(apex_to_mesh(m), 2.0, 1e-12);
    o.project_boundary = false;
    o.coverage_passes = 0;
    o.target_min_sj = 0.05;
    o.gap_distance = 0.5;
    const ImproveResult r = improve_mesh(m, idx, {}, o);
    EXPECT_GE(r.gap_moves, 1);
    EXPECT_LT(apex_to_mesh(m), 1.5);
    EXPECT_GE(worst_at_centre(m), o.gap_min_sj);
    EXPECT_FALSE(r.kept_input);
    EXPECT_LT(idx.closest_point(m.points[centre]).distance, 1e-9);
    o.gap_min_sj = 1.0;
    EXPECT_THROW(improve_mesh(m, idx, {}, o), hexmap::InvalidInput);
}

TEST(ImprovementTest, GoodMeshIsNotMadeWorse)
{
    const TriangleSurface e = test::make_ellipsoid(6, 5, 4, 32, 64);
    const SurfaceIndex idx(e);
    const BlockStructure b = test::blocks_on_ellipsoid(idx);
    MeshingResult mr = mesh_blocks(b, &idx, {});
    const double before = min_sj(mr.mesh);
    const ImproveResult r = improve_mesh(mr.mesh, idx, mr.surface_node, {});
    EXPECT_GE(min_sj(mr.mesh), before);
    EXPECT_GE(r.min_sj_after, r.min_sj_input);
    for (size_t i = 0; i < mr.mesh.points.size(); ++i)
        if (mr.surface_node[i]) {
            EXPECT_LT(idx.closest_point(mr.mesh.points[i]).distance, 1e-3);
        }
}


/// test::blocks_on_ellipsoid with every vertex moved by up to 0.8 mm per axis (a fixed
/// pseudo-random sequence from `seed`), the exterior ones back onto the surface; `roles` gets
/// them sliding on it.
BlockStructure jittered_blocks_on_ellipsoid(const SurfaceIndex& idx, unsigned seed, std::vector<VertexRole>& roles)
{
    BlockStructure b = test::blocks_on_ellipsoid(idx);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-0.8, 0.8);
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    roles.assign(b.points.size(), VertexRole::free);
    for (int v : t.exterior_vertices)
        roles[v] = VertexRole::on_surface;
    for (size_t v = 0; v < b.points.size(); ++v) {
        b.points[v] += Vec3(u(rng), u(rng), u(rng));
        if (roles[v] == VertexRole::on_surface)
            b.points[v] = idx.closest_point(b.points[v]).point;
    }
    return b;
}

// The scaled Jacobian does not see a hex flattened into a slab with square corners, and moves
// that raise the worst corner make such slabs: the blocks fitted to the ellipsoid, perturbed
// (16 draws) and optimised towards 0.9 with the exterior sliding on the surface, end with edge
// ratios up to 56 without a limit. With `max_edge_ratio` 20 no move raises the ratio around a
// vertex above 20 (or above what it was), and the minimum scaled Jacobian is as good.
TEST(ImprovementTest, OptimiserMovesKeepTheEdgeRatioLimit)
{
    const TriangleSurface ell = test::make_ellipsoid(6, 5, 4);
    const SurfaceIndex idx(ell);
    auto largest_ratio = [](const std::vector<Vec3>& p, const std::vector<Hex>& hexes) {
        double m = 1;
        for (const Hex& h : hexes)
            m = std::max(m, hex_edge_ratio(hex::corners_of(p, h)));
        return m;
    };
    int above_without = 0;
    for (unsigned seed = 1; seed <= 16; ++seed) {
        std::vector<VertexRole> roles;
        const BlockStructure b = jittered_blocks_on_ellipsoid(idx, seed, roles);
        std::vector<Vec3> free = b.points, limited = b.points;
        HexOptimizationOptions o;
        o.target_quality = 0.9;
        const HexOptimizationResult rf = optimize_hexes(free, b.blocks, roles, &idx, o);
        o.max_edge_ratio = 20;
        const HexOptimizationResult rl = optimize_hexes(limited, b.blocks, roles, &idx, o);
        std::vector<Vec3> again = b.points; // vertices of one colour move in parallel
        optimize_hexes(again, b.blocks, roles, &idx, o);
        EXPECT_EQ(again, limited) << "draw " << seed << ": not deterministic";
        const double start = largest_ratio(b.points, b.blocks);
        if (largest_ratio(free, b.blocks) > 20)
            ++above_without;
        EXPECT_LE(largest_ratio(limited, b.blocks), std::max(20.0, start) + 1e-9) << "draw " << seed;
        EXPECT_EQ(rl.inverted_after, 0) << "draw " << seed;
        EXPECT_GT(rl.min_quality_after, rf.min_quality_after - 0.05) << "draw " << seed;
    }
    // (Measured: 11 of the 16 above 20 without the limit, up to 56.)
    EXPECT_GE(above_without, 8);
    HexOptimizationOptions bad;
    bad.max_edge_ratio = 0.5;
    std::vector<Vec3> p = test::blocks_on_ellipsoid(idx).points;
    EXPECT_THROW(optimize_hexes(p, test::blocks_on_ellipsoid(idx).blocks, {}, nullptr, bad), InvalidInput);
}

// The verdict calls an element with an edge under 5% of the median edge nearly collapsed, and
// its scaled Jacobian does not show it. With min_edge_length, no optimiser move takes an edge
// below that floor, or below the length it started with if that was shorter.
TEST(ImprovementTest, OptimiserMovesKeepTheEdgeLengthFloor)
{
    const TriangleSurface ell = test::make_ellipsoid(6, 5, 4);
    const SurfaceIndex idx(ell);
    const auto lengths = [](const std::vector<Vec3>& p, const std::vector<Hex>& hexes) {
        std::vector<double> l;
        for (const Hex& h : hexes)
            for (const auto& ed : hex::edges)
                l.push_back((p[h[ed[0]]] - p[h[ed[1]]]).norm());
        return l;
    };
    int shortened_without = 0;
    for (unsigned seed = 1; seed <= 8; ++seed) {
        std::vector<VertexRole> roles;
        const BlockStructure b = jittered_blocks_on_ellipsoid(idx, seed, roles);
        const std::vector<double> start = lengths(b.points, b.blocks);
        std::vector<double> sorted = start;
        std::sort(sorted.begin(), sorted.end());
        const double floor = sorted[sorted.size() / 10]; // a tenth of the edges start shorter
        std::vector<Vec3> free = b.points, limited = b.points;
        HexOptimizationOptions o;
        o.target_quality = 0.9;
        const HexOptimizationResult rf = optimize_hexes(free, b.blocks, roles, &idx, o);
        o.min_edge_length = floor;
        const HexOptimizationResult rl = optimize_hexes(limited, b.blocks, roles, &idx, o);
        const std::vector<double> after_free = lengths(free, b.blocks), after = lengths(limited, b.blocks);
        bool below = false;
        for (size_t k = 0; k < start.size(); ++k) {
            below = below || after_free[k] < std::min(floor, start[k]) - 1e-12;
            EXPECT_GE(after[k], std::min(floor, start[k]) - 1e-12) << "draw " << seed << ", edge " << k;
        }
        shortened_without += below ? 1 : 0;
        EXPECT_EQ(rl.inverted_after, 0) << "draw " << seed;
        // A floor this high (a tenth of the edges start below it) costs some quality (measured:
        // 0.43-0.50 against 0.51-0.66 without), but the optimiser still works.
        EXPECT_GT(rl.min_quality_after, rl.min_quality_before + 0.1) << "draw " << seed;
        EXPECT_GT(rl.min_quality_after, rf.min_quality_after - 0.25) << "draw " << seed;
    }
    EXPECT_GE(shortened_without, 4) << "the optimiser no longer shortens edges here: this test needs another case";
    HexOptimizationOptions bad;
    bad.min_edge_length = -1;
    std::vector<Vec3> p = test::blocks_on_ellipsoid(idx).points;
    EXPECT_THROW(optimize_hexes(p, test::blocks_on_ellipsoid(idx).blocks, {}, nullptr, bad), InvalidInput);
}

} // namespace
} // namespace hexmap
