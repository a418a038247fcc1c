// Hex quality metrics against analytic values (table-driven, named cases in the manner of
// Verdict's unit tests) and against VTK's vtkMeshQuality on IA-FEMesh's FullMesh.vtk.
#include "hexmap/algorithms/quality/quality.h"

#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <vtkCell.h>
#include <vtkCellType.h>
#include <vtkHexahedron.h>
#include <vtkMeshQuality.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridReader.h>

#include "hexmap/core/errors.h"
#include "test_data.h"

namespace
{

using hexmap::Vec3;
using hexmap::hex::Corners;

constexpr double inf = std::numeric_limits<double>::infinity();
constexpr double nan_value = std::numeric_limits<double>::quiet_NaN();
constexpr double deg = 180.0 / std::numbers::pi;

Corners parallelepiped(const Vec3& o, const Vec3& a, const Vec3& b, const Vec3& c)
{
    return {o, o + a, o + a + b, o + b, o + c, o + a + c, o + a + b + c, o + b + c};
}

Corners box(const Vec3& o, const Vec3& size)
{
    return parallelepiped(o, Vec3(size.x(), 0, 0), Vec3(0, size.y(), 0), Vec3(0, 0, size.z()));
}

Corners unit_cube()
{
    return box(Vec3::Zero(), Vec3::Ones());
}

/// A hex with every corner moved off the unit cube, generic enough that no metric is special.
Corners generic_hex()
{
    Corners c = unit_cube();
    const std::array<Vec3, 8> d{Vec3(0.05, -0.02, 0.03), Vec3(0.1, 0.04, -0.06),  Vec3(-0.07, 0.12, 0.02),
                                Vec3(0.03, -0.05, 0.08), Vec3(-0.04, 0.06, -0.1), Vec3(0.09, -0.03, 0.05),
                                Vec3(0.02, 0.08, 0.11),  Vec3(-0.06, 0.01, -0.04)};
    for (int k = 0; k < 8; ++k)
        c[k] += d[k];
    return c;
}

double angle_between(const Vec3& u, const Vec3& v)
{
    return std::acos(u.dot(v) / (u.norm() * v.norm())) * deg;
}

/// Expected values of one named hex; an empty optional is not checked.
struct MetricCase {
    std::string name;
    Corners corners;
    std::optional<double> scaled_jacobian;
    std::optional<double> volume;
    std::optional<double> jacobian;
    std::optional<double> skew;
    std::optional<double> edge_ratio;
    std::optional<double> min_angle;
    std::optional<double> max_angle;
    std::optional<bool> distorted;
};

// gtest prints a parameter with this instead of its raw bytes.
void PrintTo(const MetricCase& c, std::ostream* os) { *os << c.name; }

MetricCase sheared(const std::string& name, double theta_deg)
{
    // Edge c leans by theta from a in the a-c plane: every corner and the centre see columns of
    // unit length with det = sin(theta); the a-c angles are theta and 180 - theta; the principal
    // axes are 4a, 4b, 4c, so skew = |cos(theta)|.
    const double t = theta_deg / deg;
    const Corners c =
        parallelepiped(Vec3(1, 2, 3), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(std::cos(t), 0, std::sin(t)));
    const double lo = std::min(theta_deg, 180 - theta_deg);
    const bool distorted = lo < 45 || std::abs(std::cos(t)) > 0.5;
    return {name, c,  std::sin(t), std::sin(t), std::sin(t), std::abs(std::cos(t)),
            1.0,  lo, 180 - lo,    distorted};
}

MetricCase general_parallelepiped()
{
    // For a parallelepiped every corner and the centre have the columns (+-a, +-b, +-c):
    // SJ = det[a, b, c] / (|a| |b| |c|), volume = Jacobian = det[a, b, c].
    const Vec3 a(2, 0, 0), b(0.5, 1.5, 0), c(0.3, 0.4, 1.2);
    const double det = a.dot(b.cross(c));
    const double ab = angle_between(a, b), ac = angle_between(a, c), bc = angle_between(b, c);
    const double lo = std::min({ab, ac, bc, 180 - ab, 180 - ac, 180 - bc});
    const double skew =
        std::max({std::abs(std::cos(ab / deg)), std::abs(std::cos(ac / deg)), std::abs(std::cos(bc / deg))});
    const double er = std::max({a.norm(), b.norm(), c.norm()}) / std::min({a.norm(), b.norm(), c.norm()});
    return {"parallelepiped",
            parallelepiped(Vec3(-3, 1, 0.5), a, b, c),
            det / (a.norm() * b.norm() * c.norm()),
            det,
            det,
            skew,
            er,
            lo,
            180 - lo,
            lo < 45 || skew > 0.5};
}

MetricCase inverted()
{
    Corners c = unit_cube();
    for (Vec3& p : c)
        p.x() = -p.x();
    return {"hex_inverted", c, -1.0, -1.0, -1.0, 0.0, 1.0, 90.0, 90.0, true};
}

MetricCase collapsed_edge()
{
    // P1 onto P0: the slice at height t is the planar quad (0,0) (t,0) (1,1) (0,1) of area
    // (1 + t) / 2, so the volume is 3/4. Corners 0 and 1 have a zero-length edge.
    Corners c = unit_cube();
    c[1] = c[0];
    return {"hex_collapsed_edge", c, 0.0, 0.75, 0.0, std::nullopt, inf, 0.0, 180.0, true};
}

MetricCase collapsed_to_point()
{
    Corners c;
    c.fill(Vec3(1, 2, 3));
    return {"hex_collapsed_to_point", c, 0.0, 0.0, 0.0, 1.0, inf, 0.0, 180.0, true};
}

MetricCase tangled()
{
    // P6 pushed through the centre to (1/4, 1/4, 1/4). At corner 6 the columns are
    // (3,-1,3)/4, (-1,3,3)/4, (3,3,-1)/4: det = -80/64, each of length sqrt(19)/4, so
    // SJ = -80 / (19 sqrt(19)). Every other corner and the centre stay positive.
    Corners c = unit_cube();
    c[6] = Vec3(0.25, 0.25, 0.25);
    return {"hex_tangled",
            c,
            -80.0 / (19.0 * std::sqrt(19.0)),
            std::nullopt,
            -1.25,
            std::nullopt,
            std::nullopt,
            std::nullopt,
            std::nullopt,
            true};
}

MetricCase trapezoid()
{
    // Frustum: bottom square of side 2, top square of side 1 centred above it, height 1.
    // Slice area (2 - t)^2, volume = integral_0^1 (2 - t)^2 dt = 7/3 (the centre Jacobian gives
    // 1.5 * 1.5 * 1 = 2.25). Bottom corners: columns (2,0,0), (0,2,0), (1/2,1/2,1): det 4,
    // SJ 1/sqrt(3/2); top corners: det 1, same SJ; centre axes (6,0,0), (0,6,0), (0,0,4): SJ 1.
    const Corners c{Vec3(0, 0, 0),     Vec3(2, 0, 0),     Vec3(2, 2, 0),     Vec3(0, 2, 0),
                    Vec3(0.5, 0.5, 1), Vec3(1.5, 0.5, 1), Vec3(1.5, 1.5, 1), Vec3(0.5, 1.5, 1)};
    const double lean = std::acos(0.5 / std::sqrt(1.5)) * deg;
    return {"trapezoid", c, 1.0 / std::sqrt(1.5), 7.0 / 3.0, 1.0, 0.0, 2.0, lean, 180 - lean, false};
}

MetricCase twisted()
{
    // Unit square centred on the z axis, top face turned by alpha. The slice at t is the square
    // mapped by (1-t) I + t R(alpha): area (1 - t + t cos a)^2 + (t sin a)^2, whose integral
    // over [0,1] is cos a + (1 - 2 cos a + cos^2 a + sin^2 a) / 3 = (2 + cos a) / 3.
    const double a = 40.0 / deg;
    const Eigen::AngleAxisd rot(a, Vec3::UnitZ());
    Corners c = box(Vec3(-0.5, -0.5, 0), Vec3::Ones());
    for (int k = 4; k < 8; ++k)
        c[k] = rot * Vec3(c[k].x(), c[k].y(), 0) + Vec3(0, 0, 1);
    // Vertical edges run from p to R p + e_z with |R p - p| = sqrt(2) sin(a/2): edge ratio
    // sqrt(1 + 2 sin^2(a/2)). X1 = 2 e_x + 2 R e_x and X2 = 2 e_y + 2 R e_y are orthogonal, and
    // X3 = (R - I) sum(p) + 4 e_z = 4 e_z: skew 0.
    const double er = std::sqrt(1 + 2 * std::pow(std::sin(a / 2), 2));
    return {"twisted",    c,           std::nullopt, (2 + std::cos(a)) / 3.0,
            std::nullopt, 0.0,         er,           std::nullopt,
            std::nullopt, std::nullopt};
}

MetricCase non_finite()
{
    Corners c = unit_cube();
    c[3].y() = nan_value;
    return {"hex_nan", c, -1.0, nan_value, -inf, 1.0, inf, 0.0, 180.0, true};
}

std::vector<MetricCase> metric_cases()
{
    return {
        {"unit_cube", unit_cube(), 1.0, 1.0, 1.0, 0.0, 1.0, 90.0, 90.0, false},
        {"scaled_box", box(Vec3(10, -5, 2), Vec3(2, 3, 5)), 1.0, 30.0, 30.0, 0.0, 2.5, 90.0, 90.0, false},
        sheared("sheared_70", 70),
        sheared("sheared_50", 50),
        sheared("sheared_40", 40),
        general_parallelepiped(),
        inverted(),
        collapsed_edge(),
        collapsed_to_point(),
        tangled(),
        trapezoid(),
        twisted(),
        non_finite(),
    };
}

void expect_value(const char* what, double actual, std::optional<double> expected)
{
    if (!expected)
        return;
    if (std::isnan(*expected)) {
        EXPECT_TRUE(std::isnan(actual)) << what << " = " << actual << ", expected NaN";
    } else if (std::isinf(*expected)) {
        EXPECT_EQ(actual, *expected) << what;
    } else {
        EXPECT_NEAR(actual, *expected, 1e-12 * std::max(1.0, std::abs(*expected))) << what;
    }
}

class QualityMetric : public ::testing::TestWithParam<MetricCase>
{
};

TEST_P(QualityMetric, matches_analytic_values)
{
    const MetricCase& m = GetParam();
    expect_value("scaled Jacobian", hexmap::hex_scaled_jacobian(m.corners), m.scaled_jacobian);
    expect_value("volume", hexmap::hex_volume(m.corners), m.volume);
    expect_value("Jacobian", hexmap::hex_jacobian(m.corners), m.jacobian);
    expect_value("skew", hexmap::hex_skew(m.corners), m.skew);
    expect_value("edge ratio", hexmap::hex_edge_ratio(m.corners), m.edge_ratio);
    expect_value("min angle", hexmap::hex_min_angle(m.corners), m.min_angle);
    expect_value("max angle", hexmap::hex_max_angle(m.corners), m.max_angle);
    if (m.distorted) {
        EXPECT_EQ(hexmap::hex_is_distorted(m.corners), *m.distorted);
    }
}

TEST_P(QualityMetric, degenerate_never_reads_as_good)
{
    const MetricCase& m = GetParam();
    const hexmap::HexQuality q = hexmap::hex_quality(m.corners);
    if (q.collapsed_edge || !q.finite) {
        EXPECT_LE(q.scaled_jacobian, 0.0);
        EXPECT_TRUE(q.distorted);
        EXPECT_TRUE(q.angle_out_of_bounds);
    }
    EXPECT_GE(q.scaled_jacobian, -1.0);
    EXPECT_LE(q.scaled_jacobian, 1.0);
    EXPECT_FALSE(std::isnan(q.scaled_jacobian));
}

TEST_P(QualityMetric, hex_quality_agrees_with_single_functions)
{
    const Corners& c = GetParam().corners;
    const hexmap::HexQuality q = hexmap::hex_quality(c);
    auto same = [](double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; };
    EXPECT_TRUE(same(q.scaled_jacobian, hexmap::hex_scaled_jacobian(c)));
    EXPECT_TRUE(same(q.volume, hexmap::hex_volume(c)));
    EXPECT_TRUE(same(q.jacobian, hexmap::hex_jacobian(c)));
    EXPECT_TRUE(same(q.skew, hexmap::hex_skew(c)));
    EXPECT_TRUE(same(q.edge_ratio, hexmap::hex_edge_ratio(c)));
    EXPECT_TRUE(same(q.min_angle, hexmap::hex_min_angle(c)));
    EXPECT_TRUE(same(q.max_angle, hexmap::hex_max_angle(c)));
    EXPECT_EQ(q.distorted, hexmap::hex_is_distorted(c));
}

INSTANTIATE_TEST_SUITE_P(Quality, QualityMetric, ::testing::ValuesIn(metric_cases()),
                         [](const ::testing::TestParamInfo<MetricCase>& p) { return p.param.name; });

TEST(QualityCornerJacobians, box_and_trapezoid_in_corner_order)
{
    for (double d : hexmap::hex_corner_jacobians(box(Vec3(1, 1, 1), Vec3(2, 3, 5))))
        EXPECT_NEAR(d, 30.0, 1e-12);
    // Trapezoid (see above): det 4 at the bottom corners 0-3, 1 at the top corners 4-7.
    const Corners t{Vec3(0, 0, 0),     Vec3(2, 0, 0),     Vec3(2, 2, 0),     Vec3(0, 2, 0),
                    Vec3(0.5, 0.5, 1), Vec3(1.5, 0.5, 1), Vec3(1.5, 1.5, 1), Vec3(0.5, 1.5, 1)};
    const auto d = hexmap::hex_corner_jacobians(t);
    for (int k = 0; k < 8; ++k)
        EXPECT_NEAR(d[k], k < 4 ? 4.0 : 1.0, 1e-12) << "corner " << k;
    // Tangled: only corner 6 is negative (-80/64).
    Corners g = unit_cube();
    g[6] = Vec3(0.25, 0.25, 0.25);
    const auto dg = hexmap::hex_corner_jacobians(g);
    for (int k = 0; k < 8; ++k) {
        if (k == 6) {
            EXPECT_NEAR(dg[k], -1.25, 1e-12);
        } else {
            EXPECT_GT(dg[k], 0.0) << "corner " << k;
        }
    }
}

TEST(QualityInvariance, rotated_translated)
{
    const Corners c = generic_hex();
    const Eigen::AngleAxisd rot(0.7, Vec3(1, -2, 0.5).normalized());
    const Vec3 shift(120.5, -33.25, 7.0);
    Corners moved;
    for (int k = 0; k < 8; ++k)
        moved[k] = rot * c[k] + shift;
    const hexmap::HexQuality a = hexmap::hex_quality(c), b = hexmap::hex_quality(moved);
    EXPECT_GT(a.scaled_jacobian, 0.5); // a real, non-special hex
    EXPECT_LT(a.scaled_jacobian, 0.99);
    EXPECT_NEAR(b.scaled_jacobian, a.scaled_jacobian, 1e-12);
    EXPECT_NEAR(b.volume, a.volume, 1e-12);
    EXPECT_NEAR(b.jacobian, a.jacobian, 1e-12);
    EXPECT_NEAR(b.skew, a.skew, 1e-12);
    EXPECT_NEAR(b.edge_ratio, a.edge_ratio, 1e-12);
    EXPECT_NEAR(b.min_angle, a.min_angle, 1e-9);
    EXPECT_NEAR(b.max_angle, a.max_angle, 1e-9);
    const auto ja = hexmap::hex_corner_jacobians(c), jb = hexmap::hex_corner_jacobians(moved);
    for (int k = 0; k < 8; ++k)
        EXPECT_NEAR(jb[k], ja[k], 1e-12);

    // Uniform scaling by s: dimensionless metrics unchanged, volume and Jacobian times s^3.
    const double s = 1e-3;
    Corners small;
    for (int k = 0; k < 8; ++k)
        small[k] = s * c[k];
    const hexmap::HexQuality q = hexmap::hex_quality(small);
    EXPECT_NEAR(q.scaled_jacobian, a.scaled_jacobian, 1e-12);
    EXPECT_NEAR(q.skew, a.skew, 1e-12);
    EXPECT_NEAR(q.edge_ratio, a.edge_ratio, 1e-12);
    EXPECT_NEAR(q.volume, a.volume * s * s * s, 1e-12 * s * s * s);
    EXPECT_NEAR(q.jacobian, a.jacobian * s * s * s, 1e-12 * s * s * s);
    EXPECT_FALSE(q.collapsed_edge);
}

TEST(QualityDistortion, limits_are_configurable)
{
    const Corners c = sheared("", 50).corners; // angles 50 and 130, skew cos 50 = 0.643
    EXPECT_TRUE(hexmap::hex_is_distorted(c));
    EXPECT_FALSE(hexmap::hex_is_distorted(c, {.min_angle_deg = 45, .max_angle_deg = 135, .max_skew = 0.7}));
    EXPECT_TRUE(hexmap::hex_is_distorted(c, {.min_angle_deg = 55, .max_angle_deg = 135, .max_skew = 0.7}));
}

// ---------------------------------------------------------------- mesh summary

/// Appends a hex with its own 8 nodes.
void add_hex(hexmap::HexMesh& mesh, const Corners& c, int block)
{
    hexmap::Hex h;
    for (int k = 0; k < 8; ++k) {
        h[k] = static_cast<int>(mesh.points.size());
        mesh.points.push_back(c[k]);
    }
    mesh.elements.push_back(h);
    mesh.block_of.push_back(block);
}

/// A structured nx x ny x nz grid of unit cells, nodes shared, interior nodes jittered (by up to
/// `jitter` mm); the boundary nodes stay on the box faces.
hexmap::HexMesh grid(int nx, int ny, int nz, double jitter)
{
    hexmap::HexMesh m;
    auto id = [&](int i, int j, int k) { return (k * (ny + 1) + j) * (nx + 1) + i; };
    for (int k = 0; k <= nz; ++k)
        for (int j = 0; j <= ny; ++j)
            for (int i = 0; i <= nx; ++i) {
                const bool interior = i > 0 && i < nx && j > 0 && j < ny && k > 0 && k < nz;
                const double h = interior ? jitter * std::sin(1.3 * i + 2.1 * j + 0.7 * k) : 0.0;
                m.points.emplace_back(i + h, j + jitter * std::cos(3.0 * h) * (interior ? 1 : 0), k + h * h);
            }
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                m.elements.push_back({id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k), id(i, j + 1, k),
                                      id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1),
                                      id(i, j + 1, k + 1)});
    return m;
}

