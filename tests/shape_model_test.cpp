// Shape model: Procrustes alignment and principal components on shapes with a known answer.
#include <cmath>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/population/shape_model.h"
#include "hexmap/core/errors.h"

namespace hexmap {
namespace {

/// The 27 points of a 2x2x2 lattice filling a 20 x 12 x 8 mm box centred at the origin, its
/// length along x extended by `dx` mm (each point moves by dx times its fraction along x).
std::vector<Vec3> stretched_box(double dx)
{
    std::vector<Vec3> p = test::make_box_blocks(2, 2, 2, Vec3(-10, -6, -4), Vec3(10, 6, 4)).points;
    for (Vec3& x : p)
        x.x() *= (20 + dx) / 20;
    return p;
}

std::vector<Vec3> moved(const std::vector<Vec3>& p, const Mat3& R, const Vec3& t, double scale = 1)
{
    std::vector<Vec3> r;
    for (const Vec3& x : p)
        r.push_back(scale * (R * x) + t);
    return r;
}

Mat3 rotation(double angle, const Vec3& axis) { return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(); }

// Boxes stretched by known amounts: PC1 is the stretch, its variance that of the stretches times
// the squared length of the per-mm displacement field, and it explains everything.
TEST(ShapeModel, FirstModeOfStretchedBoxesIsTheStretch)
{
    const std::vector<double> dx = {-2, -1, 0, 1.5, 3};
    std::vector<std::vector<Vec3>> shapes;
    for (double d : dx)
        shapes.push_back(stretched_box(d));
    // d x_i / d dx = x_i / 20 for the box of length 20.
    const std::vector<Vec3> base = stretched_box(0);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(3 * base.size()));
    for (std::size_t i = 0; i < base.size(); ++i)
        w[static_cast<Eigen::Index>(3 * i)] = base[i].x() / 20;
    const double S = static_cast<double>(dx.size());
    double mean_dx = 0, var_dx = 0;
    for (double d : dx)
        mean_dx += d / S;
    for (double d : dx)
        var_dx += (d - mean_dx) * (d - mean_dx) / (S - 1);

