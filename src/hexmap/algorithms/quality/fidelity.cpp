#include "hexmap/algorithms/quality/fidelity.h"

#include <algorithm>
#include <cmath>

#include <tbb/parallel_for.h>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/enclose.h"
#include "hexmap/core/errors.h"

namespace hexmap {

DistanceStats distance_stats(std::vector<double> d)
{
    DistanceStats s;
    s.samples = static_cast<int>(d.size());
    if (d.empty())
        return s;
    std::sort(d.begin(), d.end());
    double sum = 0;
    for (double x : d)
        sum += x;
    s.mean = sum / static_cast<double>(d.size());
    s.max = d.back();
    s.p95 = d[std::min(d.size() - 1, static_cast<size_t>(std::ceil(0.95 * static_cast<double>(d.size()))) - 1)];
    return s;
}

SurfaceFidelity surface_fidelity(const HexMesh& mesh, const SurfaceIndex& surface)
{
    if (mesh.elements.empty())
        throw InvalidInput("surface fidelity of an empty mesh");
    SurfaceFidelity f;
    const HexTopology topo = hex_topology(mesh.elements, static_cast<int>(mesh.points.size()));
    const TriangleSurface boundary = exterior_surface(mesh.points, topo);
    const SurfaceIndex bidx(boundary);

    std::vector<double> d1(topo.exterior_vertices.size());
    tbb::parallel_for(size_t(0), d1.size(), [&](size_t i) {
        d1[i] = surface.closest_point(mesh.points[topo.exterior_vertices[i]]).distance;
    });
    const auto& sp = surface.surface().points;
    std::vector<char> used(sp.size(), 0);
    for (const Tri& t : surface.surface().triangles)
        for (int v : t)
            used[v] = 1;
    std::vector<double> d2(sp.size(), -1);
    tbb::parallel_for(size_t(0), sp.size(), [&](size_t i) {
        if (used[i])
            d2[i] = bidx.closest_point(sp[i]).distance;
    });
    f.vertex_distance = d2;
    d2.erase(std::remove(d2.begin(), d2.end(), -1.0), d2.end());
    // By area: each triangle's centroid, weighing as the triangle's area.
    const auto& tris = surface.surface().triangles;
    std::vector<std::pair<double, double>> da(tris.size()); // distance, area
    std::vector<Vec3> centroid(tris.size());
    tbb::parallel_for(size_t(0), tris.size(), [&](size_t i) {
        const Vec3& a = sp[tris[i][0]];
        const Vec3& b = sp[tris[i][1]];
        const Vec3& c = sp[tris[i][2]];
        centroid[i] = (a + b + c) / 3.0;
        da[i] = {bidx.closest_point(centroid[i]).distance, 0.5 * (b - a).cross(c - a).norm()};
    });
    {
        std::vector<size_t> order(tris.size());
        for (size_t i = 0; i < order.size(); ++i)
            order[i] = i;
        std::sort(order.begin(), order.end(), [&](size_t x, size_t y) {
            return da[x].first > da[y].first || (da[x].first == da[y].first && x < y);
        });
        const double apart = 0.02 * surface.diagonal(), on_mesh = 1e-6 * surface.diagonal();
        for (size_t i : order) {
            if (f.worst_misses.size() >= 10 || da[i].first <= on_mesh)
                break;
            bool near_listed = false;
            for (const SurfaceMiss& m : f.worst_misses)
                near_listed = near_listed || (m.point - centroid[i]).norm() < apart;
            if (!near_listed)
                f.worst_misses.push_back({centroid[i], da[i].first});
        }
    }
    std::sort(da.begin(), da.end());
    double area = 0, weighted = 0;
    for (const auto& [dist, w] : da) {
        area += w;
        weighted += w * dist;
    }
    if (area > 0) {
        f.surface_to_mesh_by_area.mean = weighted / area;
        double acc = 0;
        for (const auto& [dist, w] : da) {
            acc += w;
            f.surface_to_mesh_by_area.p99 = dist;
            if (acc >= 0.99 * area)
                break;
        }
    }
    {
        const int ne = static_cast<int>(mesh.elements.size());
        std::vector<double> depth(static_cast<size_t>(ne), -1.0); // of a centroid outside; -1 inside
        std::vector<Vec3> centre(static_cast<size_t>(ne));
        tbb::parallel_for(0, ne, [&](int e) {
            Vec3 c = Vec3::Zero();
            for (int v : mesh.elements[e])
                c += mesh.points[v];
            c /= 8.0;
            centre[e] = c;
            if (!surface.inside(c))
                depth[e] = surface.closest_point(c).distance;
        });
        std::vector<int> outside;
        for (int e = 0; e < ne; ++e)
            if (depth[e] >= 0)
                outside.push_back(e);
        f.elements_outside = static_cast<int>(outside.size());
        std::sort(outside.begin(), outside.end(),
                  [&](int x, int y) { return depth[x] > depth[y] || (depth[x] == depth[y] && x < y); });
        const double apart = 0.02 * surface.diagonal();
        for (int e : outside) {
            if (f.outside_places.size() >= 10)
                break;
            bool near_listed = false;
            for (const SurfaceMiss& m : f.outside_places)
                near_listed = near_listed || (m.point - centre[e]).norm() < apart;
            if (!near_listed)
                f.outside_places.push_back({centre[e], depth[e]});
        }
    }
    f.mesh_to_surface = distance_stats(std::move(d1));
    f.surface_to_mesh = distance_stats(std::move(d2));
    f.mesh_volume = signed_volume(boundary);
    f.surface_volume = signed_volume(surface.surface());
    f.volume_ratio = f.surface_volume != 0 ? f.mesh_volume / f.surface_volume : 0;
    return f;
}

} // namespace hexmap