TEST(QualitySummary, boxes_grid)
{
    const hexmap::HexMesh m = grid(3, 2, 2, 0.0);
    const hexmap::QualitySummary s = hexmap::summarize_quality(m);
    ASSERT_EQ(s.elements, 12u);
    ASSERT_EQ(s.scaled_jacobian.size(), 12u);
    EXPECT_DOUBLE_EQ(s.min_scaled_jacobian, 1.0);
    EXPECT_DOUBLE_EQ(s.mean_scaled_jacobian, 1.0);
    EXPECT_DOUBLE_EQ(s.p1_scaled_jacobian, 1.0);
    EXPECT_NEAR(s.total_volume, 12.0, 1e-12);
    EXPECT_NEAR(s.min_volume, 1.0, 1e-12);
    EXPECT_EQ(s.distorted.count, 0u);
    EXPECT_EQ(s.sj_nonpositive.count, 0u);
    ASSERT_EQ(s.sj_histogram.size(), 20u);
    EXPECT_EQ(s.sj_histogram.back(), 12u);
    ASSERT_EQ(s.worst.size(), 10u);
    for (int w = 0; w < 10; ++w) {
        EXPECT_EQ(s.worst[w].element, w); // ties broken by element index
        EXPECT_EQ(s.worst[w].block, -1);
    }
    EXPECT_TRUE(s.worst[0].centroid.isApprox(Vec3(0.5, 0.5, 0.5)));
}

