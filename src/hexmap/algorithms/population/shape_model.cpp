#include "hexmap/algorithms/population/shape_model.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/SVD>

#include "hexmap/core/errors.h"
#include "hexmap/core/tolerances.h"

namespace hexmap {

namespace {

Vec3 centroid(const std::vector<Vec3>& p)
{
    Vec3 c = Vec3::Zero();
    for (const Vec3& x : p)
        c += x;
    return c / static_cast<double>(p.size());
}

/// RMS distance of the points to their centroid, mm.
double rms_size(const std::vector<Vec3>& p)
{
    const Vec3 c = centroid(p);
    double s = 0;
    for (const Vec3& x : p)
        s += (x - c).squaredNorm();
    return std::sqrt(s / static_cast<double>(p.size()));
}

std::vector<Vec3> transformed(const AffineTransform& t, const std::vector<Vec3>& p)
{
    std::vector<Vec3> r(p.size());
    for (std::size_t i = 0; i < p.size(); ++i)
        r[i] = t.apply(p[i]);
    return r;
}

double rms_distance(const std::vector<Vec3>& a, const std::vector<Vec3>& b)
{
    double s = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        s += (a[i] - b[i]).squaredNorm();
    return std::sqrt(s / static_cast<double>(a.size()));
}

std::vector<Vec3> average(const std::vector<std::vector<Vec3>>& shapes)
{
    std::vector<Vec3> m(shapes.front().size(), Vec3::Zero());
    for (const auto& s : shapes)
        for (std::size_t i = 0; i < m.size(); ++i)
            m[i] += s[i];
    for (Vec3& x : m)
        x /= static_cast<double>(shapes.size());
    return m;
}

} // namespace

AffineTransform procrustes_fit(const std::vector<Vec3>& from, const std::vector<Vec3>& to, bool with_scale)
{
    if (from.empty() || from.size() != to.size())
        throw InvalidInput("Procrustes fit: " + std::to_string(from.size()) + " points onto " +
                           std::to_string(to.size()) + " (the counts must be equal and not 0)");
    const Vec3 cf = centroid(from), ct = centroid(to);
    Mat3 cross = Mat3::Zero();
    double var_f = 0;
    for (std::size_t i = 0; i < from.size(); ++i) {
        const Vec3 a = from[i] - cf, b = to[i] - ct;
        cross += b * a.transpose();
        var_f += a.squaredNorm();
    }
    // Umeyama (1991): R = U D V^T with D flipping the last axis when U V^T would mirror.
    const Eigen::JacobiSVD<Mat3> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 D = Mat3::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0)
        D(2, 2) = -1;
    const Mat3 R = svd.matrixU() * D * svd.matrixV().transpose();
    double s = 1;
    if (with_scale && var_f > 0)
        s = (svd.singularValues().asDiagonal() * D).trace() / var_f;
    AffineTransform t;
    t.linear = s * R;
    t.translation = ct - t.linear * cf;
    return t;
}

