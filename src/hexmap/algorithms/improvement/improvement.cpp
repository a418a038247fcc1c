#include "hexmap/algorithms/improvement/improvement.h"

#include <algorithm>
#include <array>
#include <limits>

#include <tbb/parallel_for.h>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/enclose.h"
#include "hexmap/algorithms/morph/harmonic.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/improvement/untangle.h"
#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

void min_and_inverted(const std::vector<Vec3>& points, const std::vector<Hex>& elements, double& min_sj, int& inverted)
{
    min_sj = 1;
    inverted = 0;
    for (const Hex& h : elements) {
        const double q = hex_scaled_jacobian(hex::corners_of(points, h));
        min_sj = std::min(min_sj, q);
        inverted += q <= 0;
    }
}

void min_and_inverted(const HexMesh& m, double& min_sj, int& inverted)
{
    min_and_inverted(m.points, m.elements, min_sj, inverted);
}

double worst_around(const HexMesh& m, const std::vector<int>& elements)
{
    double w = 1;
    for (int e : elements)
        w = std::min(w, hex_scaled_jacobian(hex::corners_of(m.points, m.elements[e])));
    return w;
}

int inverted_around(const HexMesh& m, const std::vector<int>& elements)
{
    int n = 0;
    for (int e : elements)
        n += hex_scaled_jacobian(hex::corners_of(m.points, m.elements[e])) <= 0;
    return n;
}

double largest_edge_ratio_around(const HexMesh& m, const std::vector<int>& elements)
{
    double w = 1;
    for (int e : elements)
        w = std::max(w, hex_edge_ratio(hex::corners_of(m.points, m.elements[e])));
    return w;
}

/// Largest edge ratio of the whole mesh (at least 1).
double largest_edge_ratio(const HexMesh& m)
{
    double w = 1;
    for (const Hex& h : m.elements)
        w = std::max(w, hex_edge_ratio(hex::corners_of(m.points, h)));
    return w;
}

/// One pass of gap closing (see ImproveOptions::gap_distance); returns the nodes moved.
std::vector<int> close_gaps(HexMesh& m, const HexTopology& topo, const std::vector<int>& boundary,
                            const std::vector<std::vector<int>>& incident, const SurfaceIndex& surface, double gap,
                            double min_sj, double max_edge_ratio)
{
    const SurfaceIndex mesh_boundary(exterior_surface(m.points, topo));
    const std::vector<Vec3>& sp = surface.surface().points;
    std::vector<double> dist(sp.size());
    tbb::parallel_for(size_t(0), sp.size(), [&](size_t i) { dist[i] = mesh_boundary.closest_point(sp[i]).distance; });
    std::vector<std::pair<double, int>> far;
    for (size_t i = 0; i < sp.size(); ++i)
        if (dist[i] > gap)
            far.emplace_back(-dist[i], static_cast<int>(i));
    std::vector<int> moved_nodes;
    if (far.empty())
        return moved_nodes;
    std::sort(far.begin(), far.end()); // farthest first
    std::vector<Vec3> bp;
    for (int i : boundary)
        bp.push_back(m.points[i]);
    const PointIndex nearest(bp);
    std::vector<char> moved(boundary.size(), 0);
    for (const auto& [negd, i] : far) {
        // The nearest boundary nodes, up to four, until one can go there.
        auto near = nearest.within(sp[i], -3.0 * negd);
        if (near.size() > 4)
            near.resize(4);
        for (const auto& [kk, d2] : near) {
            const auto k = static_cast<size_t>(kk);
            if (moved[k])
                break; // that part of the boundary has just been moved
            const int node = boundary[k];
            const Vec3 x0 = m.points[node];
            // All the way onto the vertex, or else as far towards it (on the surface) as the
            // elements allow; a point of the surface no nearer the vertex (across a thin part,
            // or sideways) is no step towards it.
            bool done = false;
            const double d0 = (x0 - sp[i]).norm();
            // Nor may the move squeeze an element's edge: a node pulled next to its neighbour
            // leaves an element that is nearly collapsed, whatever its scaled Jacobian.
            const double ratio_limit = std::max(max_edge_ratio, largest_edge_ratio_around(m, incident[node]));
            for (const double t : {1.0, 0.75, 0.5, 0.25}) {
                m.points[node] = t == 1.0 ? sp[i] : surface.closest_point(x0 + t * (sp[i] - x0)).point;
                if ((m.points[node] - sp[i]).norm() < d0 && worst_around(m, incident[node]) >= min_sj &&
                    largest_edge_ratio_around(m, incident[node]) <= ratio_limit) {
                    done = true;
                    break;
                }
            }
            if (done) {
                moved[k] = 1;
                moved_nodes.push_back(node);
                break;
            }
            m.points[node] = x0;
        }
    }
    return moved_nodes;
}