TEST(QualitySummary, mixed_elements_counted_by_hand)
{
    hexmap::HexMesh m;
    add_hex(m, unit_cube(), 7);              // SJ 1
    add_hex(m, inverted().corners, 8);       // SJ -1, distorted
    add_hex(m, collapsed_edge().corners, 9); // SJ 0, distorted, collapsed
    add_hex(m, tangled().corners, 10);       // SJ -0.966, distorted
    add_hex(m, trapezoid().corners, 11);     // SJ 0.816
    const double tangled_sj = -80.0 / (19.0 * std::sqrt(19.0));
    const double trapezoid_sj = 1.0 / std::sqrt(1.5);

    hexmap::QualityOptions options;
    options.worst_count = 3;
    const hexmap::QualitySummary s = hexmap::summarize_quality(m, options);
    EXPECT_EQ(s.elements, 5u);
    EXPECT_EQ(s.sj_nonpositive.count, 3u);
    EXPECT_DOUBLE_EQ(s.sj_nonpositive.fraction, 0.6);
    EXPECT_EQ(s.sj_below_0_2.count, 3u);
    EXPECT_EQ(s.sj_below_0_5.count, 3u);
    EXPECT_EQ(s.distorted.count, 3u);
    EXPECT_EQ(s.collapsed.count, 1u);
    EXPECT_EQ(s.non_finite.count, 0u);
    EXPECT_EQ(s.angle_out_of_bounds.count, 1u); // only the collapsed one; the others stay within 45-135
    EXPECT_NEAR(s.min_scaled_jacobian, -1.0, 1e-12);
    EXPECT_NEAR(s.max_scaled_jacobian, 1.0, 1e-12);
    EXPECT_NEAR(s.mean_scaled_jacobian, (1 - 1 + 0 + tangled_sj + trapezoid_sj) / 5, 1e-12);
    // Sorted: -1, tangled, 0, trapezoid, 1. Position p/100 * 4.
    EXPECT_NEAR(s.p50_scaled_jacobian, 0.0, 1e-12);
    EXPECT_NEAR(s.p1_scaled_jacobian, -1 + 0.04 * (tangled_sj + 1), 1e-12);
    EXPECT_NEAR(s.p5_scaled_jacobian, -1 + 0.20 * (tangled_sj + 1), 1e-12);
    EXPECT_NEAR(s.total_volume, 1 - 1 + 0.75 + hexmap::hex_volume(tangled().corners) + 7.0 / 3.0, 1e-12);
    EXPECT_NEAR(s.min_volume, -1.0, 1e-12);
    EXPECT_NEAR(s.max_volume, 7.0 / 3.0, 1e-12);
    EXPECT_NEAR(s.min_jacobian, -1.25, 1e-12);
    EXPECT_EQ(s.max_edge_ratio, inf);
    // Bins of width 0.1 from -1: -1 and -0.966 in bin 0, 0 in bin 10, 0.816 in bin 18, 1 in bin 19.
    std::vector<std::size_t> hist(20, 0);
    hist[0] = 2;
    hist[10] = 1;
    hist[18] = 1;
    hist[19] = 1;
    EXPECT_EQ(s.sj_histogram, hist);
    ASSERT_EQ(s.worst.size(), 3u);
    EXPECT_EQ(s.worst[0].element, 1);
    EXPECT_EQ(s.worst[0].block, 8);
    EXPECT_TRUE(s.worst[0].centroid.isApprox(Vec3(-0.5, 0.5, 0.5)));
    EXPECT_EQ(s.worst[1].element, 3);
    EXPECT_EQ(s.worst[1].block, 10);
    EXPECT_EQ(s.worst[2].element, 2);
    EXPECT_NEAR(s.worst[2].scaled_jacobian, 0.0, 1e-15);
}

