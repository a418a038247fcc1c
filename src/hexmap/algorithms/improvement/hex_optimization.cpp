#include "hexmap/algorithms/improvement/hex_optimization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "hexmap/algorithms/improvement/linear_program.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"

#include <tbb/parallel_for.h>

namespace hexmap {

namespace {

// Determinants (mm^3; the centre one of the summed edge vectors) and scaled Jacobians at the 9
// sample points in one pass (a zero-length edge reads as 0, never as good), and the mean edge
// length (each edge is a column at two corners).
struct Samples {
    std::array<double, 9> det{}, q{};
    double mean_edge = 0;
    double edge_ratio = 0; ///< hex_edge_ratio of the hex (infinite with a collapsed edge)
};

// For corner k and its m-th neighbour (hex::corner_neighbors[k][m]), the edge (hex::edges)
// between them; every such pair is an edge (checked at compile time).
constexpr std::array<std::array<int, 3>, 8> corner_edges = [] {
    std::array<std::array<int, 3>, 8> t{};
    for (int k = 0; k < 8; ++k)
        for (int m = 0; m < 3; ++m) {
            const int n = hex::corner_neighbors[k][m];
            t[k][m] = -1;
            for (int e = 0; e < 12; ++e)
                if ((hex::edges[e][0] == k && hex::edges[e][1] == n) || (hex::edges[e][0] == n && hex::edges[e][1] == k))
                    t[k][m] = e;
        }
    return t;
}();
static_assert([] {
    for (const auto& row : corner_edges)
        for (int e : row)
            if (e < 0)
                return false;
    return true;
}(), "a corner's neighbour that is not along an edge");

Samples samples(const hex::Corners& c)
{
    // Each edge's length once (the two corners at its ends see the same length).
    std::array<double, 12> el{};
    for (int e = 0; e < 12; ++e)
        el[e] = (c[hex::edges[e][1]] - c[hex::edges[e][0]]).norm();
    Samples s;
    s.edge_ratio = hex_edge_ratio_of_lengths(el);
    double edge_sum = 0;
    auto put = [&s](int k, const Vec3& a, const Vec3& b, const Vec3& d, double la, double lb, double ld) {
        s.det[k] = a.dot(b.cross(d));
        const double l = la * lb * ld;
        s.q[k] = l > 0 ? s.det[k] / l : 0.0;
    };
    for (int k = 0; k < 8; ++k) {
        const auto& nb = hex::corner_neighbors[k];
        const Vec3 a = c[nb[0]] - c[k], b = c[nb[1]] - c[k], d = c[nb[2]] - c[k];
        const double la = el[corner_edges[k][0]], lb = el[corner_edges[k][1]], ld = el[corner_edges[k][2]];
        edge_sum += la + lb + ld;
        put(k, a, b, d, la, lb, ld);
    }
    const Vec3 x1 = (c[1] - c[0]) + (c[2] - c[3]) + (c[5] - c[4]) + (c[6] - c[7]);
    const Vec3 x2 = (c[3] - c[0]) + (c[2] - c[1]) + (c[7] - c[4]) + (c[6] - c[5]);
    const Vec3 x3 = (c[4] - c[0]) + (c[5] - c[1]) + (c[6] - c[2]) + (c[7] - c[3]);
    put(8, x1, x2, x3, x1.norm(), x2.norm(), x3.norm());
    s.mean_edge = edge_sum / 24.0;
    return s;
}

class Optimizer {
public:
    Optimizer(std::vector<Vec3>& p, const std::vector<Hex>& h, const std::vector<VertexRole>& roles,
              const SurfaceIndex* s, const HexOptimizationOptions& o)
        : pts_(p), hexes_(h), roles_(roles), surface_(s), opt_(o), incident_(p.size())
    {
        for (int e = 0; e < static_cast<int>(h.size()); ++e)
            for (int k = 0; k < 8; ++k)
                incident_[h[e][k]].push_back(e);
        edge_neighbours_.resize(p.size());
        for (const Hex& hx : h)
            for (const auto& ed : hex::edges) {
                edge_neighbours_[hx[ed[0]]].push_back(hx[ed[1]]);
                edge_neighbours_[hx[ed[1]]].push_back(hx[ed[0]]);
            }
        for (auto& nb : edge_neighbours_) {
            std::sort(nb.begin(), nb.end());
            nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
        }
        // Greedy colouring: no two vertices of a colour share a hex.
        std::vector<int> colour(p.size(), -1);
        for (size_t v = 0; v < p.size(); ++v) {
            std::vector<char> used;
            for (int e : incident_[v])
                for (int u : h[e])
                    if (colour[u] >= 0) {
                        if (static_cast<size_t>(colour[u]) >= used.size())
                            used.resize(colour[u] + 1, 0);
                        used[colour[u]] = 1;
                    }
            int c = 0;
            while (c < static_cast<int>(used.size()) && used[c])
                ++c;
            colour[v] = c;
            if (c >= static_cast<int>(colour_groups_.size()))
                colour_groups_.resize(c + 1);
            colour_groups_[c].push_back(static_cast<int>(v));
        }
        start_edge_.resize(p.size());
        start_length_.resize(p.size());
        for (size_t v = 0; v < p.size(); ++v) {
            start_edge_[v] = min_incident_edge(static_cast<int>(v));
            for (int u : edge_neighbours_[v])
                start_length_[v].push_back((p[v] - p[u]).norm());
        }
    }