ShapeModel build_shape_model(const std::vector<std::vector<Vec3>>& shapes, const ShapeModelOptions& options)
{
    const std::size_t S = shapes.size();
    if (S < 2)
        throw InvalidInput("shape model: " + std::to_string(S) + " shape given, at least 2 are needed");
    const std::size_t N = shapes.front().size();
    if (N == 0)
        throw InvalidInput("shape model: the shapes have no points");
    for (std::size_t s = 0; s < S; ++s) {
        if (shapes[s].size() != N)
            throw InvalidInput("shape model: shape " + std::to_string(s) + " has " + std::to_string(shapes[s].size()) +
                               " points, shape 0 has " + std::to_string(N) + " (the same node ids are needed)");
        for (std::size_t i = 0; i < N; ++i)
            if (!shapes[s][i].allFinite())
                throw InvalidInput("shape model: point " + std::to_string(i) + " of shape " + std::to_string(s) +
                                   " has a non-finite coordinate");
    }
    const bool with_scale = options.alignment == ShapeAlignment::similarity;
    if (with_scale)
        for (std::size_t s = 0; s < S; ++s)
            if (!(rms_size(shapes[s]) > 0))
                throw InvalidInput("shape model: shape " + std::to_string(s) +
                                   " has all its points at one place; its scale cannot be removed");

    ShapeModel m;
    m.transforms.assign(S, AffineTransform{});
    m.aligned = shapes;
    if (options.alignment != ShapeAlignment::none) {
        // The mean is defined up to a rigid (similarity) transform; it is kept in the first shape's
        // frame, at its size, so the iteration has one fixed point and the model lies where a
        // subject does.
        const std::vector<Vec3>& reference = shapes.front();
        const double reference_size = rms_size(reference);
        std::vector<Vec3> mean = reference;
        m.converged = false;
        for (int it = 0; it < options.max_iterations; ++it) {
            for (std::size_t s = 0; s < S; ++s) {
                m.transforms[s] = procrustes_fit(shapes[s], mean, with_scale);
                m.aligned[s] = transformed(m.transforms[s], shapes[s]);
            }
            std::vector<Vec3> next = average(m.aligned);
            // Back into the reference frame; for similarity also back to the reference's size
            // (otherwise the mean shrinks from one iteration to the next).
            AffineTransform back = procrustes_fit(next, reference, false);
            if (with_scale) {
                const double size = rms_size(next);
                const Vec3 c = centroid(next);
                AffineTransform scale;
                scale.linear *= reference_size / size;
                scale.translation = c - scale.linear * c;
                back = back.after(scale);
            }
            next = transformed(back, next);
            const double change = rms_distance(next, mean);
            mean = std::move(next);
            m.iterations = it + 1;
            if (change <= options.relative_tolerance * std::max(rms_size(mean), 1e-300)) {
                m.converged = true;
                break;
            }
        }
        // The shapes fitted once more onto the final mean, so `aligned` and `mean` agree.
        for (std::size_t s = 0; s < S; ++s) {
            m.transforms[s] = procrustes_fit(shapes[s], mean, with_scale);
            m.aligned[s] = transformed(m.transforms[s], shapes[s]);
        }
    }
    m.mean = average(m.aligned);

    // PCA: thin SVD of the centred S x 3N matrix; S is small, so this costs O(3N S^2).
    Eigen::MatrixXd X(static_cast<Eigen::Index>(S), static_cast<Eigen::Index>(3 * N));
    for (std::size_t s = 0; s < S; ++s)
        for (std::size_t i = 0; i < N; ++i)
            for (int k = 0; k < 3; ++k)
                X(static_cast<Eigen::Index>(s), static_cast<Eigen::Index>(3 * i + k)) = m.aligned[s][i][k] - m.mean[i][k];
    const Eigen::BDCSVD<Eigen::MatrixXd> svd(X, Eigen::ComputeThinV);
    const Eigen::VectorXd sigma = svd.singularValues();
    const double dof = static_cast<double>(S - 1);
    m.total_variance = sigma.squaredNorm() / dof;
    // A centred matrix of S rows has rank S - 1 at most; modes of (numerically) zero variance
    // carry no direction and are left out.
    const double negligible =
        tolerance::negligible_shape_mode * rms_size(m.mean) * std::sqrt(static_cast<double>(N) * dof);
    const Eigen::Index K = std::min<Eigen::Index>(std::max(options.modes, 0), static_cast<Eigen::Index>(S - 1));
    for (Eigen::Index k = 0; k < K && k < sigma.size(); ++k) {
        if (!(sigma[k] > negligible))
            break;
        Eigen::VectorXd v = svd.matrixV().col(k);
        Eigen::Index largest = 0;
        v.cwiseAbs().maxCoeff(&largest);
        if (v[largest] < 0)
            v = -v;
        m.modes.push_back(v.normalized());
        const double var = sigma[k] * sigma[k] / dof;
        m.variances.push_back(var);
        m.explained.push_back(m.total_variance > 0 ? var / m.total_variance : 0.0);
    }
    m.rms_to_mean.resize(S);
    for (std::size_t s = 0; s < S; ++s)
        m.rms_to_mean[s] = rms_distance(m.aligned[s], m.mean);
    return m;
}

} // namespace hexmap
