#include "hexmap/algorithms/registration/registration.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <tbb/parallel_for.h>

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/tolerances.h"

namespace hexmap {

PrincipalFrame principal_frame(const std::vector<Vec3>& points)
{
    PrincipalFrame f;
    if (points.empty())
        return f;
    for (const Vec3& p : points)
        f.centroid += p;
    f.centroid /= static_cast<double>(points.size());
    Mat3 cov = Mat3::Zero();
    for (const Vec3& p : points) {
        const Vec3 d = p - f.centroid;
        cov += d * d.transpose();
    }
    cov /= static_cast<double>(points.size());
    Eigen::SelfAdjointEigenSolver<Mat3> es(cov);
    // Eigen sorts ascending; we want descending.
    for (int k = 0; k < 3; ++k) {
        f.axes.col(k) = es.eigenvectors().col(2 - k);
        f.sigma[k] = std::sqrt(std::max(0.0, es.eigenvalues()[2 - k]));
    }
    // Deterministic signs: largest component of each axis positive, then right-handed.
    for (int k = 0; k < 2; ++k) {
        int i = 0;
        f.axes.col(k).cwiseAbs().maxCoeff(&i);
        if (f.axes(i, k) < 0)
            f.axes.col(k) *= -1;
    }
    f.axes.col(2) = f.axes.col(0).cross(f.axes.col(1));
    return f;
}

namespace {

std::vector<Vec3> strided(const std::vector<Vec3>& p, int max_points)
{
    if (max_points <= 0 || static_cast<int>(p.size()) <= max_points)
        return p;
    std::vector<Vec3> out;
    out.reserve(max_points);
    const double step = static_cast<double>(p.size()) / max_points;
    for (int i = 0; i < max_points; ++i)
        out.push_back(p[static_cast<size_t>(i * step)]);
    return out;
}

struct Pair {
    Vec3 from, to;
    double d2;
};

// Weighted least-squares fit of `mode` to pairs (from -> to).
AffineTransform fit(const std::vector<Pair>& pairs, RegistrationMode mode, double band, double sim_scale)
{
    const double n = static_cast<double>(pairs.size());
    Vec3 cf = Vec3::Zero(), ct = Vec3::Zero();
    for (const Pair& p : pairs) {
        cf += p.from;
        ct += p.to;
    }
    cf /= n;
    ct /= n;
    Mat3 cross = Mat3::Zero(), ff = Mat3::Zero();
    double var_f = 0;
    for (const Pair& p : pairs) {
        const Vec3 a = p.from - cf, b = p.to - ct;
        cross += b * a.transpose();
        ff += a * a.transpose();
        var_f += a.squaredNorm();
    }
    AffineTransform t;
    if (mode == RegistrationMode::affine) {
        Mat3 A = cross * ff.inverse();
        // Keep the singular values within the band around the similarity scale.
        Eigen::JacobiSVD<Mat3> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Vec3 s = svd.singularValues();
        for (int k = 0; k < 3; ++k)
            s[k] = std::clamp(s[k], sim_scale / band, sim_scale * band);
        Mat3 U = svd.matrixU(), V = svd.matrixV();
        if ((U * V.transpose()).determinant() < 0) // never mirror
            U.col(2) *= -1;
        t.linear = U * s.asDiagonal() * V.transpose();
    } else {
        // Umeyama (1991).
        Eigen::JacobiSVD<Mat3> svd(cross, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Mat3 D = Mat3::Identity();
        if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0)
            D(2, 2) = -1;
        const Mat3 R = svd.matrixU() * D * svd.matrixV().transpose();
        double s = 1;
        if (mode == RegistrationMode::similarity && var_f > 0)
            s = (svd.singularValues().asDiagonal() * D).trace() / var_f;
        t.linear = s * R;
    }
    t.translation = ct - t.linear * cf;
    return t;
}

class Icp {
public:
    Icp(const std::vector<Vec3>& src, const std::vector<Vec3>& tgt, const RegistrationOptions& o)
        : src_(src), tgt_(tgt), tgt_index_(tgt), opt_(o)
    {
        const double diag = bounding_box(tgt).diagonal();
        negligible_cost_ = std::pow(tolerance::icp_negligible_residual * diag, 2);
    }