    [[nodiscard]] double hex_min(int e) const
    {
        const auto q = samples(hex::corners_of(pts_, hexes_[e])).q;
        return *std::min_element(q.begin(), q.end());
    }

    // Energy and worst quality of the hexes around v. The energy measures each sample point's
    // determinant against the cube of the hex's mean edge length (smooth through zero, so an
    // inverted corner is pulled back through a flat one rather than into a collapsed edge);
    // the worst quality is the true scaled Jacobian.
    // With `edge_ratio`, also the largest edge ratio of those hexes (edge_ratio_around).
    void local(int v, double& energy, double& worst, double* edge_ratio = nullptr) const
    {
        energy = 0;
        worst = 1;
        if (edge_ratio)
            *edge_ratio = 1;
        for (int e : incident_[v]) {
            const Samples smp = samples(hex::corners_of(pts_, hexes_[e]));
            if (edge_ratio)
                *edge_ratio = std::max(*edge_ratio, smp.edge_ratio);
            const double l3 = std::max(smp.mean_edge * smp.mean_edge * smp.mean_edge, 1e-300);
            for (int k = 0; k < 9; ++k) {
                // The centre determinant is of summed edge vectors: 64 times a corner's scale.
                const double x = scaled_energy_ ? smp.q[k] : smp.det[k] / (k == 8 ? 64.0 * l3 : l3);
                const double d = std::max(0.0, opt_.target_quality - x);
                energy += d * d;
                worst = std::min(worst, smp.q[k]);
            }
        }
    }

    [[nodiscard]] double min_incident_edge(int v) const
    {
        double m = std::numeric_limits<double>::infinity();
        for (int e : incident_[v])
            for (const auto& ed : hex::edges) {
                const int a = hexes_[e][ed[0]], b = hexes_[e][ed[1]];
                if (a == v || b == v)
                    m = std::min(m, (pts_[a] - pts_[b]).norm());
            }
        return m;
    }

    /// Length scale of the moves of v: its shortest edge, unless that edge is collapsed (under
    /// a fifth of the mean edge at v, as where projection bunched nodes together); then half
    /// the mean edge, so that the vertex can take steps long enough to leave.
    [[nodiscard]] double move_scale(int v, double min_edge) const
    {
        double sum = 0;
        int n = 0;
        for (int u : edge_neighbours_[v]) {
            sum += (pts_[u] - pts_[v]).norm();
            ++n;
        }
        const double mean = n > 0 ? sum / n : 0.0;
        return min_edge < 0.2 * mean ? 0.5 * mean : min_edge;
    }

    [[nodiscard]] VertexRole role(int v) const { return roles_.empty() ? VertexRole::free : roles_[v]; }

    // Puts v at x (a surface vertex back onto the surface) and measures the hexes around it;
    // false if that collapses an edge at v or raises the largest edge ratio around v above the
    // cap (edge_ratio_cap; 0: none).
    bool trial(int v, const Vec3& x, double cap, double& energy, double& worst)
    {
        pts_[v] = role(v) == VertexRole::on_surface ? surface_->closest_point(x).point : x;
        double ratio = 1;
        local(v, energy, worst, cap > 0 ? &ratio : nullptr);
        // One pass over the edges at v: none collapsed below a quarter of v's shortest edge at
        // the start, none below the floor (min_edge_length, or its own length at the start).
        const std::vector<int>& nb = edge_neighbours_[v];
        for (size_t k = 0; k < nb.size(); ++k) {
            const double l = (pts_[v] - pts_[nb[k]]).norm();
            if (l < 0.25 * start_edge_[v] ||
                (opt_.min_edge_length > 0 && l < std::min(opt_.min_edge_length, start_length_[v][k])))
                return false;
        }
        return cap <= 0 || ratio <= cap;
    }

