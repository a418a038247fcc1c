#include "hexmap/algorithms/morph/harmonic.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "hexmap/core/hex.h"

namespace hexmap {

std::vector<std::vector<int>> hex_edge_neighbours(const std::vector<Hex>& hexes, int vertex_count)
{
    std::vector<std::vector<int>> nbr(static_cast<size_t>(vertex_count));
    for (const Hex& h : hexes)
        for (const auto& e : hex::edges) {
            nbr[static_cast<size_t>(h[e[0]])].push_back(h[e[1]]);
            nbr[static_cast<size_t>(h[e[1]])].push_back(h[e[0]]);
        }
    for (auto& v : nbr) {
        std::sort(v.begin(), v.end());
        v.erase(std::unique(v.begin(), v.end()), v.end());
    }
    return nbr;
}

WeightedNeighbours hex_laplacian_neighbours(const std::vector<Vec3>& points, const std::vector<Hex>& hexes)
{
    const size_t n = points.size();
    std::vector<std::vector<std::pair<int, double>>> rows(n);
    const double g = 0.5 / std::sqrt(3.0);
    const std::array<double, 2> gauss{0.5 - g, 0.5 + g};
    for (const Hex& h : hexes) {
        const hex::Corners c = hex::corners_of(points, h);
        Eigen::Matrix<double, 8, 8> k = Eigen::Matrix<double, 8, 8>::Zero();
        for (double r : gauss)
            for (double s : gauss)
                for (double t : gauss) {
                    // Derivatives of the 8 shape functions in (r, s, t).
                    Eigen::Matrix<double, 3, 8> dn;
                    for (int a = 0; a < 8; ++a) {
                        const auto& q = hex::corner_rst[static_cast<size_t>(a)];
                        const double fr = q[0] ? r : 1 - r, fs = q[1] ? s : 1 - s, ft = q[2] ? t : 1 - t;
                        const double sr = q[0] ? 1 : -1, ss = q[1] ? 1 : -1, st = q[2] ? 1 : -1;
                        dn(0, a) = sr * fs * ft;
                        dn(1, a) = fr * ss * ft;
                        dn(2, a) = fr * fs * st;
                    }
                    Mat3 jac = Mat3::Zero(); // jac(i, j) = d x_i / d r_j
                    for (int a = 0; a < 8; ++a)
                        jac += c[static_cast<size_t>(a)] * dn.col(a).transpose();
                    const double det = jac.determinant();
                    if (!(std::abs(det) > 0))
                        continue;
                    const Eigen::Matrix<double, 3, 8> grad = jac.inverse().transpose() * dn;
                    k += (grad.transpose() * grad) * (std::abs(det) / 8.0);
                }
        for (int a = 0; a < 8; ++a)
            for (int b = 0; b < 8; ++b)
                if (a != b)
                    rows[static_cast<size_t>(h[a])].push_back({h[b], -k(a, b)});
    }
    WeightedNeighbours out;
    out.neighbours.resize(n);
    out.weights.resize(n);
    for (size_t i = 0; i < n; ++i) {
        auto& row = rows[i];
        std::sort(row.begin(), row.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
        for (size_t k = 0; k < row.size(); ++k) {
            if (k > 0 && row[k].first == row[k - 1].first)
                out.weights[i].back() += row[k].second;
            else {
                out.neighbours[i].push_back(row[k].first);
                out.weights[i].push_back(row[k].second);
            }
        }
    }
    return out;
}

namespace {

/// Over-relaxed Gauss-Seidel; `weight(i, k)` is the weight of the k-th neighbour of i.
template <class Weight>
void spread(std::vector<Vec3>& d, const std::vector<std::vector<int>>& nbr, const std::vector<char>& fixed,
            int max_sweeps, Weight weight)
{
    const size_t n = d.size();
    double dmax = 0;
    for (size_t i = 0; i < n; ++i)
        if (fixed[i])
            dmax = std::max(dmax, d[i].norm());
    const double settle = 1e-6 * std::max(dmax, 1e-300);
    for (int sweep = 0; sweep < max_sweeps; ++sweep) {
        double change = 0;
        for (size_t i = 0; i < n; ++i) {
            if (fixed[i] || nbr[i].empty())
                continue;
            Vec3 avg = Vec3::Zero();
            double total = 0;
            for (size_t k = 0; k < nbr[i].size(); ++k) {
                const double w = weight(i, k);
                avg += w * d[static_cast<size_t>(nbr[i][k])];
                total += w;
            }
            if (!(total > 0))
                continue;
            avg /= total;
            const Vec3 next = d[i] + 1.6 * (avg - d[i]);
            change = std::max(change, (next - d[i]).norm());
            d[i] = next;
        }
        if (change < settle)
            break;
    }
}

} // namespace

void spread_harmonically(std::vector<Vec3>& d, const std::vector<std::vector<int>>& nbr, const std::vector<char>& fixed,
                         int max_sweeps)
{
    spread(d, nbr, fixed, max_sweeps, [](size_t, size_t) { return 1.0; });
}

void spread_harmonically(std::vector<Vec3>& d, const std::vector<std::vector<int>>& nbr,
                         const std::vector<std::vector<double>>& weights, const std::vector<char>& fixed,
                         int max_sweeps)
{
    spread(d, nbr, fixed, max_sweeps, [&](size_t i, size_t k) { return weights[i][k]; });
}

} // namespace hexmap
