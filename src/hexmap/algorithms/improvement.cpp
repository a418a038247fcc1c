#include "hexmap/algorithms/improvement.h"

#include <algorithm>

#include "hexmap/algorithms/block_topology.h"
#include "hexmap/algorithms/quality.h"
#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

void min_and_inverted(const HexMesh& m, double& min_sj, int& inverted)
{
    min_sj = 1;
    inverted = 0;
    for (const Hex& h : m.elements) {
        const double q = hex_scaled_jacobian(hex::corners_of(m.points, h));
        min_sj = std::min(min_sj, q);
        inverted += q <= 0;
    }
}

} // namespace

ImproveResult improve_mesh(HexMesh& mesh, const SurfaceIndex& surface, const std::vector<char>& surface_nodes,
                           const ImproveOptions& options, const ProgressCallback& progress)
{
    if (!surface_nodes.empty() && surface_nodes.size() != mesh.points.size())
        throw InvalidInput("improvement: " + std::to_string(surface_nodes.size()) + " surface-node flags for " +
                           std::to_string(mesh.points.size()) + " nodes");
    ImproveResult r;
    min_and_inverted(mesh, r.min_sj_input, r.inverted_input);
    const std::vector<Vec3> input = mesh.points;

    std::vector<char> on = surface_nodes;
    if (on.empty()) {
        const HexTopology t = hex_topology(mesh.elements, static_cast<int>(mesh.points.size()));
        on = t.is_exterior;
    }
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
    int inv = 0;
    min_and_inverted(mesh, r.min_sj_before, inv);
    report(progress, MessageKind::info,
           "boundary on the surface: min scaled Jacobian " + std::to_string(r.min_sj_before) + ", " +
               std::to_string(inv) + " inverted");

    HexOptimizationOptions o;
    o.target_quality = options.target_min_sj;
    o.max_sweeps = options.max_sweeps;
    r.optimization = optimize_hexes(mesh.points, mesh.elements, roles, &surface, o, progress);
    min_and_inverted(mesh, r.min_sj_after, r.inverted_after);
    if (r.min_sj_after < r.min_sj_input) {
        mesh.points = input;
        r.kept_input = true;
        min_and_inverted(mesh, r.min_sj_after, r.inverted_after);
    }
    r.goal_reached = r.min_sj_after >= options.target_min_sj;
    std::vector<std::pair<double, int>> bad;
    for (int e = 0; e < static_cast<int>(mesh.elements.size()); ++e) {
        const double q = hex_scaled_jacobian(hex::corners_of(mesh.points, mesh.elements[e]));
        if (q < options.target_min_sj)
            bad.emplace_back(q, e);
    }
    std::sort(bad.begin(), bad.end());
    r.below_goal_count = static_cast<int>(bad.size());
    for (size_t i = 0; i < bad.size() && i < 100; ++i)
        r.below_goal.push_back(bad[i].second);
    return r;
}

} // namespace hexmap
