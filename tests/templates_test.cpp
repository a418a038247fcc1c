// Automatic templates (O-grid and voxel kinds), the surface morph, harmonic spreading and the pillow need.
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/enclose.h"
#include "hexmap/algorithms/morph/harmonic.h"
#include "hexmap/algorithms/registration/mirror.h"
#include "hexmap/algorithms/morph/morph.h"
#include "hexmap/algorithms/pipeline.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/algorithms/templates/voxel_blocks.h"
#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "test_data.h"

namespace hexmap {
namespace {

/// Euler characteristic V - E + F of the exterior quads of a block structure (2 for a sphere's
/// topology, 0 for a torus').
int exterior_euler_characteristic(const BlockStructure& b)
{
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    std::set<std::pair<int, int>> edges;
    for (const BlockFace& f : t.exterior_faces)
        for (int k = 0; k < 4; ++k)
            edges.insert({std::min(f.v[k], f.v[(k + 1) % 4]), std::max(f.v[k], f.v[(k + 1) % 4])});
    return static_cast<int>(t.exterior_vertices.size()) - static_cast<int>(edges.size()) +
           static_cast<int>(t.exterior_faces.size());
}

double max_exterior_distance(const BlockStructure& b, const SurfaceIndex& s)
{
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    double worst = 0;
    for (int v : t.exterior_vertices)
        worst = std::max(worst, s.closest_point(b.points[v]).distance);
    return worst;
}

TEST(VoxelBlocksTest, EllipsoidGivesAValidPillowedTemplateOnItsSurface)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    VoxelOptions o;
    o.block_size = 8;
    const VoxelBlocksResult r = make_voxel_blocks(s, o);
    EXPECT_GT(r.core_blocks, 10);
    EXPECT_GT(r.pillow_blocks, 0);
    EXPECT_EQ(r.core_blocks + r.pillow_blocks, static_cast<int>(r.blocks.blocks.size()));
    EXPECT_EQ(r.inverted_blocks, 0);
    EXPECT_GT(r.min_scaled_jacobian, 0.2);
    EXPECT_DOUBLE_EQ(r.min_scaled_jacobian, min_scaled_jacobian(r.blocks.points, r.blocks.blocks));
    const SurfaceIndex index(s);
    EXPECT_LT(max_exterior_distance(r.blocks, index), 1e-6 * index.diagonal());
    // The pillow layer: no block has two exterior faces, so no element will have two faces on the surface.
    const PillowNeed need = pillow_need(r.blocks);
    EXPECT_EQ(need.blocks_with_two_exterior_faces, 0);
    EXPECT_FALSE(need.needed());
    EXPECT_EQ(exterior_euler_characteristic(r.blocks), 2);
    EXPECT_TRUE(seed_conflicts(r.blocks.blocks, r.blocks.seeds).empty());
    // Deterministic.
    const VoxelBlocksResult again = make_voxel_blocks(s, o);
    EXPECT_EQ(again.blocks.blocks, r.blocks.blocks);
    EXPECT_EQ(again.blocks.points, r.blocks.points);
}

TEST(VoxelBlocksTest, TorusKeepsItsHoleWhenTheBlocksAreSmallerThanIt)
{
    const TriangleSurface s = test::make_torus(30, 10);
    VoxelOptions o;
    o.block_size = 5;
    const VoxelBlocksResult r = make_voxel_blocks(s, o);
    EXPECT_EQ(r.inverted_blocks, 0);
    EXPECT_EQ(exterior_euler_characteristic(r.blocks), 0); // genus 1
    // The centre of the hole is outside the blocks.
    const HexTopology t = hex_topology(r.blocks.blocks, static_cast<int>(r.blocks.points.size()));
    const SurfaceIndex blocks_surface(exterior_surface(r.blocks.points, t));
    EXPECT_FALSE(blocks_surface.inside(Vec3::Zero()));
    EXPECT_TRUE(blocks_surface.inside(Vec3(30, 0, 0)));
}

TEST(VoxelBlocksTest, WithoutPillowEveryCubeIsABlock)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    VoxelOptions o;
    o.block_size = 8;
    o.pillow = false;
    const VoxelBlocksResult r = make_voxel_blocks(s, o);
    EXPECT_EQ(r.pillow_blocks, 0);
    EXPECT_EQ(r.core_blocks, static_cast<int>(r.blocks.blocks.size()));
    EXPECT_TRUE(pillow_need(r.blocks).needed());
}

