#include "hexmap/algorithms/registration/surface_registration.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <tbb/parallel_for.h>

#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

/// Thins `p` to the point nearest the centre of each occupied cell of a grid of spacing `h`,
/// in cell order (deterministic); points whose normals `n` lie in different octants count as
/// in different cells, so both sides of a wall thinner than `h` keep their points.
std::vector<size_t> thin_to_grid(const std::vector<Vec3>& p, const std::vector<Vec3>& n, double h)
{
    std::map<std::array<long long, 4>, std::pair<double, size_t>> best;
    for (size_t i = 0; i < p.size(); ++i) {
        std::array<long long, 4> key{};
        key[3] = (n[i].x() > 0) + 2 * (n[i].y() > 0) + 4 * (n[i].z() > 0);
        double d2 = 0;
        for (int k = 0; k < 3; ++k) {
            const double c = std::floor(p[i][k] / h);
            key[static_cast<size_t>(k)] = static_cast<long long>(c);
            d2 += std::pow(p[i][k] - (c + 0.5) * h, 2);
        }
        auto [it, fresh] = best.try_emplace(key, d2, i);
        if (!fresh && d2 < it->second.first)
            it->second = {d2, i};
    }
    std::vector<size_t> out;
    out.reserve(best.size());
    for (const auto& [key, v] : best)
        out.push_back(v.second);
    return out;
}

/// Blending of the nodes nearest to a point: their indices and weights (summing to 1).
struct Blend {
    std::array<int, 8> node{};
    std::array<double, 8> weight{};
    int count = 0;
};

Blend blend_at(const Vec3& p, const PointIndex& nodes, int k)
{
    const auto near = nodes.nearest_k(p, static_cast<size_t>(k + 1));
    Blend b;
    const double dmax = near.size() > static_cast<size_t>(k) ? std::sqrt(near.back().second) : 0.0;
    double sum = 0;
    for (size_t i = 0; i < near.size() && i < static_cast<size_t>(k); ++i) {
        const double d = std::sqrt(near[i].second);
        const double w = dmax > 0 ? std::pow(std::max(0.0, 1.0 - d / dmax), 2) : 1.0;
        if (w <= 0)
            continue;
        b.node[static_cast<size_t>(b.count)] = static_cast<int>(near[i].first);
        b.weight[static_cast<size_t>(b.count)] = w;
        ++b.count;
        sum += w;
    }
    if (b.count == 0) { // every node equally far: the nearest alone
        b.node[0] = static_cast<int>(near.front().first);
        b.weight[0] = 1;
        b.count = 1;
        sum = 1;
    }
    for (int i = 0; i < b.count; ++i)
        b.weight[static_cast<size_t>(i)] /= sum;
    return b;
}

Vec3 blended(const DeformationGraph& g, const Blend& b, const Vec3& p)
{
    Vec3 out = Vec3::Zero();
    for (int i = 0; i < b.count; ++i) {
        const auto j = static_cast<size_t>(b.node[static_cast<size_t>(i)]);
        out += b.weight[static_cast<size_t>(i)] * (g.linear[j] * (p - g.nodes[j]) + g.nodes[j] + g.shift[j]);
    }
    return out;
}

Mat3 blended_linear(const DeformationGraph& g, const Blend& b)
{
    Mat3 a = Mat3::Zero();
    for (int i = 0; i < b.count; ++i)
        a += b.weight[static_cast<size_t>(i)] * g.linear[static_cast<size_t>(b.node[static_cast<size_t>(i)])];
    return a;
}

/// The normal equations of the linear least-squares problem, in 4x4 blocks per pair of nodes,
/// the same for the three coordinates. Unknowns per node j and coordinate c: the row c of its
/// affine map, x(4j + d, c) = A_j(c, d) for d < 3 and t_j(c) for d = 3. A term is
/// r = sum_m X_{n_m}^T h_m - y (X_j the 4x3 matrix of node j's unknowns, h_m 4-vectors),
/// weighing w |r|^2.
class NormalEquations {
public:
    explicit NormalEquations(size_t nodes) : rhs_(Eigen::MatrixX3d::Zero(static_cast<Eigen::Index>(4 * nodes), 3)) {}

    void add(int count, const int* node, const Eigen::Vector4d* h, const Vec3& y, double w)
    {
        for (int a = 0; a < count; ++a) {
            rhs_.middleRows<4>(4 * node[a]) += w * h[a] * y.transpose();
            for (int b = 0; b < count; ++b)
                block(node[a], node[b]) += w * h[a] * h[b].transpose();
        }
    }