TEST(QualitySummary, parallel_equals_serial)
{
    const hexmap::HexMesh m = grid(32, 30, 28, 0.3); // 26880 elements
    hexmap::QualityOptions serial, parallel;
    serial.parallel_min_elements = m.elements.size() + 1;
    parallel.parallel_min_elements = 1;
    const hexmap::QualitySummary a = hexmap::summarize_quality(m, serial);
    const hexmap::QualitySummary b = hexmap::summarize_quality(m, parallel);
    EXPECT_EQ(a.scaled_jacobian, b.scaled_jacobian);
    EXPECT_EQ(a.mean_scaled_jacobian, b.mean_scaled_jacobian);
    EXPECT_EQ(a.total_volume, b.total_volume);
    EXPECT_EQ(a.sj_histogram, b.sj_histogram);
    EXPECT_EQ(a.distorted.count, b.distorted.count);
    EXPECT_EQ(a.median_edge_mm, b.median_edge_mm);
    EXPECT_EQ(a.min_edge_element, b.min_edge_element);
    EXPECT_EQ(a.near_collapsed_elements.count, b.near_collapsed_elements.count);
    ASSERT_EQ(a.worst.size(), b.worst.size());
    for (std::size_t w = 0; w < a.worst.size(); ++w)
        EXPECT_EQ(a.worst[w].element, b.worst[w].element);
    EXPECT_LT(a.min_scaled_jacobian, 0.9); // the jitter makes the grid non-trivial
    // Neighbouring trilinear hexes share their bilinear faces and the boundary stays the box, so
    // the exact volumes add up to the box volume.
    const double box_volume = 32.0 * 30.0 * 28.0;
    EXPECT_NEAR(a.total_volume, box_volume, 1e-9 * box_volume);
}

