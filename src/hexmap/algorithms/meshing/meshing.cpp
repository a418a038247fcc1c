#include "hexmap/algorithms/meshing/meshing.h"

#include <algorithm>
#include <unordered_map>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/harmonic.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

// Topological identity of a node: the block entity it lies on (vertex, edge, face or the
// inside of a block) and its index coordinates measured from a canonical corner.
struct NodeKey {
    int kind = 0; // 0 vertex, 1 edge, 2 face, 3 block interior
    std::array<int, 4> ids{};
    int p = 0, q = 0, r = 0;
    bool operator==(const NodeKey& o) const
    {
        return kind == o.kind && ids == o.ids && p == o.p && q == o.q && r == o.r;
    }
};

struct NodeKeyHash {
    size_t operator()(const NodeKey& k) const
    {
        size_t h = static_cast<size_t>(k.kind);
        auto mix = [&h](long long v) { h = (h ^ static_cast<size_t>(v)) * 1099511628211ull; };
        for (int v : k.ids)
            mix(v);
        mix(k.p);
        mix(k.q);
        mix(k.r);
        return h;
    }
};

struct Grid {
    int n[3] = {2, 2, 2}; // nodes along r, s, t
    std::vector<int> node; // global node id of each local (i, j, k), i fastest
    [[nodiscard]] int at(int i, int j, int k) const { return node[i + n[0] * (j + n[1] * k)]; }
};

std::array<int, 3> corner_index(const Grid& g, int corner)
{
    const auto& c = hex::corner_rst[corner];
    return {c[0] * (g.n[0] - 1), c[1] * (g.n[1] - 1), c[2] * (g.n[2] - 1)};
}

int dot_steps(const std::array<int, 3>& from, const std::array<int, 3>& to, const std::array<int, 3>& node)
{
    // Index distance of `node` from `from` along the direction from -> to (an axis direction).
    int d = 0;
    for (int a = 0; a < 3; ++a)
        if (to[a] != from[a])
            d = (node[a] - from[a]) * (to[a] > from[a] ? 1 : -1);
    return d;
}

// Key of the node at local (i, j, k) of block `b`.
NodeKey key_of(const Hex& h, int b, const Grid& g, int i, int j, int k)
{
    const std::array<int, 3> idx{i, j, k};
    int on_min[3], on_max[3], boundary = 0;
    for (int a = 0; a < 3; ++a) {
        on_min[a] = idx[a] == 0;
        on_max[a] = idx[a] == g.n[a] - 1;
        boundary += on_min[a] || on_max[a];
    }
    NodeKey key;
    if (boundary == 0) {
        key.kind = 3;
        key.ids = {b, 0, 0, 0};
        key.p = i;
        key.q = j;
        key.r = k;
        return key;
    }
    // Local corners of the entity: those whose rst matches on every boundary axis.
    std::vector<int> corners;
    for (int c = 0; c < 8; ++c) {
        bool ok = true;
        for (int a = 0; a < 3; ++a) {
            if (on_min[a] && hex::corner_rst[c][a] != 0)
                ok = false;
            if (on_max[a] && hex::corner_rst[c][a] != 1)
                ok = false;
        }
        if (ok)
            corners.push_back(c);
    }
    if (boundary == 3) {
        key.kind = 0;
        key.ids = {h[corners[0]], -1, -1, -1};
        return key;
    }
    if (boundary == 2) {
        key.kind = 1;
        int c0 = corners[0], c1 = corners[1];
        if (h[c0] > h[c1])
            std::swap(c0, c1);
        key.ids = {h[c0], h[c1], -1, -1};
        key.p = dot_steps(corner_index(g, c0), corner_index(g, c1), idx);
        return key;
    }
    // Face: origin at the corner of smallest global id; first axis towards its face neighbour
    // of smaller global id.
    key.kind = 2;
    int origin = corners[0];
    for (int c : corners)
        if (h[c] < h[origin])
            origin = c;
    std::vector<int> nbrs; // face corners that share an edge with the origin
    for (int c : corners) {
        int diff = 0;
        for (int a = 0; a < 3; ++a)
            diff += hex::corner_rst[c][a] != hex::corner_rst[origin][a];
        if (diff == 1)
            nbrs.push_back(c);
    }
    if (h[nbrs[0]] > h[nbrs[1]])
        std::swap(nbrs[0], nbrs[1]);
    std::array<int, 4> ids{h[corners[0]], h[corners[1]], h[corners[2]], h[corners[3]]};
    std::sort(ids.begin(), ids.end());
    key.ids = ids;
    key.p = dot_steps(corner_index(g, origin), corner_index(g, nbrs[0]), idx);
    key.q = dot_steps(corner_index(g, origin), corner_index(g, nbrs[1]), idx);
    return key;
}

