#include "hexmap/algorithms/morph/thin_plate_spline.h"

#include <map>

#include <Eigen/Dense>

#include "hexmap/core/errors.h"
#include "hexmap/core/tolerances.h"

namespace hexmap {

Vec3 ThinPlateSpline::apply(const Vec3& x) const
{
    Vec3 y = affine.row(0).transpose() + affine.block<3, 3>(1, 0).transpose() * x;
    for (size_t i = 0; i < sources.size(); ++i)
        y += (x - sources[i]).norm() * weights.row(static_cast<long>(i)).transpose();
    return y;
}

ThinPlateSpline fit_thin_plate_spline(const std::vector<Vec3>& from, const std::vector<Vec3>& to,
                                      const ThinPlateSplineOptions& options)
{
    if (from.size() != to.size())
        throw InvalidInput("thin-plate spline: " + std::to_string(from.size()) + " sources but " +
                           std::to_string(to.size()) + " targets");
    // Merge coincident sources: a repeated landmark makes the kernel matrix singular.
    const double eps = tolerance::coincident_points * std::max(bounding_box(from).diagonal(), 1e-300);
    std::vector<Vec3> src, dst;
    std::vector<int> count;
    {
        std::map<std::array<long long, 3>, int> cells;
        for (size_t i = 0; i < from.size(); ++i) {
            const std::array<long long, 3> key{std::llround(from[i].x() / eps), std::llround(from[i].y() / eps),
                                               std::llround(from[i].z() / eps)};
            auto [it, inserted] = cells.emplace(key, static_cast<int>(src.size()));
            if (inserted) {
                src.push_back(from[i]);
                dst.push_back(to[i]);
                count.push_back(1);
            } else {
                dst[it->second] += to[i];
                ++count[it->second];
            }
        }
        for (size_t i = 0; i < dst.size(); ++i)
            dst[i] /= count[i];
    }
    const int n = static_cast<int>(src.size());
    if (n < 4)
        throw InvalidInput("thin-plate spline: needs at least 4 distinct landmarks, got " + std::to_string(n));

    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n + 4, n + 4);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 4, 3);
    for (int i = 0; i < n; ++i) {
        for (int j = i + 1; j < n; ++j) {
            const double r = (src[i] - src[j]).norm();
            L(i, j) = r;
            L(j, i) = r;
        }
        L(i, i) = options.regularization;
        L(i, n) = 1;
        L(n, i) = 1;
        for (int k = 0; k < 3; ++k) {
            L(i, n + 1 + k) = src[i][k];
            L(n + 1 + k, i) = src[i][k];
        }
        rhs.row(i) = dst[i].transpose();
    }
    const Eigen::PartialPivLU<Eigen::MatrixXd> lu(L);
    const Eigen::MatrixXd sol = lu.solve(rhs);
    // Coplanar landmarks leave the affine part undetermined: the solve is then garbage.
    const double residual = (L * sol - rhs).norm() / std::max(rhs.norm(), 1e-300);
    if (!sol.allFinite() || residual > 1e-6)
        throw InvalidInput("thin-plate spline: the landmark system is singular (landmarks coplanar?)");
    ThinPlateSpline tps;
    tps.sources = std::move(src);
    tps.weights = sol.topRows(n);
    tps.affine = sol.bottomRows(4);
    return tps;
}

} // namespace hexmap