    for (ShapeAlignment a : {ShapeAlignment::none, ShapeAlignment::rigid}) {
        ShapeModelOptions o;
        o.alignment = a;
        const ShapeModel m = build_shape_model(shapes, o);
        ASSERT_EQ(m.modes.size(), 1u) << "one stretch, one mode";
        EXPECT_NEAR(std::abs(m.modes[0].dot(w.normalized())), 1.0, 1e-9);
        EXPECT_NEAR(m.variances[0], var_dx * w.squaredNorm(), 1e-9);
        EXPECT_NEAR(m.explained[0], 1.0, 1e-12);
        EXPECT_NEAR(m.total_variance, m.variances[0], 1e-9);
        ASSERT_EQ(m.mean.size(), base.size());
        for (std::size_t i = 0; i < base.size(); ++i)
            EXPECT_NEAR((m.mean[i] - stretched_box(mean_dx)[i]).norm(), 0, 1e-9);
        // Each shape's distance to the mean is its stretch's distance to the mean stretch.
        for (std::size_t s = 0; s < dx.size(); ++s)
            EXPECT_NEAR(m.rms_to_mean[s], std::abs(dx[s] - mean_dx) * w.norm() / std::sqrt(double(base.size())), 1e-9);
    }
}

// Two independent stretches (x and y, uncorrelated amounts): two modes, by decreasing variance.
TEST(ShapeModel, TwoStretchesGiveTwoOrthogonalModes)
{
    const double ax[4] = {-3, 3, -3, 3}, ay[4] = {-1, -1, 1, 1};
    std::vector<std::vector<Vec3>> shapes;
    for (int s = 0; s < 4; ++s) {
        std::vector<Vec3> p = stretched_box(ax[s]);
        for (Vec3& x : p)
            x.y() *= (12 + ay[s]) / 12;
        shapes.push_back(p);
    }
    ShapeModelOptions o;
    o.alignment = ShapeAlignment::none;
    const ShapeModel m = build_shape_model(shapes, o);
    ASSERT_EQ(m.modes.size(), 2u);
    EXPECT_GT(m.variances[0], m.variances[1]);
    EXPECT_NEAR(m.modes[0].dot(m.modes[1]), 0, 1e-9);
    // PC1 moves x only, PC2 y only.
    for (std::size_t i = 0; i < shapes[0].size(); ++i) {
        EXPECT_NEAR(m.modes[0][static_cast<Eigen::Index>(3 * i + 1)], 0, 1e-9);
        EXPECT_NEAR(m.modes[1][static_cast<Eigen::Index>(3 * i)], 0, 1e-9);
    }
    EXPECT_NEAR(m.explained[0] + m.explained[1], 1.0, 1e-12);
}

// Rotated and translated copies of one shape: rigid alignment brings them back onto it exactly,
// in the frame of the first; without alignment the motion is all the variance.
TEST(ShapeModel, RigidAlignmentRemovesRotationAndTranslation)
{
    const std::vector<Vec3> box = stretched_box(1);
    const std::vector<std::vector<Vec3>> shapes = {
        box, moved(box, rotation(0.7, Vec3(1, 2, 3)), Vec3(5, -3, 12)),
        moved(box, rotation(2.5, Vec3(-1, 0, 1)), Vec3(-40, 7, 1)), moved(box, rotation(-1.2, Vec3(0, 0, 1)), Vec3(0, 0, -9))};
    const ShapeModel m = build_shape_model(shapes, {});
    EXPECT_TRUE(m.converged);
    EXPECT_TRUE(m.modes.empty()) << "equal shapes have no mode";
    EXPECT_NEAR(m.total_variance, 0, 1e-18);
    for (double r : m.rms_to_mean)
        EXPECT_LT(r, 1e-9);
    for (std::size_t i = 0; i < box.size(); ++i)
        EXPECT_NEAR((m.mean[i] - box[i]).norm(), 0, 1e-9) << "the mean stays in the first shape's frame";
    for (std::size_t s = 0; s < shapes.size(); ++s)
        for (std::size_t i = 0; i < box.size(); ++i)
            EXPECT_NEAR((m.transforms[s].apply(shapes[s][i]) - m.aligned[s][i]).norm(), 0, 1e-12);

    ShapeModelOptions none;
    none.alignment = ShapeAlignment::none;
    const ShapeModel raw = build_shape_model(shapes, none);
    EXPECT_GT(raw.total_variance, 100.0);
    EXPECT_EQ(raw.modes.size(), 3u);
}

// Scaled copies: rigid alignment cannot remove the scale (it becomes a mode); similarity can,
// and keeps the first shape's size.
TEST(ShapeModel, ScaledCopiesNeedSimilarity)
{
    const std::vector<Vec3> box = stretched_box(0);
    const std::vector<std::vector<Vec3>> shapes = {box, moved(box, rotation(0.3, Vec3(0, 1, 0)), Vec3(1, 2, 3), 1.2),
                                                   moved(box, rotation(-0.5, Vec3(1, 1, 0)), Vec3(-4, 0, 2), 0.85)};
    const ShapeModel rigid = build_shape_model(shapes, {});
    ASSERT_EQ(rigid.modes.size(), 1u);
    EXPECT_GT(rigid.variances[0], 1.0);
    ShapeModelOptions o;
    o.alignment = ShapeAlignment::similarity;
    const ShapeModel sim = build_shape_model(shapes, o);
    EXPECT_TRUE(sim.converged);
    EXPECT_TRUE(sim.modes.empty());
    for (double r : sim.rms_to_mean)
        EXPECT_LT(r, 1e-9);
    for (std::size_t i = 0; i < box.size(); ++i)
        EXPECT_NEAR((sim.mean[i] - box[i]).norm(), 0, 1e-9);
}

// A stretch under rigid motion: alignment removes the motion and leaves the stretch.
TEST(ShapeModel, StretchSurvivesRigidAlignmentOfMovedShapes)
{
    const std::vector<double> dx = {-2, 0, 2};
    std::vector<std::vector<Vec3>> shapes;
    for (std::size_t s = 0; s < dx.size(); ++s)
        shapes.push_back(moved(stretched_box(dx[s]), rotation(0.4 * double(s), Vec3(1, 1, 1)), Vec3(3.0 * double(s), 0, 1)));
    const ShapeModel m = build_shape_model(shapes, {});
    ASSERT_EQ(m.modes.size(), 1u);
    // In the first shape's frame the stretch runs along its own x axis (shape 0 is not moved).
    const std::vector<Vec3> base = stretched_box(0);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(3 * base.size()));
    for (std::size_t i = 0; i < base.size(); ++i)
        w[static_cast<Eigen::Index>(3 * i)] = base[i].x() / 20;
    EXPECT_NEAR(std::abs(m.modes[0].dot(w.normalized())), 1.0, 1e-9);
    EXPECT_NEAR(m.variances[0], 4.0 * w.squaredNorm(), 1e-9);
}

