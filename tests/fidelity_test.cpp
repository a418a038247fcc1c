#include <map>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/algorithms/meshing/meshing.h"

namespace hexmap {
namespace {

/// Triangles from quads, points shared by position.
struct QuadSurface {
    TriangleSurface s;
    std::map<std::array<long long, 3>, int> ids;
    int point(const Vec3& p)
    {
        const std::array<long long, 3> key{std::llround(p.x() * 1e6), std::llround(p.y() * 1e6),
                                           std::llround(p.z() * 1e6)};
        const auto [it, added] = ids.emplace(key, static_cast<int>(s.points.size()));
        if (added)
            s.points.push_back(p);
        return it->second;
    }
    /// A quad a-b-c-d cut into n x n quads, each in two triangles.
    void quad(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, int n = 1)
    {
        auto at = [&](int i, int j) {
            const double u = double(i) / n, v = double(j) / n;
            return point((1 - u) * (1 - v) * a + u * (1 - v) * b + u * v * c + (1 - u) * v * d);
        };
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                s.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
                s.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
            }
    }
};

/// The box [0, 4]^2 x [0, 4.2], its sides cut at z = 4, its top in top_cuts^2 quads.
TriangleSurface raised_box(int top_cuts)
{
    QuadSurface q;
    const double lo = 0, hi = 4, mid = 4, top = 4.2;
    const Vec3 c[4] = {{lo, lo, 0}, {hi, lo, 0}, {hi, hi, 0}, {lo, hi, 0}};
    auto up = [](const Vec3& p, double z) { return Vec3(p.x(), p.y(), z); };
    q.quad(c[0], c[3], c[2], c[1]); // bottom
    q.quad(up(c[0], top), up(c[1], top), up(c[2], top), up(c[3], top), top_cuts);
    for (int k = 0; k < 4; ++k) {
        const Vec3& a = c[k];
        const Vec3& b = c[(k + 1) % 4];
        q.quad(a, b, up(b, mid), up(a, mid));
        q.quad(up(a, mid), up(b, mid), up(b, top), up(a, top));
    }
    return q.s;
}

// The mesh is the box [0, 4]^3, the surface that box raised to 4.2: the top lies 0.2 mm off,
// the strips of the sides above z = 4 from 0 to 0.2 mm, the rest on the mesh. By area: mean
// (16 * 0.2 + 4 * 0.8 * 0.1) / 99.2 mm and 99% within 0.2 mm, however finely the top is cut;
// by vertex the figures follow where the vertices are.
TEST(Fidelity, ByAreaDoesNotDependOnWhereTheVerticesAre)
{
    const BlockStructure b = test::make_box_blocks(1, 1, 1, Vec3(0, 0, 0), Vec3(4, 4, 4), {5, 5, 5});
    const HexMesh mesh = mesh_blocks(b, nullptr, {Projection::none}).mesh;
    const double area_mean = (16 * 0.2 + 4 * 0.8 * 0.1) / 99.2;
    const SurfaceIndex coarse_index(raised_box(1));
    const SurfaceFidelity coarse = surface_fidelity(mesh, coarse_index);
    EXPECT_NEAR(coarse.surface_to_mesh_by_area.mean, area_mean, 1e-9);
    EXPECT_NEAR(coarse.surface_to_mesh_by_area.p99, 0.2, 1e-9);
    EXPECT_NEAR(coarse.surface_to_mesh.mean, 4 * 0.2 / 12, 1e-9); // 12 vertices, the 4 on top off
    EXPECT_NEAR(coarse.surface_to_mesh.max, 0.2, 1e-9);
    const SurfaceIndex fine_index(raised_box(4));
    const SurfaceFidelity fine = surface_fidelity(mesh, fine_index);
    EXPECT_NEAR(fine.surface_to_mesh_by_area.mean, area_mean, 1e-9);
    EXPECT_NEAR(fine.surface_to_mesh_by_area.p99, 0.2, 1e-9);
    EXPECT_NEAR(fine.surface_to_mesh.mean, 25 * 0.2 / 33, 1e-9); // 25 of 33 vertices on top
}

// The mesh's own box surface and, 1 mm above its top, a small loose triangle (0.005 mm^2, under
// 1% of the area): the largest distance is 1 mm, the area's 99% is on the mesh.
TEST(Fidelity, NinetyNinePercentByAreaLeavesOutASmallFarPart)
{
    const BlockStructure b = test::make_box_blocks(1, 1, 1, Vec3(0, 0, 0), Vec3(4, 4, 4), {5, 5, 5});
    const HexMesh mesh = mesh_blocks(b, nullptr, {Projection::none}).mesh;
    QuadSurface q;
    const Vec3 c[8] = {{0, 0, 0}, {4, 0, 0}, {4, 4, 0}, {0, 4, 0}, {0, 0, 4}, {4, 0, 4}, {4, 4, 4}, {0, 4, 4}};
    for (const auto& f : hex::faces)
        q.quad(c[f[0]], c[f[1]], c[f[2]], c[f[3]]);
    const int t0 = q.point(Vec3(2, 2, 5)), t1 = q.point(Vec3(2.1, 2, 5)), t2 = q.point(Vec3(2, 2.1, 5));
    q.s.triangles.push_back({t0, t1, t2});
    const SurfaceIndex idx(q.s);
    const SurfaceFidelity f = surface_fidelity(mesh, idx);
    EXPECT_NEAR(f.surface_to_mesh.max, 1.0, 1e-9);
    EXPECT_NEAR(f.surface_to_mesh_by_area.p99, 0.0, 1e-9);
    EXPECT_NEAR(f.surface_to_mesh_by_area.mean, 0.005 * 1.0 / (96 + 0.005), 1e-9);
    // The loose triangle is the worst place, listed once, at its centroid; the rest lie on the mesh.
    ASSERT_FALSE(f.worst_misses.empty());
    EXPECT_NEAR(f.worst_misses[0].distance, 1.0, 1e-9);
    EXPECT_NEAR((f.worst_misses[0].point - Vec3(6.1 / 3, 6.1 / 3, 5)).norm(), 0, 1e-9);
    EXPECT_EQ(f.worst_misses.size(), 1u); // the rest of the surface lies on the mesh
    ASSERT_EQ(f.vertex_distance.size(), q.s.points.size());
    EXPECT_NEAR(f.vertex_distance[static_cast<size_t>(t0)], 1.0, 1e-9);
}

// The genus counts a surface's handles: a ball 0, a torus 1, a ball and two tori 2 (summed
// over components); an open surface has none defined.
TEST(SurfaceGenus, counts_handles_over_components_and_is_undefined_when_open)
{
    TriangleSurface ball = test::make_ellipsoid(10, 8, 6);
    EXPECT_EQ(prepare_surface(ball, "ball").genus, 0);
    TriangleSurface torus = test::make_torus(30, 10);
    const SurfaceCheckResult t = prepare_surface(torus, "torus");
    EXPECT_EQ(t.genus, 1);
    EXPECT_EQ(t.euler_characteristic, 0);
    TriangleSurface three = test::make_ellipsoid(10, 8, 6);
    for (const Vec3& shift : {Vec3(100, 0, 0), Vec3(0, 100, 0)}) {
        TriangleSurface tor = test::make_torus(30, 10);
        for (Vec3& p : tor.points)
            p += shift;
        three = test::joined(three, tor);
    }
    const SurfaceCheckResult r = prepare_surface(three, "three");
    EXPECT_EQ(r.components, 3);
    EXPECT_EQ(r.genus, 2);
    TriangleSurface open = test::make_torus(30, 10);
    open.triangles.pop_back();
    EXPECT_EQ(prepare_surface(open, "open").genus, -1);
}

// A mesh of the box [0, 4]^3 in 1 mm elements on the surface of the box with a slot cut through
// its middle (x in [1.2, 2.8], the whole height): the two layers of elements over the slot lie
// in air, and are counted and listed where they are; on the whole box, none.
TEST(Fidelity, ElementsInAirAreCountedAndPlaced)
{
    const BlockStructure b = test::make_box_blocks(1, 1, 1, Vec3(0, 0, 0), Vec3(4, 4, 4), {5, 5, 5});
    const HexMesh mesh = mesh_blocks(b, nullptr, {Projection::none}).mesh;
    ASSERT_EQ(mesh.elements.size(), 64u);
    const TriangleSurface slotted = test::joined(test::box_surface(Vec3(0, 0, 0), Vec3(1.2, 4, 4)),
                                                 test::box_surface(Vec3(2.8, 0, 0), Vec3(4, 4, 4)));
    const SurfaceFidelity f = surface_fidelity(mesh, SurfaceIndex(slotted));
    EXPECT_EQ(f.elements_outside, 32); // the 2 x 4 x 4 with centroids at x = 1.5 and 2.5
    ASSERT_FALSE(f.outside_places.empty());
    for (const SurfaceMiss& m : f.outside_places) {
        EXPECT_NEAR(std::abs(m.point.x() - 2.0), 0.5, 1e-9);
        EXPECT_NEAR(m.distance, 0.3, 1e-9); // from x = 1.5 to the wall at 1.2, or 2.5 to 2.8
    }
    const SurfaceFidelity whole = surface_fidelity(mesh, SurfaceIndex(test::box_surface(Vec3(0, 0, 0), Vec3(4, 4, 4))));
    EXPECT_EQ(whole.elements_outside, 0);
    EXPECT_TRUE(whole.outside_places.empty());
}

} // namespace
} // namespace hexmap