    // Two-way correspondences under transform t; returns untrimmed RMS both ways.
    void pairs(const AffineTransform& t, std::vector<Pair>& out, double& rms_f, double& rms_b, bool trim) const
    {
        std::vector<Vec3> moved(src_.size());
        for (size_t i = 0; i < src_.size(); ++i)
            moved[i] = t.apply(src_[i]);
        const PointIndex moved_index(moved);
        std::vector<Pair> fwd(src_.size()), bwd(tgt_.size());
        tbb::parallel_for(size_t(0), src_.size(), [&](size_t i) {
            double d2 = 0;
            const int j = tgt_index_.nearest(moved[i], &d2);
            fwd[i] = {src_[i], tgt_[j], d2};
        });
        tbb::parallel_for(size_t(0), tgt_.size(), [&](size_t j) {
            double d2 = 0;
            const int i = moved_index.nearest(tgt_[j], &d2);
            bwd[j] = {src_[i], tgt_[j], d2};
        });
        // Sums in a fixed order keep the result independent of the thread count.
        double sf = 0, sb = 0;
        for (const Pair& p : fwd)
            sf += p.d2;
        for (const Pair& p : bwd)
            sb += p.d2;
        rms_f = std::sqrt(sf / static_cast<double>(src_.size()));
        rms_b = std::sqrt(sb / static_cast<double>(tgt_.size()));
        out.clear();
        for (auto* set : {&fwd, &bwd}) {
            std::vector<Pair>& v = *set;
            size_t keep = v.size();
            if (trim && opt_.trim_fraction > 0) {
                keep = std::max<size_t>(4, static_cast<size_t>(static_cast<double>(v.size()) * (1.0 - opt_.trim_fraction)));
                keep = std::min(keep, v.size());
                std::nth_element(v.begin(), v.begin() + static_cast<long>(keep - 1), v.end(),
                                 [](const Pair& a, const Pair& b) { return a.d2 < b.d2; });
            }
            // Each direction weighs the same whatever its point count: replicate the smaller set's
            // influence by normalising through equal sample counts.
            out.insert(out.end(), v.begin(), v.begin() + static_cast<long>(keep));
        }
    }

    struct Stage {
        AffineTransform t;
        double rms_f = 0, rms_b = 0;
        int iterations = 0;
        bool converged = false;
    };

