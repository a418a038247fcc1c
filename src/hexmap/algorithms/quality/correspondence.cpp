#include "hexmap/algorithms/quality/correspondence.h"

#include <algorithm>

#include <tbb/parallel_for.h>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

/// Barycentric coordinates of `p` (a point on or near triangle a, b, c) in that triangle.
Vec3 barycentric(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c)
{
    const Vec3 e0 = b - a, e1 = c - a, d = p - a;
    const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), d20 = d.dot(e0), d21 = d.dot(e1);
    const double den = d00 * d11 - d01 * d01;
    if (!(den > 0))
        return {1.0, 0.0, 0.0}; // a degenerate triangle: its first vertex
    const double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den;
    return {1.0 - v - w, v, w};
}

} // namespace

std::vector<int> boundary_nodes(const HexMesh& mesh)
{
    return hex_topology(mesh.elements, static_cast<int>(mesh.points.size())).exterior_vertices;
}

CorrespondenceResult measure_correspondence(const HexMesh& mesh_a, const TriangleSurface& surface_a,
                                            const HexMesh& mesh_b, const TriangleSurface& surface_b)
{
    if (mesh_a.points.size() != mesh_b.points.size() || mesh_a.elements != mesh_b.elements)
        throw InvalidInput("the two meshes differ in node count or connectivity (" +
                           std::to_string(mesh_a.points.size()) + " and " + std::to_string(mesh_b.points.size()) +
                           " nodes, " + std::to_string(mesh_a.elements.size()) + " and " +
                           std::to_string(mesh_b.elements.size()) +
                           " elements): node i is not the same node on both, so there is nothing to compare");
    if (mesh_a.elements.empty())
        throw InvalidInput("the meshes have no element");
    std::string differ;
    if (surface_a.points.size() != surface_b.points.size())
        differ = std::to_string(surface_a.points.size()) + " and " + std::to_string(surface_b.points.size()) + " vertices";
    else if (surface_a.triangles.size() != surface_b.triangles.size())
        differ = std::to_string(surface_a.triangles.size()) + " and " + std::to_string(surface_b.triangles.size()) +
                 " triangles";
    else
        for (size_t f = 0; f < surface_a.triangles.size() && differ.empty(); ++f)
            if (surface_a.triangles[f] != surface_b.triangles[f])
                differ = "triangle " + std::to_string(f) + " (counted from 0) has other vertices";
    if (!differ.empty())
        throw InvalidInput("the two surfaces differ (" + differ +
                           "): their correspondence is unknown; it is known only for surfaces with the same "
                           "triangles, vertex i of one matching vertex i of the other");
    const SurfaceIndex index_a(surface_a), index_b(surface_b);
    CorrespondenceResult r;
    r.nodes = boundary_nodes(mesh_a);
    r.error.assign(mesh_a.points.size(), -1.0);
    r.offset.assign(mesh_a.points.size(), Vec3::Zero());
    std::vector<double> locate(r.nodes.size()), locate_b(r.nodes.size());
    tbb::parallel_for(size_t(0), r.nodes.size(), [&](size_t k) {
        const int i = r.nodes[k];
        const ClosestPoint cp = index_a.closest_point(mesh_a.points[i]);
        const Tri& t = surface_a.triangles[static_cast<size_t>(cp.triangle)];
        const Vec3 w = barycentric(cp.point, surface_a.points[t[0]], surface_a.points[t[1]], surface_a.points[t[2]]);
        const Vec3 truth = w[0] * surface_b.points[t[0]] + w[1] * surface_b.points[t[1]] + w[2] * surface_b.points[t[2]];
        r.offset[i] = mesh_b.points[i] - truth;
        r.error[i] = r.offset[i].norm();
        locate[k] = cp.distance;
        locate_b[k] = index_b.closest_point(mesh_b.points[i]).distance;
    });
    std::vector<double> e;
    e.reserve(r.nodes.size());
    for (int i : r.nodes)
        e.push_back(r.error[i]);
    r.stats = distance_stats(std::move(e));
    for (size_t k = 0; k < locate.size(); ++k) {
        r.max_locate_distance = std::max(r.max_locate_distance, locate[k]);
        r.max_locate_distance_b = std::max(r.max_locate_distance_b, locate_b[k]);
    }
    return r;
}

HexMesh closest_point_baseline(const HexMesh& mesh_a, const TriangleSurface& surface_a,
                               const TriangleSurface& surface_b, const RegistrationOptions& registration,
                               const ProgressCallback& progress)
{
    const RegistrationResult reg = register_points(surface_a.points, surface_b.points, registration, progress);
    HexMesh out = mesh_a;
    for (Vec3& p : out.points)
        p = reg.transform.apply(p);
    const SurfaceIndex index_b(surface_b);
    const std::vector<int> nodes = boundary_nodes(mesh_a);
    tbb::parallel_for(size_t(0), nodes.size(), [&](size_t k) {
        Vec3& p = out.points[static_cast<size_t>(nodes[k])];
        p = index_b.closest_point(p).point;
    });
    return out;
}

} // namespace hexmap