// A flat ellipsoid in 3 mm cubes: the first grid's fit leaves no block inverted but four
// nearly collapsed (edge ratio 24); meshed, they would give elements no FE solver can use. A
// poor block makes another grid be tried, as an inverted one does.
TEST(VoxelBlocksTest, flat_ellipsoid_first_grid_poor_but_not_inverted)
{
    const TriangleSurface s = test::make_ellipsoid(25, 12, 4, 32, 64);
    VoxelOptions o;
    o.block_size = 3;
    o.try_shifted_grids = false;
    o.polish_sj = 0; // the choice of grid is the point here; the polish comes after it
    const VoxelBlocksResult first = make_voxel_blocks(s, o);
    ASSERT_EQ(first.inverted_blocks, 0);
    ASSERT_GT(first.poor_blocks, 0) << "the first grid fits without poor blocks: this test needs another case";
    EXPECT_GT(first.max_edge_ratio, o.poor_block_edge_ratio);

    o.try_shifted_grids = true;
    const VoxelBlocksResult r = make_voxel_blocks(s, o);
    EXPECT_GT(r.attempts, 1);
    EXPECT_EQ(r.poor_blocks, 0);
    double worst_ratio = 0, worst_sj = 1;
    for (const Hex& h : r.blocks.blocks) {
        const hex::Corners c = hex::corners_of(r.blocks.points, h);
        worst_ratio = std::max(worst_ratio, hex_edge_ratio(c));
        worst_sj = std::min(worst_sj, hex_scaled_jacobian(c));
    }
    EXPECT_DOUBLE_EQ(r.max_edge_ratio, worst_ratio);
    EXPECT_LE(worst_ratio, o.poor_block_edge_ratio);
    EXPECT_GE(worst_sj, o.poor_block_sj);

    // Counting only inverted blocks as failures, the first grid is kept as it was.
    o.poor_block_sj = 0;
    o.poor_block_edge_ratio = 1e9;
    const VoxelBlocksResult only_inverted = make_voxel_blocks(s, o);
    EXPECT_EQ(only_inverted.attempts, 1);
    EXPECT_EQ(only_inverted.blocks.points, first.blocks.points);
}

// The fit repairs blocks only up to a scaled Jacobian of 0.2; a template is made once and
// mapped onto many bones, and its blocks need room for the deformation of the mapping. Polished
// on their own bone (the inside only), the blocks come out better.
TEST(VoxelBlocksTest, TemplateIsPolishedOnItsOwnBone)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    VoxelOptions o;
    o.block_size = 8;
    o.try_shifted_grids = false;
    o.polish_sj = 0;
    const VoxelBlocksResult rough = make_voxel_blocks(s, o);
    o.polish_sj = 0.5;
    const VoxelBlocksResult r = make_voxel_blocks(s, o);
    const auto below = [](const BlockStructure& b, double q) {
        return static_cast<int>(blocks_below(b.points, b.blocks, q).size());
    };
    ASSERT_EQ(rough.inverted_blocks, 0);
    ASSERT_GT(below(rough.blocks, 0.5), 0) << "every block is good without polishing: this test needs another case";
    ASSERT_EQ(r.blocks.blocks, rough.blocks.blocks);
    EXPECT_EQ(r.blocks.seeds, rough.blocks.seeds);
    EXPECT_EQ(r.inverted_blocks, 0);
    EXPECT_GT(r.min_scaled_jacobian, rough.min_scaled_jacobian + 0.05);
    EXPECT_LT(below(r.blocks, 0.5), below(rough.blocks, 0.5));
    EXPECT_LE(r.max_edge_ratio, o.poor_block_edge_ratio);
    // The exterior vertices stay where the fit put them, on the surface: only the inside moves.
    const HexTopology t = hex_topology(r.blocks.blocks, static_cast<int>(r.blocks.points.size()));
    int interior_moved = 0;
    for (size_t v = 0; v < r.blocks.points.size(); ++v)
        if (t.is_exterior[v])
            EXPECT_EQ(r.blocks.points[v], rough.blocks.points[v]) << "vertex " << v;
        else
            interior_moved += r.blocks.points[v] != rough.blocks.points[v] ? 1 : 0;
    EXPECT_GT(interior_moved, 0);
    // What the result reports is what it holds.
    EXPECT_DOUBLE_EQ(r.min_scaled_jacobian, min_scaled_jacobian(r.blocks.points, r.blocks.blocks));
    EXPECT_EQ(r.inverted_blocks, below(r.blocks, 0.0));
    double ratio = 1;
    for (const Hex& h : r.blocks.blocks)
        ratio = std::max(ratio, hex_edge_ratio(hex::corners_of(r.blocks.points, h)));
    EXPECT_DOUBLE_EQ(r.max_edge_ratio, ratio);
    // The pillow layer keeps about its depth (the interior move includes its inner vertices).
    const int first = pillow_layer_start(r.blocks);
    ASSERT_GE(first, 0);
    const double depth_rough = pillow_layer_thickness(rough.blocks, first), depth = pillow_layer_thickness(r.blocks, first);
    EXPECT_NEAR(depth, depth_rough, 0.25 * depth_rough);
    std::printf("ellipsoid in 8 mm cubes: min SJ %.3f -> %.3f, blocks below 0.5 %d -> %d of %zu, pillow depth %.3f -> "
                "%.3f of the exterior edges\n",
                rough.min_scaled_jacobian, r.min_scaled_jacobian, below(rough.blocks, 0.5), below(r.blocks, 0.5),
                r.blocks.blocks.size(), depth_rough, depth);
}

