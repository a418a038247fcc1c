#include <random>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/spatial.h"

namespace hexmap {
namespace {

TEST(SpatialTest, ClosestPointMatchesBruteForce)
{
    const TriangleSurface s = test::make_ellipsoid(10, 6, 4, 16, 32);
    const SurfaceIndex idx(s);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-15, 15);
    for (int q = 0; q < 200; ++q) {
        const Vec3 p(u(rng), u(rng), u(rng));
        double best = std::numeric_limits<double>::infinity();
        for (const Tri& t : s.triangles)
            best = std::min(best, (closest_point_on_triangle(p, s.points[t[0]], s.points[t[1]], s.points[t[2]]) - p).norm());
        const ClosestPoint cp = idx.closest_point(p);
        EXPECT_NEAR(cp.distance, best, 1e-12);
        EXPECT_NEAR((cp.point - p).norm(), cp.distance, 1e-12);
    }
}

TEST(SpatialTest, NearestPointOfKdTree)
{
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<Vec3> pts(500);
    for (Vec3& p : pts)
        p = Vec3(u(rng), u(rng), u(rng));
    const PointIndex idx(pts);
    for (int q = 0; q < 100; ++q) {
        const Vec3 p(u(rng), u(rng), u(rng));
        int best = 0;
        for (int i = 1; i < 500; ++i)
            if ((pts[i] - p).squaredNorm() < (pts[best] - p).squaredNorm())
                best = i;
        double d2 = 0;
        EXPECT_EQ(idx.nearest(p, &d2), best);
        EXPECT_DOUBLE_EQ(d2, (pts[best] - p).squaredNorm());
    }
}

TEST(SpatialTest, WindingNumberInsideOutside)
{
    const TriangleSurface s = test::make_ellipsoid(10, 6, 4);
    const SurfaceIndex idx(s);
    // The hierarchical evaluation is approximate: to about 1e-3 far from the surface, a few
    // 1e-3 near it; inside/outside (threshold 0.5) is exact away from the surface.
    EXPECT_NEAR(idx.winding_number(Vec3(0, 0, 0)), 1.0, 1e-3);
    EXPECT_NEAR(idx.winding_number(Vec3(8, 0, 0)), 1.0, 2e-2);
    EXPECT_NEAR(idx.winding_number(Vec3(30, 5, 0)), 0.0, 5e-3);
    EXPECT_NEAR(idx.winding_number(Vec3(0, 0, 4.5)), 0.0, 1e-2);
    EXPECT_TRUE(idx.inside(Vec3(9.5, 0, 0)));
    EXPECT_FALSE(idx.inside(Vec3(10.5, 0, 0)));
}

TEST(SpatialTest, WindingNumberToleratesAHole)
{
    TriangleSurface s = test::make_ellipsoid(10, 6, 4);
    s.triangles.erase(s.triangles.begin() + 100, s.triangles.begin() + 104); // a small hole
    const SurfaceIndex idx(s);
    EXPECT_TRUE(idx.inside(Vec3(0, 0, 0)));
    EXPECT_TRUE(idx.inside(Vec3(5, 2, 0)));
    EXPECT_FALSE(idx.inside(Vec3(0, 0, 8)));
}

TEST(SpatialTest, LineHitBothDirections)
{
    const TriangleSurface s = test::make_ellipsoid(10, 10, 10, 32, 64);
    const SurfaceIndex idx(s);
    auto hit = idx.nearest_line_hit(Vec3(0, 0, 0), Vec3(1, 0, 0), 100);
    ASSERT_TRUE(hit);
    EXPECT_NEAR(std::abs(hit->t), 10.0, 0.1);
    // From outside, looking away from the sphere, the hit behind is found (negative t).
    hit = idx.nearest_line_hit(Vec3(12, 0, 0), Vec3(1, 0, 0), 100);
    ASSERT_TRUE(hit);
    EXPECT_LT(hit->t, 0);
    EXPECT_NEAR(hit->point.x(), 10.0, 0.1);
    EXPECT_FALSE(idx.nearest_line_hit(Vec3(12, 0, 0), Vec3(1, 0, 0), 1.0));
}

// The two walls of a notch 1 mm wide: two boxes, one under z = 0 and one above z = 1, whose
// faces at z = 0 (normal +z) and z = 1 (normal -z) face each other. A node just under the
// upper box's wall (at z = 0.9, its outward normal -z) is closest to that wall; one that the
// blocks put at z = 0.2 with the same normal is closest to the lower box's wall, which faces the
// other way: its own side is still the upper wall.
TEST(SpatialTest, ClosestPointFacingKeepsToTheNodesSideOfANotch)
{
    const SurfaceIndex idx(test::joined(test::box_surface(Vec3(0, 0, -5), Vec3(10, 10, 0)),
                                        test::box_surface(Vec3(0, 0, 1), Vec3(10, 10, 6))));
    const Vec3 q(5, 5, 0.2), down(0, 0, -1);
    EXPECT_NEAR(idx.closest_point(q).point.z(), 0.0, 1e-12); // the lower box's top, facing +z
    const auto facing = idx.closest_point_facing(q, down);
    ASSERT_TRUE(facing);
    EXPECT_NEAR(facing->point.z(), 1.0, 1e-12); // the upper box's bottom, facing -z
    EXPECT_NEAR(facing->distance, 0.8, 1e-12);
    EXPECT_GT(idx.triangle_unit_normal(facing->triangle).dot(down), 0.99);
    // Facing +z: the lower wall, as the plain closest point.
    const auto up = idx.closest_point_facing(q, -down);
    ASSERT_TRUE(up);
    EXPECT_NEAR(up->point.z(), 0.0, 1e-12);
    // A zero direction gives the plain closest point; a cone no triangle is in, nothing.
    EXPECT_NEAR(idx.closest_point_facing(q, Vec3::Zero())->point.z(), 0.0, 1e-12);
    EXPECT_FALSE(idx.closest_point_facing(q, down, 1.0));
    // Along the line, only the facing wall counts with `facing`.
    const auto any = idx.nearest_line_hit(q, down, 10);
    ASSERT_TRUE(any);
    EXPECT_NEAR(any->point.z(), 0.0, 1e-12);
    const auto own = idx.nearest_line_hit(q, down, 10, true);
    ASSERT_TRUE(own);
    EXPECT_NEAR(own->point.z(), 1.0, 1e-12);
}

} // namespace
} // namespace hexmap
