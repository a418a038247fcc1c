#include <algorithm>
#include <cmath>
#include <iostream>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/displacement.h"
#include "hexmap/algorithms/morph/enclose.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/algorithms/registration/mirror.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/templates/voxel_blocks.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "test_data.h"

namespace hexmap {
namespace {

TEST(BlockTopologyTest, BoxGridExterior)
{
    const BlockStructure b = test::make_box_blocks(3, 3, 3, Vec3(0, 0, 0), Vec3(3, 3, 3));
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    EXPECT_EQ(t.exterior_faces.size(), 54u);
    EXPECT_EQ(t.exterior_vertices.size(), 64u - 8u);
    EXPECT_EQ(t.neighbour_pairs.size(), 54u);
    const auto n = exterior_vertex_normals(b.points, t);
    EXPECT_NEAR(n[0].dot(Vec3(-1, -1, -1).normalized()), 1.0, 1e-12); // a corner points out diagonally
}

TEST(BlockTopologyTest, RejectsNonConformingBlocks)
{
    BlockStructure b = test::make_box_blocks(2, 1, 1, Vec3(0, 0, 0), Vec3(2, 1, 1));
    // Detach one vertex of the shared face: the two blocks now share 3 vertices.
    b.points.push_back(b.points[b.blocks[1][0]]);
    b.blocks[1][0] = static_cast<int>(b.points.size()) - 1;
    EXPECT_THROW(check_blocks(b, "nc.vtk"), InvalidInput);
}

TEST(BlockTopologyTest, ReportsAndReordersInsideOutBlocks)
{
    BlockStructure b = test::make_box_blocks(2, 1, 1, Vec3(0, 0, 0), Vec3(2, 1, 1));
    Hex& h = b.blocks[1];
    h = Hex{h[1], h[0], h[3], h[2], h[5], h[4], h[7], h[6]};
    BlockStructure copy = b;
    const auto r = check_blocks(copy, "x.vtk");
    ASSERT_EQ(r.inverted_blocks.size(), 1u);
    EXPECT_EQ(r.inverted_blocks[0], 1);
    BlockCheckOptions o;
    o.reorder_inside_out = true;
    const auto r2 = check_blocks(b, "x.vtk", o);
    EXPECT_TRUE(r2.inverted_blocks.empty());
    EXPECT_EQ(r2.reordered_blocks, std::vector<int>{1});
}

TEST(SeedingTest, ChordsOfAGrid)
{
    const BlockStructure b = test::make_box_blocks(3, 2, 1, Vec3(0, 0, 0), Vec3(3, 2, 1));
    const Chords c = block_chords(b.blocks);
    EXPECT_EQ(c.count, 3 + 2 + 1);
    std::vector<Seed> s = b.seeds;
    EXPECT_TRUE(seed_conflicts(b.blocks, s).empty());
    s[0][hex::seed_component_of_axis[1]] = 7; // block 0's s axis is shared with blocks 1 and 2
    const auto conflicts = seed_conflicts(b.blocks, s);
    ASSERT_EQ(conflicts.size(), 1u);
    const auto fixed = make_seeds_consistent(b.blocks, s);
    EXPECT_TRUE(seed_conflicts(b.blocks, fixed).empty());
    EXPECT_EQ(hex::nodes_along(fixed[2], 1), 7);
    EXPECT_EQ(hex::nodes_along(fixed[3], 1), 3); // another chord, untouched
}

TEST(SeedingTest, FromElementSize)
{
    const BlockStructure b = test::make_box_blocks(2, 1, 1, Vec3(0, 0, 0), Vec3(4, 1, 1));
    const auto s = seeds_from_element_size(b, 0.5);
    EXPECT_EQ(hex::nodes_along(s[0], 0), 5); // edge 2 mm / 0.5 + 1
    EXPECT_EQ(hex::nodes_along(s[0], 1), 3);
    EXPECT_EQ(element_count(s), 2 * 4 * 2 * 2);
    EXPECT_THROW(seeds_from_element_size(b, 0), InvalidInput);
    const auto n = seeds_for_element_count(b, 1000);
    EXPECT_NEAR(static_cast<double>(element_count(n)), 1000, 300);
}

// Displacement mapping puts the exterior vertices of a box structure on an ellipsoid.
TEST(DisplacementTest, BoxOntoEllipsoid)
{
    const TriangleSurface e = test::make_ellipsoid(12, 7, 5, 32, 64);
    const double diag = bounding_box(e).diagonal();
    const SurfaceIndex idx(e);
    BlockStructure b = test::make_box_blocks(3, 3, 3, Vec3(-14, -9, -7), Vec3(14, 9, 7));
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    const DisplacementResult r = map_to_surface(b.points, t, idx, {});
    EXPECT_EQ(r.vertices, 56);
    for (int v : t.exterior_vertices)
        EXPECT_LT(idx.closest_point(b.points[v]).distance, 1e-3 * diag);
    EXPECT_LT(r.max_distance, 1e-3 * diag);
}

// A block whose underside lies in a notch 1 mm wide, nearer its far wall (the lower bone's top,
// which faces the block) than its own (the upper bone's underside): its underside's vertices
// go onto the surface that faces their way, not onto the nearest, where they would turn the
// block's face against the bone.
TEST(DisplacementTest, VerticesInANotchGoToTheirOwnWall)
{
    const SurfaceIndex idx(test::joined(test::box_surface(Vec3(-10, -10, -5), Vec3(10, 10, 0)),
                                        test::box_surface(Vec3(-10, -10, 1), Vec3(10, 10, 6))));
    for (const bool facing : {true, false}) {
        BlockStructure b = test::make_box_blocks(1, 1, 1, Vec3(-3, -3, 0.3), Vec3(3, 3, 4));
        const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
        DisplacementOptions o;
        o.facing = facing;
        map_to_surface(b.points, t, idx, o);
        for (int v = 0; v < 4; ++v) // the underside (VTK order: corners 0-3 at the low z)
            EXPECT_NEAR(b.points[static_cast<size_t>(v)].z(), facing ? 1.0 : 0.0, 1e-9) << "facing " << facing;
        for (int v = 4; v < 8; ++v) // the top: onto the upper bone's top
            EXPECT_NEAR(b.points[static_cast<size_t>(v)].z(), 6.0, 1e-9) << "facing " << facing;
    }
}

// A pillowed box whose exterior goes far inward (its corners by more than the layer's
// thickness) onto a ball: spread smoothly from the outer vertices, the layer's inner vertices
// lag behind, and the layer folds (48 blocks inverted) or collapses; refitted, the layer is as
// thick as it was made again, and no block is inverted.
TEST(PillowRefitTest, box_pillow_layer_folded_by_the_fit)
{
    const TriangleSurface ball = test::make_ellipsoid(4.2, 4.2, 4.2, 32, 64);
    const SurfaceIndex idx(ball);
    PillowOptions po;
    po.thickness = 0.3;
    const BlockStructure core = test::make_box_blocks(3, 3, 3, Vec3(-5, -5, -5), Vec3(5, 5, 5));
    BlockStructure b = pillow_blocks(core, po);
    FitOptions fo;
    fo.harmonic_interior = true;
    fo.global_untangling = false;
    fo.repair.max_sweeps = 0; // the layer as placed, not as repaired
    fit_blocks(b, idx, fo);
    const auto worst_edge_ratio = [&] {
        double worst = 0;
        for (const Hex& h : b.blocks)
            worst = std::max(worst, hex_edge_ratio(hex::corners_of(b.points, h)));
        return worst;
    };
    const std::vector<Vec3> exterior_before = b.points;
    ASSERT_GT(blocks_below(b.points, b.blocks, 0.0).size(), 0u) << "the fit no longer folds the layer: this test needs another case";

    // Where each inner vertex should go: the layer's thickness (0.3 of the mean exterior edge at
    // its outer vertex) under it, along the exterior's vertex normal.
    const HexTopology before_topo = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    const std::vector<Vec3> normals = exterior_vertex_normals(b.points, before_topo);
    std::vector<double> edge_sum(b.points.size(), 0.0);
    std::vector<int> edge_count(b.points.size(), 0);
    for (const BlockFace& f : before_topo.exterior_faces)
        for (int k = 0; k < 4; ++k) {
            const double l = (b.points[f.v[k]] - b.points[f.v[(k + 1) % 4]]).norm();
            edge_sum[f.v[k]] += l;
            ++edge_count[f.v[k]];
            edge_sum[f.v[(k + 1) % 4]] += l;
            ++edge_count[f.v[(k + 1) % 4]];
        }
    const PillowRefit r = refit_pillow_layer(b, static_cast<int>(core.blocks.size()), idx, po);
    for (size_t e = core.blocks.size(); e < b.blocks.size(); ++e)
        for (int k = 0; k < 4; ++k) {
            const int in = b.blocks[e][k], out = b.blocks[e][k + 4];
            const Vec3 want = b.points[out] - po.thickness * edge_sum[out] / edge_count[out] * normals[out];
            EXPECT_LT((b.points[in] - want).norm(), 1e-9) << "inner vertex " << in;
        }
    EXPECT_EQ(r.inner_vertices, 56);
    EXPECT_GT(r.thin, 0);
    EXPECT_EQ(r.kept, 0);
    EXPECT_LT(r.thinnest_before, 0.0); // folded
    EXPECT_LT(worst_edge_ratio(), 8.0);
    EXPECT_EQ(blocks_below(b.points, b.blocks, 0.0).size(), 0u);
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    for (int v : t.exterior_vertices)
        EXPECT_EQ(b.points[v], exterior_before[v]) << "exterior vertex " << v << " moved";
}

TEST(PillowRefitTest, BadInputIsRefused)
{
    const SurfaceIndex idx(test::make_ellipsoid(4.2, 4.2, 4.2));
    const BlockStructure core = test::make_box_blocks(2, 2, 2, Vec3(-3, -3, -3), Vec3(3, 3, 3));
    BlockStructure b = pillow_blocks(core);
    PillowOptions thick;
    thick.thickness = 0.5;
    EXPECT_THROW(refit_pillow_layer(b, 8, idx, thick), InvalidInput);
    EXPECT_THROW(refit_pillow_layer(b, -1, idx), InvalidInput);
    EXPECT_THROW(refit_pillow_layer(b, static_cast<int>(b.blocks.size()) + 1, idx), InvalidInput);
    EXPECT_THROW(refit_pillow_layer(b, 0, idx), InvalidInput) << "core blocks taken for pillow blocks";
    PillowOptions leaning;
    leaning.refit_beyond_degrees = 90;
    EXPECT_THROW(refit_pillow_layer(b, 8, idx, leaning), InvalidInput);
    leaning.refit_beyond_degrees = -1;
    EXPECT_THROW(refit_pillow_layer(b, 8, idx, leaning), InvalidInput);
}

TEST(PillowRefitTest, LayerOfAPillowedStructureIsFound)
{
    const BlockStructure core = test::make_box_blocks(2, 2, 2, Vec3(-3, -3, -3), Vec3(3, 3, 3));
    EXPECT_EQ(pillow_layer_start(core), -1) << "box blocks reach the exterior with every face";
    PillowOptions po;
    po.thickness = 0.2;
    const BlockStructure b = pillow_blocks(core, po);
    EXPECT_EQ(pillow_layer_start(b), 8);
    EXPECT_NEAR(pillow_layer_thickness(b, 8), 0.2, 0.05);
    EXPECT_EQ(pillow_layer_thickness(b, -1), 0.0);
    // A core block moved behind the layer in the list: no longer a layer at the end.
    BlockStructure shuffled = b;
    std::rotate(shuffled.blocks.begin(), shuffled.blocks.begin() + 1, shuffled.blocks.end());
    EXPECT_EQ(pillow_layer_start(shuffled), -1);
    // A pillow block moved in front of the core: an earlier block reaches the exterior.
    BlockStructure front = b;
    std::rotate(front.blocks.begin(), front.blocks.end() - 1, front.blocks.end());
    EXPECT_EQ(pillow_layer_start(front), -1);
    // A pillow block turned over (outer face first) is no pillow block.
    BlockStructure turned = b;
    Hex& h = turned.blocks.back();
    h = {h[4], h[7], h[6], h[5], h[0], h[3], h[2], h[1]};
    EXPECT_EQ(pillow_layer_start(turned), -1);
}

/// Angles (degrees) of the pillow layer's radial edges (inner to outer vertex) from the
/// exterior's vertex normal at the outer vertex, sorted.
std::vector<double> pillow_edge_angles(const BlockStructure& b, int first)
{
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    const std::vector<Vec3> n = exterior_vertex_normals(b.points, t);
    std::vector<double> a;
    for (size_t e = static_cast<size_t>(first); e < b.blocks.size(); ++e)
        for (int k = 0; k < 4; ++k) {
            const Vec3 d = (b.points[b.blocks[e][k + 4]] - b.points[b.blocks[e][k]]).normalized();
            a.push_back(std::acos(std::clamp(d.dot(n[b.blocks[e][k + 4]].normalized()), -1.0, 1.0)) * 180 / 3.14159265358979);
        }
    std::sort(a.begin(), a.end());
    return a;
}

// A template of `hexmap blocks`' kind (voxel cubes under a pillow layer) made on an ellipsoid,
// mapped onto an ellipsoid sheared along its length: the spline carries the layer's inner
// vertices along with the interior, and the layer, a third of a cube thick, comes out leaning
// along the surface, where meshing gives thin elements that improvement shears flat. Refitted
// after the mapping, the edges leaning more than 20 degrees follow the surface normal again, as
// on the template's own bone; the others stay.
TEST(PillowRefitTest, MappedPillowLayerStandsOnTheSurfaceAgain)
{
    const TriangleSurface own = test::make_ellipsoid(40, 20, 15, 32, 64);
    VoxelOptions vo;
    vo.block_size = 8;
    vo.polish_sj = 0; // polished, its layer leans less after the mapping (over 30 degrees: 5, not 28)
    const BlockStructure tmpl = make_voxel_blocks(own, vo).blocks;
    const int first = pillow_layer_start(tmpl);
    ASSERT_GT(first, 0);
    TriangleSurface target = own;
    for (Vec3& p : target.points)
        p += Vec3(1.2 * p.z() + 0.006 * p.y() * p.y(), 0.03 * p.x() * p.z() / 15, 0.4 * std::sin(p.x() / 10) * p.z());
    const std::vector<double> in_template = pillow_edge_angles(tmpl, first);
    MapOptions without;
    without.refit_pillow_layer = false;
    const MapResult a = map_blocks(tmpl, target, &own, without);
    const MapResult b = map_blocks(tmpl, target, &own, {});
    ASSERT_TRUE(a.inverted_blocks.empty());
    ASSERT_TRUE(b.inverted_blocks.empty());
    const std::vector<double> left = pillow_edge_angles(a.blocks, first), refit = pillow_edge_angles(b.blocks, first);
    const auto over = [](const std::vector<double>& x, double deg) {
        return static_cast<int>(std::count_if(x.begin(), x.end(), [&](double v) { return v > deg; }));
    };
    std::cout << "pillow edges leaning over 20 / 30 degrees, of " << left.size() << ": template " << over(in_template, 20)
              << " / " << over(in_template, 30) << ", mapped " << over(left, 20) << " / " << over(left, 30)
              << ", mapped and refitted " << over(refit, 20) << " / " << over(refit, 30) << "\n";
    EXPECT_FALSE(a.pillow_refit_ran);
    EXPECT_TRUE(b.pillow_refit_ran);
    EXPECT_TRUE(b.pillow_refitted);
    EXPECT_GT(b.pillow_refit.inner_vertices, 0);
    EXPECT_GT(b.pillow_refit.upright, 0) << "the upright inner vertices stay";
    // Measured: over 20 degrees 5 on the template, 109 mapped, 24 refitted (the repair moves
    // some again); over 30 degrees 0, 28, 0.
    ASSERT_GE(over(left, 30), 10) << "the mapping no longer shears the layer: this test needs another case";
    EXPECT_LE(over(refit, 30), over(left, 30) / 10);
    EXPECT_LT(over(refit, 20), over(left, 20) / 3);
    EXPECT_LE(b.max_exterior_distance, a.max_exterior_distance + 1e-9); // the exterior stays where the fit put it
}

TEST(EncloseTest, PushesFacesOutUntilTheBlocksEnclose)
{
    const TriangleSurface e = test::make_ellipsoid(12, 7, 5, 32, 64);
    const SurfaceIndex idx(e);
    BlockStructure b = test::make_box_blocks(2, 2, 2, Vec3(-8, -5, -3), Vec3(8, 5, 3));
    const auto before = b.points;
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    const EncloseResult r = enclose_surface(b.points, b.blocks, t, idx, {});
    EXPECT_LT(r.inside_before, 0.9);
    EXPECT_EQ(r.inside_after, 1.0);
    for (int v : t.exterior_vertices) // never inward
        EXPECT_GE(b.points[v].cwiseAbs().maxCoeff(), before[v].cwiseAbs().maxCoeff() - 1e-12);
}

TEST(MappingTest, BoxOntoEllipsoidEndToEnd)
{
    const TriangleSurface e = test::make_ellipsoid(12, 7, 5, 32, 64);
    const BlockStructure b = test::make_box_blocks(3, 2, 2, Vec3(-1, -1, -1), Vec3(2, 1, 1));
    MapOptions o;
    o.registration.initial_alignment = true;
    const MapResult r = map_blocks(b, e, nullptr, o);
    EXPECT_TRUE(r.inverted_blocks.empty());
    EXPECT_LT(r.max_exterior_distance, 1e-3 * r.target_diagonal);
    EXPECT_EQ(r.blocks.seeds, b.seeds);
    EXPECT_FALSE(r.pillow_refit_ran) << "box blocks have no pillow layer";
}

struct PhalanxCase {
    const char* name;
    const char* target;
};

void PrintTo(const PhalanxCase& c, std::ostream* os) { *os << c.name; }

class PhalanxMapping : public ::testing::TestWithParam<PhalanxCase> {};

// The thesis's cases 1 and 2 with IA-FEMesh's own template.
TEST_P(PhalanxMapping, SlowIaFemeshTemplateOntoRealPhalanx)
{
    HEXMAP_REQUIRE_SHARED(target_path, GetParam().target);
    BlockStructure blocks = io::read_blocks(test::example_dir() / "1P_4Box_Gaus05Hypercube.vtk");
    check_blocks(blocks, "template");
    TriangleSurface tsurf = io::read_surface(test::example_dir() / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    prepare_surface(tsurf, "template surface");
    TriangleSurface target = io::read_surface(target_path);
    prepare_surface(target, "target");
    const MapResult r = map_blocks(blocks, target, &tsurf, {});
    EXPECT_TRUE(r.inverted_blocks.empty()) << r.inverted_blocks.size() << " inverted";
    EXPECT_GT(r.min_scaled_jacobian, 0.0);
    EXPECT_LT(r.max_exterior_distance, 0.05);
    EXPECT_TRUE(r.registration.converged);
    EXPECT_EQ(r.blocks.seeds, blocks.seeds);
}

INSTANTIATE_TEST_SUITE_P(Thesis, PhalanxMapping,
                         ::testing::Values(PhalanxCase{"proximal", "phalanx/opensim_mobl_r_index_proximal.stl"},
                                           PhalanxCase{"distal", "phalanx/opensim_mobl_r_index_distal.stl"}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(MirrorTest, MirroredHexesStayPositiveWithTheirIds)
{
    BlockStructure b = test::make_box_blocks(2, 1, 1, Vec3(0, 0, 0), Vec3(2, 1, 1), {3, 4, 5});
    const auto before = b.blocks;
    for (int axis = 0; axis < 3; ++axis) {
        BlockStructure m = b;
        mirror_hexes(m.points, m.blocks, axis);
        for (size_t e = 0; e < m.blocks.size(); ++e) {
            EXPECT_NEAR(hex_scaled_jacobian(hex::corners_of(m.points, m.blocks[e])), 1.0, 1e-12);
            std::array<int, 8> a = m.blocks[e], c = before[e];
            std::sort(a.begin(), a.end());
            std::sort(c.begin(), c.end());
            EXPECT_EQ(a, c); // the same nodes
            for (int ax = 0; ax < 3; ++ax) // the same node counts along each local axis
                EXPECT_EQ(hex::nodes_along(m.seeds[e], ax), hex::nodes_along(b.seeds[e], ax));
            // edge 0-1 still joins the same two nodes, so seeds along r still apply
            EXPECT_EQ(std::minmax(m.blocks[e][0], m.blocks[e][1]), std::minmax(before[e][0], before[e][1]));
        }
        EXPECT_NEAR(m.points[1][axis], -b.points[1][axis], 1e-15);
    }
}

} // namespace
} // namespace hexmap