// Gordon-Hall transfinite interpolation of node (i, j, k) from the grid's boundary values.
Vec3 transfinite(const std::vector<Vec3>& x, const Grid& g, int i, int j, int k)
{
    const int N = g.n[0] - 1, M = g.n[1] - 1, L = g.n[2] - 1;
    const double r = double(i) / N, s = double(j) / M, t = double(k) / L;
    auto P = [&](int a, int b, int c) -> const Vec3& { return x[g.at(a, b, c)]; };
    const Vec3 faces = (1 - r) * P(0, j, k) + r * P(N, j, k) + (1 - s) * P(i, 0, k) + s * P(i, M, k) +
                       (1 - t) * P(i, j, 0) + t * P(i, j, L);
    const Vec3 edges = (1 - r) * (1 - s) * P(0, 0, k) + r * (1 - s) * P(N, 0, k) + (1 - r) * s * P(0, M, k) +
                       r * s * P(N, M, k) + (1 - s) * (1 - t) * P(i, 0, 0) + s * (1 - t) * P(i, M, 0) +
                       (1 - s) * t * P(i, 0, L) + s * t * P(i, M, L) + (1 - r) * (1 - t) * P(0, j, 0) +
                       r * (1 - t) * P(N, j, 0) + (1 - r) * t * P(0, j, L) + r * t * P(N, j, L);
    const Vec3 corners = (1 - r) * (1 - s) * (1 - t) * P(0, 0, 0) + r * (1 - s) * (1 - t) * P(N, 0, 0) +
                         r * s * (1 - t) * P(N, M, 0) + (1 - r) * s * (1 - t) * P(0, M, 0) +
                         (1 - r) * (1 - s) * t * P(0, 0, L) + r * (1 - s) * t * P(N, 0, L) + r * s * t * P(N, M, L) +
                         (1 - r) * s * t * P(0, M, L);
    return faces - edges + corners;
}

// Coons patch of a node on a block face: same formula restricted to the face (the face's
// fixed axis contributes its boundary only).
Vec3 coons_on_face(const std::vector<Vec3>& x, const Grid& g, int fixed_axis, int i, int j, int k)
{
    const std::array<int, 3> idx{i, j, k};
    int a0 = (fixed_axis + 1) % 3, a1 = (fixed_axis + 2) % 3;
    const int Na = g.n[a0] - 1, Nb = g.n[a1] - 1;
    const double u = double(idx[a0]) / Na, v = double(idx[a1]) / Nb;
    auto P = [&](int ia, int ib) -> const Vec3& {
        std::array<int, 3> q = idx;
        q[a0] = ia;
        q[a1] = ib;
        return x[g.at(q[0], q[1], q[2])];
    };
    const int ia = idx[a0], ib = idx[a1];
    return (1 - u) * P(0, ib) + u * P(Na, ib) + (1 - v) * P(ia, 0) + v * P(ia, Nb) -
           ((1 - u) * (1 - v) * P(0, 0) + u * (1 - v) * P(Na, 0) + u * v * P(Na, Nb) + (1 - u) * v * P(0, Nb));
}

} // namespace