    Stage run(AffineTransform t, RegistrationMode mode, int max_iter, double sim_scale) const
    {
        Stage s;
        std::vector<Pair> pr;
        double prev = std::numeric_limits<double>::infinity();
        for (int it = 0; it < max_iter; ++it) {
            double rf = 0, rb = 0;
            pairs(t, pr, rf, rb, true);
            const double cost = rf * rf + rb * rb;
            s.iterations = it + 1;
            // Converged when the residual stops changing, or is negligible for the model size
            // (an exact match makes every relative change large).
            if (std::abs(prev - cost) <= opt_.relative_tolerance * cost || cost <= negligible_cost_) {
                s.converged = true;
                break;
            }
            prev = cost;
            t = fit(pr, mode, opt_.affine_band, sim_scale);
        }
        s.t = t;
        pairs(t, pr, s.rms_f, s.rms_b, false);
        return s;
    }

private:
    std::vector<Vec3> src_, tgt_;
    PointIndex tgt_index_;
    RegistrationOptions opt_;
    double negligible_cost_ = 0;
};

double cbrt_det(const Mat3& m) { return std::cbrt(std::abs(m.determinant())); }

} // namespace

RegistrationResult register_points(const std::vector<Vec3>& source, const std::vector<Vec3>& target,
                                   const RegistrationOptions& options, const ProgressCallback& progress)
{
    if (source.size() < 4 || target.size() < 4)
        throw InvalidInput("registration needs at least 4 points in each set");
    const std::vector<Vec3> src = strided(source, options.max_points);
    const std::vector<Vec3> tgt = strided(target, options.max_points);
    const PrincipalFrame fs = principal_frame(src), ft = principal_frame(tgt);
    if (!(fs.sigma[1] > 1e-9 * fs.sigma[0]) || !(ft.sigma[1] > 1e-9 * ft.sigma[0]))
        throw InvalidInput("registration: a point set is degenerate (all points on a line)");

    const Icp icp(src, tgt, options);
    RegistrationOptions coarse_options = options;
    coarse_options.max_points = options.hypothesis_points;
    const Icp coarse(strided(src, options.hypothesis_points), strided(tgt, options.hypothesis_points), coarse_options);
    const bool scaled = options.mode != RegistrationMode::rigid;
    const RegistrationMode first_mode = scaled ? RegistrationMode::similarity : RegistrationMode::rigid;
    RegistrationResult res;

    AffineTransform start = options.initial;
    if (options.initial_alignment) {
        // Hypotheses: every rotation taking the source's principal axes onto the target's (the
        // 6 orders of the axes, each with the 4 sign choices that keep it a rotation: 24); scale
        // from the spreads. Pairing the axes by spread alone fails where the target has a part
        // the template lacks, or two spreads nearly agree: a vertebra with a long spinous process
        // (spreads 6.2, 14.3, 14.7 mm) has its two major axes in the other order than its
        // template's (5.4, 10.8, 15.8), starts a quarter turn off and converges there (two-way
        // RMS 3.3 mm against 1.1-2.2 on the others of the group). The pairings by spread come
        // first, so that where one of them wins nothing changes.
        const double s = scaled ? std::sqrt(ft.sigma.squaredNorm() / fs.sigma.squaredNorm()) : 1.0;
        static constexpr int orders[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
        // The hypotheses are independent: refined side by side, then the first of the lowest
        // scores taken in their fixed order, so the choice does not depend on the thread count.
        constexpr int count = 24;
        std::vector<AffineTransform> refined(count);
        std::vector<double> score(count);
        tbb::parallel_for(0, count, [&](int h) {
            const int* order = orders[h / 4];
            const int signs = h % 4;
            Mat3 As;
            for (int k = 0; k < 3; ++k)
                As.col(k) = fs.axes.col(order[k]);
            Vec3 d(signs & 1 ? -1 : 1, signs & 2 ? -1 : 1, 1);
            Mat3 R = ft.axes * d.asDiagonal() * As.transpose();
            if (R.determinant() < 0) {
                d[2] = -1;
                R = ft.axes * d.asDiagonal() * As.transpose();
            }
            const AffineTransform t{s * R, ft.centroid - s * R * fs.centroid};
            const auto st = coarse.run(t, first_mode, options.hypothesis_iterations, s);
            refined[h] = st.t;
            score[h] = st.rms_f * st.rms_f + st.rms_b * st.rms_b;
        });
        double best = std::numeric_limits<double>::infinity();
        for (int h = 0; h < count; ++h)
            if (score[h] < best) {
                best = score[h];
                start = refined[h];
                res.hypothesis = h;
            }
        res.hypotheses_tried = count;
        report(progress, MessageKind::info,
               "registration: best of " + std::to_string(res.hypotheses_tried) + " principal-axis hypotheses is " +
                   std::to_string(res.hypothesis));
    }
    auto st = icp.run(start, first_mode, options.max_iterations, cbrt_det(start.linear));
    res.iterations = st.iterations;
    if (options.mode == RegistrationMode::affine) {
        const double sim_scale = cbrt_det(st.t.linear);
        st = icp.run(st.t, RegistrationMode::affine, options.max_iterations, sim_scale);
        res.iterations += st.iterations;
    }
    res.transform = st.t;
    res.rms_forward = st.rms_f;
    res.rms_backward = st.rms_b;
    res.converged = st.converged;
    res.scale = cbrt_det(st.t.linear);
    res.singular_values = Eigen::JacobiSVD<Mat3>(st.t.linear).singularValues();
    return res;
}

} // namespace hexmap