/// Sets r.goal_reached, below_goal_count and below_goal (the worst 100, worst first) for `mesh`.
void list_below_goal(const HexMesh& mesh, double target, ImproveResult& r)
{
    r.goal_reached = r.min_sj_after >= target;
    std::vector<std::pair<double, int>> bad;
    for (int e = 0; e < static_cast<int>(mesh.elements.size()); ++e) {
        const double q = hex_scaled_jacobian(hex::corners_of(mesh.points, mesh.elements[e]));
        if (q < target)
            bad.emplace_back(q, e);
    }
    std::sort(bad.begin(), bad.end());
    r.below_goal_count = static_cast<int>(bad.size());
    r.below_goal.clear();
    for (size_t i = 0; i < bad.size() && i < 100; ++i)
        r.below_goal.push_back(bad[i].second);
}

/// Shortest edge at node v (mm), to its edge neighbours `neighbours`.
double shortest_edge_at(const HexMesh& m, const std::vector<int>& neighbours, int v)
{
    double w = std::numeric_limits<double>::infinity();
    for (int u : neighbours)
        w = std::min(w, (m.points[u] - m.points[v]).norm());
    return w;
}

/// Median edge of the mesh (mm), each edge once; 0 for an empty mesh.
double median_edge(const HexMesh& m)
{
    std::vector<std::pair<int, int>> keys;
    keys.reserve(12 * m.elements.size());
    for (const Hex& h : m.elements)
        for (const auto& ed : hex::edges)
            keys.emplace_back(std::min(h[ed[0]], h[ed[1]]), std::max(h[ed[0]], h[ed[1]]));
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    if (keys.empty())
        return 0;
    std::vector<double> l(keys.size());
    for (size_t i = 0; i < keys.size(); ++i)
        l[i] = (m.points[keys[i].first] - m.points[keys[i].second]).norm();
    // As the verdict's median (quality.h): the middle one, or the mean of the two middle ones.
    std::sort(l.begin(), l.end());
    const size_t n = l.size();
    return n % 2 == 1 ? l[n / 2] : 0.5 * (l[n / 2 - 1] + l[n / 2]);
}

/// The quality optimiser's options as improvement uses them: its goal, budget, edge ratio limit
/// and edge floor (ImproveOptions::min_edge_fraction of `mesh`'s median edge, as it is now).
HexOptimizationOptions optimiser_options(const ImproveOptions& options, const HexMesh& mesh)
{
    HexOptimizationOptions o;
    o.max_edge_ratio = options.max_edge_ratio;
    o.min_edge_length = options.min_edge_fraction * median_edge(mesh);
    o.target_quality = options.target_min_sj;
    o.max_sweeps = options.max_sweeps;
    return o;
}

