#include "hexmap/algorithms/quality/quality.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <numeric>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "hexmap/core/errors.h"

namespace hexmap
{
namespace
{

constexpr double infinity = std::numeric_limits<double>::infinity();
constexpr double not_a_number = std::numeric_limits<double>::quiet_NaN();
constexpr double degrees_per_radian = 180.0 / std::numbers::pi;

/// What every metric of one hex needs: its edges leaving each corner, its principal axes and the
/// length below which an edge counts as collapsed.
struct HexFrame {
    std::array<std::array<Vec3, 3>, 8> corner_edges; ///< edges from corner k to corner_neighbors[k]
    std::array<Vec3, 3> axes;                        ///< X1, X2, X3 (each a sum of 4 edges)
    double collapse_length = 0;                      ///< mm
    double min_edge = 0;                             ///< mm, NaN when not finite
    bool collapsed = false;
    bool finite = true;
};

HexFrame make_frame(const hex::Corners& c)
{
    HexFrame f;
    for (const Vec3& p : c)
        f.finite = f.finite && p.allFinite();

    std::array<double, 12> length{};
    double longest = 0;
    for (std::size_t e = 0; e < hex::edges.size(); ++e) {
        length[e] = (c[hex::edges[e][1]] - c[hex::edges[e][0]]).norm();
        longest = std::max(longest, length[e]);
    }
    // Relative to the hex's own size, so the test is scale invariant; `!(x > y)` also catches NaN.
    f.collapse_length = collapsed_edge_tolerance * longest;
    for (double l : length)
        f.collapsed = f.collapsed || !(l > f.collapse_length);
    f.min_edge = f.finite ? *std::min_element(length.begin(), length.end()) : not_a_number;

    for (int k = 0; k < 8; ++k)
        for (int j = 0; j < 3; ++j)
            f.corner_edges[k][j] = c[hex::corner_neighbors[k][j]] - c[k];

    f.axes[0] = (c[1] - c[0]) + (c[2] - c[3]) + (c[5] - c[4]) + (c[6] - c[7]);
    f.axes[1] = (c[3] - c[0]) + (c[2] - c[1]) + (c[7] - c[4]) + (c[6] - c[5]);
    f.axes[2] = (c[4] - c[0]) + (c[5] - c[1]) + (c[6] - c[2]) + (c[7] - c[3]);
    return f;
}

double det3(const Vec3& a, const Vec3& b, const Vec3& c)
{
    return a.dot(b.cross(c));
}

/// det[a, b, c] / (|a| |b| |c|), or 0 when a column is not longer than `min_length`. The columns
/// are normalised before the determinant so tiny or huge hexes neither underflow nor overflow.
double scaled_det(const Vec3& a, const Vec3& b, const Vec3& c, double min_length)
{
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    if (!(la > min_length && lb > min_length && lc > min_length))
        return 0.0;
    return std::clamp(det3(a / la, b / lb, c / lc), -1.0, 1.0);
}

double scaled_jacobian_of(const HexFrame& f)
{
    if (!f.finite)
        return -1.0;
    double sj = scaled_det(f.axes[0], f.axes[1], f.axes[2], 4 * f.collapse_length);
    for (const auto& e : f.corner_edges)
        sj = std::min(sj, scaled_det(e[0], e[1], e[2], f.collapse_length));
    return sj;
}

std::array<double, 8> corner_jacobians_of(const HexFrame& f)
{
    std::array<double, 8> d{};
    for (int k = 0; k < 8; ++k)
        d[k] = det3(f.corner_edges[k][0], f.corner_edges[k][1], f.corner_edges[k][2]);
    return d;
}

double jacobian_of(const HexFrame& f)
{
    if (!f.finite)
        return -infinity;
    // The principal axes are 4 times the derivatives at the centre of [0,1]^3.
    double jac = det3(f.axes[0], f.axes[1], f.axes[2]) / 64.0;
    for (double d : corner_jacobians_of(f))
        jac = std::min(jac, d);
    return jac;
}

/// Derivatives of the trilinear map from [0,1]^3 at (r, s, t), as columns.
Mat3 jacobian_matrix(const hex::Corners& c, double r, double s, double t)
{
    const double ro = 1 - r, so = 1 - s, to = 1 - t;
    Mat3 m;
    m.col(0) =
        so * to * (c[1] - c[0]) + s * to * (c[2] - c[3]) + so * t * (c[5] - c[4]) + s * t * (c[6] - c[7]);
    m.col(1) =
        ro * to * (c[3] - c[0]) + r * to * (c[2] - c[1]) + ro * t * (c[7] - c[4]) + r * t * (c[6] - c[5]);
    m.col(2) =
        ro * so * (c[4] - c[0]) + r * so * (c[5] - c[1]) + r * s * (c[6] - c[2]) + ro * s * (c[7] - c[3]);
    return m;
}

double volume_of(const hex::Corners& c)
{
    // det J of a trilinear map has degree <= 2 in each parameter: 2-point Gauss is exact.
    const double g = 0.5 / std::sqrt(3.0);
    const std::array<double, 2> x{0.5 - g, 0.5 + g};
    double sum = 0;
    for (double r : x)
        for (double s : x)
            for (double t : x)
                sum += jacobian_matrix(c, r, s, t).determinant();
    return sum / 8.0;
}

double skew_of(const HexFrame& f)
{
    if (!f.finite)
        return 1.0;
    std::array<Vec3, 3> u;
    for (int i = 0; i < 3; ++i) {
        const double l = f.axes[i].norm();
        if (!(l > 4 * f.collapse_length))
            return 1.0;
        u[i] = f.axes[i] / l;
    }
    const double skew =
        std::max({std::abs(u[0].dot(u[1])), std::abs(u[0].dot(u[2])), std::abs(u[1].dot(u[2]))});
    return std::min(skew, 1.0);
}

double angle_deg(const Vec3& u, const Vec3& v)
{
    return std::atan2(u.cross(v).norm(), u.dot(v)) * degrees_per_radian;
}

/// Smallest and largest of the 24 corner edge-pair angles, degrees.
std::array<double, 2> angle_range_of(const HexFrame& f)
{
    if (!f.finite || f.collapsed)
        return {0.0, 180.0};
    double lo = 180.0, hi = 0.0;
    for (const auto& e : f.corner_edges) {
        for (const double a : {angle_deg(e[0], e[1]), angle_deg(e[0], e[2]), angle_deg(e[1], e[2])}) {
            lo = std::min(lo, a);
            hi = std::max(hi, a);
        }
    }
    return {lo, hi};
}

HexQuality quality_of(const hex::Corners& c, const HexFrame& f, const DistortionLimits& limits)
{
    HexQuality q;
    q.finite = f.finite;
    q.collapsed_edge = f.collapsed;
    q.scaled_jacobian = scaled_jacobian_of(f);
    q.jacobian = jacobian_of(f);
    q.volume = f.finite ? volume_of(c) : not_a_number;
    q.skew = skew_of(f);
    q.edge_ratio = hex_edge_ratio(c);
    const auto angles = angle_range_of(f);
    q.min_angle = angles[0];
    q.max_angle = angles[1];
    q.min_edge = f.min_edge;
    q.angle_out_of_bounds =
        !f.finite || f.collapsed || q.min_angle < limits.min_angle_deg || q.max_angle > limits.max_angle_deg;
    q.distorted = !f.finite || f.collapsed || !(q.volume > 0) || !(q.jacobian > 0) ||
                  q.skew > limits.max_skew || q.angle_out_of_bounds;
    return q;
}

/// Linear interpolation between order statistics of `sorted` (non-empty) at percent `p`.
double percentile(const std::vector<double>& sorted, double p)
{
    const double pos = p / 100.0 * static_cast<double>(sorted.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
    const double w = pos - static_cast<double>(lo);
    return (1 - w) * sorted[lo] + w * sorted[hi];
}

ElementCount count_of(std::size_t count, std::size_t total)
{
    return {count, total == 0 ? 0.0 : static_cast<double>(count) / static_cast<double>(total)};
}

/// Median length of the edges of the finite elements, each edge once; NaN when there is none.
double median_edge_length(const HexMesh& mesh, const std::vector<HexQuality>& q, bool parallel)
{
    std::vector<std::uint64_t> keys;
    keys.reserve(12 * mesh.elements.size());
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        if (!q[e].finite)
            continue;
        for (const auto& edge : hex::edges) {
            const auto a = static_cast<std::uint32_t>(mesh.elements[e][edge[0]]);
            const auto b = static_cast<std::uint32_t>(mesh.elements[e][edge[1]]);
            keys.push_back(std::uint64_t{std::min(a, b)} << 32 | std::max(a, b));
        }
    }
    if (parallel)
        tbb::parallel_sort(keys.begin(), keys.end());
    else
        std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    if (keys.empty())
        return not_a_number;
    std::vector<double> length(keys.size());
    for (std::size_t i = 0; i < keys.size(); ++i)
        length[i] = (mesh.points[keys[i] >> 32] - mesh.points[keys[i] & 0xffffffffu]).norm();
    // As percentile(sorted, 50): the middle order statistic, or the mean of the two middle ones.
    const auto mid = length.begin() + static_cast<std::ptrdiff_t>((length.size() - 1) / 2);
    std::nth_element(length.begin(), mid, length.end());
    const double lo = *mid;
    const double hi = length.size() % 2 == 1 ? lo : *std::min_element(mid + 1, length.end());
    return 0.5 * (lo + hi);
}

void check_input(const HexMesh& mesh, const QualityOptions& options)
{
    if (options.histogram_bins < 1)
        throw InvalidInput("summarize_quality: histogram_bins must be at least 1, not " +
                           std::to_string(options.histogram_bins));
    if (options.worst_count < 0)
        throw InvalidInput("summarize_quality: worst_count must not be negative, not " +
                           std::to_string(options.worst_count));
    if (!(options.near_collapsed_edge_fraction >= 0))
        throw InvalidInput("summarize_quality: near_collapsed_edge_fraction must be at least 0, not " +
                           std::to_string(options.near_collapsed_edge_fraction));
    if (!mesh.block_of.empty() && mesh.block_of.size() != mesh.elements.size())
        throw InvalidInput("summarize_quality: block_of has " + std::to_string(mesh.block_of.size()) +
                           " entries for " + std::to_string(mesh.elements.size()) + " elements");
    const auto n_points = static_cast<long long>(mesh.points.size());
    for (std::size_t e = 0; e < mesh.elements.size(); ++e)
        for (int v : mesh.elements[e])
            if (v < 0 || v >= n_points)
                throw InvalidInput("summarize_quality: element " + std::to_string(e) + " refers to node " +
                                   std::to_string(v) + " of " + std::to_string(n_points));
}

} // namespace

double hex_scaled_jacobian(const hex::Corners& c)
{
    return scaled_jacobian_of(make_frame(c));
}

std::array<double, 8> hex_corner_jacobians(const hex::Corners& c)
{
    return corner_jacobians_of(make_frame(c));
}

double hex_jacobian(const hex::Corners& c)
{
    return jacobian_of(make_frame(c));
}

double hex_volume(const hex::Corners& c)
{
    return volume_of(c);
}

double hex_skew(const hex::Corners& c)
{
    return skew_of(make_frame(c));
}

double hex_edge_ratio_of_lengths(const std::array<double, 12>& lengths)
{
    // A non-finite corner gives a non-finite length, which counts as collapsed (`!(l > x)`).
    double longest = 0;
    for (double l : lengths)
        longest = std::max(longest, l);
    const double collapse_length = collapsed_edge_tolerance * longest;
    double shortest = infinity;
    for (double l : lengths) {
        if (!(l > collapse_length))
            return infinity;
        shortest = std::min(shortest, l);
    }
    return longest / shortest;
}

double hex_edge_ratio(const hex::Corners& c)
{
    std::array<double, 12> length{};
    for (std::size_t e = 0; e < hex::edges.size(); ++e)
        length[e] = (c[hex::edges[e][1]] - c[hex::edges[e][0]]).norm();
    return hex_edge_ratio_of_lengths(length);
}

double hex_min_angle(const hex::Corners& c)
{
    return angle_range_of(make_frame(c))[0];
}

double hex_max_angle(const hex::Corners& c)
{
    return angle_range_of(make_frame(c))[1];
}

bool hex_is_distorted(const hex::Corners& c, const DistortionLimits& limits)
{
    return hex_quality(c, limits).distorted;
}

HexQuality hex_quality(const hex::Corners& c, const DistortionLimits& limits)
{
    return quality_of(c, make_frame(c), limits);
}

QualitySummary summarize_quality(const HexMesh& mesh, const QualityOptions& options)
{
    check_input(mesh, options);
    const std::size_t n = mesh.elements.size();

    // Each element writes only its own slot and all reductions below are serial and in index
    // order, so the summary is the same with or without threads.
    std::vector<HexQuality> q(n);
    auto evaluate = [&](std::size_t i) {
        q[i] = hex_quality(hex::corners_of(mesh.points, mesh.elements[i]), options.limits);
    };
    if (n >= options.parallel_min_elements && n > 1) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024),
                          [&](const tbb::blocked_range<std::size_t>& range) {
                              for (std::size_t i = range.begin(); i != range.end(); ++i)
                                  evaluate(i);
                          });
    } else {
        for (std::size_t i = 0; i < n; ++i)
            evaluate(i);
    }

    QualitySummary s;
    s.elements = n;
    s.scaled_jacobian.resize(n);
    s.sj_histogram.assign(static_cast<std::size_t>(options.histogram_bins), 0);

    std::size_t le0 = 0, lt02 = 0, lt05 = 0, angle_out = 0, distorted = 0, collapsed = 0, non_finite = 0;
    double sj_sum = 0;
    double total_volume = 0, min_volume = infinity, max_volume = -infinity;
    double min_jacobian = infinity, max_edge_ratio = -infinity, max_skew = -infinity;
    const double bins = options.histogram_bins;
    for (std::size_t i = 0; i < n; ++i) {
        const HexQuality& h = q[i];
        const double sj = h.scaled_jacobian;
        s.scaled_jacobian[i] = sj;
        sj_sum += sj;
        le0 += sj <= 0 ? 1 : 0;
        lt02 += sj < 0.2 ? 1 : 0;
        lt05 += sj < 0.5 ? 1 : 0;
        angle_out += h.angle_out_of_bounds ? 1 : 0;
        distorted += h.distorted ? 1 : 0;
        collapsed += h.collapsed_edge ? 1 : 0;
        const auto bin = static_cast<long long>(std::floor((sj + 1.0) / 2.0 * bins));
        ++s.sj_histogram[static_cast<std::size_t>(
            std::clamp(bin, 0LL, static_cast<long long>(options.histogram_bins) - 1))];
        if (!h.finite) {
            ++non_finite;
            continue;
        }
        total_volume += h.volume;
        min_volume = std::min(min_volume, h.volume);
        max_volume = std::max(max_volume, h.volume);
        min_jacobian = std::min(min_jacobian, h.jacobian);
        max_edge_ratio = std::max(max_edge_ratio, h.edge_ratio);
        max_skew = std::max(max_skew, h.skew);
    }

    s.sj_nonpositive = count_of(le0, n);
    s.sj_below_0_2 = count_of(lt02, n);
    s.sj_below_0_5 = count_of(lt05, n);
    s.angle_out_of_bounds = count_of(angle_out, n);
    s.distorted = count_of(distorted, n);
    s.collapsed = count_of(collapsed, n);
    s.non_finite = count_of(non_finite, n);

    // Edges: the shortest, the median, and the elements with an edge far shorter than the median.
    const bool parallel = n >= options.parallel_min_elements && n > 1;
    s.median_edge_mm = median_edge_length(mesh, q, parallel);
    s.near_collapsed_edge_fraction = options.near_collapsed_edge_fraction;
    const double near_collapsed_length = options.near_collapsed_edge_fraction * s.median_edge_mm;
    double min_edge = infinity;
    std::size_t near_collapsed = 0;
    for (std::size_t i = 0; i < n; ++i) {
        if (!q[i].finite)
            continue;
        if (q[i].min_edge < min_edge) {
            min_edge = q[i].min_edge;
            s.min_edge_element = static_cast<int>(i);
        }
        near_collapsed += q[i].min_edge < near_collapsed_length ? 1 : 0;
    }
    s.min_edge_mm = s.min_edge_element >= 0 ? min_edge : not_a_number;
    s.near_collapsed_elements = count_of(near_collapsed, n);

    const bool any_finite = non_finite < n;
    s.total_volume = total_volume;
    s.min_volume = any_finite ? min_volume : not_a_number;
    s.max_volume = any_finite ? max_volume : not_a_number;
    s.min_jacobian = any_finite ? min_jacobian : not_a_number;
    s.max_edge_ratio = any_finite ? max_edge_ratio : not_a_number;
    s.max_skew = any_finite ? max_skew : not_a_number;

    if (n == 0) {
        s.min_scaled_jacobian = s.mean_scaled_jacobian = s.max_scaled_jacobian = not_a_number;
        s.p1_scaled_jacobian = s.p5_scaled_jacobian = s.p50_scaled_jacobian = not_a_number;
        return s;
    }
    std::vector<double> sorted = s.scaled_jacobian;
    std::sort(sorted.begin(), sorted.end());
    s.min_scaled_jacobian = sorted.front();
    s.max_scaled_jacobian = sorted.back();
    s.mean_scaled_jacobian = sj_sum / static_cast<double>(n);
    s.p1_scaled_jacobian = percentile(sorted, 1);
    s.p5_scaled_jacobian = percentile(sorted, 5);
    s.p50_scaled_jacobian = percentile(sorted, 50);

    const std::size_t n_worst = std::min(n, static_cast<std::size_t>(options.worst_count));
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(n_worst), order.end(),
                      [&](int a, int b) {
                          const double sa = s.scaled_jacobian[a], sb = s.scaled_jacobian[b];
                          return sa < sb || (sa == sb && a < b);
                      });
    s.worst.reserve(n_worst);
    for (std::size_t w = 0; w < n_worst; ++w) {
        const int e = order[w];
        const hex::Corners c = hex::corners_of(mesh.points, mesh.elements[e]);
        Vec3 centroid = Vec3::Zero();
        for (const Vec3& p : c)
            centroid += p;
        s.worst.push_back(
            {e, mesh.block_of.empty() ? -1 : mesh.block_of[e], s.scaled_jacobian[e], centroid / 8.0});
    }
    return s;
}

} // namespace hexmap