    [[nodiscard]] double edge_ratio_around(int v) const
    {
        double m = 1;
        for (int e : incident_[v])
            m = std::max(m, hex_edge_ratio(hex::corners_of(pts_, hexes_[e])));
        return m;
    }

    // The moves of v may not raise the largest edge ratio around it above the option or what it
    // is now, whichever is larger; no limit while a hex around v is inverted (`worst` <= 0).
    [[nodiscard]] double edge_ratio_cap(int v, double worst) const
    {
        return opt_.max_edge_ratio > 0 && worst > 0 ? std::max(opt_.max_edge_ratio, edge_ratio_around(v)) : 0.0;
    }

    // One attempt to improve vertex v; true if it moved.
    bool improve(int v)
    {
        if (role(v) == VertexRole::fixed || incident_[v].empty())
            return false;
        double e0 = 0, w0 = 0;
        local(v, e0, w0);
        if (e0 <= 0)
            return false;
        const double cap = edge_ratio_cap(v, w0);
        double min_edge = std::numeric_limits<double>::infinity();
        for (int e : incident_[v])
            for (const auto& ed : hex::edges) {
                const int a = hexes_[e][ed[0]], b = hexes_[e][ed[1]];
                if (a == v || b == v) {
                    const double l = (pts_[a] - pts_[b]).norm();
                    if (l > 0)
                        min_edge = std::min(min_edge, l);
                }
            }
        if (!std::isfinite(min_edge))
            return false;
        const Vec3 x0 = pts_[v];
        const double h = 1e-4 * min_edge;
        Vec3 g;
        for (int k = 0; k < 3; ++k) { // forward differences: the step only needs a direction
            double ep = 0, w = 0;
            pts_[v] = x0;
            pts_[v][k] += h;
            local(v, ep, w);
            g[k] = (ep - e0) / h;
        }
        pts_[v] = x0;
        Vec3 normal = Vec3::Zero();
        if (role(v) == VertexRole::on_surface) {
            const ClosestPoint cp = surface_->closest_point(x0);
            normal = surface_->triangle_unit_normal(cp.triangle);
            g -= g.dot(normal) * normal;
        }
        const double gn = g.norm();
        if (!(gn > 0))
            return false;
        const Vec3 dir = -g / gn;
        double step = opt_.initial_step * move_scale(v, min_edge);
        for (int tries = 0; tries < 8; ++tries, step *= 0.5) {
            double e1 = 0, w1 = 0;
            // Also refuse moves that collapse an edge at the vertex.
            if (trial(v, x0 + step * dir, cap, e1, w1) && e1 < e0 && w1 >= w0)
                return true;
        }
        // The gradient step failed: try the mean of the edge neighbours (for a surface vertex,
        // of its surface neighbours, put back on the surface), whole and half way; this spreads
        // nodes that projection bunched together where the gradient is flat.
        Vec3 mean = Vec3::Zero();
        int count = 0;
        for (int u : edge_neighbours_[v])
            if (role(v) != VertexRole::on_surface || role(u) == VertexRole::on_surface) {
                mean += pts_[u];
                ++count;
            }
        if (count > 0) {
            mean /= count;
            for (double f : {1.0, 0.5, 0.25}) {
                double e1 = 0, w1 = 0;
                if (trial(v, x0 + f * (mean - x0), cap, e1, w1) && e1 < e0 && w1 >= w0)
                    return true;
            }
        }
        pts_[v] = x0;
        return false;
    }

    // Two unit vectors spanning the surface's tangent plane at (the closest point to) x.
    [[nodiscard]] std::pair<Vec3, Vec3> tangent_basis(const Vec3& x) const
    {
        const Vec3 n = surface_->triangle_unit_normal(surface_->closest_point(x).triangle);
        const Vec3 t1 = n.unitOrthogonal();
        return {t1, n.cross(t1)};
    }