TEST(QualitySummary, empty_mesh_and_bad_input)
{
    const hexmap::QualitySummary s = hexmap::summarize_quality(hexmap::HexMesh{});
    EXPECT_EQ(s.elements, 0u);
    EXPECT_TRUE(std::isnan(s.min_scaled_jacobian));
    EXPECT_TRUE(std::isnan(s.min_volume));
    EXPECT_EQ(s.total_volume, 0.0);
    EXPECT_TRUE(s.worst.empty());
    EXPECT_TRUE(std::isnan(s.min_edge_mm));
    EXPECT_TRUE(std::isnan(s.median_edge_mm));
    EXPECT_EQ(s.min_edge_element, -1);
    EXPECT_EQ(s.near_collapsed_elements.count, 0u);

    hexmap::HexMesh bad = grid(1, 1, 1, 0.0);
    bad.elements[0][5] = 8; // only nodes 0-7 exist
    EXPECT_THROW((void)hexmap::summarize_quality(bad), hexmap::InvalidInput);
    hexmap::HexMesh wrong_blocks = grid(2, 1, 1, 0.0);
    wrong_blocks.block_of = {0};
    EXPECT_THROW((void)hexmap::summarize_quality(wrong_blocks), hexmap::InvalidInput);
    hexmap::QualityOptions no_bins;
    no_bins.histogram_bins = 0;
    EXPECT_THROW((void)hexmap::summarize_quality(grid(1, 1, 1, 0.0), no_bins), hexmap::InvalidInput);
}