/// Relief of nearly collapsed elements (see ImproveOptions::max_edge_ratio and
/// min_edge_fraction): for each element whose edge ratio is above `limit` (0: none is), or
/// whose shortest edge is below `short_edge` mm (0: none is), the ends of its shortest edge try
/// the mean of their edge neighbours (a surface node of its surface neighbours, put back on the
/// surface), whole, half and a quarter of the way; a move is kept when the largest edge ratio
/// around the node falls, or the shortest edge around it grows without that ratio rising above
/// `limit` (or above what it was), and the worst scaled Jacobian around it stays at least
/// `floor` (or where it was, if lower). Returns the moves kept.
int relieve_collapsed(HexMesh& m, const std::vector<char>& on, const std::vector<std::vector<int>>& incident,
                      const SurfaceIndex& surface, double limit, double floor, int passes, double short_edge)
{
    const std::vector<std::vector<int>> neighbours =
        hex_edge_neighbours(m.elements, static_cast<int>(m.points.size()));
    int kept = 0;
    for (int pass = 0; pass < passes; ++pass) {
        int moved = 0;
        for (int e = 0; e < static_cast<int>(m.elements.size()); ++e) {
            const Hex& h = m.elements[e];
            std::array<int, 2> shortest{h[0], h[1]};
            double best = std::numeric_limits<double>::infinity();
            for (const auto& ed : hex::edges)
                if (const double l = (m.points[h[ed[0]]] - m.points[h[ed[1]]]).norm(); l < best) {
                    best = l;
                    shortest = {h[ed[0]], h[ed[1]]};
                }
            const bool too_short = best < short_edge;
            const bool too_stretched = limit > 0 && hex_edge_ratio(hex::corners_of(m.points, h)) > limit;
            if (!too_short && !too_stretched)
                continue;
            for (const int v : shortest) {
                Vec3 mean = Vec3::Zero();
                int count = 0;
                for (int u : neighbours[v])
                    if (!on[v] || on[u]) {
                        mean += m.points[u];
                        ++count;
                    }
                if (count == 0)
                    continue;
                mean /= count;
                const Vec3 x0 = m.points[v];
                const double ratio0 = largest_edge_ratio_around(m, incident[v]);
                const int other = v == shortest[0] ? shortest[1] : shortest[0];
                const auto edge = [&] { return (m.points[v] - m.points[other]).norm(); };
                const double edge0 = edge(), short_at0 = shortest_edge_at(m, neighbours[v], v);
                const double local = worst_around(m, incident[v]);
                const int inverted0 = inverted_around(m, incident[v]);
                // Not below the floor, nor below where the node's elements are; and a node whose
                // elements are all valid keeps them valid.
                double sj_floor = std::min(floor, local);
                if (local > 0)
                    sj_floor = std::max(sj_floor, std::min(local, 1e-3));
                // Towards the neighbours' mean; for an edge too short, also straight away from
                // its other end, to 2, 1.5 and 1.1 times the shortest allowed.
                std::vector<Vec3> tries;
                for (const double f : {1.0, 0.5, 0.25})
                    tries.push_back(x0 + f * (mean - x0));
                if (too_short && best > 0)
                    for (const double f : {2.0, 1.5, 1.1})
                        tries.push_back(m.points[other] + (f * short_edge / best) * (x0 - m.points[other]));
                bool done = false;
                for (const Vec3& x : tries) {
                    m.points[v] = on[v] ? surface.closest_point(x).point : x;
                    // A stretched element: the ratio around the node falls. A short edge: it
                    // grows, no edge at the node gets shorter than the shortest there was, and
                    // the ratio does not rise above the limit (or above what it was).
                    const double ratio = largest_edge_ratio_around(m, incident[v]);
                    const bool eased =
                        (too_stretched && ratio < ratio0) ||
                        (too_short && edge() > edge0 && shortest_edge_at(m, neighbours[v], v) >= short_at0 &&
                         ratio <= std::max(limit, ratio0));
                    if (eased && worst_around(m, incident[v]) >= sj_floor && inverted_around(m, incident[v]) <= inverted0) {
                        done = true;
                        break;
                    }
                }
                if (done) {
                    ++moved;
                    break;
                }
                m.points[v] = x0;
            }
        }
        kept += moved;
        if (moved == 0)
            break;
    }
    return kept;
}

} // namespace

