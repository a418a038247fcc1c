#include "hexmap/algorithms/morph/displacement.h"

#include <algorithm>

#include "hexmap/core/errors.h"

namespace hexmap {

DisplacementResult map_to_surface(std::vector<Vec3>& points, const HexTopology& topology, const SurfaceIndex& surface,
                                  const DisplacementOptions& options, const ProgressCallback& progress)
{
    if (options.steps < 1)
        throw InvalidInput("displacement mapping needs at least one step, got " + std::to_string(options.steps));
    DisplacementResult r;
    r.vertices = static_cast<int>(topology.exterior_vertices.size());
    const std::vector<Vec3> start = points;
    const double slack = 0.01 * surface.diagonal();
    const int n = options.steps;
    for (int i = 1; i <= n; ++i) {
        const std::vector<Vec3> normals = exterior_vertex_normals(points, topology);
        const double w = static_cast<double>(i) / n;
        int hits = 0;
        for (int v : topology.exterior_vertices) {
            const Vec3 x = points[v];
            const ClosestPoint cp = surface.closest_point(x);
            Vec3 y = cp.point;
            if (normals[v].squaredNorm() > 0) {
                // Only surface that faces the way the vertex's own normal does: the far wall of
                // a notch or of a plate thinner than the blocks faces the other way, and a vertex
                // put there turns its block faces inside out against the bone.
                const double limit = options.max_hit_ratio * cp.distance + slack;
                if (auto hit = surface.nearest_line_hit(x, normals[v], limit, options.facing)) {
                    y = hit->point;
                    ++hits;
                } else if (options.facing && surface.triangle_unit_normal(cp.triangle).dot(normals[v]) <= 0) {
                    if (auto facing = surface.closest_point_facing(x, normals[v]))
                        y = facing->point;
                }
            }
            points[v] = i == n ? y : Vec3(x + w * (y - x));
        }
        if (i == n) {
            r.along_normal = hits;
            r.closest_point = r.vertices - hits;
        }
        report(progress, MessageKind::info, "displacement step " + std::to_string(i) + "/" + std::to_string(n));
    }
    for (int v : topology.exterior_vertices) {
        r.max_distance = std::max(r.max_distance, surface.closest_point(points[v]).distance);
        r.max_move = std::max(r.max_move, (points[v] - start[v]).norm());
    }
    return r;
}

} // namespace hexmap
