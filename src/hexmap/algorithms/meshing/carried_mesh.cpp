#include "hexmap/algorithms/meshing/carried_mesh.h"

#include <algorithm>

#include <tbb/parallel_for.h>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/harmonic.h"
#include "hexmap/core/errors.h"

namespace hexmap {

CarriedMesh carry_template_mesh(const BlockStructure& template_blocks, const SurfaceIndex& template_surface,
                                const AffineTransform& registration, const DeformationGraph& field,
                                const SurfaceIndex& target,
                                const CarryOptions& options, const ProgressCallback& progress)
{
    if (options.harmonic_sweeps < 1)
        throw InvalidInput("carrying a mesh: harmonic_sweeps must be >= 1");
    CarriedMesh r;
    report(progress, MessageKind::info, "meshing the template on its own surface");
    r.mesh = mesh_blocks(template_blocks, &template_surface, options.meshing, progress);
    std::vector<Vec3>& x = r.mesh.mesh.points;
    for (Vec3& p : x)
        p = registration.apply(p);
    const std::vector<Vec3> registered = x;
    const std::vector<char>& on = r.mesh.surface_node;
    const size_t nn = x.size();
    std::vector<Vec3> boundary;
    for (size_t i = 0; i < nn; ++i)
        if (on[i])
            boundary.push_back(x[i]);
    field.apply(boundary);
    for (size_t i = 0, k = 0; i < nn; ++i)
        if (on[i])
            x[i] = boundary[k++];
    r.carried = x;

    // The residual, removed at the boundary: the closest point, unless it faces away from the
    // mesh there (the far side of a thin wall); then the hit along the normal, if it faces right.
    const HexTopology topo = hex_topology(r.mesh.mesh.elements, static_cast<int>(nn));
    const std::vector<Vec3> normal = exterior_vertex_normals(x, topo);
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
            disp[i] = x[i] - registered[i];
    const WeightedNeighbours lap = hex_laplacian_neighbours(registered, r.mesh.mesh.elements);
    spread_harmonically(disp, lap.neighbours, lap.weights, on, options.harmonic_sweeps);
    for (size_t i = 0; i < nn; ++i)
        if (!on[i])
            x[i] = registered[i] + disp[i];
    report(progress, MessageKind::info,
           "carried mesh: boundary residual mean " + std::to_string(r.residual.mean) + " mm, max " +
               std::to_string(r.residual.max) + " mm");
    return r;
}

} // namespace hexmap
