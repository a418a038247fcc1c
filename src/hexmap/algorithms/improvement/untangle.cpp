#include "hexmap/algorithms/improvement/untangle.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <string>

#include <Eigen/Dense>

#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"

namespace hexmap {

namespace {

using Mat3 = Eigen::Matrix3d;

/// chi(D, eps) = (D + sqrt(eps^2 + D^2)) / 2, in a form without cancellation for D < 0.
double chi(double d, double eps)
{
    const double r = std::sqrt(eps * eps + d * d);
    return d > 0 ? 0.5 * (d + r) : 0.5 * eps * eps / (r - d);
}

/// d chi / d D.
double chi_derivative(double d, double eps) { return 0.5 + 0.5 * d / std::sqrt(eps * eps + d * d); }

/// Cofactor matrix of J: d det(J) / d J.
Mat3 cofactor(const Mat3& j)
{
    Mat3 c;
    c.col(0) = j.col(1).cross(j.col(2));
    c.col(1) = j.col(2).cross(j.col(0));
    c.col(2) = j.col(0).cross(j.col(1));
    return c;
}

/// The nine Jacobian samples of a hex on the unit cube: J = sum over corners i of x_i g_i^T.
/// Samples 0-7 are the corner tetrahedra (Verdict's), sample 8 the centre (principal axes).
using SampleWeights = std::array<std::array<Vec3, 8>, 9>;

SampleWeights unit_cube_samples()
{
    SampleWeights w{};
    for (auto& s : w)
        s.fill(Vec3::Zero());
    for (int k = 0; k < 8; ++k) {
        w[k][k] = Vec3(-1, -1, -1);
        for (int c = 0; c < 3; ++c)
            w[k][hex::corner_neighbors[k][c]][c] = 1;
    }
    for (int i = 0; i < 8; ++i)
        for (int c = 0; c < 3; ++c)
            w[8][i][c] = (2 * hex::corner_rst[i][c] - 1) / 4.0;
    return w;
}

/// Limited-memory BFGS with a backtracking (Armijo) line search; minimises `f` from `x`.
/// `f(x, g)` returns the value and writes the gradient. Returns the iterations run.
int minimise_lbfgs(Eigen::VectorXd& x, const std::function<double(const Eigen::VectorXd&, Eigen::VectorXd&)>& f,
                   int max_iterations, double gradient_tolerance, double max_first_step)
{
    constexpr int memory = 8;
    std::deque<Eigen::VectorXd> s_hist, y_hist;
    std::deque<double> rho_hist;
    Eigen::VectorXd g(x.size()), g_new(x.size()), x_new(x.size());
    double fx = f(x, g);
    int it = 0;
    for (; it < max_iterations; ++it) {
        if (g.lpNorm<Eigen::Infinity>() < gradient_tolerance)
            break;
        // Two-loop recursion.
        Eigen::VectorXd d = -g;
        std::vector<double> alpha(s_hist.size());
        for (int k = static_cast<int>(s_hist.size()) - 1; k >= 0; --k) {
            alpha[k] = rho_hist[k] * s_hist[k].dot(d);
            d -= alpha[k] * y_hist[k];
        }
        if (!s_hist.empty())
            d *= s_hist.back().dot(y_hist.back()) / y_hist.back().squaredNorm();
        for (size_t k = 0; k < s_hist.size(); ++k) {
            const double beta = rho_hist[k] * y_hist[k].dot(d);
            d += (alpha[k] - beta) * s_hist[k];
        }
        double slope = g.dot(d);
        if (!(slope < 0)) {
            s_hist.clear();
            y_hist.clear();
            rho_hist.clear();
            d = -g;
            slope = g.dot(d);
        }
        double step = 1;
        if (s_hist.empty())
            step = std::min(1.0, max_first_step / std::max(d.lpNorm<Eigen::Infinity>(), 1e-300));
        bool accepted = false;
        double f_new = 0;
        for (int k = 0; k < 40; ++k) {
            x_new = x + step * d;
            f_new = f(x_new, g_new);
            if (std::isfinite(f_new) && f_new <= fx + 1e-4 * step * slope) {
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if (!accepted) {
            break;
        }
        const Eigen::VectorXd s = x_new - x;
        const Eigen::VectorXd y = g_new - g;
        const double sy = s.dot(y);
        if (sy > 1e-12 * s.squaredNorm()) {
            s_hist.push_back(s);
            y_hist.push_back(y);
            rho_hist.push_back(1.0 / sy);
            if (static_cast<int>(s_hist.size()) > memory) {
                s_hist.pop_front();
                y_hist.pop_front();
                rho_hist.pop_front();
            }
        }
        const bool stalled = fx - f_new <= 1e-12 * std::max(1.0, std::abs(fx));
        x = x_new;
        g = g_new;
        fx = f_new;
        if (stalled) {
            break;
        }
    }
    return it;
}

/// The region, its moving vertices and their frames; holds the energy.
class Untangler {
public:
    Untangler(std::vector<Vec3>& points, const std::vector<Hex>& hexes, const std::vector<VertexRole>& roles,
              const SurfaceIndex* surface, const UntangleOptions& o)
        : points_(points), hexes_(hexes), roles_(roles), surface_(surface), o_(o)
    {
    }

    /// Picks the region; false when there is nothing to move.
    bool select(const std::vector<double>& sj)
    {
        const int n = static_cast<int>(points_.size());
        std::vector<std::vector<int>> incident(static_cast<size_t>(n));
        for (int e = 0; e < static_cast<int>(hexes_.size()); ++e)
            for (int v : hexes_[static_cast<size_t>(e)])
                incident[static_cast<size_t>(v)].push_back(e);
        std::vector<char> in(hexes_.size(), 0);
        std::vector<int> front;
        for (int e = 0; e < static_cast<int>(hexes_.size()); ++e)
            if (sj[static_cast<size_t>(e)] <= o_.seed_below_sj ||
                (o_.seed_above_edge_ratio < std::numeric_limits<double>::infinity() &&
                 hex_edge_ratio(hex::corners_of(points_, hexes_[static_cast<size_t>(e)])) > o_.seed_above_edge_ratio)) {
                in[static_cast<size_t>(e)] = 1;
                front.push_back(e);
            }
        if (front.empty())
            return false;
        for (int ring = 0; ring < o_.rings; ++ring) {
            std::vector<int> next;
            for (int e : front)
                for (int v : hexes_[static_cast<size_t>(e)])
                    for (int f : incident[static_cast<size_t>(v)])
                        if (!in[static_cast<size_t>(f)]) {
                            in[static_cast<size_t>(f)] = 1;
                            next.push_back(f);
                        }
            front = std::move(next);
        }
        var_of_.assign(static_cast<size_t>(n), -1);
        for (int v = 0; v < n; ++v) {
            const auto& inc = incident[static_cast<size_t>(v)];
            if (inc.empty() || (!roles_.empty() && roles_[static_cast<size_t>(v)] == VertexRole::fixed))
                continue;
            bool all_in = true;
            for (int e : inc)
                all_in = all_in && in[static_cast<size_t>(e)];
            if (!all_in)
                continue;
            var_of_[static_cast<size_t>(v)] = static_cast<int>(moving_.size());
            moving_.push_back(v);
        }
        for (int e = 0; e < static_cast<int>(hexes_.size()); ++e)
            if (in[static_cast<size_t>(e)]) {
                ++region_elements_;
                bool moves = false;
                for (int v : hexes_[static_cast<size_t>(e)])
                    moves = moves || var_of_[static_cast<size_t>(v)] >= 0;
                if (moves)
                    elements_.push_back(e);
            }
        if (moving_.empty())
            return false;
        // The reference shape of each sample. A good element is its own reference (it is where
        // its energy is least, so it only moves as far as its neighbours need). Another element
        // is asked to become a cube of its mean edge, at least half the region's
        // median, so that a collapsed element opens up to the size of its neighbours. Lengths
        // are in units of the region's median element size, which makes the problem scale-free.
        std::vector<double> mean_edge;
        for (int e : elements_) {
            const hex::Corners c = hex::corners_of(points_, hexes_[static_cast<size_t>(e)]);
            double sum = 0;
            for (const auto& ed : hex::edges)
                sum += (c[ed[1]] - c[ed[0]]).norm();
            mean_edge.push_back(sum / 12.0);
        }
        std::vector<double> sorted = mean_edge;
        std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
        unit_ = sorted[sorted.size() / 2] > 0 ? sorted[sorted.size() / 2] : 1.0;
        const SampleWeights cube = unit_cube_samples();
        for (size_t k = 0; k < elements_.size(); ++k) {
            const int e = elements_[k];
            SampleWeights w = cube;
            const double size = std::max(mean_edge[k], 0.5 * unit_) / unit_;
            const hex::Corners c = hex::corners_of(points_, hexes_[static_cast<size_t>(e)]);
            // A thin slab (edge ratio above the limit) is asked to become a cube too.
            const bool own_ratio_ok = o_.own_shape_max_edge_ratio == std::numeric_limits<double>::infinity() ||
                                      hex_edge_ratio(c) <= o_.own_shape_max_edge_ratio;
            for (size_t q = 0; q < w.size(); ++q) {
                Mat3 ref = size * Mat3::Identity();
                if (sj[static_cast<size_t>(e)] >= o_.own_shape_above_sj && own_ratio_ok) {
                    ref.setZero();
                    for (int i = 0; i < 8; ++i)
                        ref += (c[i] / unit_) * cube[q][i].transpose();
                }
                const Mat3 inv_t = ref.inverse().transpose();
                for (int i = 0; i < 8; ++i)
                    w[q][i] = inv_t * cube[q][i];
            }
            weights_.push_back(w);
        }
        rebase();
        return true;
    }

    int region_elements() const { return region_elements_; }
    int moving_vertices() const { return static_cast<int>(moving_.size()); }

    /// Runs the eps continuation; returns the minimisations run.
    int run(const ProgressCallback& progress)
    {
        // A mesh folded far (normalised det -1 and below) starts from the paper's eps = 1, where
        // the energy is smooth; a mesh nearly valid (a few samples just below zero) from an eps
        // near its worst det, since a large eps would let valid samples fold on the way.
        const double d0 = min_det();
        double eps = std::clamp(2 * std::abs(d0), 0.01, 1.0);
        // A valid region being smoothed: eps well below its worst det makes folding a sample
        // very costly from the first step.
        if (o_.barrier_when_valid && d0 > 0)
            eps = 0.01 * d0;
        int outer = 0;
        Eigen::VectorXd x = Eigen::VectorXd::Zero(dofs_);
        Eigen::VectorXd g(dofs_);
        double e_prev = energy(x, g, eps);
        for (; outer < o_.max_outer; ++outer) {
            minimise_lbfgs(
                x, [&](const Eigen::VectorXd& y, Eigen::VectorXd& grad) { return energy(y, grad, eps); },
                o_.max_inner, 1e-4, 0.1);
            const double e = energy(x, g, eps);
            apply(x);
            rebase(); // the new positions; surface vertices back onto the surface, new tangent planes
            x.setZero();
            const double dmin = min_det();
            report(progress, MessageKind::info,
                   "untangling: step " + std::to_string(outer + 1) + ", eps " + std::to_string(eps) +
                       ", smallest normalised det " + std::to_string(dmin));
            // Untangled: every sample of the region is positive. Raising the minimum further is
            // the quality optimiser's work.
            if (dmin > 0) {
                ++outer;
                break;
            }
            // Lower eps as far as the worst sample allows (the paper's rule).
            const double sigma = std::max(1.0 - e / e_prev, 0.1);
            const double mu = (1 - sigma) * chi(dmin, eps);
            eps = dmin < mu ? 2 * std::sqrt(mu * (mu - dmin)) : 1e-10;
            e_prev = energy(x, g, eps);
        }
        return outer;
    }

private:
    /// Sets the positions of the moving vertices for variables `x` (displacements from the
    /// base, region units). A surface vertex is where its displaced point projects onto the
    /// surface: it slides on the surface, over edges and corners too, and its energy's gradient
    /// is taken along the surface (the normal part dropped).
    void place(const Eigen::VectorXd& x) const
    {
        for (size_t k = 0; k < moving_.size(); ++k) {
            const Vec3 q = base_[k] + x.segment<3>(3 * static_cast<long>(k));
            if (!on_surface_[k]) {
                pos_[k] = q;
                continue;
            }
            const ClosestPoint cp = surface_->closest_point(q * unit_);
            pos_[k] = cp.point / unit_;
            normal_[k] = surface_->triangle_unit_normal(cp.triangle);
        }
    }

    /// Position of vertex v after place() (region units).
    Vec3 position(int v) const
    {
        const int k = var_of_[static_cast<size_t>(v)];
        return k < 0 ? Vec3(points_[static_cast<size_t>(v)] / unit_) : pos_[static_cast<size_t>(k)];
    }

    double energy(const Eigen::VectorXd& x, Eigen::VectorXd& grad, double eps) const
    {
        grad.setZero(dofs_);
        place(x);
        double total = 0;
        const double theta = o_.theta;
        for (size_t k = 0; k < elements_.size(); ++k) {
            const Hex& h = hexes_[static_cast<size_t>(elements_[k])];
            std::array<Vec3, 8> p;
            for (int i = 0; i < 8; ++i)
                p[i] = position(h[i]);
            std::array<Vec3, 8> gp;
            gp.fill(Vec3::Zero());
            for (const auto& w : weights_[k]) {
                Mat3 j = Mat3::Zero();
                for (int i = 0; i < 8; ++i)
                    j += p[i] * w[i].transpose();
                const double d = j.determinant();
                const double c1 = chi(d, eps);
                const double c2 = std::cbrt(c1 * c1);
                const double c3 = chi_derivative(d, eps);
                const double f = j.squaredNorm() / c2;
                const double gv = (1 + d * d) / c1;
                const double es = (1 - theta) * f + theta * gv;
                const Mat3 cof = cofactor(j);
                Mat3 de = (1 - theta) * (2.0 / c2 * j - (2.0 * f * c3 / (3.0 * c1)) * cof) +
                          theta * ((2 * d - gv * c3) / c1) * cof;
                if (o_.power != 1) {
                    // (es / 2.5)^p: 2.5 is about a cube's, so the worst samples weigh most.
                    const double t = es / 2.5;
                    const double tp = std::pow(t, o_.power - 1);
                    total += 2.5 * tp * t;
                    de *= o_.power * tp;
                } else {
                    total += es;
                }
                for (int i = 0; i < 8; ++i)
                    gp[i] += de * w[i];
            }
            for (int i = 0; i < 8; ++i) {
                const int vk = var_of_[static_cast<size_t>(h[i])];
                if (vk >= 0)
                    grad.segment<3>(3 * static_cast<long>(vk)) += gp[i];
            }
        }
        // Along the surface for surface vertices; a weak pull of the displaced point back to
        // its projection keeps the variables from drifting along the normal.
        for (size_t k = 0; k < moving_.size(); ++k) {
            if (!on_surface_[k])
                continue;
            auto gk = grad.segment<3>(3 * static_cast<long>(k));
            const Vec3 n = normal_[k];
            gk -= n * n.dot(gk);
            const Vec3 off = base_[k] + x.segment<3>(3 * static_cast<long>(k)) - pos_[k];
            total += o_.surface_weight * off.squaredNorm();
            gk += 2 * o_.surface_weight * off;
        }
        return total;
    }

    /// Smallest normalised det over the samples of the region's moving elements, at x = 0.
    double min_det() const
    {
        double m = std::numeric_limits<double>::max();
        place(Eigen::VectorXd::Zero(dofs_));
        for (size_t k = 0; k < elements_.size(); ++k) {
            const Hex& h = hexes_[static_cast<size_t>(elements_[k])];
            std::array<Vec3, 8> p;
            for (int i = 0; i < 8; ++i)
                p[i] = position(h[i]);
            for (const auto& w : weights_[k]) {
                Mat3 j = Mat3::Zero();
                for (int i = 0; i < 8; ++i)
                    j += p[i] * w[i].transpose();
                m = std::min(m, j.determinant());
            }
        }
        return m;
    }

    /// Moves the moving vertices to x (mm).
    void apply(const Eigen::VectorXd& x)
    {
        place(x);
        for (size_t k = 0; k < moving_.size(); ++k)
            points_[static_cast<size_t>(moving_[k])] = pos_[k] * unit_;
    }

    /// The current positions become the base (surface vertices put on the surface first).
    void rebase()
    {
        base_.clear();
        on_surface_.clear();
        for (int v : moving_) {
            Vec3& p = points_[static_cast<size_t>(v)];
            const bool on = surface_ != nullptr && !roles_.empty() && roles_[static_cast<size_t>(v)] == VertexRole::on_surface;
            if (on)
                p = surface_->closest_point(p).point;
            on_surface_.push_back(on);
            base_.push_back(p / unit_);
        }
        dofs_ = 3 * static_cast<int>(moving_.size());
        pos_.assign(moving_.size(), Vec3::Zero());
        normal_.assign(moving_.size(), Vec3::Zero());
    }

    std::vector<Vec3>& points_;
    const std::vector<Hex>& hexes_;
    const std::vector<VertexRole>& roles_;
    const SurfaceIndex* surface_;
    UntangleOptions o_;
    std::vector<SampleWeights> weights_; // per element of elements_: J = sum x_i w_i^T, reference shape = I
    std::vector<int> var_of_;   // per point: index into moving_, or -1
    std::vector<int> moving_;   // the vertices that move
    std::vector<int> elements_; // region elements with a moving vertex
    std::vector<Vec3> base_;    // per moving vertex: position at x = 0, region units
    std::vector<char> on_surface_;       // per moving vertex
    mutable std::vector<Vec3> pos_;      // per moving vertex: position after place(), region units
    mutable std::vector<Vec3> normal_;   // per moving surface vertex: surface normal there
    int dofs_ = 0;
    int region_elements_ = 0;
    double unit_ = 1;           // mm: the region's median element size
};

void quality_of(const std::vector<Vec3>& points, const std::vector<Hex>& hexes, std::vector<double>& sj, int& inverted,
                double& min_sj)
{
    sj.resize(hexes.size());
    inverted = 0;
    min_sj = hexes.empty() ? 1.0 : std::numeric_limits<double>::max();
    for (size_t e = 0; e < hexes.size(); ++e) {
        sj[e] = hex_scaled_jacobian(hex::corners_of(points, hexes[e]));
        inverted += sj[e] <= 0;
        min_sj = std::min(min_sj, sj[e]);
    }
}

} // namespace

UntangleResult untangle_hexes(std::vector<Vec3>& points, const std::vector<Hex>& hexes,
                              const std::vector<VertexRole>& roles, const SurfaceIndex* surface,
                              const UntangleOptions& options, const ProgressCallback& progress)
{
    if (!(options.seed_below_sj >= 0 && options.seed_below_sj < 1))
        throw InvalidInput("untangling: seed_below_sj must be in [0, 1), got " + std::to_string(options.seed_below_sj));
    if (options.rings < 1)
        throw InvalidInput("untangling: rings must be >= 1, got " + std::to_string(options.rings));
    if (!(options.theta > 0 && options.theta < 1))
        throw InvalidInput("untangling: theta must be in (0, 1), got " + std::to_string(options.theta));
    if (!(options.own_shape_above_sj > options.seed_below_sj && options.own_shape_above_sj <= 1))
        throw InvalidInput("untangling: own_shape_above_sj must be in (seed_below_sj, 1], got " +
                           std::to_string(options.own_shape_above_sj));
    if (!(options.surface_weight > 0))
        throw InvalidInput("untangling: surface_weight must be > 0, got " + std::to_string(options.surface_weight));
    if (!(options.power >= 1) || !std::isfinite(options.power))
        throw InvalidInput("untangling: power must be >= 1, got " + std::to_string(options.power));
    if (!(options.seed_above_edge_ratio >= 1) || !(options.own_shape_max_edge_ratio >= 1))
        throw InvalidInput("untangling: seed_above_edge_ratio and own_shape_max_edge_ratio must be >= 1");
    if (options.max_outer < 1 || options.max_inner < 1)
        throw InvalidInput("untangling: max_outer and max_inner must be >= 1");
    if (!roles.empty() && roles.size() != points.size())
        throw InvalidInput("untangling: " + std::to_string(roles.size()) + " roles for " +
                           std::to_string(points.size()) + " points");
    bool needs_surface = false;
    for (VertexRole r : roles)
        needs_surface = needs_surface || r == VertexRole::on_surface;
    if (needs_surface && surface == nullptr)
        throw InvalidInput("untangling: vertices on the surface but no surface given");
    for (const Hex& h : hexes)
        for (int v : h)
            if (v < 0 || v >= static_cast<int>(points.size()))
                throw InvalidInput("untangling: a hex refers to vertex " + std::to_string(v) + " of " +
                                   std::to_string(points.size()));

    UntangleResult r;
    std::vector<double> sj;
    quality_of(points, hexes, sj, r.inverted_before, r.min_sj_before);
    r.inverted_after = r.inverted_before;
    r.min_sj_after = r.min_sj_before;
    const std::vector<Vec3> input = points;
    Untangler u(points, hexes, roles, surface, options);
    if (!u.select(sj))
        return r;
    r.region_elements = u.region_elements();
    r.moving_vertices = u.moving_vertices();
    report(progress, MessageKind::info,
           "untangling: " + std::to_string(r.moving_vertices) + " vertices of " + std::to_string(r.region_elements) +
               " elements move together");
    r.outer_iterations = u.run(progress);
    quality_of(points, hexes, sj, r.inverted_after, r.min_sj_after);
    if (r.inverted_after > r.inverted_before ||
        (r.inverted_after == r.inverted_before && r.min_sj_after < r.min_sj_before)) {
        report(progress, MessageKind::info,
               "untangling: not kept (" + std::to_string(r.inverted_after) + " inverted, min scaled Jacobian " +
                   std::to_string(r.min_sj_after) + ")");
        points = input;
        r.inverted_after = r.inverted_before;
        r.min_sj_after = r.min_sj_before;
        r.kept_input = true;
    }
    return r;
}

} // namespace hexmap