TEST(VoxelBlocksTest, RejectsUnusableOptions)
{
    VoxelOptions o;
    o.block_size = 500; // one cube, centred in the torus's hole
    EXPECT_THROW(make_voxel_blocks(test::make_torus(30, 10), o), InvalidInput);
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    o.block_size = -1;
    EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput);
    o.block_size = 8;
    o.pillow_thickness = 0.7;
    EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput);
    o.pillow_thickness = 0.3;
    o.coverage = 0;
    EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput);
    o.coverage = 0.4;
    o.poor_block_sj = 1;
    EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput);
    o.poor_block_sj = -0.1;
    EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput);
    o.poor_block_sj = 0.1;
    o.poor_block_edge_ratio = 0.5;
    EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput);
    o.poor_block_edge_ratio = 20;
    o.polish_sj = 1;
    EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput);
    o.polish_sj = 0.5;
    for (int grid : {-2, 5}) {
        o.grid = grid;
        EXPECT_THROW(make_voxel_blocks(s, o), InvalidInput) << grid;
    }
    EXPECT_THROW(make_voxel_blocks(TriangleSurface{}, VoxelOptions{}), InvalidInput);
}

// VoxelOptions::grid makes the template on that grid alone: shifted by half a cube along the
// principal axes it names, one grid tried.
TEST(VoxelBlocksTest, GridOptionPicksOneGrid)
{
    const TriangleSurface s = test::make_ellipsoid(40, 20, 15);
    const Vec3 expected[] = {Vec3(0, 0, 0), Vec3(0.5, 0, 0), Vec3(0, 0.5, 0), Vec3(0, 0, 0.5), Vec3(0.5, 0.5, 0.5)};
    VoxelOptions o;
    o.block_size = 8;
    o.polish_sj = 0;
    std::vector<Vec3> first_points;
    for (int grid = 0; grid < 5; ++grid) {
        o.grid = grid;
        const VoxelBlocksResult r = make_voxel_blocks(s, o);
        EXPECT_EQ(r.grid_shift, expected[grid]) << grid;
        EXPECT_EQ(r.attempts, 1) << grid;
        EXPECT_EQ(r.inverted_blocks, 0) << grid;
        if (grid == 0)
            first_points = r.blocks.points;
        else
            EXPECT_NE(r.blocks.points, first_points) << grid; // another grid, other blocks
    }
}

TEST(OgridBlocksTest, SlabsOfFiveBlocksAlongTheLongAxis)
{
    const TriangleSurface s = test::make_ellipsoid(15, 60, 20); // long along y
    OgridOptions o;
    o.slabs = 6;
    const BlockStructure b = make_ogrid_blocks(s, o);
    ASSERT_EQ(b.blocks.size(), 5u * 6u);
    EXPECT_EQ(b.points.size(), 8u * 7u);
    EXPECT_GT(min_scaled_jacobian(b.points, b.blocks), 0.0);
    EXPECT_EQ(exterior_euler_characteristic(b), 2);
    EXPECT_TRUE(seed_conflicts(b.blocks, b.seeds).empty());
    // The stations run along the long axis and span the surface.
    double lo = 1e9, hi = -1e9;
    for (const Vec3& p : b.points) {
        lo = std::min(lo, p.y());
        hi = std::max(hi, p.y());
        EXPECT_LE(std::abs(p.x()), 15.0 + 1e-9);
        EXPECT_LE(std::abs(p.z()), 20.0 + 1e-9);
    }
    EXPECT_NEAR(lo, -60, 1e-6);
    EXPECT_NEAR(hi, 60, 1e-6);
}

TEST(OgridBlocksTest, DefaultSeedsGiveAboutTheElementCountOnAnyShape)
{
    // A slender and a stubby bone-like shape: a size from the bounding box's diagonal would give
    // them very different counts.
    for (const TriangleSurface& s : {test::make_ellipsoid(10, 120, 12), test::make_ellipsoid(20, 30, 25)}) {
        const BlockStructure b = make_ogrid_blocks(s);
        const double n = static_cast<double>(element_count(b.seeds));
        EXPECT_NEAR(n, 16000.0, 0.15 * 16000.0);
    }
    OgridOptions o;
    o.elements = 2000;
    EXPECT_NEAR(static_cast<double>(element_count(make_ogrid_blocks(test::make_ellipsoid(20, 30, 25), o).seeds)),
                2000.0, 0.25 * 2000.0);
    // An element size is honoured: the seeds are those of seeds_from_element_size.
    o.element_size = 5;
    const BlockStructure sized = make_ogrid_blocks(test::make_ellipsoid(20, 30, 25), o);
    EXPECT_EQ(sized.seeds, seeds_from_element_size(sized, 5));
}

TEST(OgridBlocksTest, RejectsUnusableOptions)
{
    const TriangleSurface s = test::make_ellipsoid(15, 60, 20);
    for (auto bad : {OgridOptions{0, 0.45, 0, 16000}, OgridOptions{8, 1.0, 0, 16000}, OgridOptions{8, 0.45, 0, 0}})
        EXPECT_THROW(make_ogrid_blocks(s, bad), InvalidInput);
    EXPECT_THROW(make_ogrid_blocks(TriangleSurface{}), InvalidInput);
}

