#include <random>

#include <gtest/gtest.h>

#include "hexmap/algorithms/morph/thin_plate_spline.h"
#include "hexmap/core/errors.h"

namespace hexmap {
namespace {

std::vector<Vec3> random_points(int n, unsigned seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-20, 20);
    std::vector<Vec3> p(n);
    for (Vec3& x : p)
        x = Vec3(u(rng), u(rng), u(rng));
    return p;
}

TEST(ThinPlateSplineTest, ReproducesLandmarksExactly)
{
    const auto from = random_points(60, 1);
    auto to = random_points(60, 2);
    for (size_t i = 0; i < to.size(); ++i)
        to[i] = from[i] + 0.2 * to[i];
    const ThinPlateSpline tps = fit_thin_plate_spline(from, to);
    for (size_t i = 0; i < from.size(); ++i)
        EXPECT_LT((tps.apply(from[i]) - to[i]).norm(), 1e-9) << "landmark " << i;
}

TEST(ThinPlateSplineTest, ReproducesAnAffineMapEverywhere)
{
    Mat3 A;
    A << 1.1, 0.2, -0.1, 0.05, 0.9, 0.3, -0.2, 0.1, 1.3;
    const Vec3 b(3, -2, 7);
    const auto from = random_points(40, 3);
    std::vector<Vec3> to;
    for (const Vec3& p : from)
        to.push_back(A * p + b);
    const ThinPlateSpline tps = fit_thin_plate_spline(from, to);
    for (const Vec3& q : random_points(100, 4))
        EXPECT_LT((tps.apply(q) - (A * q + b)).norm(), 1e-8);
    EXPECT_LT(tps.weights.norm(), 1e-10);
}

TEST(ThinPlateSplineTest, RejectsTooFewOrCoplanarLandmarks)
{
    const std::vector<Vec3> three{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    EXPECT_THROW(fit_thin_plate_spline(three, three), InvalidInput);
    std::vector<Vec3> flat;
    for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 5; ++j)
            flat.emplace_back(i, j, 0);
    EXPECT_THROW(fit_thin_plate_spline(flat, flat), InvalidInput);
    EXPECT_THROW(fit_thin_plate_spline(random_points(5, 1), random_points(6, 1)), InvalidInput);
}

TEST(ThinPlateSplineTest, MergesRepeatedLandmarks)
{
    auto from = random_points(10, 5);
    from.push_back(from[0]);
    auto to = from;
    const ThinPlateSpline tps = fit_thin_plate_spline(from, to);
    EXPECT_EQ(tps.sources.size(), 10u);
    EXPECT_LT((tps.apply(from[3]) - from[3]).norm(), 1e-9);
}

} // namespace
} // namespace hexmap