namespace {

/// The interior nodes (not `on`) follow the moves of the surface nodes from `input` as a
/// harmonic field (ImproveOptions::carry_interior); kept when fewer elements are inverted, or as
/// many and the minimum is higher, and then `min_sj` and `inverted` are updated.
void carry_interior(HexMesh& mesh, const std::vector<Vec3>& input, const std::vector<char>& on, double& min_sj,
                    int& inverted, const ProgressCallback& progress)
{
    std::vector<Vec3> d(mesh.points.size(), Vec3::Zero());
    bool moved = false;
    for (size_t i = 0; i < on.size(); ++i)
        if (on[i]) {
            d[i] = mesh.points[i] - input[i];
            moved = moved || d[i] != Vec3::Zero();
        }
    if (!moved)
        return;
    const WeightedNeighbours w = hex_laplacian_neighbours(input, mesh.elements);
    spread_harmonically(d, w.neighbours, w.weights, on);
    std::vector<Vec3> carried = mesh.points;
    for (size_t i = 0; i < on.size(); ++i)
        if (!on[i])
            carried[i] = input[i] + d[i];
    double q = 0;
    int n = 0;
    min_and_inverted(carried, mesh.elements, q, n);
    const bool kept = n < inverted || (n == inverted && q > min_sj);
    report(progress, MessageKind::info,
           "interior carried along with the surface nodes: min scaled Jacobian " + std::to_string(min_sj) + " -> " +
               std::to_string(q) + ", inverted " + std::to_string(inverted) + " -> " + std::to_string(n) +
               (kept ? "" : "; not kept"));
    if (kept) {
        mesh.points = std::move(carried);
        min_sj = q;
        inverted = n;
    }
}

/// One round: boundary onto the surface, coverage relaxation, gap closing, optimisation, gap
/// closing again with a second optimisation; `lp_moves` for the optimiser's polishing.
ImproveResult improve_round(HexMesh& mesh, const SurfaceIndex& surface, const std::vector<char>& surface_nodes,
                            bool lp_moves, const ImproveOptions& options, const ProgressCallback& progress)
{
    if (!surface_nodes.empty() && surface_nodes.size() != mesh.points.size())
        throw InvalidInput("improvement: " + std::to_string(surface_nodes.size()) + " surface-node flags for " +
                           std::to_string(mesh.points.size()) + " nodes");
    ImproveResult r;
    min_and_inverted(mesh, r.min_sj_input, r.inverted_input);
    const std::vector<Vec3> input = mesh.points;

    const HexTopology topo = hex_topology(mesh.elements, static_cast<int>(mesh.points.size()));
    const std::vector<char> on = surface_nodes.empty() ? topo.is_exterior : surface_nodes;
    std::vector<VertexRole> roles(mesh.points.size(), VertexRole::free);
    for (size_t i = 0; i < on.size(); ++i)
        if (on[i]) {
            roles[i] = VertexRole::on_surface;
            if (options.project_boundary)
                mesh.points[i] = surface.closest_point(mesh.points[i]).point;
        }
    // Coverage relaxation (Lloyd steps on the surface), each surface vertex weighted by a third
    // of the area of its triangles.
    const TriangleSurface& surf = surface.surface();
    std::vector<double> weight(surf.points.size(), 0.0);
    for (int f = 0; f < static_cast<int>(surf.triangles.size()); ++f)
        for (int v : surf.triangles[f])
            weight[v] += triangle_normal(surf, f).norm() / 6.0;
    std::vector<int> boundary;
    for (size_t i = 0; i < on.size(); ++i)
        if (on[i])
            boundary.push_back(static_cast<int>(i));
    for (int pass = 0; pass < options.coverage_passes && !boundary.empty(); ++pass) {
        std::vector<Vec3> bp;
        for (int i : boundary)
            bp.push_back(mesh.points[i]);
        const PointIndex nearest(bp);
        std::vector<Vec3> sum(boundary.size(), Vec3::Zero());
        std::vector<double> mass(boundary.size(), 0.0);
        for (size_t v = 0; v < surf.points.size(); ++v) {
            if (weight[v] <= 0)
                continue;
            const int k = nearest.nearest(surf.points[v]);
            sum[k] += weight[v] * surf.points[v];
            mass[k] += weight[v];
        }
        for (size_t k = 0; k < boundary.size(); ++k)
            if (mass[k] > 0) {
                const Vec3 target = sum[k] / mass[k];
                mesh.points[boundary[k]] = surface.closest_point(0.5 * (bp[k] + target)).point;
            }
    }
    std::vector<std::vector<int>> incident(mesh.points.size());
    for (int e = 0; e < static_cast<int>(mesh.elements.size()); ++e)
        for (int v : mesh.elements[e])
            incident[v].push_back(e);
    auto gaps = [&]() {
        std::vector<int> moved;
        if (options.gap_distance > 0 && !boundary.empty())
            for (int pass = 0; pass < options.gap_passes; ++pass) {
                const std::vector<int> n = close_gaps(mesh, topo, boundary, incident, surface, options.gap_distance,
                                                      options.gap_min_sj, options.gap_max_edge_ratio);
                moved.insert(moved.end(), n.begin(), n.end());
                if (n.empty())
                    break;
            }
        r.gap_moves += static_cast<int>(moved.size());
        return moved;
    };
    gaps();
    int inv = 0;
    min_and_inverted(mesh, r.min_sj_before, inv);
    if (options.carry_interior)
        carry_interior(mesh, input, on, r.min_sj_before, inv, progress);
    report(progress, MessageKind::info,
           "boundary put on the surface, spread and gaps closed: min scaled Jacobian " +
               std::to_string(r.min_sj_before) + ", " + std::to_string(inv) + " inverted before optimisation");

    HexOptimizationOptions o = optimiser_options(options, mesh);
    o.lp_moves = lp_moves;
    r.optimization = optimize_hexes(mesh.points, mesh.elements, roles, &surface, o, progress);
    // Optimisation slides boundary nodes off rims again: close the gaps once more and let the
    // optimiser tidy up after that.
    if (const std::vector<int> pinned = gaps(); !pinned.empty()) {
        // The nodes just put on rims and into pits stay there.
        std::vector<VertexRole> roles2 = roles;
        for (int v : pinned)
            roles2[v] = VertexRole::fixed;
        const HexOptimizationResult second = optimize_hexes(mesh.points, mesh.elements, roles2, &surface, o, progress);
        r.optimization.sweeps += second.sweeps;
        r.optimization.moves += second.moves;
        r.optimization.min_quality_after = second.min_quality_after;
        r.optimization.inverted_after = second.inverted_after;
        r.optimization.target_reached = second.target_reached;
    }
    report(progress, MessageKind::info, "gap closing: " + std::to_string(r.gap_moves) + " boundary node move(s)");
    min_and_inverted(mesh, r.min_sj_after, r.inverted_after);
    if (r.min_sj_after < r.min_sj_input) {
        mesh.points = input;
        r.kept_input = true;
        min_and_inverted(mesh, r.min_sj_after, r.inverted_after);
    }
    list_below_goal(mesh, options.target_min_sj, r);
    return r;
}

} // namespace