TEST(PillowNeedTest, BoxGridNeedsItAndItsPillowedFormDoesNot)
{
    const BlockStructure b = test::make_box_blocks(3, 3, 3, Vec3::Zero(), Vec3(3, 3, 3));
    const PillowNeed need = pillow_need(b);
    EXPECT_EQ(need.blocks_with_two_exterior_faces, 20); // all but the centre and the 6 face centres
    EXPECT_TRUE(need.needed());
    // A single block pillowed: exterior creases at the box edges (90 degrees) remain.
    const BlockStructure one = test::make_box_blocks(1, 1, 1, Vec3::Zero(), Vec3(1, 1, 1));
    const PillowNeed p = pillow_need(pillow_blocks(one));
    EXPECT_EQ(p.blocks_with_two_exterior_faces, 0);
    EXPECT_EQ(p.exterior_edges, 12);
    EXPECT_EQ(p.creases, 12);
}

TEST(PillowNeedTest, SeedsForAPillowedCountHitTheCountWithTheLayer)
{
    const BlockStructure b = test::make_box_blocks(2, 2, 3, Vec3::Zero(), Vec3(20, 20, 30));
    for (long long n : {4000LL, 20000LL}) { // fine enough for whole node counts to come close
        BlockStructure s = b;
        s.seeds = seeds_for_pillowed_count(b, n);
        EXPECT_TRUE(seed_conflicts(s.blocks, s.seeds).empty());
        const long long with_layer = element_count(pillow_blocks(s).seeds);
        EXPECT_NEAR(static_cast<double>(with_layer), static_cast<double>(n), 0.15 * static_cast<double>(n)) << n;
        // Without the correction the layer adds its elements on top.
        BlockStructure plain = b;
        plain.seeds = seeds_for_element_count(b, n);
        EXPECT_GT(element_count(pillow_blocks(plain).seeds), with_layer) << n;
    }
    // 12 blocks and a layer of 32 over their 32 exterior faces: 44 elements at least, and the
    // message counts the layer.
    BlockStructure least = b;
    least.seeds = seeds_for_pillowed_count(b, 44);
    EXPECT_EQ(element_count(pillow_blocks(least).seeds), 44);
    try {
        (void)seeds_for_pillowed_count(b, 43);
        ADD_FAILURE() << "43 elements accepted";
    } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("12 blocks and its pillow layer 32 more"), std::string::npos) << e.what();
    }
}

TEST(HarmonicTest, SpreadsLinearlyAlongAChain)
{
    // A chain of 11 vertices with the ends fixed at 0 and 10: the harmonic field is linear.
    std::vector<std::vector<int>> nbr(11);
    for (int i = 0; i + 1 < 11; ++i) {
        nbr[i].push_back(i + 1);
        nbr[i + 1].push_back(i);
    }
    std::vector<Vec3> d(11, Vec3::Zero());
    d[10] = Vec3(10, -5, 0);
    std::vector<char> fixed(11, 0);
    fixed[0] = fixed[10] = 1;
    spread_harmonically(d, nbr, fixed, 2000);
    for (int i = 0; i < 11; ++i)
        EXPECT_NEAR((d[i] - Vec3(i, -0.5 * i, 0)).norm(), 0.0, 1e-4) << i;
}

// The finite-element Laplacian reproduces a linear field exactly on any grid of hexes, so
// boundary values of an affine map give the affine map inside. Uniform weights over the graph
// do not on a graded grid: the interior drifts towards the fine side.
TEST(HarmonicTest, FiniteElementWeightsReproduceAnAffineFieldOnAGradedGrid)
{
    BlockStructure b = test::make_box_blocks(6, 6, 6, Vec3::Zero(), Vec3(1, 1, 1));
    for (Vec3& p : b.points)
        p = Vec3(p.x() * p.x() * 3, 0.2 * p.y() + 0.8 * p.y() * p.y() * p.y(), p.z() + 0.3 * p.x() * p.z());
    const Mat3 a = (Mat3() << 0.1, -0.3, 0.2, 0.05, 0.2, -0.1, 0.3, 0.0, 0.15).finished();
    const Vec3 shift(1, -2, 0.5);
    const int n = static_cast<int>(b.points.size());
    const auto topo = hex_topology(b.blocks, n);
    std::vector<Vec3> exact(n), fe(n, Vec3::Zero()), uniform(n, Vec3::Zero());
    std::vector<char> fixed(n, 0);
    for (int i = 0; i < n; ++i) {
        exact[i] = a * b.points[i] + shift;
        fixed[i] = topo.is_exterior[i];
        if (fixed[i])
            fe[i] = uniform[i] = exact[i];
    }
    const WeightedNeighbours lap = hex_laplacian_neighbours(b.points, b.blocks);
    for (int i = 0; i < n; ++i) {
        double total = 0;
        for (double w : lap.weights[i])
            total += w;
        EXPECT_GT(total, 0) << i;
    }
    spread_harmonically(fe, lap.neighbours, lap.weights, fixed, 4000);
    spread_harmonically(uniform, hex_edge_neighbours(b.blocks, n), fixed, 4000);
    double fe_error = 0, uniform_error = 0;
    for (int i = 0; i < n; ++i) {
        fe_error = std::max(fe_error, (fe[i] - exact[i]).norm());
        uniform_error = std::max(uniform_error, (uniform[i] - exact[i]).norm());
    }
    // Both stop when a sweep changes nothing by more than 1e-6 of the largest value (about 2.5).
    EXPECT_LT(fe_error, 1e-4);
    EXPECT_GT(uniform_error, 100 * fe_error) << uniform_error;
}