    // Direct search on the worst scaled Jacobian around v (compass directions, for a surface
    // vertex in its tangent plane and put back on the surface, steps from a quarter of the
    // move scale down to 1/128 of it); true if the worst rose. Where it finds no move, with
    // lp_moves, lp_move; true if that moved v.
    bool polish(int v)
    {
        if (role(v) == VertexRole::fixed || incident_[v].empty())
            return false;
        double e0 = 0, w0 = 0;
        local(v, e0, w0);
        if (w0 >= opt_.target_quality)
            return false;
        const double cap = edge_ratio_cap(v, w0);
        const double min_edge = min_incident_edge(v);
        if (!(min_edge > 0) || !std::isfinite(min_edge))
            return false;
        const double scale = move_scale(v, min_edge);
        const Vec3 x0 = pts_[v];
        std::vector<Vec3> dirs;
        if (role(v) == VertexRole::on_surface) {
            const auto [t1, t2] = tangent_basis(x0);
            for (double a = 0; a < 2 * std::numbers::pi - 1e-9; a += std::numbers::pi / 4)
                dirs.push_back(std::cos(a) * t1 + std::sin(a) * t2);
        } else {
            for (int k = 0; k < 3; ++k)
                for (double sgn : {1.0, -1.0}) {
                    Vec3 d = Vec3::Zero();
                    d[k] = sgn;
                    dirs.push_back(d);
                }
        }
        for (double step = 0.25 * scale; step > scale / 128.0; step *= 0.5) {
            double best = w0;
            Vec3 best_x = x0;
            for (const Vec3& d : dirs) {
                double e1 = 0, w1 = 0;
                if (trial(v, x0 + step * d, cap, e1, w1) && w1 > best + 1e-9) {
                    best = w1;
                    best_x = pts_[v];
                }
            }
            if (best > w0) {
                pts_[v] = best_x;
                return true;
            }
        }
        pts_[v] = x0;
        return opt_.lp_moves && lp_move(v, scale, cap);
    }

    // The scaled Jacobians of the samples around v that move with it (corners at v or next to
    // it along an edge, and the centres), in a fixed order.
    void moving_samples(int v, std::vector<double>& q) const
    {
        q.clear();
        for (int e : incident_[v]) {
            const Hex& h = hexes_[e];
            const int lv = static_cast<int>(std::find(h.begin(), h.end(), v) - h.begin());
            const auto s = samples(hex::corners_of(pts_, h)).q;
            for (int k = 0; k < 8; ++k) {
                const auto& nb = hex::corner_neighbors[k];
                if (k == lv || nb[0] == lv || nb[1] == lv || nb[2] == lv)
                    q.push_back(s[k]);
            }
            q.push_back(s[8]);
        }
    }

    // Local untangling by linear programming (Freitag and Plassmann 2000): the move of v by at
    // most half its move scale along each axis (along two tangent directions for a surface
    // vertex) that maximises the worst of the samples moving with it, those linearised at the
    // current position; tried whole, half and a quarter way, put back on the surface, and kept
    // where the worst of the moving samples rises most without more hexes around v inverted.
    // The samples that do not move with v stay as they are, so the worst around v cannot fall.
    // True if v moved.
    bool lp_move(int v, double scale, double cap)
    {
        const Vec3 x0 = pts_[v];
        std::vector<Vec3> dirs;
        if (role(v) == VertexRole::on_surface) {
            const auto [t1, t2] = tangent_basis(x0);
            dirs = {t1, t2};
        } else {
            dirs = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
        }
        std::vector<double> q0, qp, qm;
        moving_samples(v, q0);
        if (q0.empty())
            return false;
        const double m0 = *std::min_element(q0.begin(), q0.end());
        if (m0 >= opt_.target_quality)
            return false;
        const double radius = 0.5 * scale, h = 1e-4 * scale;
        // Unknowns: along each direction a move forward and one back, in units of the radius,
        // then the gain tau. Rows: tau - sum_i g_ki (y_i+ - y_i-) <= q_k - m0 for each sample,
        // then y <= 1 and tau <= target - m0.
        const size_t nd = dirs.size(), nvar = 2 * nd + 1, ns = q0.size();
        std::vector<std::vector<double>> a(ns, std::vector<double>(nvar, 0.0));
        for (size_t i = 0; i < nd; ++i) {
            pts_[v] = x0 + h * dirs[i];
            moving_samples(v, qp);
            pts_[v] = x0 - h * dirs[i];
            moving_samples(v, qm);
            for (size_t k = 0; k < ns; ++k) {
                const double g = (qp[k] - qm[k]) / (2 * h) * radius;
                a[k][2 * i] = -g;
                a[k][2 * i + 1] = g;
            }
        }
        pts_[v] = x0;
        std::vector<double> b(ns);
        for (size_t k = 0; k < ns; ++k) {
            a[k][nvar - 1] = 1;
            b[k] = q0[k] - m0;
        }
        for (size_t j = 0; j < nvar; ++j) {
            std::vector<double> row(nvar, 0.0);
            row[j] = 1;
            a.push_back(std::move(row));
            b.push_back(j + 1 < nvar ? 1.0 : opt_.target_quality - m0);
        }
        // Maximise tau; a small cost on the move picks the shortest of equal optima.
        std::vector<double> c(nvar, -1e-3);
        c[nvar - 1] = 1;
        const LinearProgramResult lp = maximize_linear(c, a, b);
        if (!lp.optimal || !(lp.x[nvar - 1] > 0))
            return false;
        Vec3 dx = Vec3::Zero();
        for (size_t i = 0; i < nd; ++i)
            dx += (lp.x[2 * i] - lp.x[2 * i + 1]) * radius * dirs[i];
        auto inverted_around = [&]() {
            int n = 0;
            for (int e : incident_[v])
                n += hex_min(e) <= 0;
            return n;
        };
        const int inverted0 = inverted_around();
        double best = m0;
        Vec3 best_x = x0;
        for (double f : {1.0, 0.5, 0.25}) {
            double e1 = 0, w1 = 0;
            if (!trial(v, x0 + f * dx, cap, e1, w1) || inverted_around() > inverted0)
                continue;
            moving_samples(v, qp);
            const double m1 = *std::min_element(qp.begin(), qp.end());
            if (m1 > best + 1e-9) {
                best = m1;
                best_x = pts_[v];
            }
        }
        pts_[v] = best > m0 ? best_x : x0;
        return best > m0;
    }