// Shortest and median edge, and elements with a near-collapsed edge (shorter than a fraction of
// the median edge), on grids of cubes with one node moved towards a neighbour.
struct EdgeCase {
    std::string name;
    hexmap::HexMesh mesh;
    double min_edge;                  // mm
    int min_edge_element;             // lowest index among those with the shortest edge
    double median_edge;               // mm
    std::size_t near_collapsed;       // elements
    double fraction = 0.05;           // QualityOptions::near_collapsed_edge_fraction
};

void PrintTo(const EdgeCase& c, std::ostream* os) { *os << c.name; }

/// grid(n, n, n) scaled by `cell` mm, node (i, j, k) moved by `move` mm.
hexmap::HexMesh moved_grid(int n, double cell, int i, int j, int k, const Vec3& move)
{
    hexmap::HexMesh m = grid(n, n, n, 0.0);
    for (Vec3& p : m.points)
        p *= cell;
    m.points[static_cast<std::size_t>((k * (n + 1) + j) * (n + 1) + i)] += move;
    return m;
}

std::vector<EdgeCase> edge_cases()
{
    const Vec3 none = Vec3::Zero();
    // In grid(3, 3, 3) element (i, j, k) is number i + 3 j + 9 k. A 3^3 grid has 144 edges.
    hexmap::HexMesh thin_layer = grid(3, 3, 3, 0.0);
    for (Vec3& p : thin_layer.points)
        p.z() = p.z() < 0.5 ? 0.0 : p.z() < 1.5 ? 1.0 : p.z() - 0.96; // layer k = 1 is 0.04 mm thick
    hexmap::HexMesh with_non_finite;
    add_hex(with_non_finite, box(Vec3::Zero(), Vec3(1, 1, 1)), 0);
    Corners tiny_non_finite = non_finite().corners; // its finite edges are 0.01 mm
    for (Vec3& p : tiny_non_finite)
        p *= 0.01;
    add_hex(with_non_finite, tiny_non_finite, 1);
    add_hex(with_non_finite, box(Vec3(2, 0, 0), Vec3(1, 1, 0.5)), 2);
    return {
        {"unit_cube_grid_none", moved_grid(3, 1.0, 0, 0, 0, none), 1.0, 0, 1.0, 0},
        {"grid_of_4mm_cubes_none", moved_grid(3, 4.0, 0, 0, 0, none), 4.0, 0, 4.0, 0},
        // The far corner node moved 0.99 mm towards node (2, 3, 3): an edge of 0.01 mm in the last element.
        {"corner_node_0.01mm_edge_one_element", moved_grid(3, 1.0, 3, 3, 3, Vec3(-0.99, 0, 0)), 0.01, 26, 1.0, 1},
        // A node on the bottom face: its edge towards node (0, 1, 0) is in elements 0 and 3.
        {"face_node_0.01mm_edge_two_elements", moved_grid(3, 1.0, 1, 1, 0, Vec3(-0.99, 0, 0)), 0.01, 0, 1.0, 2},
        // An interior node: its edge towards node (0, 1, 1) is in elements 0, 3, 9 and 12.
        {"interior_node_0.01mm_edge_four_elements", moved_grid(3, 1.0, 1, 1, 1, Vec3(-0.99, 0, 0)), 0.01, 0, 1.0, 4},
        // The case that went unnoticed: a 0.016 mm edge in a mesh of 4 mm elements.
        {"0.016mm_edge_in_4mm_mesh", moved_grid(3, 4.0, 3, 3, 3, Vec3(-3.984, 0, 0)), 0.016, 26, 4.0, 1},
        {"edge_at_6_percent_of_median_not_counted", moved_grid(3, 1.0, 3, 3, 3, Vec3(-0.94, 0, 0)), 0.06, 26, 1.0, 0},
        {"edge_at_4_percent_of_median_counted", moved_grid(3, 1.0, 3, 3, 3, Vec3(-0.96, 0, 0)), 0.04, 26, 1.0, 1},
        {"larger_fraction_counts_the_6_percent_edge", moved_grid(3, 1.0, 3, 3, 3, Vec3(-0.94, 0, 0)), 0.06, 26, 1.0, 1,
         0.1},
        {"collapsed_edge_of_zero_length", moved_grid(3, 1.0, 3, 3, 3, Vec3(-1, 0, 0)), 0.0, 26, 1.0, 1},
        // Relative to the median, so a whole layer of thin elements is counted (16 of the 144 edges are 0.04 mm).
        {"thin_layer_all_nine_counted", thin_layer, 0.04, 9, 1.0, 9},
        // Separate elements, 20 edges of 1 mm and 4 of 0.5 mm; the non-finite one is left out.
        {"non_finite_element_left_out", with_non_finite, 0.5, 2, 1.0, 0},
    };
}

class QualityEdges : public ::testing::TestWithParam<EdgeCase> {};

TEST_P(QualityEdges, shortest_median_and_near_collapsed)
{
    const EdgeCase& c = GetParam();
    hexmap::QualityOptions options;
    options.near_collapsed_edge_fraction = c.fraction;
    const hexmap::QualitySummary s = hexmap::summarize_quality(c.mesh, options);
    EXPECT_NEAR(s.min_edge_mm, c.min_edge, 1e-12);
    EXPECT_EQ(s.min_edge_element, c.min_edge_element);
    EXPECT_NEAR(s.median_edge_mm, c.median_edge, 1e-12);
    EXPECT_EQ(s.near_collapsed_elements.count, c.near_collapsed);
    EXPECT_DOUBLE_EQ(s.near_collapsed_elements.fraction,
                     static_cast<double>(c.near_collapsed) / static_cast<double>(c.mesh.elements.size()));
    EXPECT_EQ(s.near_collapsed_edge_fraction, c.fraction);
}

