#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "test_data.h"

namespace hexmap {
namespace {

TriangleSurface phalanx()
{
    TriangleSurface s = io::read_surface(test::example_dir() / "opensim_mobl_r_index_proximal.stl");
    prepare_surface(s, "phalanx");
    return s;
}

AffineTransform random_similarity(std::mt19937& rng, bool scale)
{
    std::uniform_real_distribution<double> u(-1, 1);
    const Eigen::Quaterniond q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    const double s = scale ? 0.6 + 0.8 * (u(rng) + 1) / 2 : 1.0;
    return {s * q.toRotationMatrix(), Vec3(50 * u(rng), 50 * u(rng), 50 * u(rng))};
}

double max_error(const std::vector<Vec3>& pts, const AffineTransform& a, const AffineTransform& b)
{
    double e = 0;
    for (const Vec3& p : pts)
        e = std::max(e, (a.apply(p) - b.apply(p)).norm());
    return e;
}

struct Case {
    const char* name;
    RegistrationMode mode;
    bool scale;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class RecoveryTest : public ::testing::TestWithParam<Case> {};

// A known random transform applied to the real phalanx is recovered to 1e-3 of the diagonal.
TEST_P(RecoveryTest, RecoversKnownTransformOfRealPhalanx)
{
    const TriangleSurface s = phalanx();
    const double diag = bounding_box(s).diagonal();
    std::mt19937 rng(2026);
    for (int trial = 0; trial < 4; ++trial) {
        const AffineTransform truth = random_similarity(rng, GetParam().scale);
        std::vector<Vec3> target;
        for (const Vec3& p : s.points)
            target.push_back(truth.apply(p));
        RegistrationOptions o;
        o.mode = GetParam().mode;
        const RegistrationResult r = register_points(s.points, target, o);
        EXPECT_LT(max_error(s.points, r.transform, truth), 1e-3 * diag) << GetParam().name << " trial " << trial;
        EXPECT_TRUE(r.converged);
        EXPECT_LT(r.rms_forward, 1e-3 * diag);
        EXPECT_LT(r.rms_backward, 1e-3 * diag);
    }
}

INSTANTIATE_TEST_SUITE_P(Modes, RecoveryTest,
                         ::testing::Values(Case{"rigid", RegistrationMode::rigid, false},
                                           Case{"similarity", RegistrationMode::similarity, true}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(RegistrationTest, AffineRecoversAnisotropicScaling)
{
    const TriangleSurface s = phalanx();
    const double diag = bounding_box(s).diagonal();
    Mat3 A = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix() * Vec3(1.15, 0.9, 1.05).asDiagonal();
    const AffineTransform truth{A, Vec3(5, -7, 12)};
    std::vector<Vec3> target;
    for (const Vec3& p : s.points)
        target.push_back(truth.apply(p));
    RegistrationOptions o;
    o.mode = RegistrationMode::affine;
    const RegistrationResult r = register_points(s.points, target, o);
    EXPECT_LT(max_error(s.points, r.transform, truth), 1e-3 * diag);
}

// Pairing the principal axes by spread alone starts a quarter turn off when a bone's two largest
// spreads come in the other order than its template's, and ICP stays there: bc11702 C6 (spreads
// 6.2, 14.3, 14.7 mm: its spinous process is long) against the verse581 C5 template (5.4, 10.8,
// 15.8). Before (the 8 pairings by spread only): RMS 3.32 mm from the template, 3.60 back; the
// other cervical vertebrae of the group: 1.1-2.2.
TEST(RegistrationTest, StartsRightWhenTheTwoLargestSpreadsComeInTheOtherOrder)
{
    HEXMAP_REQUIRE_SHARED(templ, "vertebra/spinetoolkit_verse581_C5.stl");
    HEXMAP_REQUIRE_SHARED(bone, "vertebra/spinetoolkit_bc11702_C6.stl");
    const TriangleSurface a = io::read_surface(templ), b = io::read_surface(bone);
    const PrincipalFrame fa = principal_frame(a.points), fb = principal_frame(b.points);
    ASSERT_GT(fa.sigma[0], 1.3 * fa.sigma[1]);
    ASSERT_LT(fb.sigma[0], 1.05 * fb.sigma[1]);
    RegistrationOptions o;
    o.mode = RegistrationMode::affine;
    const RegistrationResult r = register_points(a.points, b.points, o);
    EXPECT_LT(r.rms_forward, 2.0);
    EXPECT_LT(r.rms_backward, 3.2);
}

// One-way ICP from matched centroids shrinks a template onto part of the target; the two-way
// residual must not: a target that is the source scaled by 1.6 gives scale 1.6.
TEST(RegistrationTest, DoesNotShrinkOntoPartOfTheTarget)
{
    const TriangleSurface e = test::make_ellipsoid(20, 8, 5);
    std::vector<Vec3> target;
    for (const Vec3& p : e.points)
        target.push_back(1.6 * p + Vec3(3, 4, 5));
    const RegistrationResult r = register_points(e.points, target, {});
    EXPECT_NEAR(r.scale, 1.6, 1e-3);
}

TEST(RegistrationTest, PrincipalFrameIsRightHandedAndSorted)
{
    const TriangleSurface e = test::make_ellipsoid(20, 8, 5);
    const PrincipalFrame f = principal_frame(e.points);
    EXPECT_NEAR(f.axes.determinant(), 1.0, 1e-12);
    EXPECT_GT(f.sigma[0], f.sigma[1]);
    EXPECT_GT(f.sigma[1], f.sigma[2]);
    EXPECT_NEAR(std::abs(f.axes(0, 0)), 1.0, 1e-9);
}

TEST(RegistrationTest, RejectsDegenerateInput)
{
    std::vector<Vec3> line;
    for (int i = 0; i < 10; ++i)
        line.emplace_back(i, 0, 0);
    EXPECT_THROW(register_points(line, line, {}), InvalidInput);
    EXPECT_THROW(register_points({Vec3::Zero()}, line, {}), InvalidInput);
}

} // namespace
} // namespace hexmap