    HexOptimizationResult run(const ProgressCallback& progress)
    {
        HexOptimizationResult r;
        std::vector<char> active(pts_.size(), 0);
        // One pass over the hexes gives the vertices still to work on, the minimum and the
        // inverted count of the current state.
        double m = 1;
        int inv = 0;
        auto mark_bad = [&]() {
            std::fill(active.begin(), active.end(), 0);
            bool any = false;
            m = 1;
            inv = 0;
            for (int e = 0; e < static_cast<int>(hexes_.size()); ++e) {
                const double q = hex_min(e);
                m = std::min(m, q);
                inv += q <= 0;
                if (q < opt_.target_quality) {
                    any = true;
                    for (int v : hexes_[e])
                        active[v] = 1;
                }
            }
            return any;
        };
        bool any_bad = mark_bad();
        r.min_quality_before = m;
        r.inverted_before = inv;
        // Two energies take turns when one stalls: determinants over the mean edge length cube
        // (escapes inversion without collapsing edges) and the scaled Jacobian itself (finishes
        // what the first leaves tangled). Each move still never lowers the local minimum.
        int stalled = 0;
        std::vector<char> dirty(pts_.size(), 1);
        double best_min = r.min_quality_before;
        int best_inv = r.inverted_before;
        int best_sweep = 0;
        for (r.sweeps = 0; r.sweeps < opt_.max_sweeps; ++r.sweeps) {
            if (!any_bad)
                break;
            int moved = 0;
            std::vector<char> next_dirty(pts_.size(), 0), did_move(pts_.size(), 0);
            // Vertices of one colour share no hex, so they move independently (in parallel, with
            // the same result as one after the other); the colours go in a fixed order.
            for (const std::vector<int>& group : colour_groups_) {
                tbb::parallel_for(size_t(0), group.size(), [&](size_t i) {
                    const int v = group[i];
                    if (active[v] && dirty[v])
                        did_move[v] = improve(v) ? 1 : 0;
                });
            }
            for (int v = 0; v < static_cast<int>(pts_.size()); ++v)
                if (did_move[v]) {
                    ++moved;
                    // The vertex and everything sharing a hex with it may now move again.
                    for (int e : incident_[v])
                        for (int u : hexes_[e])
                            next_dirty[u] = 1;
                }
            dirty.swap(next_dirty);
            r.moves += moved;
            if (moved == 0) {
                if (++stalled >= 2)
                    break;
                scaled_energy_ = !scaled_energy_;
                std::fill(dirty.begin(), dirty.end(), 1); // a new energy: everyone may move
                continue;
            }
            stalled = 0;
            any_bad = mark_bad();
            // Stop when the worst element has not gained for a while (with inverted elements
            // left, when their number has not fallen either, for three times as long: moves
            // that go on shuffling the same tangle gain nothing but time).
            if (m > best_min + 1e-3 || inv < best_inv) {
                best_min = std::max(best_min, m);
                best_inv = std::min(best_inv, inv);
                best_sweep = r.sweeps;
            } else if (r.sweeps - best_sweep >= (inv == 0 ? 1 : 3) * opt_.patience) {
                break;
            }
            if (progress && (r.sweeps % 10) == 9) {
                report(progress, MessageKind::info,
                       "optimisation sweep " + std::to_string(r.sweeps + 1) + ": min scaled Jacobian " +
                           std::to_string(m) + ", " + std::to_string(inv) + " inverted");
            }
        }
        // Polishing: direct search on the worst element around each vertex still below the
        // target, while the minimum keeps rising (with lp_moves, a vertex that direct search
        // cannot move tries its linear program).
        best_min = m;
        best_inv = inv;
        best_sweep = 0;
        for (int sweep = 0; sweep < opt_.max_sweeps && any_bad; ++sweep, ++r.sweeps) {
            std::vector<char> did_move(pts_.size(), 0);
            for (const std::vector<int>& group : colour_groups_)
                tbb::parallel_for(size_t(0), group.size(), [&](size_t i) {
                    const int v = group[i];
                    if (active[v])
                        did_move[v] = polish(v) ? 1 : 0;
                });
            const int moved = static_cast<int>(std::count(did_move.begin(), did_move.end(), 1));
            r.moves += moved;
            if (moved == 0)
                break;
            any_bad = mark_bad();
            // Gaining is raising the minimum or inverting fewer; `patience` sweeps without either
            // end it (on a tangle whose worst element stays just below zero, further sweeps
            // shuffle it for nothing but time).
            if (m > best_min + 1e-3 || inv < best_inv) {
                best_min = std::max(best_min, m);
                best_inv = std::min(best_inv, inv);
                best_sweep = sweep;
            } else if (sweep - best_sweep >= opt_.patience) {
                break;
            }
            if (progress && (sweep % 10) == 9)
                report(progress, MessageKind::info,
                       "polishing sweep " + std::to_string(sweep + 1) + ": min scaled Jacobian " + std::to_string(m) +
                           ", " + std::to_string(inv) + " inverted");
        }
        summarize(r.min_quality_after, r.inverted_after);
        r.target_reached = r.min_quality_after >= opt_.target_quality;
        return r;
    }

private:
    void summarize(double& min_q, int& inverted) const
    {
        min_q = 1;
        inverted = 0;
        for (int e = 0; e < static_cast<int>(hexes_.size()); ++e) {
            const double q = hex_min(e);
            min_q = std::min(min_q, q);
            inverted += q <= 0;
        }
    }