INSTANTIATE_TEST_SUITE_P(Quality, QualityEdges, ::testing::ValuesIn(edge_cases()),
                         [](const ::testing::TestParamInfo<EdgeCase>& i) {
                             std::string n = i.param.name;
                             for (char& ch : n)
                                 if (!std::isalnum(static_cast<unsigned char>(ch)))
                                     ch = '_';
                             return n;
                         });

// The median is over the mesh's edges, each shared edge once: a 2^3 grid of 1 mm cubes and five
// separate cubes of 3 mm have 54 edges of 1 mm and 60 of 3 mm (by element, 96 of 1 mm); the
// median of an even count is the mean of the two middle lengths.
TEST(QualitySummary, median_edge_counts_shared_edges_once)
{
    hexmap::HexMesh m = grid(2, 2, 2, 0.0);
    for (int c = 0; c < 5; ++c)
        add_hex(m, box(Vec3(5 + 4 * c, 0, 0), Vec3(3, 3, 3)), 0);
    m.block_of.clear();
    EXPECT_NEAR(hexmap::summarize_quality(m).median_edge_mm, 3.0, 1e-12);
    hexmap::HexMesh n = grid(1, 1, 1, 0.0);
    add_hex(n, box(Vec3(5, 0, 0), Vec3(3, 3, 3)), 0);
    n.block_of.clear();
    EXPECT_NEAR(hexmap::summarize_quality(n).median_edge_mm, 2.0, 1e-12); // 12 of 1 mm, 12 of 3 mm
    hexmap::QualityOptions bad;
    bad.near_collapsed_edge_fraction = -0.1;
    EXPECT_THROW((void)hexmap::summarize_quality(n, bad), hexmap::InvalidInput);
}

// ---------------------------------------------------------------- VTK cross-check

constexpr double vtk_sentinel = 1e29; // vtkMeshQuality returns 1e30 (VERDICT_DBL_MAX) for degenerate hexes

/// VTK 9.1's HexEdgeRatio: longest of edges 0-5 over shortest of all 12.
double vtk91_edge_ratio(const Corners& c)
{
    double lo = inf, hi = 0;
    for (std::size_t e = 0; e < hexmap::hex::edges.size(); ++e) {
        const double l = (c[hexmap::hex::edges[e][1]] - c[hexmap::hex::edges[e][0]]).norm();
        lo = std::min(lo, l);
        if (e < 6)
            hi = std::max(hi, l);
    }
    return hi / lo;
}

/// det[X1, X2, X3] / 64: the centre Jacobian, which VTK 9.1 returns as the hex volume.
double centre_jacobian(const Corners& c)
{
    const Vec3 x1 = (c[1] - c[0]) + (c[2] - c[3]) + (c[5] - c[4]) + (c[6] - c[7]);
    const Vec3 x2 = (c[3] - c[0]) + (c[2] - c[1]) + (c[7] - c[4]) + (c[6] - c[5]);
    const Vec3 x3 = (c[4] - c[0]) + (c[5] - c[1]) + (c[6] - c[2]) + (c[7] - c[3]);
    return x1.dot(x2.cross(x3)) / 64.0;
}

TEST(QualityVtk, table_cases_match_vtkMeshQuality)
{
    for (const MetricCase& m : metric_cases()) {
        const hexmap::HexQuality q = hexmap::hex_quality(m.corners);
        if (q.collapsed_edge || !q.finite)
            continue;
        vtkNew<vtkHexahedron> h;
        h->GetPoints()->SetDataTypeToDouble();
        h->GetPoints()->SetNumberOfPoints(8);
        for (int k = 0; k < 8; ++k) {
            h->GetPoints()->SetPoint(k, m.corners[k].data());
            h->GetPointIds()->SetId(k, k);
        }
        EXPECT_NEAR(q.scaled_jacobian, vtkMeshQuality::HexScaledJacobian(h), 1e-12) << m.name;
        EXPECT_NEAR(q.jacobian, vtkMeshQuality::HexJacobian(h), 1e-12) << m.name;
        EXPECT_NEAR(q.skew, vtkMeshQuality::HexSkew(h), 1e-12) << m.name;
        EXPECT_NEAR(centre_jacobian(m.corners), vtkMeshQuality::HexVolume(h), 1e-12) << m.name;
        EXPECT_NEAR(vtk91_edge_ratio(m.corners), vtkMeshQuality::HexEdgeRatio(h), 1e-12) << m.name;
    }
}