    /// Solves with a little damping towards `x` (its value on entry, `damping` added to the
    /// diagonal); returns false, leaving `x`, if the factorisation fails.
    bool solve(double damping, Eigen::MatrixX3d& x) const
    {
        std::vector<Eigen::Triplet<double>> t;
        t.reserve(blocks_.size() * 16 + static_cast<size_t>(rhs_.rows()));
        for (const auto& [key, idx] : index_) {
            const auto j = static_cast<int>(key >> 32), k = static_cast<int>(key & 0xffffffffu);
            const Eigen::Matrix4d& blk = blocks_[idx];
            for (int r = 0; r < 4; ++r)
                for (int c = 0; c < 4; ++c)
                    t.emplace_back(4 * j + r, 4 * k + c, blk(r, c));
        }
        for (Eigen::Index i = 0; i < rhs_.rows(); ++i)
            t.emplace_back(i, i, damping);
        Eigen::SparseMatrix<double> a(rhs_.rows(), rhs_.rows());
        a.setFromTriplets(t.begin(), t.end());
        Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(a);
        if (ldlt.info() != Eigen::Success)
            return false;
        const Eigen::MatrixX3d next = ldlt.solve(rhs_ + damping * x);
        if (ldlt.info() != Eigen::Success || !next.allFinite())
            return false;
        x = next;
        return true;
    }

private:
    Eigen::Matrix4d& block(int j, int k)
    {
        const auto key = (static_cast<unsigned long long>(j) << 32) | static_cast<unsigned int>(k);
        auto [it, fresh] = index_.try_emplace(key, blocks_.size());
        if (fresh)
            blocks_.push_back(Eigen::Matrix4d::Zero());
        return blocks_[it->second];
    }

    std::unordered_map<unsigned long long, size_t> index_;
    std::vector<Eigen::Matrix4d> blocks_;
    Eigen::MatrixX3d rhs_;
};

} // namespace

void sample_surface_evenly(const TriangleSurface& s, double spacing, std::vector<Vec3>& points,
                           std::vector<Vec3>& normals)
{
    std::vector<Vec3> dense, dense_n;
    const double step = 0.5 * spacing;
    for (size_t f = 0; f < s.triangles.size(); ++f) {
        const Tri& t = s.triangles[f];
        const Vec3 &a = s.points[t[0]], &b = s.points[t[1]], &c = s.points[t[2]];
        const Vec3 n = (b - a).cross(c - a);
        if (!(n.norm() > 0))
            continue;
        const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
        const int k = std::clamp(static_cast<int>(std::ceil(longest / step)), 1, 1000);
        for (int i = 0; i <= k; ++i)
            for (int j = 0; i + j <= k; ++j) {
                dense.push_back(a + (double(i) / k) * (b - a) + (double(j) / k) * (c - a));
                dense_n.push_back(n.normalized());
            }
    }
    points.clear();
    normals.clear();
    for (size_t i : thin_to_grid(dense, dense_n, spacing)) {
        points.push_back(dense[i]);
        normals.push_back(dense_n[i]);
    }
}

Vec3 DeformationGraph::apply(const Vec3& p, const PointIndex& node_index) const
{
    return blended(*this, blend_at(p, node_index, neighbours), p);
}

void DeformationGraph::apply(std::vector<Vec3>& points) const
{
    if (nodes.empty())
        return;
    const PointIndex index(nodes);
    tbb::parallel_for(size_t(0), points.size(), [&](size_t i) { points[i] = apply(points[i], index); });
}

