#include <set>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "test_data.h"

namespace hexmap {
namespace {

TEST(MeshingTest, SharedNodesAreCreatedOnceByTopology)
{
    const BlockStructure b = test::make_box_blocks(2, 2, 1, Vec3(0, 0, 0), Vec3(4, 4, 2), {3, 3, 3});
    MeshingOptions o;
    o.projection = Projection::none;
    const MeshingResult m = mesh_blocks(b, nullptr, o);
    EXPECT_EQ(m.mesh.elements.size(), 4u * 2 * 2 * 2);
    EXPECT_EQ(m.mesh.points.size(), 5u * 5 * 3);
    std::set<std::array<long long, 3>> distinct;
    for (const Vec3& p : m.mesh.points)
        distinct.insert({std::llround(p.x() * 1e6), std::llround(p.y() * 1e6), std::llround(p.z() * 1e6)});
    EXPECT_EQ(distinct.size(), m.mesh.points.size()); // no duplicated node
    for (const Hex& h : m.mesh.elements) {
        const auto c = hex::corners_of(m.mesh.points, h);
        EXPECT_NEAR(hex_scaled_jacobian(c), 1.0, 1e-12);
        EXPECT_NEAR(hex_volume(c), 1.0, 1e-12);
    }
    EXPECT_EQ(m.mesh.block_of.size(), m.mesh.elements.size());
}

TEST(MeshingTest, SharedFacesMatchWhateverTheBlockOrientation)
{
    // Two blocks whose local axes differ: the second block is the first's neighbour, rotated in
    // its numbering. The shared face must still get one set of nodes.
    BlockStructure b = test::make_box_blocks(2, 1, 1, Vec3(0, 0, 0), Vec3(2, 1, 1), {4, 5, 6});
    Hex& h = b.blocks[1];
    h = Hex{h[3], h[0], h[1], h[2], h[7], h[4], h[5], h[6]}; // r and s swapped roles
    b.seeds[1] = {6, 6, 6};
    b.seeds = make_seeds_consistent(b.blocks, b.seeds);
    MeshingOptions o;
    o.projection = Projection::none;
    const MeshingResult m = mesh_blocks(b, nullptr, o);
    std::set<std::array<long long, 3>> distinct;
    for (const Vec3& p : m.mesh.points)
        distinct.insert({std::llround(p.x() * 1e6), std::llround(p.y() * 1e6), std::llround(p.z() * 1e6)});
    EXPECT_EQ(distinct.size(), m.mesh.points.size());
    for (const Hex& hx : m.mesh.elements)
        EXPECT_GT(hex_scaled_jacobian(hex::corners_of(m.mesh.points, hx)), 0.99);
}

TEST(MeshingTest, InconsistentSeedsNameTheBlocks)
{
    BlockStructure b = test::make_box_blocks(2, 1, 1, Vec3(0, 0, 0), Vec3(2, 1, 1));
    b.seeds[1][0] = 7; // along s, shared with block 0
    try {
        mesh_blocks(b, nullptr, {Projection::none});
        FAIL() << "no error";
    } catch (const InvalidInput& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("block 0"), std::string::npos) << msg;
        EXPECT_NE(msg.find("block 1"), std::string::npos) << msg;
    }
}

TEST(MeshingTest, NumberingDependsOnTopologyOnly)
{
    const BlockStructure a = test::make_box_blocks(2, 2, 2, Vec3(0, 0, 0), Vec3(2, 2, 2), {4, 3, 5});
    BlockStructure b = a;
    for (Vec3& p : b.points)
        p = Vec3(1.5 * p.x() + 0.2 * p.y() * p.y(), p.y() - 0.1 * p.z(), 0.8 * p.z());
    const auto ma = mesh_blocks(a, nullptr, {Projection::none});
    const auto mb = mesh_blocks(b, nullptr, {Projection::none});
    EXPECT_EQ(ma.mesh.elements, mb.mesh.elements);
    EXPECT_EQ(ma.mesh.points.size(), mb.mesh.points.size());
}

TEST(MeshingTest, BoundaryNodesOnTheSurface)
{
    const TriangleSurface e = test::make_ellipsoid(6, 5, 4, 32, 64);
    const SurfaceIndex idx(e);
    // Blocks already on the ellipsoid: a 3x3x3 grid inside it, exterior vertices projected.
    const BlockStructure b = test::blocks_on_ellipsoid(idx);
    const MeshingResult m = mesh_blocks(b, &idx, {});
    int boundary = 0;
    for (size_t i = 0; i < m.mesh.points.size(); ++i)
        if (m.surface_node[i]) {
            ++boundary;
            EXPECT_LT(idx.closest_point(m.mesh.points[i]).distance, 1e-9);
        }
    EXPECT_EQ(boundary, 10 * 10 * 10 - 8 * 8 * 8);
}

// IA-FEMesh's blocks on their own surface with their own seeds: IA-FEMesh's own meshing leaves
// 3.9% of the 8586 elements with SJ <= 0; hexmap's meshing (blocks fitted to the surface, then
// meshed), before improvement, at most 1%.
TEST(MeshingTest, SlowIaFemeshBlocksOnTheirOwnSurface)
{
    BlockStructure b = io::read_blocks(test::example_dir() / "1P_4Box_Gaus05Hypercube.vtk");
    TriangleSurface s = io::read_surface(test::example_dir() / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    prepare_surface(s, "surface");
    const SurfaceIndex idx(s);
    const FitResult fit = fit_blocks(b, idx);
    EXPECT_EQ(fit.repair.inverted_after, 0);
    const MeshingResult m = mesh_blocks(b, &idx, {});
    EXPECT_EQ(m.mesh.elements.size(), 8586u);
    const QualitySummary q = summarize_quality(m.mesh);
    std::printf("IA-FEMesh blocks, own seeds: %zu elements, %zu with SJ <= 0 (%.2f%%), min SJ %.3f\n", q.elements,
                q.sj_nonpositive.count, 100 * q.sj_nonpositive.fraction, q.min_scaled_jacobian);
    EXPECT_LE(q.sj_nonpositive.fraction, 0.01); // IA-FEMesh: 3.9%
    for (size_t i = 0; i < m.mesh.points.size(); ++i)
        if (m.surface_node[i]) {
            ASSERT_LT(idx.closest_point(m.mesh.points[i]).distance, 1e-9);
        }
}

// The same with a pillow layer under the surface (no element with two faces on it): the
// meshing alone stays under 1% of elements with SJ <= 0.
TEST(MeshingTest, SlowIaFemeshBlocksPillowedOnTheirOwnSurface)
{
    BlockStructure b = io::read_blocks(test::example_dir() / "1P_4Box_Gaus05Hypercube.vtk");
    TriangleSurface s = io::read_surface(test::example_dir() / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    prepare_surface(s, "surface");
    const SurfaceIndex idx(s);
    const size_t exterior_faces = hex_topology(b.blocks, static_cast<int>(b.points.size())).exterior_faces.size();
    b = pillow_blocks(b);
    EXPECT_EQ(b.blocks.size(), 28u + exterior_faces); // one new block per exterior face
    EXPECT_TRUE(seed_conflicts(b.blocks, b.seeds).empty());
    const FitResult fit = fit_blocks(b, idx);
    EXPECT_EQ(fit.repair.inverted_after, 0);
    const MeshingResult m = mesh_blocks(b, &idx, {});
    const QualitySummary q = summarize_quality(m.mesh);
    std::printf("IA-FEMesh blocks pillowed: %zu elements, %zu with SJ <= 0 (%.2f%%), min SJ %.3f\n", q.elements,
                q.sj_nonpositive.count, 100 * q.sj_nonpositive.fraction, q.min_scaled_jacobian);
    EXPECT_LE(q.sj_nonpositive.fraction, 0.01);
}

TEST(PillowTest, LayerOverABoxGrid)
{
    const BlockStructure b = test::make_box_blocks(2, 2, 2, Vec3(0, 0, 0), Vec3(2, 2, 2), {3, 4, 5});
    const BlockStructure p = pillow_blocks(b);
    EXPECT_EQ(p.blocks.size(), 8u + 24u);
    EXPECT_EQ(p.points.size(), 27u + 26u);
    EXPECT_TRUE(seed_conflicts(p.blocks, p.seeds).empty());
    for (const Hex& h : p.blocks)
        EXPECT_GT(hex_scaled_jacobian(hex::corners_of(p.points, h)), 0.0);
    // The old exterior vertices are still the exterior.
    const HexTopology t = hex_topology(p.blocks, static_cast<int>(p.points.size()));
    EXPECT_EQ(t.exterior_vertices.size(), 26u);
    for (int v : t.exterior_vertices)
        EXPECT_LT(v, 27);
}

} // namespace
} // namespace hexmap