namespace {

/// Roles for the untangler and the optimiser: the nodes that must stay on the surface
/// (`surface_nodes`, or the boundary's if empty) slide on it, the others are free.
std::vector<VertexRole> surface_roles(const HexMesh& mesh, const std::vector<char>& surface_nodes)
{
    const std::vector<char> on = surface_nodes.empty()
                                     ? hex_topology(mesh.elements, static_cast<int>(mesh.points.size())).is_exterior
                                     : surface_nodes;
    std::vector<VertexRole> roles(mesh.points.size(), VertexRole::free);
    for (size_t i = 0; i < on.size(); ++i)
        if (on[i])
            roles[i] = VertexRole::on_surface;
    return roles;
}

} // namespace

ImproveResult improve_mesh(HexMesh& mesh, const SurfaceIndex& surface, const std::vector<char>& surface_nodes,
                           const ImproveOptions& options, const ProgressCallback& progress)
{
    if (!(options.target_min_sj >= 0 && options.target_min_sj < 1))
        throw InvalidInput("improvement: target_min_sj must be in [0, 1), got " + std::to_string(options.target_min_sj));
    if (options.restarts < 0)
        throw InvalidInput("improvement: restarts must be >= 0, got " + std::to_string(options.restarts));
    if (!(options.restart_below_sj >= 0 && options.restart_below_sj < 1))
        throw InvalidInput("improvement: restart_below_sj must be in [0, 1), got " +
                           std::to_string(options.restart_below_sj));
    if (!(options.max_edge_ratio == 0 || options.max_edge_ratio >= 1))
        throw InvalidInput("improvement: max_edge_ratio must be 0 (off) or >= 1, got " +
                           std::to_string(options.max_edge_ratio));
    if (!(options.relief_sj_fraction > 0 && options.relief_sj_fraction <= 1))
        throw InvalidInput("improvement: relief_sj_fraction must be in (0, 1], got " +
                           std::to_string(options.relief_sj_fraction));
    if (!(options.min_edge_fraction >= 0 && options.min_edge_fraction < 1))
        throw InvalidInput("improvement: min_edge_fraction must be in [0, 1), got " +
                           std::to_string(options.min_edge_fraction));
    if (!(options.gap_max_edge_ratio >= 1))
        throw InvalidInput("improvement: gap_max_edge_ratio must be >= 1, got " +
                           std::to_string(options.gap_max_edge_ratio));
    if (!(options.gap_min_sj > 0 && options.gap_min_sj < 1))
        throw InvalidInput("improvement: gap_min_sj must be in (0, 1), got " + std::to_string(options.gap_min_sj));
    if (!(options.give_up_fraction >= 0 && options.give_up_fraction < 1) || options.give_up_count < 1 ||
        options.release_at_most < 0)
        throw InvalidInput("improvement: give_up_fraction must be in [0, 1), give_up_count >= 1 and "
                           "release_at_most >= 0");
    const std::vector<Vec3> given = mesh.points;
    ImproveResult r = improve_round(mesh, surface, surface_nodes, false, options, progress);
    r.gave_up = options.give_up_fraction > 0 && r.inverted_after >= options.give_up_count &&
                r.inverted_after >= options.give_up_fraction * static_cast<double>(mesh.elements.size());
    if (r.gave_up)
        report(progress, MessageKind::warning,
               "improvement: " + std::to_string(r.inverted_after) + " of " + std::to_string(mesh.elements.size()) +
                   " elements still inverted after the first round; further rounds would not make the mesh valid");
    // Each round starts by putting the boundary back on the surface and spreading it, which
    // can undo some of what the round before reached: the best round is kept (fewest inverted
    // elements, then the highest minimum).
    std::vector<Vec3> best = mesh.points;
    ImproveResult best_r = r;
    auto short_of_goal = [&](const ImproveResult& x) {
        return x.inverted_after > 0 || x.min_sj_after < options.restart_below_sj;
    };
    auto better = [](const ImproveResult& x, const ImproveResult& than) {
        return x.inverted_after < than.inverted_after ||
               (x.inverted_after == than.inverted_after && x.min_sj_after > than.min_sj_after);
    };
    auto add_round = [&r](const ImproveResult& x) {
        r.gap_moves += x.gap_moves;
        r.optimization.sweeps += x.optimization.sweeps;
        r.optimization.moves += x.optimization.moves;
        ++r.rounds;
    };
    for (int k = 0; !r.gave_up && k < options.restarts && short_of_goal(best_r); ++k) {
        report(progress, MessageKind::info,
               "improvement: " +
                   (best_r.inverted_after > 0
                        ? std::to_string(best_r.inverted_after) + " element(s) still inverted"
                        : "min scaled Jacobian " + std::to_string(best_r.min_sj_after) + " still below " +
                              std::to_string(options.restart_below_sj)) +
                   "; round " + std::to_string(k + 2));
        const ImproveResult again = improve_round(mesh, surface, surface_nodes, false, options, progress);
        add_round(again);
        if (better(again, best_r)) {
            best = mesh.points;
            best_r = again;
        } else {
            // The next round would start from the same best mesh and, being deterministic,
            // repeat this one: stop.
            mesh.points = best;
            report(progress, MessageKind::info,
                   "improvement: round " + std::to_string(k + 2) + " gained nothing; no further rounds");
            break;
        }
    }
    // Per-vertex moves lock where every move of a vertex would invert a neighbour: then the
    // vertices around the inverted elements move together (untangle.h), and the optimiser
    // raises the minimum from there; kept only if better.
    if (!r.gave_up && options.global_untangling && best_r.inverted_after > 0) {
        mesh.points = best;
        std::vector<VertexRole> roles = surface_roles(mesh, surface_nodes);
        const HexOptimizationOptions o = optimiser_options(options, mesh);
        // Untangling and polishing take turns while they gain.
        for (int pass = 0; pass < 8 && best_r.inverted_after > 0; ++pass) {
            const UntangleResult u = untangle_hexes(mesh.points, mesh.elements, roles, &surface, {}, progress);
            if (pass == 0)
                r.untangling = u;
            r.untangling.inverted_after = u.inverted_after;
            r.untangling.min_sj_after = u.min_sj_after;
            r.untangling.outer_iterations += pass == 0 ? 0 : u.outer_iterations;
            ++r.untangling_runs;
            const HexOptimizationResult polished =
                optimize_hexes(mesh.points, mesh.elements, roles, &surface, o, progress);
            ImproveResult x = best_r;
            min_and_inverted(mesh, x.min_sj_after, x.inverted_after);
            x.optimization = polished;
            x.goal_reached = x.min_sj_after >= options.target_min_sj;
            report(progress, MessageKind::info,
                   "global untangling: " + std::to_string(best_r.inverted_after) + " -> " +
                       std::to_string(x.inverted_after) + " inverted element(s)" + (better(x, best_r) ? "" : "; not kept"));
            if (!better(x, best_r)) {
                mesh.points = best;
                break;
            }
            list_below_goal(mesh, options.target_min_sj, x);
            best = mesh.points;
            best_r = x;
            r.untangling_kept = true;
        }
    }
    // Corners whose four nodes lie on the surface, folded over a rim or a thin part, do not
    // open by sliding on the surface: the surface nodes of the elements still inverted may
    // leave it; kept only if better.
    if (!r.gave_up && options.release_at_most > 0 && best_r.inverted_after > 0 &&
        best_r.inverted_after <= options.release_at_most) {
        mesh.points = best;
        std::vector<VertexRole> roles = surface_roles(mesh, surface_nodes);
        std::vector<int> released;
        for (const Hex& h : mesh.elements)
            if (hex_scaled_jacobian(hex::corners_of(mesh.points, h)) <= 0)
                for (int v : h)
                    if (roles[v] == VertexRole::on_surface) {
                        roles[v] = VertexRole::free;
                        released.push_back(v);
                    }
        const HexOptimizationOptions o = optimiser_options(options, mesh);
        UntangleOptions uo;
        uo.max_outer = 40;
        untangle_hexes(mesh.points, mesh.elements, roles, &surface, uo, progress);
        const HexOptimizationResult polished = optimize_hexes(mesh.points, mesh.elements, roles, &surface, o, progress);
        // Back onto the surface, or as far towards it as keeps the elements around at a scaled
        // Jacobian of 0.4 times the goal (or where they are, if below it): most released nodes
        // were not stuck, and a node on the surface is worth some quality.
        {
            std::vector<std::vector<int>> incident(mesh.points.size());
            for (int e = 0; e < static_cast<int>(mesh.elements.size()); ++e)
                for (int v : mesh.elements[e])
                    incident[v].push_back(e);
            const auto worst_around = [&](int v) {
                double w = std::numeric_limits<double>::infinity();
                for (int e : incident[v])
                    w = std::min(w, hex_scaled_jacobian(hex::corners_of(mesh.points, mesh.elements[e])));
                return w;
            };
            for (int pass = 0; pass < 3; ++pass)
                for (int v : released) {
                    const Vec3 p = mesh.points[v];
                    const Vec3 on_surface = surface.closest_point(p).point;
                    if ((on_surface - p).norm() < 1e-12)
                        continue;
                    const double floor = std::min(worst_around(v), 0.4 * options.target_min_sj);
                    for (double t : {1.0, 0.75, 0.5, 0.25}) {
                        mesh.points[v] = t == 1.0 ? on_surface : Vec3(p + t * (on_surface - p));
                        const double w = worst_around(v);
                        if (w > 0 && w >= floor)
                            break;
                        mesh.points[v] = p;
                    }
                }
        }
        ImproveResult x = best_r;
        min_and_inverted(mesh, x.min_sj_after, x.inverted_after);
        x.optimization = polished;
        x.goal_reached = x.min_sj_after >= options.target_min_sj;
        double off = 0;
        for (int v : released)
            off = std::max(off, surface.closest_point(mesh.points[v]).distance);
        report(progress, MessageKind::info,
               "released " + std::to_string(released.size()) + " surface node(s) of the inverted elements: " +
                   std::to_string(best_r.inverted_after) + " -> " + std::to_string(x.inverted_after) +
                   " inverted, the farthest " + std::to_string(off) + " mm off the surface" +
                   (better(x, best_r) ? "" : "; not kept"));
        if (better(x, best_r)) {
            list_below_goal(mesh, options.target_min_sj, x);
            best = mesh.points;
            best_r = x;
            r.untangling_kept = true;
            r.released_nodes = static_cast<int>(released.size());
            r.released_off_surface = off;
        } else {
            mesh.points = best;
        }
    }
    if (!r.gave_up && options.lp_round && best_r.inverted_after > 0) {
        report(progress, MessageKind::info,
               "improvement: " + std::to_string(best_r.inverted_after) +
                   " element(s) still inverted; a last round with linear-programming moves");
        mesh.points = best;
        const ImproveResult again = improve_round(mesh, surface, surface_nodes, true, options, progress);
        add_round(again);
        if (better(again, best_r)) {
            best = mesh.points;
            best_r = again;
            r.lp_round_kept = true;
        }
    }
    if (r.rounds > 1 || r.untangling_kept) {
        mesh.points = best;
        r.min_sj_after = best_r.min_sj_after;
        r.inverted_after = best_r.inverted_after;
        r.goal_reached = best_r.goal_reached;
        r.kept_input = r.kept_input && best_r.kept_input;
        r.optimization.min_quality_after = best_r.optimization.min_quality_after;
        r.optimization.inverted_after = best_r.optimization.inverted_after;
        r.optimization.target_reached = best_r.optimization.target_reached;
        r.below_goal_count = best_r.below_goal_count;
        r.below_goal = best_r.below_goal;
    }
    const std::vector<char> on = surface_nodes.empty()
                                     ? hex_topology(mesh.elements, static_cast<int>(mesh.points.size())).is_exterior
                                     : surface_nodes;
    std::vector<std::vector<int>> incident(mesh.points.size());
    for (int e = 0; e < static_cast<int>(mesh.elements.size()); ++e)
        for (int v : mesh.elements[e])
            incident[v].push_back(e);
    const double short_edge = options.min_edge_fraction > 0 ? options.min_edge_fraction * median_edge(mesh) : 0.0;
    if (options.max_edge_ratio > 0 || short_edge > 0) {
        // Quality may not fall below `relief_sj_fraction` of the goal, nor below the input's
        // minimum, nor below the mesh's minimum where that is lower.
        double min_sj = 0;
        int inverted = 0;
        min_and_inverted(mesh, min_sj, inverted);
        r.collapse_relief_moves = relieve_collapsed(
            mesh, on, incident, surface, options.max_edge_ratio,
            std::min(min_sj, std::max(options.relief_sj_fraction * options.target_min_sj, r.min_sj_input)), 10,
            short_edge);
        if (r.collapse_relief_moves > 0) {
            min_and_inverted(mesh, r.min_sj_after, r.inverted_after);
            list_below_goal(mesh, options.target_min_sj, r);
            r.kept_input = false;
            report(progress, MessageKind::info,
                   "nearly collapsed elements: " + std::to_string(r.collapse_relief_moves) + " node move(s)");
        }
    }
    // A valid mesh still below the goal: the vertices around its poorest elements minimise the
    // untangler's energy together, nearly a barrier (folding costs very much), so the worst
    // elements open where per-vertex moves stopped; then the optimiser polishes. Kept only if
    // better.
    if (!r.gave_up && options.global_smoothing && r.inverted_after == 0) {
        std::vector<Vec3> kept = mesh.points;
        ImproveResult kept_r = r;
        double best_ratio = largest_edge_ratio(mesh);
        std::vector<VertexRole> roles = surface_roles(mesh, surface_nodes);
        const HexOptimizationOptions o = optimiser_options(options, mesh);
        UntangleOptions uo;
        uo.rings = 2;
        uo.max_outer = 1;
        uo.barrier_when_valid = true;
        uo.power = 4;
        if (options.max_edge_ratio > 0) {
            uo.seed_above_edge_ratio = options.max_edge_ratio;
            uo.own_shape_max_edge_ratio = std::max(1.0, 0.5 * options.max_edge_ratio);
        }
        // Pass 0: the optimiser alone, with the nodes that gap closing held free to slide again
        // (often all it takes); then up to 3 passes of the energy and the optimiser.
        for (int pass = 0; pass < 4; ++pass) {
            // Within 2% of the goal (where the optimiser stops) is reached.
            if (kept_r.min_sj_after >= 0.98 * options.target_min_sj &&
                (options.max_edge_ratio == 0 || best_ratio <= options.max_edge_ratio))
                break;
            // The elements within 0.2 of the worst (and below the goal) seed the region: on a
            // mesh with many poor elements, the region stays around the worst.
            if (pass > 0) {
                uo.seed_below_sj = std::min(0.98 * options.target_min_sj, kept_r.min_sj_after + 0.2);
                uo.own_shape_above_sj = std::min(1.0, std::max(options.target_min_sj, uo.seed_below_sj + 0.01));
                if (untangle_hexes(mesh.points, mesh.elements, roles, &surface, uo, progress).region_elements == 0)
                    break;
            }
            const HexOptimizationResult polished =
                optimize_hexes(mesh.points, mesh.elements, roles, &surface, o, progress);
            ImproveResult x = kept_r;
            min_and_inverted(mesh, x.min_sj_after, x.inverted_after);
            if ((options.max_edge_ratio > 0 || short_edge > 0) && x.inverted_after == 0)
                x.collapse_relief_moves += relieve_collapsed(mesh, on, incident, surface, options.max_edge_ratio,
                                                             std::min(x.min_sj_after, options.target_min_sj), 10,
                                                             short_edge);
            min_and_inverted(mesh, x.min_sj_after, x.inverted_after);
            x.optimization = polished;
            x.goal_reached = x.min_sj_after >= options.target_min_sj;
            r.optimization.sweeps += polished.sweeps;
            r.optimization.moves += polished.moves;
            const double ratio = largest_edge_ratio(mesh);
            // Kept when nothing inverts, the minimum does not fall, the largest edge ratio does
            // not rise above its limit (or above what it was, if more), and one of them gains.
            const bool ratio_ok = options.max_edge_ratio == 0 || ratio <= std::max(best_ratio, options.max_edge_ratio);
            const bool gained = x.inverted_after == 0 && x.min_sj_after >= kept_r.min_sj_after && ratio_ok &&
                                (x.min_sj_after > kept_r.min_sj_after + 1e-3 || ratio < 0.95 * best_ratio);
            report(progress, MessageKind::info,
                   std::string(pass == 0 ? "optimiser with every surface node sliding" : "global smoothing") +
                       ": min scaled Jacobian " + std::to_string(kept_r.min_sj_after) + " -> " +
                       std::to_string(x.min_sj_after) + ", largest edge ratio " + std::to_string(best_ratio) +
                       " -> " + std::to_string(ratio) + (gained ? "" : "; not kept"));
            if (!gained) {
                mesh.points = kept;
                if (pass == 0)
                    continue;
                break;
            }
            list_below_goal(mesh, options.target_min_sj, x);
            kept = mesh.points;
            kept_r = x;
            best_ratio = ratio;
            r.smoothing_kept = true;
        }
        mesh.points = kept;
        if (r.smoothing_kept) {
            r.optimization.min_quality_after = kept_r.optimization.min_quality_after;
            r.optimization.inverted_after = kept_r.optimization.inverted_after;
            r.optimization.target_reached = kept_r.optimization.target_reached;
            r.min_sj_after = kept_r.min_sj_after;
            r.goal_reached = kept_r.goal_reached;
            r.collapse_relief_moves = kept_r.collapse_relief_moves;
            r.below_goal_count = kept_r.below_goal_count;
            r.below_goal = kept_r.below_goal;
            r.kept_input = false;
        }
    }
    std::vector<double> slide;
    for (size_t i = 0; i < on.size(); ++i)
        if (on[i])
            slide.push_back((mesh.points[i] - given[i]).norm());
    r.boundary_slide = distance_stats(std::move(slide));
    return r;
}

} // namespace hexmap