TEST(HarmonicTest, EdgeNeighboursOfOneHex)
{
    const BlockStructure b = test::make_box_blocks(1, 1, 1, Vec3::Zero(), Vec3(1, 1, 1));
    const auto nbr = hex_edge_neighbours(b.blocks, 8);
    for (const auto& n : nbr)
        EXPECT_EQ(n.size(), 3u);
}

TEST(MorphTest, SphereOntoEllipsoidCarriesTheBlocksWithoutFolding)
{
    const TriangleSurface sphere = test::make_ellipsoid(20, 20, 20);
    const TriangleSurface target = test::make_ellipsoid(26, 18, 14);
    BlockStructure b = test::make_box_blocks(3, 3, 3, Vec3(-10, -10, -10), Vec3(10, 10, 10));
    const SurfaceIndex index(target);
    const MorphResult r = morph_onto(sphere.points, index, b.points, &b.blocks);
    EXPECT_GT(r.rms_before, 3.0);
    EXPECT_LT(r.rms_after, 0.25 * r.rms_before);
    EXPECT_GT(r.min_block_quality, 0.1);
    EXPECT_TRUE(blocks_below(b.points, b.blocks, 0.0).empty());
    // The blocks were stretched along x and squeezed along z, as the bone was.
    const BoundingBox box = bounding_box(b.points);
    EXPECT_GT(box.max.x() - box.min.x(), 20.0);
    EXPECT_LT(box.max.z() - box.min.z(), 20.0);
    EXPECT_EQ(r.samples.size(), sphere.points.size());
}

// One poor block must not stop the morph everywhere. Beside the blocks of the sphere-onto-
// ellipsoid case, a sheared block (scaled Jacobian 0.15) lies in the sphere's xz plane, tilted
// so that the ellipsoid's stretch along x and squeeze along z flatten it further. With one step
// for all, the morph stops when that block reaches the floor; with local step control only its
// vertices stop, and the rest reaches the target.
TEST(MorphTest, OnePoorBlockDoesNotStopTheMorphEverywhere)
{
    const TriangleSurface sphere = test::make_ellipsoid(20, 20, 20);
    const TriangleSurface target = test::make_ellipsoid(30, 18, 10);
    const SurfaceIndex index(target);
    auto with_sheared_block = [] {
        BlockStructure b = test::make_box_blocks(3, 3, 3, Vec3(-10, -10, -10), Vec3(10, 10, 10));
        const double sin_angle = 0.15, len = 3;
        const Vec3 o(12, -1.5, 0), e1(len, 0, 0), e2(0, len, 0),
            e3 = len * Vec3(std::sqrt(1 - sin_angle * sin_angle), 0, sin_angle);
        const int first = static_cast<int>(b.points.size());
        for (const Vec3& p : {o, Vec3(o + e1), Vec3(o + e1 + e2), Vec3(o + e2), Vec3(o + e3), Vec3(o + e1 + e3),
                              Vec3(o + e1 + e2 + e3), Vec3(o + e2 + e3)})
            b.points.push_back(p);
        b.blocks.push_back({first, first + 1, first + 2, first + 3, first + 4, first + 5, first + 6, first + 7});
        return b;
    };
    BlockStructure global = with_sheared_block(), local = global;
    const double start = min_scaled_jacobian(global.points, global.blocks);
    ASSERT_NEAR(start, 0.15, 1e-9);
    MorphOptions o;
    o.local_step_control = false;
    const MorphResult g = morph_onto(sphere.points, index, global.points, &global.blocks, o);
    const MorphResult l = morph_onto(sphere.points, index, local.points, &local.blocks);
    // (Measured: one step for all stops after 2 of 32 iterations at 3.1 mm; local, 0.99 mm.)
    EXPECT_LT(g.iterations, 8);
    EXPECT_EQ(l.iterations, 32);
    EXPECT_LT(l.rms_after, 0.5 * g.rms_after) << l.rms_after << " against " << g.rms_after << " mm";
    // Floor: the smaller of 0.1 and half the worst block at the start.
    EXPECT_GE(l.min_block_quality, 0.5 * start - 1e-9);
    EXPECT_GE(min_scaled_jacobian(local.points, local.blocks), 0.5 * start - 1e-9);
    EXPECT_GT(l.steps_halved, 0);
}

