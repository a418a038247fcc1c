#include "hexmap/algorithms/carried_mesh.h"

#include <algorithm>
#include <map>

#include <tbb/parallel_for.h>

#include "hexmap/algorithms/harmonic.h"

namespace hexmap {

std::vector<Vec3> boundary_normals(const HexMesh& mesh, const std::vector<char>& surface_node)
{
    std::map<std::array<int, 4>, std::pair<int, std::array<int, 4>>> faces; // sorted key -> uses, oriented face
    for (const Hex& h : mesh.elements)
        for (const auto& f : hex::faces) {
            const std::array<int, 4> face{h[f[0]], h[f[1]], h[f[2]], h[f[3]]};
            std::array<int, 4> key = face;
            std::sort(key.begin(), key.end());
            auto& e = faces[key];
            ++e.first;
            e.second = face;
        }
    std::vector<Vec3> n(mesh.points.size(), Vec3::Zero());
    for (const auto& [key, e] : faces) {
        if (e.first != 1)
            continue;
        const auto& f = e.second;
        const Vec3 a = mesh.points[f[2]] - mesh.points[f[0]], b = mesh.points[f[3]] - mesh.points[f[1]];
        const Vec3 fn = 0.5 * a.cross(b); // area vector of the quad, outward (faces are CCW from outside)
        for (int v : f)
            n[static_cast<size_t>(v)] += fn;
    }
    for (size_t i = 0; i < n.size(); ++i) {
        const double l = n[i].norm();
        n[i] = (i < surface_node.size() && surface_node[i] && l > 0) ? Vec3(n[i] / l) : Vec3::Zero();
    }
    return n;
}

CarriedMesh carry_template_mesh(const BlockStructure& template_blocks, const SurfaceIndex& template_surface,
                                const AffineTransform& registration, const DeformationGraph& field,
                                const SurfaceIndex& target,
                                const CarryOptions& options, const ProgressCallback& progress)
{
    CarriedMesh r;
    report(progress, MessageKind::info, "meshing the template on its own surface");
    r.mesh = mesh_blocks(template_blocks, &template_surface, options.meshing, progress);
    std::vector<Vec3>& x = r.mesh.mesh.points;
    for (Vec3& p : x)
        p = registration.apply(p);
    field.apply(x);
    r.carried = x;
    const std::vector<char>& on = r.mesh.surface_node;

    // The residual, removed at the boundary: the closest point, unless it faces away from the
    // mesh there (the far side of a thin wall); then the hit along the normal, if it faces right.
    const std::vector<Vec3> normal = boundary_normals(r.mesh.mesh, on);
    const size_t nn = x.size();
    std::vector<double> dist(nn, 0.0);
    std::vector<char> far_side(nn, 0);
    tbb::parallel_for(size_t(0), nn, [&](size_t i) {
        if (!on[i])
            return;
        const ClosestPoint cp = target.closest_point(x[i]);
        Vec3 to = cp.point;
        if (normal[i].squaredNorm() > 0 && target.triangle_unit_normal(cp.triangle).dot(normal[i]) < 0) {
            const double reach = 3 * cp.distance + 0.01 * target.diagonal();
            if (auto hit = target.nearest_line_hit(x[i], normal[i], reach);
                hit && target.triangle_unit_normal(hit->triangle).dot(normal[i]) > 0) {
                to = hit->point;
                far_side[i] = 1;
            }
        }
        dist[i] = (to - x[i]).norm();
        x[i] = to;
    });
    std::vector<double> d;
    for (size_t i = 0; i < nn; ++i)
        if (on[i]) {
            d.push_back(dist[i]);
            r.far_side_hits += far_side[i];
        }
    r.residual = distance_stats(std::move(d));

    std::vector<Vec3> disp(nn, Vec3::Zero());
    for (size_t i = 0; i < nn; ++i)
        if (on[i])
            disp[i] = x[i] - r.carried[i];
    const WeightedNeighbours lap = hex_laplacian_neighbours(r.carried, r.mesh.mesh.elements);
    spread_harmonically(disp, lap.neighbours, lap.weights, on, options.harmonic_sweeps);
    for (size_t i = 0; i < nn; ++i)
        if (!on[i])
            x[i] = r.carried[i] + disp[i];
    report(progress, MessageKind::info,
           "carried mesh: boundary residual mean " + std::to_string(r.residual.mean) + " mm, max " +
               std::to_string(r.residual.max) + " mm");
    return r;
}

} // namespace hexmap