TEST(ShapeModel, ModesAreCappedByRequestAndRank)
{
    std::vector<std::vector<Vec3>> shapes;
    for (int s = 0; s < 6; ++s) {
        std::vector<Vec3> p = stretched_box(0);
        for (std::size_t k = 0; k < p.size(); ++k) {
            const double i = static_cast<double>(k);
            p[k] += 0.1 * Vec3(std::sin(1.0 + s * 7.0 + i), std::cos(2.0 * s + i * 3.0), std::sin(5.0 * s * i + 0.5));
        }
        shapes.push_back(p);
    }
    ShapeModelOptions o;
    o.modes = 3;
    EXPECT_EQ(build_shape_model(shapes, o).modes.size(), 3u);
    o.modes = 50;
    const ShapeModel m = build_shape_model(shapes, o);
    EXPECT_EQ(m.modes.size(), 5u) << "6 shapes have 5 modes";
    double sum = 0;
    for (std::size_t k = 0; k < m.explained.size(); ++k) {
        sum += m.explained[k];
        EXPECT_NEAR(m.modes[k].norm(), 1.0, 1e-12);
        if (k > 0) {
            EXPECT_LE(m.variances[k], m.variances[k - 1]);
        }
    }
    EXPECT_NEAR(sum, 1.0, 1e-9);
}

TEST(ShapeModel, RefusesOneShapeAndMismatchedCounts)
{
    const std::vector<Vec3> box = stretched_box(0);
    EXPECT_THROW((void)build_shape_model({box}, {}), InvalidInput);
    EXPECT_THROW((void)build_shape_model({}, {}), InvalidInput);
    std::vector<Vec3> fewer = box;
    fewer.pop_back();
    try {
        (void)build_shape_model({box, fewer}, {});
        FAIL() << "mismatched point counts accepted";
    } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("26 points"), std::string::npos) << e.what();
    }
    std::vector<Vec3> bad = box;
    bad[3].y() = std::nan("");
    EXPECT_THROW((void)build_shape_model({box, bad}, {}), InvalidInput);
    ShapeModelOptions sim;
    sim.alignment = ShapeAlignment::similarity;
    EXPECT_THROW((void)build_shape_model({box, std::vector<Vec3>(box.size(), Vec3(1, 1, 1))}, sim), InvalidInput);
}

TEST(ShapeModel, ProcrustesFitNeverMirrors)
{
    const std::vector<Vec3> box = stretched_box(3);
    std::vector<Vec3> mirrored = box;
    for (Vec3& p : mirrored)
        p.x() = -p.x();
    const AffineTransform t = procrustes_fit(box, mirrored, true);
    EXPECT_GT(t.linear.determinant(), 0);
    const AffineTransform exact = procrustes_fit(box, moved(box, rotation(1.0, Vec3(0, 1, 2)), Vec3(1, 2, 3), 2.0), true);
    EXPECT_NEAR(exact.linear.determinant(), 8.0, 1e-9);
    EXPECT_THROW((void)procrustes_fit(box, {}, false), InvalidInput);
}

} // namespace
} // namespace hexmap