// A template already on its bone stays where it is: the pulls between the surfaces' points
// (sparse at the coarse levels, on a surface curved between them) must not drag it along. The
// template is the bone sampled otherwise (its triangles' centroids), so no pull is zero by
// construction.
TEST(MorphTest, SurfaceOntoItselfStaysPut)
{
    TriangleSurface bone = io::read_surface(test::example_dir() / "opensim_mobl_r_index_proximal.stl");
    prepare_surface(bone, "bone");
    const SurfaceIndex index(bone);
    std::vector<Vec3> centroids;
    for (const Tri& t : bone.triangles)
        centroids.push_back((bone.points[t[0]] + bone.points[t[1]] + bone.points[t[2]]) / 3.0);
    std::vector<Vec3> carried = centroids;
    MorphOptions o;
    o.max_points = 1500; // fewer than the bone's points: the coarse levels' samples are sparse
    o.sample_spacing = 0;
    ASSERT_GT(bone.points.size(), static_cast<size_t>(o.max_points));
    const MorphResult r = morph_onto(centroids, index, carried, nullptr, o);
    double moved = 0, sum = 0;
    for (size_t i = 0; i < carried.size(); ++i) {
        moved = std::max(moved, (carried[i] - centroids[i]).norm());
        sum += (carried[i] - centroids[i]).norm();
    }
    const double mean = sum / static_cast<double>(carried.size());
    // (Before the pulls were taken between the dense sets along the target's normal: 0.51 mm on
    // average, 3.5 mm at most; now about 0.02 and 0.1 mm.)
    EXPECT_LT(mean, 1e-3 * index.diagonal()) << mean << " mm on average";
    EXPECT_LT(moved, 1e-2 * index.diagonal()) << "a point moved by " << moved << " mm";
    EXPECT_LT(r.rms_after, r.rms_before + 1e-3 * index.diagonal());
}

// A template shorter than the bone grows into the part it lacks. The template's round end lies
// inside the target's cylinder, whose closest points pull it sideways: only the target's points
// beyond it draw it out. (Those on the cylinder's sides pull along their normals, square to the
// cylinder; the end still gets 8 of the 10 mm. Taking their whole offset when they lie far from
// the template reached 9 of 10 here, but gave poorer meshes on femurs and vertebrae: minimum
// scaled Jacobian 0.27 instead of 0.36 on the ICL femur, 14 instead of 16 of 17 valid cervical
// meshes.)
TEST(MorphTest, ShortTemplateGrowsIntoTheLongerBone)
{
    // A capsule: a ball of radius 5 whose half at x > 0 is moved along x by `stretch`.
    auto capsule = [](double stretch) {
        TriangleSurface c = test::make_ellipsoid(5, 5, 5, 24, 48);
        for (Vec3& p : c.points)
            if (p.x() > 1e-9)
                p.x() += stretch;
        return c;
    };
    const TriangleSurface source = capsule(10), target = capsule(20); // ends at x = 15 and 25
    const SurfaceIndex index(target);
    std::vector<Vec3> carried = source.points;
    morph_onto(source.points, index, carried, nullptr);
    double reach = -1e9;
    for (const Vec3& p : carried)
        reach = std::max(reach, p.x());
    EXPECT_GT(reach, 21.0) << "the template's end reached x = " << reach << " of the bone's 25";
}

// The walls of a narrow notch: two pancakes 1 mm apart in the template, 3 mm apart in the bone
// (the upper one 2 mm higher). The closest point of the upper pancake's underside is the lower
// one's top, which faces the other way: pulled there, the underside sinks while the top rises
// and the upper pancake is squashed. With the template's normals, each sample is pulled only
// to surface facing its way, and the upper pancake moves up whole.
TEST(MorphTest, NotchWallsAreNotPulledOntoEachOther)
{
    auto pancakes = [](double upper_z) {
        return test::joined(test::make_ellipsoid(10, 10, 2.5, 24, 48, Vec3(0, 0, -3)),
                            test::make_ellipsoid(10, 10, 2.5, 24, 48, Vec3(0, 0, upper_z)));
    };
    const TriangleSurface source = pancakes(3), target = pancakes(8); // gaps of 1 and 6 mm
    const SurfaceIndex index(target);
    const std::vector<Vec3> start = {Vec3(0, 0, 1.0), Vec3(0, 0, 5.0)}; // in the upper pancake, near its under- and upper side
    std::vector<Vec3> with = start, without = start;
    morph_onto(source.points, index, with, nullptr, {}, {}, vertex_normals(source));
    morph_onto(source.points, index, without, nullptr);
    // The upper pancake moves up (by 5 mm), both sides with it; without the normals its underside
    // lags, pulled down onto the lower pancake.
    std::printf("[ NOTCH    ] upper pancake's underside / top moved up %.2f / %.2f mm with the normals, "
                "%.2f / %.2f mm without (the bone: 5)\n",
                with[0].z() - start[0].z(), with[1].z() - start[1].z(), without[0].z() - start[0].z(),
                without[1].z() - start[1].z());
    EXPECT_GT(with[0].z() - start[0].z(), 4.5);
    EXPECT_LT(with[0].z() - start[0].z(), 6.5);
    EXPECT_NEAR(with[1].z() - start[1].z(), 5.0, 0.5);
    EXPECT_LT(without[0].z() - start[0].z(), 4.0);
    EXPECT_THROW(morph_onto(source.points, index, with, nullptr, {}, {}, std::vector<Vec3>(3, Vec3::UnitZ())),
                 InvalidInput);
}

TEST(MorphTest, RejectsBadOptions)
{
    const TriangleSurface s = test::make_ellipsoid(20, 20, 20);
    const SurfaceIndex index(s);
    std::vector<Vec3> none;
    MorphOptions o;
    o.step = 0;
    EXPECT_THROW(morph_onto(s.points, index, none, nullptr, o), InvalidInput);
    EXPECT_THROW(morph_onto(std::vector<Vec3>(3, Vec3::Zero()), index, none, nullptr), InvalidInput);
}