    std::vector<Vec3>& pts_;
    const std::vector<Hex>& hexes_;
    const std::vector<VertexRole>& roles_;
    const SurfaceIndex* surface_;
    HexOptimizationOptions opt_;
    std::vector<std::vector<int>> incident_;
    bool scaled_energy_ = false;
    std::vector<double> start_edge_; // shortest edge at each vertex before optimisation, mm
    std::vector<std::vector<double>> start_length_; // per edge_neighbours_ entry: its length then, mm
    std::vector<std::vector<int>> edge_neighbours_;
    std::vector<std::vector<int>> colour_groups_; // vertex ids per colour, ascending
};

} // namespace

HexOptimizationResult optimize_hexes(std::vector<Vec3>& points, const std::vector<Hex>& hexes,
                                     const std::vector<VertexRole>& roles, const SurfaceIndex* surface,
                                     const HexOptimizationOptions& options, const ProgressCallback& progress)
{
    if (!roles.empty() && roles.size() != points.size())
        throw InvalidInput("hex optimisation: " + std::to_string(roles.size()) + " vertex roles for " +
                           std::to_string(points.size()) + " points");
    if (!surface && std::find(roles.begin(), roles.end(), VertexRole::on_surface) != roles.end())
        throw InvalidInput("hex optimisation: vertices on a surface need the surface");
    if (!(options.min_edge_length >= 0))
        throw InvalidInput("hex optimisation: min_edge_length must be >= 0, got " +
                           std::to_string(options.min_edge_length));
    if (!(options.max_edge_ratio == 0 || options.max_edge_ratio >= 1))
        throw InvalidInput("hex optimisation: max_edge_ratio must be 0 (no limit) or >= 1, got " +
                           std::to_string(options.max_edge_ratio));
    Optimizer o(points, hexes, roles, surface, options);
    return o.run(progress);
}

} // namespace hexmap