SurfaceRegistrationResult register_surface_nonrigid(const TriangleSurface& source, const SurfaceIndex& target,
                                                    const SurfaceRegistrationOptions& o,
                                                    const ProgressCallback& progress)
{
    if (o.graph_nodes < 4 || o.max_samples < 100 || o.stiffness.empty() ||
        o.iterations < 1 || !(o.backward >= 0) || o.node_neighbours < 2 ||
        o.node_neighbours > 8)
        throw InvalidInput("surface registration: graph_nodes >= 4, max_samples >= 100, at least one stiffness, "
                           "iterations >= 1, weights >= 0, node_neighbours in [2, 8]");
    for (double s : o.stiffness)
        if (!(s > 0))
            throw InvalidInput("surface registration: stiffnesses must be > 0");
    const double diag = target.diagonal();
    const double src_area = area(source), tgt_area = area(target.surface());
    if (!(src_area > 0) || !(tgt_area > 0) || !(diag > 0))
        throw InvalidInput("surface registration: a surface has no area");

    SurfaceRegistrationResult r;
    // Samples evenly by area, about max_samples of them.
    auto spacing_for = [&](double a) { return std::sqrt(a / static_cast<double>(o.max_samples)); };
    std::vector<Vec3> sp, sn, tp, tn;
    sample_surface_evenly(source, spacing_for(src_area), sp, sn);
    sample_surface_evenly(target.surface(), spacing_for(tgt_area), tp, tn);
    r.samples = static_cast<int>(sp.size());
    r.target_samples = static_cast<int>(tp.size());

    DeformationGraph& g = r.field;
    g.neighbours = o.node_neighbours;
    const double h = std::sqrt(src_area / static_cast<double>(o.graph_nodes));
    for (size_t i : thin_to_grid(sp, sn, h))
        g.nodes.push_back(sp[i]);
    if (g.nodes.size() < 4) // a tiny surface: a few nodes anyway
        g.nodes = std::vector<Vec3>(sp.begin(), sp.begin() + static_cast<long>(std::min<size_t>(sp.size(), 4)));
    const size_t nn = g.nodes.size();
    g.linear.assign(nn, Mat3::Identity());
    g.shift.assign(nn, Vec3::Zero());
    const PointIndex node_index(g.nodes);
    std::vector<Blend> blend(sp.size());
    tbb::parallel_for(size_t(0), sp.size(), [&](size_t i) { blend[i] = blend_at(sp[i], node_index, g.neighbours); });

    // The graph: each node with its nearest nodes, each pair once.
    std::vector<std::pair<int, int>> edges;
    for (size_t j = 0; j < nn; ++j)
        for (const auto& [k, d2] : node_index.nearest_k(g.nodes[j], static_cast<size_t>(o.node_neighbours + 1)))
            if (k != j)
                edges.emplace_back(static_cast<int>(std::min(j, k)), static_cast<int>(std::max(j, k)));
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());

    std::vector<Vec3> def(sp.size());
    auto deform_samples = [&] {
        tbb::parallel_for(size_t(0), sp.size(), [&](size_t i) { def[i] = blended(g, blend[i], sp[i]); });
    };
    auto forward_rms = [&] {
        double sum = 0;
        for (const Vec3& p : def)
            sum += std::pow(target.closest_point(p).distance, 2);
        return std::sqrt(sum / static_cast<double>(def.size()));
    };
    deform_samples();
    r.rms_before = forward_rms();

    const double ns = static_cast<double>(sp.size()), nt = static_cast<double>(tp.size());
    const double ne = static_cast<double>(std::max<size_t>(edges.size(), 1));
    std::vector<ClosestPoint> cp(sp.size());
    std::vector<Vec3> dn(sp.size());
    for (size_t stage = 0; stage < o.stiffness.size(); ++stage) {
        const double alpha = o.stiffness[stage];
        report(progress, MessageKind::info, "surface registration: stage " + std::to_string(stage + 1) + "/" +
                                                std::to_string(o.stiffness.size()) + ", stiffness " +
                                                std::to_string(alpha));
        for (int it = 0; it < o.iterations; ++it) {
            NormalEquations eq(nn);
            std::array<Eigen::Vector4d, 8> hv;
            // Forward: deformed template samples onto their closest target points, unless that
            // point faces the other way (the far side of a thin wall) or is an outlier.
            tbb::parallel_for(size_t(0), sp.size(), [&](size_t i) {
                cp[i] = target.closest_point(def[i]);
                const Mat3 a = blended_linear(g, blend[i]);
                const Vec3 n = a.inverse().transpose() * sn[i];
                dn[i] = n.norm() > 0 ? Vec3(n.normalized()) : sn[i];
            });
            std::vector<double> dist(sp.size());
            for (size_t i = 0; i < sp.size(); ++i)
                dist[i] = cp[i].distance;
            std::vector<double> sorted = dist;
            std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
            const double cut = std::max(4.0 * sorted[sorted.size() / 2], 0.5 * h);
            int accepted = 0;
            for (size_t i = 0; i < sp.size(); ++i) {
                const Vec3 n = target.triangle_unit_normal(cp[i].triangle);
                if (dist[i] > cut || n.dot(dn[i]) < 0.3)
                    continue;
                ++accepted;
                const Blend& b = blend[i];
                Vec3 y = cp[i].point;
                for (int m = 0; m < b.count; ++m) {
                    const auto j = static_cast<size_t>(b.node[static_cast<size_t>(m)]);
                    const double w = b.weight[static_cast<size_t>(m)];
                    hv[static_cast<size_t>(m)] << w * (sp[i] - g.nodes[j]), w;
                    y -= w * g.nodes[j];
                }
                eq.add(b.count, b.node.data(), hv.data(), y, 1.0 / ns);
            }
            r.accepted_fraction = static_cast<double>(accepted) / ns;
            // Backward: each target sample pulls its nearest deformed template sample.
            if (o.backward > 0) {
                const PointIndex di(def);
                for (size_t l = 0; l < tp.size(); ++l) {
                    double d2 = 0;
                    const auto i = static_cast<size_t>(di.nearest(tp[l], &d2));
                    if (std::sqrt(d2) > cut || tn[l].dot(dn[i]) < 0.3)
                        continue;
                    const Blend& b = blend[i];
                    Vec3 y = tp[l];
                    for (int m = 0; m < b.count; ++m) {
                        const auto j = static_cast<size_t>(b.node[static_cast<size_t>(m)]);
                        const double w = b.weight[static_cast<size_t>(m)];
                        hv[static_cast<size_t>(m)] << w * (sp[i] - g.nodes[j]), w;
                        y -= w * g.nodes[j];
                    }
                    eq.add(b.count, b.node.data(), hv.data(), y, o.backward / nt);
                }
            }
            // Stiffness: node j's map takes node k where node k's map does, and neighbouring
            // linear parts agree (both zero for one affine map of the whole graph).
            const double reg = alpha / ne, reg_a = 0.1 * alpha * h * h / ne;
            for (const auto& [j, k] : edges) {
                const int pair[2] = {j, k};
                Eigen::Vector4d hp[2];
                const Vec3 gk = g.nodes[static_cast<size_t>(k)], gj = g.nodes[static_cast<size_t>(j)];
                hp[0] << gk - gj, 1.0;
                hp[1] << 0.0, 0.0, 0.0, -1.0;
                eq.add(2, pair, hp, gk - gj, reg);
                hp[0] << gj - gk, 1.0; // and the other way round
                hp[1] << 0.0, 0.0, 0.0, -1.0;
                const int rev[2] = {k, j};
                eq.add(2, rev, hp, gj - gk, reg);
                for (int d = 0; d < 3; ++d) {
                    hp[0] = Eigen::Vector4d::Unit(d);
                    hp[1] = -Eigen::Vector4d::Unit(d);
                    eq.add(2, pair, hp, Vec3::Zero(), reg_a);
                }
            }
            Eigen::MatrixX3d x(static_cast<Eigen::Index>(4 * nn), 3);
            for (size_t j = 0; j < nn; ++j)
                for (int c = 0; c < 3; ++c) {
                    const auto row = static_cast<Eigen::Index>(4 * j);
                    for (int d = 0; d < 3; ++d)
                        x(row + d, c) = g.linear[j](c, d);
                    x(row + 3, c) = g.shift[j][c];
                }
            if (!eq.solve(1e-9 * alpha / ne * h * h, x)) {
                r.solve_failed = true; // keep the last good field
                report(progress, MessageKind::warning, "surface registration: a solve failed; the field stops there");
                break;
            }
            for (size_t j = 0; j < nn; ++j)
                for (int c = 0; c < 3; ++c) {
                    const auto row = static_cast<Eigen::Index>(4 * j);
                    for (int d = 0; d < 3; ++d)
                        g.linear[j](c, d) = x(row + d, c);
                    g.shift[j][c] = x(row + 3, c);
                }
            deform_samples();
            ++r.iterations;
        }
        if (r.solve_failed)
            break;
    }
    r.rms_after = forward_rms();
    {
        const PointIndex di(def);
        double sum = 0;
        for (const Vec3& q : tp) {
            double d2 = 0;
            (void)di.nearest(q, &d2);
            sum += d2;
        }
        r.backward_rms_after = std::sqrt(sum / nt);
    }
    return r;
}

} // namespace hexmap