TriangleSurface load_bone(const std::filesystem::path& p)
{
    TriangleSurface s = io::read_surface(p);
    prepare_surface(s, p.string());
    return s;
}

// Which cubes a lamina or a process fills depends on where the grid lies: on this L3 in 4 mm
// cubes, with per-vertex repair alone, the first grid's fit leaves poor blocks (nearly flat or
// nearly collapsed), and a grid shifted by half a cube fewer.
TEST(TemplatesSlow, VoxelTemplateTriesShiftedGridsWhileBlocksArePoor)
{
    HEXMAP_REQUIRE_SHARED(l3, "vertebra/spinetoolkit_verse561_L3.stl");
    const TriangleSurface s = load_bone(l3);
    VoxelOptions vo;
    vo.block_size = 4;
    vo.try_shifted_grids = false;
    vo.untangle_blocks = false;
    const VoxelBlocksResult first = make_voxel_blocks(s, vo);
    ASSERT_GT(first.poor_blocks, 0) << "the first grid fits without poor blocks: this test needs another case";
    EXPECT_EQ(first.attempts, 1);
    vo.try_shifted_grids = true;
    const VoxelBlocksResult r = make_voxel_blocks(s, vo);
    EXPECT_GT(r.attempts, 1);
    EXPECT_LT(r.poor_blocks, first.poor_blocks);
    EXPECT_EQ(r.inverted_blocks, 0);
    EXPECT_NE(r.grid_shift, Vec3::Zero());
    EXPECT_EQ(blocks_below(r.blocks.points, r.blocks.blocks, 0.0).size(), 0u);
    vo.try_shifted_grids = false;
    vo.untangle_blocks = true;
    const VoxelBlocksResult u = make_voxel_blocks(s, vo);
    EXPECT_EQ(u.inverted_blocks, 0);
    EXPECT_EQ(blocks_below(u.blocks.points, u.blocks.blocks, 0.0).size(), 0u);
    EXPECT_EQ(u.attempts, 1);
    EXPECT_EQ(u.blocks.blocks.size(), first.blocks.blocks.size());
    std::printf("L3 at 4 mm: first grid %d poor blocks (%d inverted, min SJ %.3f, edge ratio %.1f); %d grid(s) tried, "
                "shift (%.1f, %.1f, %.1f): %d poor, min SJ %.3f, edge ratio %.1f, %zu blocks\n",
                first.poor_blocks, first.inverted_blocks, first.min_scaled_jacobian, first.max_edge_ratio, r.attempts,
                r.grid_shift.x(), r.grid_shift.y(), r.grid_shift.z(), r.poor_blocks, r.min_scaled_jacobian,
                r.max_edge_ratio, r.blocks.blocks.size());
}

// With the default size (the diagonal / 20, 23 mm on this femur) the blocks leave most of the
// bone out (the shaft is thinner than two cubes, and the head is cut off with it); the default
// options try smaller cubes until every vertex of the surface lies within 0.4 cube edges of the blocks.
TEST(TemplatesSlow, DefaultVoxelTemplateTriesSmallerCubesUntilTheBoneIsCovered)
{
    HEXMAP_REQUIRE_SHARED(femur, "femur/staple_JIA_MRI_femur_l.stl");
    const TriangleSurface s = load_bone(femur);
    VoxelOptions vo;
    vo.size_attempts = 1;
    const VoxelBlocksResult one = make_voxel_blocks(s, vo);
    ASSERT_GT(one.uncovered, one.block_size) << "the default size covers this bone: this test needs another case";
    EXPECT_EQ(one.sizes_tried, 1);
    const VoxelBlocksResult r = make_voxel_blocks(s, VoxelOptions{});
    EXPECT_EQ(r.inverted_blocks, 0);
    EXPECT_GT(r.sizes_tried, 1);
    EXPECT_LT(r.block_size, one.block_size);
    EXPECT_LE(r.uncovered, r.block_size); // 0.4 cube edges is asked for; six sizes may not reach it
    EXPECT_LE(r.element_size, 0.5 * r.block_size + 1e-12);
    EXPECT_GE(r.element_size, r.block_size / 6 - 1e-12);
    const SurfaceFidelity f = surface_fidelity(HexMesh{r.blocks.points, r.blocks.blocks, {}}, SurfaceIndex(s));
    EXPECT_NEAR(f.surface_to_mesh.max, r.uncovered, 1e-9);
    EXPECT_LT(f.surface_to_mesh.max, 0.2 * one.uncovered);
    EXPECT_EQ(static_cast<int>(blocks_below(r.blocks.points, r.blocks.blocks, 0.0).size()), 0);
    std::printf("JIA femur l: bone up to %.1f mm from %.1f mm cubes; %.1f mm from %.1f mm cubes after %d sizes, %zu blocks\n",
                one.uncovered, one.block_size, r.uncovered, r.block_size, r.sizes_tried, r.blocks.blocks.size());
}

/// The femur template of the tests below: the TLEM2 MRI right femur in 8 mm cubes.
VoxelBlocksResult femur_template(const TriangleSurface& tlem)
{
    VoxelOptions vo;
    vo.block_size = 8;
    return make_voxel_blocks(tlem, vo);
}