MeshingResult mesh_blocks(const BlockStructure& blocks, const SurfaceIndex* surface, const MeshingOptions& options,
                          const ProgressCallback& progress)
{
    const int nb = static_cast<int>(blocks.blocks.size());
    if (static_cast<int>(blocks.seeds.size()) != nb)
        throw InvalidInput("meshing needs a seed (node counts) for every block");
    for (int b = 0; b < nb; ++b)
        for (int c = 0; c < 3; ++c)
            if (blocks.seeds[b][c] < 2)
                throw InvalidInput("seed of block " + std::to_string(b) + " is below 2");
    if (element_count(blocks.seeds) > options.max_elements)
        throw InvalidInput("the seeds ask for " + std::to_string(element_count(blocks.seeds)) +
                           " elements, more than the limit of " + std::to_string(options.max_elements) +
                           " (use a larger element size)");
    const auto conflicts = seed_conflicts(blocks.blocks, blocks.seeds);
    if (!conflicts.empty()) {
        const auto& c = conflicts.front();
        throw InvalidInput("seeds disagree along a chord of blocks: block " + std::to_string(c.block_a) + " has " +
                           std::to_string(c.count_a) + " nodes, block " + std::to_string(c.block_b) + " has " +
                           std::to_string(c.count_b) + " (" + std::to_string(conflicts.size()) +
                           " chord(s) in conflict; --fix-seeds makes them consistent)");
    }
    if (!surface && options.projection != Projection::none)
        throw InvalidInput("meshing with projection needs a surface");

    const HexTopology topo = hex_topology(blocks.blocks, static_cast<int>(blocks.points.size()));
    // Exterior block faces by sorted vertex ids, for telling exterior entities.
    std::unordered_map<long long, char> exterior_edge;
    auto ekey = [](int a, int b) {
        if (a > b)
            std::swap(a, b);
        return (static_cast<long long>(a) << 32) | static_cast<unsigned>(b);
    };
    std::vector<std::vector<char>> face_is_exterior(nb, std::vector<char>(6, 0));
    for (const BlockFace& f : topo.exterior_faces) {
        face_is_exterior[f.block][f.local_face] = 1;
        for (int k = 0; k < 4; ++k)
            exterior_edge[ekey(f.v[k], f.v[(k + 1) % 4])] = 1;
    }

    // 1. Node ids by topology.
    MeshingResult res;
    std::vector<Grid> grids(nb);
    std::unordered_map<NodeKey, int, NodeKeyHash> ids;
    std::vector<int> kind_of_node;
    for (int b = 0; b < nb; ++b) {
        Grid& g = grids[b];
        for (int a = 0; a < 3; ++a)
            g.n[a] = hex::nodes_along(blocks.seeds[b], a);
        g.node.resize(static_cast<size_t>(g.n[0]) * g.n[1] * g.n[2]);
        for (int k = 0; k < g.n[2]; ++k)
            for (int j = 0; j < g.n[1]; ++j)
                for (int i = 0; i < g.n[0]; ++i) {
                    const NodeKey key = key_of(blocks.blocks[b], b, g, i, j, k);
                    auto [it, inserted] = ids.emplace(key, static_cast<int>(kind_of_node.size()));
                    if (inserted)
                        kind_of_node.push_back(key.kind);
                    g.node[i + g.n[0] * (j + g.n[1] * k)] = it->second;
                }
    }
    const int nn = static_cast<int>(kind_of_node.size());
    std::vector<Vec3>& x = res.mesh.points;
    x.assign(nn, Vec3::Zero());
    std::vector<char> done(nn, 0);
    res.surface_node.assign(nn, 0);
    report(progress, MessageKind::info, std::to_string(nn) + " nodes");

    const std::vector<Vec3> vertex_normals = exterior_vertex_normals(blocks.points, topo);
    // Direction of normal projection: the structure's vertex normals, interpolated over the
    // block (on a face only that face's corners count), so neighbouring nodes get neighbouring
    // directions and their images on the surface keep their order.
    auto normal_at = [&](const Hex& h, const Grid& g, const std::array<int, 3>& idx) -> Vec3 {
        hex::Corners n;
        for (int c = 0; c < 8; ++c)
            n[c] = vertex_normals[h[c]];
        const Vec3 v = hex::trilinear(n, double(idx[0]) / (g.n[0] - 1), double(idx[1]) / (g.n[1] - 1),
                                      double(idx[2]) / (g.n[2] - 1));
        const double l = v.norm();
        return l > 0 ? Vec3(v / l) : Vec3::Zero();
    };
    bool projecting = false;
    auto project = [&](const Vec3& p, const Vec3& normal) -> Vec3 {
        if (!projecting || options.projection == Projection::none)
            return p;
        const ClosestPoint cp = surface->closest_point(p);
        if (normal.squaredNorm() == 0)
            return cp.point;
        const double reach = 3 * cp.distance + 0.01 * surface->diagonal();
        if (options.projection == Projection::normal) {
            if (auto hit = surface->nearest_line_hit(p, normal, reach))
                return hit->point;
        } else if (surface->triangle_unit_normal(cp.triangle).dot(normal) < 0) {
            // The closest point faces away from the block face: the far side of a plate thinner
            // than the blocks. The hit along the normal, when it faces the right way, is the
            // near side.
            if (auto hit = surface->nearest_line_hit(p, normal, reach);
                hit && surface->triangle_unit_normal(hit->triangle).dot(normal) > 0)
                return hit->point;
            // No such hit (a notch narrower than the blocks, the node over its far wall): the
            // closest point that faces the right way, on the node's own side.
            if (auto facing = surface->closest_point_facing(p, normal))
                return facing->point;
        }
        return cp.point;
    };

    // 2. Vertices, then edges, then faces, then block interiors: each stage interpolates from
    // the (projected) nodes of the one before.
    auto place = [&](int last_stage) {
    std::fill(done.begin(), done.end(), 0);
    for (int stage = 0; stage <= last_stage; ++stage) {
        for (int b = 0; b < nb; ++b) {
            const Grid& g = grids[b];
            const Hex& h = blocks.blocks[b];
            const auto corners = hex::corners_of(blocks.points, h);
            for (int k = 0; k < g.n[2]; ++k)
                for (int j = 0; j < g.n[1]; ++j)
                    for (int i = 0; i < g.n[0]; ++i) {
                        const int id = g.at(i, j, k);
                        if (done[id] || kind_of_node[id] != stage)
                            continue;
                        done[id] = 1;
                        const std::array<int, 3> idx{i, j, k};
                        int fixed_axes = 0, free_axis = -1, fixed_axis = -1;
                        for (int a = 0; a < 3; ++a) {
                            if (idx[a] == 0 || idx[a] == g.n[a] - 1) {
                                ++fixed_axes;
                                fixed_axis = a;
                            } else {
                                free_axis = a;
                            }
                        }
                        if (stage == 0) {
                            int c = 0;
                            for (int cc = 0; cc < 8; ++cc)
                                if (corner_index(g, cc) == idx)
                                    c = cc;
                            x[id] = corners[c];
                            res.surface_node[id] = topo.is_exterior[h[c]];
                            if (res.surface_node[id])
                                x[id] = project(x[id], vertex_normals[h[c]]);
                        } else if (stage == 1) {
                            // Straight between the edge's end nodes, then onto the surface if exterior.
                            std::array<int, 3> lo = idx, hi = idx;
                            lo[free_axis] = 0;
                            hi[free_axis] = g.n[free_axis] - 1;
                            const double w = double(idx[free_axis]) / (g.n[free_axis] - 1);
                            const Vec3 a = x[g.at(lo[0], lo[1], lo[2])], c = x[g.at(hi[0], hi[1], hi[2])];
                            x[id] = (1 - w) * a + w * c;
                            int va = -1, vc = -1;
                            for (int cc = 0; cc < 8; ++cc) {
                                if (corner_index(g, cc) == lo)
                                    va = h[cc];
                                if (corner_index(g, cc) == hi)
                                    vc = h[cc];
                            }
                            if (exterior_edge.count(ekey(va, vc))) {
                                res.surface_node[id] = 1;
                                x[id] = project(x[id], normal_at(h, g, idx));
                            }
                        } else if (stage == 2) {
                            // The face this node is on: the one axis at its bound.
                            for (int a = 0; a < 3; ++a)
                                if (idx[a] == 0 || idx[a] == g.n[a] - 1)
                                    fixed_axis = a;
                            x[id] = coons_on_face(x, g, fixed_axis, i, j, k);
                            const int local_face = 2 * fixed_axis + (idx[fixed_axis] == 0 ? 0 : 1);
                            if (face_is_exterior[b][local_face]) {
                                res.surface_node[id] = 1;
                                x[id] = project(x[id], normal_at(h, g, idx));
                            }
                        } else {
                            x[id] = transfinite(x, g, i, j, k);
                        }
                        (void)fixed_axes;
                    }
        }
    }
    };

    // 3. Elements (before the nodes are placed: the harmonic placement needs them): per block in k, j, i order.
    for (int b = 0; b < nb; ++b) {
        const Grid& g = grids[b];
        for (int k = 0; k + 1 < g.n[2]; ++k)
            for (int j = 0; j + 1 < g.n[1]; ++j)
                for (int i = 0; i + 1 < g.n[0]; ++i) {
                    res.mesh.elements.push_back({g.at(i, j, k), g.at(i + 1, j, k), g.at(i + 1, j + 1, k),
                                                 g.at(i, j + 1, k), g.at(i, j, k + 1), g.at(i + 1, j, k + 1),
                                                 g.at(i + 1, j + 1, k + 1), g.at(i, j + 1, k + 1)});
                    res.mesh.block_of.push_back(b);
                    res.element_position.push_back({i, j, k});
                }
    }
    if (options.interior == InteriorPlacement::transfinite || options.projection == Projection::none) {
        projecting = true;
        place(3);
    } else {
        // Reference positions without projection, then the boundary projected, then the
        // boundary displacement spread harmonically into the rest of the mesh.
        projecting = false;
        place(3);
        const std::vector<Vec3> reference = x;
        projecting = true;
        place(2);
        std::vector<Vec3> d(nn, Vec3::Zero());
        for (int i = 0; i < nn; ++i)
            if (res.surface_node[i])
                d[i] = x[i] - reference[i];
        const WeightedNeighbours lap = hex_laplacian_neighbours(reference, res.mesh.elements);
        spread_harmonically(d, lap.neighbours, lap.weights, res.surface_node, options.harmonic_sweeps);
        for (int i = 0; i < nn; ++i)
            if (!res.surface_node[i])
                x[i] = reference[i] + d[i];
    }

    report(progress, MessageKind::info, std::to_string(res.mesh.elements.size()) + " elements");
    return res;
}

} // namespace hexmap
