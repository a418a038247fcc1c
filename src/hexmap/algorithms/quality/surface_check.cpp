#include "hexmap/algorithms/quality/surface_check.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <unordered_map>

#include "hexmap/core/errors.h"
#include "hexmap/core/tolerances.h"

namespace hexmap {

namespace {

struct EdgeUse {
    int f0 = -1, f1 = -1;
    int count = 0;
};

inline long long edge_key(int a, int b)
{
    if (a > b)
        std::swap(a, b);
    return (static_cast<long long>(a) << 32) | static_cast<unsigned>(b);
}

// True when triangle f traverses edge (a -> b) in that direction.
inline bool has_directed_edge(const Tri& t, int a, int b)
{
    for (int k = 0; k < 3; ++k)
        if (t[k] == a && t[(k + 1) % 3] == b)
            return true;
    return false;
}

} // namespace

SurfaceCheckResult prepare_surface(TriangleSurface& s, const std::string& name, const SurfaceCheckOptions& options)
{
    SurfaceCheckResult r;
    r.triangles_in = static_cast<int>(s.triangles.size());
    if (s.points.empty() || s.triangles.empty())
        throw InvalidInput(name + ": the surface is empty (no triangle)");
    const int np = static_cast<int>(s.points.size());
    for (int i = 0; i < np; ++i)
        if (!s.points[i].allFinite())
            throw InvalidInput(name + ": point " + std::to_string(i) + " has a non-finite coordinate");
    for (size_t f = 0; f < s.triangles.size(); ++f)
        for (int v : s.triangles[f])
            if (v < 0 || v >= np)
                throw InvalidInput(name + ": triangle " + std::to_string(f) + " refers to point " +
                                   std::to_string(v) + ", but there are " + std::to_string(np));
    r.diagonal = bounding_box(s).diagonal();
    if (!(r.diagonal > 0))
        throw InvalidInput(name + ": all points coincide");

    if (options.remove_degenerate) {
        const double min_area2 = std::pow(tolerance::degenerate_triangle_area * r.diagonal * r.diagonal, 2);
        std::vector<Tri> kept;
        kept.reserve(s.triangles.size());
        for (size_t f = 0; f < s.triangles.size(); ++f) {
            const Tri& t = s.triangles[f];
            const bool repeated = t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
            if (repeated || triangle_normal(s, static_cast<int>(f)).squaredNorm() * 0.25 <= min_area2)
                ++r.degenerate_removed;
            else
                kept.push_back(t);
        }
        s.triangles = std::move(kept);
        if (s.triangles.empty())
            throw InvalidInput(name + ": every triangle is degenerate");
        if (r.degenerate_removed > 0)
            r.warnings.push_back(name + ": removed " + std::to_string(r.degenerate_removed) +
                                 " degenerate triangle(s)");
    }

    const int nf = static_cast<int>(s.triangles.size());
    std::vector<char> used(np, 0);
    for (const Tri& t : s.triangles)
        for (int v : t)
            used[v] = 1;
    r.unreferenced_points = static_cast<int>(std::count(used.begin(), used.end(), 0));

    std::unordered_map<long long, EdgeUse> edges;
    edges.reserve(static_cast<size_t>(nf) * 2);
    for (int f = 0; f < nf; ++f)
        for (int k = 0; k < 3; ++k) {
            EdgeUse& e = edges[edge_key(s.triangles[f][k], s.triangles[f][(k + 1) % 3])];
            if (e.count == 0)
                e.f0 = f;
            else if (e.count == 1)
                e.f1 = f;
            ++e.count;
        }
    for (const auto& [key, e] : edges) {
        if (e.count == 1)
            ++r.boundary_edges;
        else if (e.count > 2)
            ++r.non_manifold_edges;
    }

    // Components over manifold edges, made to agree by a breadth-first walk.
    std::vector<int> comp(nf, -1);
    std::vector<char> flip(nf, 0);
    std::vector<std::vector<int>> members;
    for (int seed = 0; seed < nf; ++seed) {
        if (comp[seed] >= 0)
            continue;
        const int c = static_cast<int>(members.size());
        members.emplace_back();
        std::queue<int> q;
        q.push(seed);
        comp[seed] = c;
        while (!q.empty()) {
            const int f = q.front();
            q.pop();
            members[c].push_back(f);
            Tri tf = s.triangles[f];
            if (flip[f])
                std::swap(tf[1], tf[2]);
            for (int k = 0; k < 3; ++k) {
                const int a = tf[k], b = tf[(k + 1) % 3];
                const EdgeUse& e = edges[edge_key(a, b)];
                if (e.count != 2)
                    continue;
                const int g = e.f0 == f ? e.f1 : e.f0;
                // Consistent neighbours traverse the shared edge in opposite directions.
                const bool g_same_dir = has_directed_edge(s.triangles[g], a, b);
                const char want = g_same_dir ? 1 : 0;
                if (comp[g] < 0) {
                    comp[g] = c;
                    flip[g] = want;
                    q.push(g);
                } else if (flip[g] != want) {
                    r.orientation_consistent = false;
                }
            }
        }
    }
    r.components = static_cast<int>(members.size());
    if (options.fix_orientation) {
        for (int f = 0; f < nf; ++f)
            if (flip[f]) {
                std::swap(s.triangles[f][1], s.triangles[f][2]);
                ++r.triangles_flipped;
            }
        // Outward: each component's signed volume positive.
        for (const auto& m : members) {
            double v = 0;
            for (int f : m) {
                const Tri& t = s.triangles[f];
                v += s.points[t[0]].dot(s.points[t[1]].cross(s.points[t[2]]));
            }
            if (v < 0) {
                for (int f : m)
                    std::swap(s.triangles[f][1], s.triangles[f][2]);
                r.triangles_flipped += static_cast<int>(m.size());
            }
        }
        if (r.triangles_flipped > 0)
            r.warnings.push_back(name + ": reoriented " + std::to_string(r.triangles_flipped) +
                                 " triangle(s) so that normals agree and point outward");
    }
    if (!r.orientation_consistent)
        r.warnings.push_back(name + ": orientation cannot be made consistent (non-orientable patch)");
    if (r.boundary_edges > 0)
        r.warnings.push_back(name + ": the surface is not closed: " + std::to_string(r.boundary_edges) +
                             " boundary edge(s); inside/outside uses the winding number, which tolerates small holes");
    if (r.non_manifold_edges > 0)
        r.warnings.push_back(name + ": " + std::to_string(r.non_manifold_edges) + " non-manifold edge(s)");
    r.signed_volume = signed_volume(s);
    const long long used_points = np - r.unreferenced_points;
    r.euler_characteristic = static_cast<int>(used_points - static_cast<long long>(edges.size()) +
                                              static_cast<long long>(s.triangles.size()));
    const int twice_genus = 2 * r.components - r.euler_characteristic;
    if (r.boundary_edges == 0 && r.non_manifold_edges == 0 && r.orientation_consistent && twice_genus >= 0 && twice_genus % 2 == 0)
        r.genus = twice_genus / 2;
    return r;
}

} // namespace hexmap