// Femur population: one voxel template of a right femur onto other right femurs and onto a
// mirrored left femur. Every mesh is valid and has the same nodes, elements and connectivity.
TEST(TemplatesSlow, FemurPopulationMeshesCorrespondNodeForNode)
{
    HEXMAP_REQUIRE_SHARED(tlem, "femur/staple_TLEM2_MRI_femur_r.stl");
    HEXMAP_REQUIRE_SHARED(icl, "femur/staple_ICL_MRI_femur_r.stl");
    HEXMAP_REQUIRE_SHARED(mc22_l, "femur/staple_MC22_femur_l.stl");
    const TriangleSurface ts = load_bone(tlem);
    const VoxelBlocksResult t = femur_template(ts);
    ASSERT_EQ(t.inverted_blocks, 0);
    const TriangleSurface targets[] = {load_bone(icl), transformed(load_bone(mc22_l), mirror_transform(0))};
    std::vector<PipelineResult> runs;
    for (const TriangleSurface& target : targets) {
        runs.push_back(run_pipeline(t.blocks, &ts, target));
        const PipelineResult& r = runs.back();
        EXPECT_EQ(r.failed_stage, PipelineStage::none) << r.failure;
        EXPECT_EQ(r.quality_improved.sj_nonpositive.count, 0);
        // No nearly collapsed element: the largest edge ratio was 13.7 on ICL and 360 on MC22
        // left before gap closing was kept from squeezing edges and such elements were
        // relieved; now 14.7 and 21.3 (the verdict's goal, 20, is just missed on MC22 left).
        EXPECT_LE(r.quality_improved.max_edge_ratio, 25.0);
        EXPECT_FALSE(r.pillowed);
        std::printf("femur: %zu nodes, %zu elements, min SJ %.3f -> %.3f, surface to mesh mean %.3f max %.3f mm\n",
                    r.mesh.mesh.points.size(), r.mesh.mesh.elements.size(), r.quality_meshed.min_scaled_jacobian,
                    r.quality_improved.min_scaled_jacobian, r.fidelity.surface_to_mesh.mean,
                    r.fidelity.surface_to_mesh.max);
    }
    // Global smoothing takes ICL to the improvement's target (0.39-0.41 before it, 0.500 now);
    // MC22 left stays at 0.36.
    EXPECT_GE(runs[0].quality_improved.min_scaled_jacobian, 0.45);
    ASSERT_EQ(runs[0].mesh.mesh.points.size(), runs[1].mesh.mesh.points.size());
    EXPECT_EQ(runs[0].mesh.mesh.elements, runs[1].mesh.mesh.elements);
    EXPECT_EQ(runs[0].mesh.mesh.block_of, runs[1].mesh.mesh.block_of);
}

// Seeded at 3 mm, the same template meets the quality and fit goals of `hexmap run` on ICL:
// valid, minimum scaled Jacobian >= 0.3, the surface within 0.1 mm of the mesh on average and
// 99% of it within 1 mm, by area; and, since global smoothing, the improvement's target (min
// SJ 0.500) and the verdict's edge ratio (16.4; 26.7 before it).
TEST(TemplatesSlow, FemurAt3mmMeetsTheFitGoals)
{
    HEXMAP_REQUIRE_SHARED(tlem, "femur/staple_TLEM2_MRI_femur_r.stl");
    HEXMAP_REQUIRE_SHARED(icl, "femur/staple_ICL_MRI_femur_r.stl");
    const TriangleSurface ts = load_bone(tlem);
    const VoxelBlocksResult t = femur_template(ts);
    ASSERT_EQ(t.inverted_blocks, 0);
    PipelineOptions po;
    po.element_size = 3;
    po.improve.restart_below_sj = 0.3; // as `run` does
    const PipelineResult r = run_pipeline(t.blocks, &ts, load_bone(icl), po);
    ASSERT_EQ(r.failed_stage, PipelineStage::none) << r.failure;
    EXPECT_EQ(r.quality_improved.sj_nonpositive.count, 0);
    EXPECT_GE(r.quality_improved.min_scaled_jacobian, 0.3);
    EXPECT_GE(r.quality_improved.min_scaled_jacobian, 0.45);
    EXPECT_LE(r.quality_improved.max_edge_ratio, 20.0);
    EXPECT_LE(r.fidelity.surface_to_mesh_by_area.mean, 0.1);
    EXPECT_LE(r.fidelity.surface_to_mesh_by_area.p99, 1.0);
    EXPECT_LE(r.fidelity.surface_to_mesh.mean, 0.1);
    EXPECT_LT(r.fidelity.mesh_to_surface.max, 1e-3);
    std::printf("ICL at 3 mm: by area mean %.4f, 99%% %.3f mm; largest edge ratio %.1f\n",
                r.fidelity.surface_to_mesh_by_area.mean, r.fidelity.surface_to_mesh_by_area.p99,
                r.quality_improved.max_edge_ratio);
    std::printf("ICL at 3 mm: %zu elements, min SJ %.3f, surface to mesh mean %.4f max %.4f mm\n",
                r.mesh.mesh.elements.size(), r.quality_improved.min_scaled_jacobian, r.fidelity.surface_to_mesh.mean,
                r.fidelity.surface_to_mesh.max);
}

} // namespace
} // namespace hexmap