TEST(QualityVtk, FullMesh_matches_vtkMeshQuality)
{
    HEXMAP_REQUIRE_SHARED(path, "phalanx/iafemesh_reference/FullMesh.vtk");
    vtkNew<vtkUnstructuredGridReader> reader;
    reader->SetFileName(path.c_str());
    reader->Update();
    vtkUnstructuredGrid* grid = reader->GetOutput();
    ASSERT_NE(grid, nullptr);
    ASSERT_EQ(grid->GetNumberOfCells(), 3500);

    hexmap::HexMesh mesh;
    for (vtkIdType i = 0; i < grid->GetNumberOfPoints(); ++i) {
        double p[3];
        grid->GetPoint(i, p);
        mesh.points.emplace_back(p[0], p[1], p[2]);
    }
    for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
        ASSERT_EQ(grid->GetCellType(c), VTK_HEXAHEDRON);
        vtkCell* cell = grid->GetCell(c);
        hexmap::Hex h;
        for (int k = 0; k < 8; ++k)
            h[k] = static_cast<int>(cell->GetPointId(k));
        mesh.elements.push_back(h);
    }
    const hexmap::QualitySummary s = hexmap::summarize_quality(mesh);

    std::size_t vtk_le0 = 0, vtk_degenerate = 0, skew_sentinel = 0, volume_differs = 0,
                edge_ratio_differs = 0;
    double d_sj = 0, d_jac = 0, d_skew = 0, d_er = 0, d_centre = 0, d_volume = 0;
    for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) {
        vtkCell* cell = grid->GetCell(c);
        const auto e = static_cast<std::size_t>(c);
        const Corners corners = hexmap::hex::corners_of(mesh.points, mesh.elements[e]);
        const hexmap::HexQuality q = hexmap::hex_quality(corners);

        const double vsj = vtkMeshQuality::HexScaledJacobian(cell);
        if (vsj > vtk_sentinel) {
            ++vtk_degenerate;
            EXPECT_LE(s.scaled_jacobian[e], 0.0) << "element " << c << ": VTK flags it degenerate";
        } else {
            vtk_le0 += vsj <= 0 ? 1 : 0;
            EXPECT_NEAR(s.scaled_jacobian[e], vsj, 1e-6) << "element " << c;
            d_sj = std::max(d_sj, std::abs(s.scaled_jacobian[e] - vsj));
        }

        const double vjac = vtkMeshQuality::HexJacobian(cell);
        const double jac_scale = std::max(1.0, std::abs(vjac));
        EXPECT_NEAR(q.jacobian, vjac, 1e-6 * jac_scale) << "element " << c;
        d_jac = std::max(d_jac, std::abs(q.jacobian - vjac) / jac_scale);

        const double vskew = vtkMeshQuality::HexSkew(cell);
        if (vskew > vtk_sentinel) {
            ++skew_sentinel;
            EXPECT_EQ(q.skew, 1.0);
        } else {
            EXPECT_NEAR(q.skew, vskew, 1e-6) << "element " << c;
            d_skew = std::max(d_skew, std::abs(q.skew - vskew));
        }

        const double ver = vtkMeshQuality::HexEdgeRatio(cell);
        if (ver > vtk_sentinel) {
            EXPECT_TRUE(q.collapsed_edge) << "element " << c;
        } else {
            // VTK 9.1 drops edges 6-11 from the maximum: ours is never smaller, and equal to the
            // VTK 9.1 formula applied to the same corners.
            EXPECT_GE(q.edge_ratio, ver * (1 - 1e-12)) << "element " << c;
            EXPECT_NEAR(vtk91_edge_ratio(corners), ver, 1e-6 * ver) << "element " << c;
            d_er = std::max(d_er, std::abs(vtk91_edge_ratio(corners) - ver) / ver);
            edge_ratio_differs += q.edge_ratio > ver * (1 + 1e-6) ? 1 : 0;
        }

        // VTK 9.1's hex volume is the centre Jacobian; ours is the exact integral.
        const double vvol = vtkMeshQuality::HexVolume(cell);
        const double vol_scale = std::max(1.0, std::abs(vvol));
        EXPECT_NEAR(centre_jacobian(corners), vvol, 1e-6 * vol_scale) << "element " << c;
        d_centre = std::max(d_centre, std::abs(centre_jacobian(corners) - vvol) / vol_scale);
        const double rel = std::abs(q.volume - vvol) / vol_scale;
        d_volume = std::max(d_volume, rel);
        volume_differs += rel > 1e-6 ? 1 : 0;
    }

    // IA-FEMesh's FullMesh: 424 of 3500 elements have SJ <= 0 by Verdict's definition, counting
    // VTK's degenerate (1e30) ones (check_mesh.py, an independent VTK script, finds the same).
    EXPECT_EQ(s.sj_nonpositive.count, vtk_le0 + vtk_degenerate);
    EXPECT_EQ(s.sj_nonpositive.count, 424u);
    std::cout << "[ info     ] FullMesh: SJ<=0 " << s.sj_nonpositive.count << " (VTK: " << vtk_le0 << " + "
              << vtk_degenerate << " degenerate), SJ<0.2 " << s.sj_below_0_2.count << ", SJ<0.5 "
              << s.sj_below_0_5.count << ", distorted " << s.distorted.count << ", angle out "
              << s.angle_out_of_bounds.count << ", collapsed " << s.collapsed.count << "\n"
              << "[ info     ] min SJ " << s.min_scaled_jacobian << ", mean SJ " << s.mean_scaled_jacobian
              << ", total volume " << s.total_volume << " mm^3\n"
              << "[ info     ] max |diff| vs VTK: SJ " << d_sj << ", Jacobian (rel) " << d_jac << ", skew "
              << d_skew << " (" << skew_sentinel << " VTK 1e30), edge ratio VTK-9.1 formula (rel) " << d_er
              << " (the 12-edge ratio is larger in " << edge_ratio_differs << ")"
              << ", centre Jacobian vs VTK volume (rel) " << d_centre << ", exact volume vs VTK volume (rel) "
              << d_volume << " (" << volume_differs << " elements differ by > 1e-6)\n";
}

} // namespace
