#include "hexmap/algorithms/morph/enclose.h"

#include <algorithm>

namespace hexmap {

TriangleSurface exterior_surface(const std::vector<Vec3>& points, const HexTopology& topology,
                                 std::vector<int>* face_of_triangle)
{
    TriangleSurface s;
    s.points = points;
    if (face_of_triangle)
        face_of_triangle->clear();
    for (int f = 0; f < static_cast<int>(topology.exterior_faces.size()); ++f) {
        const auto& v = topology.exterior_faces[f].v;
        const int c = static_cast<int>(s.points.size());
        s.points.push_back(0.25 * (points[v[0]] + points[v[1]] + points[v[2]] + points[v[3]]));
        for (int k = 0; k < 4; ++k) {
            s.triangles.push_back({v[k], v[(k + 1) % 4], c});
            if (face_of_triangle)
                face_of_triangle->push_back(f);
        }
    }
    return s;
}

EncloseResult enclose_surface(std::vector<Vec3>& points, const std::vector<Hex>& blocks, const HexTopology& topology,
                              const SurfaceIndex& target, const EncloseOptions& options,
                              const ProgressCallback& progress)
{
    (void)blocks;
    EncloseResult r;
    const auto& tp = target.surface().points;
    std::vector<Vec3> samples;
    const size_t stride = std::max<size_t>(1, tp.size() / std::max(1, options.max_samples));
    for (size_t i = 0; i < tp.size(); i += stride)
        samples.push_back(tp[i]);
    const double margin = options.margin * target.diagonal();
    const std::vector<Vec3> start = points;
    const int nf = static_cast<int>(topology.exterior_faces.size());

    for (r.iterations = 0; r.iterations <= options.max_iterations; ++r.iterations) {
        std::vector<int> face_of_tri;
        const TriangleSurface boundary = exterior_surface(points, topology, &face_of_tri);
        const SurfaceIndex bidx(boundary);
        const std::vector<Vec3> vn = exterior_vertex_normals(points, topology);
        std::vector<double> demand(nf, 0.0);
        int inside = 0;
        for (const Vec3& y : samples) {
            if (bidx.inside(y)) {
                ++inside;
                continue;
            }
            const ClosestPoint cp = bidx.closest_point(y);
            const int f = face_of_tri[cp.triangle];
            demand[f] = std::max(demand[f], cp.distance + margin);
        }
        const double frac = samples.empty() ? 1.0 : static_cast<double>(inside) / static_cast<double>(samples.size());
        if (r.iterations == 0)
            r.inside_before = frac;
        r.inside_after = frac;

        // Per vertex: the largest demand of its faces, corrected for the angle between the
        // vertex normal and the face normal; exterior vertices inside the target go out too.
        std::vector<double> push(points.size(), 0.0);
        for (int f = 0; f < nf; ++f) {
            if (demand[f] <= 0)
                continue;
            const auto& v = topology.exterior_faces[f].v;
            Vec3 fn = (points[v[2]] - points[v[0]]).cross(points[v[3]] - points[v[1]]);
            if (fn.norm() > 0)
                fn.normalize();
            for (int x : v) {
                const double c = std::max(0.3, vn[x].dot(fn));
                push[x] = std::max(push[x], demand[f] / c);
            }
        }
        for (int x : topology.exterior_vertices) {
            if (target.inside(points[x])) {
                const ClosestPoint cp = target.closest_point(points[x]);
                push[x] = std::max(push[x], cp.distance + margin);
            }
        }
        bool any = false;
        for (int x : topology.exterior_vertices)
            if (push[x] > 0) {
                points[x] += push[x] * vn[x];
                any = true;
            }
        if (!any)
            break;
        report(progress, MessageKind::info,
               "enclose: iteration " + std::to_string(r.iterations + 1) + ", " +
                   std::to_string(100.0 * frac) + "% of the target inside the blocks");
    }
    for (size_t i = 0; i < points.size(); ++i) {
        const double d = (points[i] - start[i]).norm();
        if (d > 0) {
            ++r.vertices_moved;
            r.max_push = std::max(r.max_push, d);
        }
    }
    return r;
}

} // namespace hexmap
