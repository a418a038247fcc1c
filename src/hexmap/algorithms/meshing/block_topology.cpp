#include "hexmap/algorithms/meshing/block_topology.h"

#include <algorithm>
#include <map>
#include <unordered_map>

#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

std::array<int, 4> sorted4(std::array<int, 4> a)
{
    std::sort(a.begin(), a.end());
    return a;
}

struct FaceKeyHash {
    size_t operator()(const std::array<int, 4>& a) const
    {
        size_t h = 1469598103934665603ull;
        for (int v : a)
            h = (h ^ static_cast<size_t>(v)) * 1099511628211ull;
        return h;
    }
};

bool is_edge_of(const Hex& h, int a, int b)
{
    for (const auto& e : hex::edges)
        if ((h[e[0]] == a && h[e[1]] == b) || (h[e[0]] == b && h[e[1]] == a))
            return true;
    return false;
}

bool is_face_of(const Hex& h, const std::vector<int>& shared)
{
    for (const auto& f : hex::faces) {
        int hits = 0;
        for (int k : f)
            hits += std::find(shared.begin(), shared.end(), h[k]) != shared.end();
        if (hits == 4)
            return true;
    }
    return false;
}

} // namespace

HexTopology hex_topology(const std::vector<Hex>& hexes, int point_count)
{
    HexTopology topo;
    struct Use {
        int count = 0;
        BlockFace first;
        int second_block = -1;
    };
    std::unordered_map<std::array<int, 4>, Use, FaceKeyHash> faces;
    faces.reserve(hexes.size() * 6);
    std::vector<std::array<int, 4>> order; // first-seen order keeps the output deterministic
    for (int b = 0; b < static_cast<int>(hexes.size()); ++b)
        for (int f = 0; f < 6; ++f) {
            BlockFace bf{b, f, {}};
            for (int k = 0; k < 4; ++k)
                bf.v[k] = hexes[b][hex::faces[f][k]];
            const auto key = sorted4(bf.v);
            Use& u = faces[key];
            if (u.count == 0) {
                u.first = bf;
                order.push_back(key);
            } else if (u.count == 1) {
                u.second_block = b;
            } else {
                throw InvalidInput("face (" + std::to_string(key[0]) + " " + std::to_string(key[1]) + " " +
                                   std::to_string(key[2]) + " " + std::to_string(key[3]) +
                                   ") is shared by more than two blocks (" + std::to_string(u.first.block) +
                                   ", " + std::to_string(u.second_block) + ", " + std::to_string(b) + ")");
            }
            ++u.count;
        }
    topo.is_exterior.assign(point_count, 0);
    for (const auto& key : order) {
        const Use& u = faces[key];
        if (u.count == 1) {
            topo.exterior_faces.push_back(u.first);
            for (int v : u.first.v)
                topo.is_exterior[v] = 1;
        } else {
            topo.neighbour_pairs.push_back({u.first.block, u.second_block});
        }
    }
    for (int v = 0; v < point_count; ++v)
        if (topo.is_exterior[v])
            topo.exterior_vertices.push_back(v);

    // Conformity: blocks that share vertices share a whole face, an edge or a single vertex.
    std::vector<std::vector<int>> blocks_of(point_count);
    for (int b = 0; b < static_cast<int>(hexes.size()); ++b)
        for (int v : hexes[b])
            blocks_of[v].push_back(b);
    for (int b = 0; b < static_cast<int>(hexes.size()); ++b) {
        std::map<int, std::vector<int>> shared; // other block -> shared vertices
        for (int v : hexes[b])
            for (int o : blocks_of[v])
                if (o > b)
                    shared[o].push_back(v);
        for (const auto& [o, sv] : shared) {
            bool ok = sv.size() == 1 || (sv.size() == 2 && is_edge_of(hexes[b], sv[0], sv[1]) &&
                                         is_edge_of(hexes[o], sv[0], sv[1])) ||
                      (sv.size() == 4 && is_face_of(hexes[b], sv) && is_face_of(hexes[o], sv));
            if (!ok)
                throw InvalidInput("blocks " + std::to_string(b) + " and " + std::to_string(o) + " share " +
                                   std::to_string(sv.size()) +
                                   " vertices that are not a whole face, edge or vertex of both: the blocks do not conform");
        }
    }
    return topo;
}

std::vector<Vec3> exterior_vertex_normals(const std::vector<Vec3>& points, const HexTopology& topology)
{
    std::vector<Vec3> n(points.size(), Vec3::Zero());
    for (const BlockFace& f : topology.exterior_faces) {
        // Quad normal from its diagonals: length is twice the (projected) area.
        const Vec3 fn = 0.5 * (points[f.v[2]] - points[f.v[0]]).cross(points[f.v[3]] - points[f.v[1]]);
        for (int v : f.v)
            n[v] += fn;
    }
    for (Vec3& x : n) {
        const double l = x.norm();
        if (l > 0)
            x /= l;
    }
    return n;
}

std::vector<int> blocks_below(const std::vector<Vec3>& points, const std::vector<Hex>& hexes, double threshold)
{
    std::vector<int> out;
    for (int b = 0; b < static_cast<int>(hexes.size()); ++b)
        if (hex_scaled_jacobian(hex::corners_of(points, hexes[b])) <= threshold)
            out.push_back(b);
    return out;
}

double min_scaled_jacobian(const std::vector<Vec3>& points, const std::vector<Hex>& hexes)
{
    double m = 1;
    for (const Hex& h : hexes)
        m = std::min(m, hex_scaled_jacobian(hex::corners_of(points, h)));
    return m;
}

BlockCheckResult check_blocks(BlockStructure& blocks, const std::string& name, const BlockCheckOptions& options)
{
    BlockCheckResult r;
    const int np = static_cast<int>(blocks.points.size());
    if (blocks.blocks.empty())
        throw InvalidInput(name + ": the block structure has no block");
    for (int i = 0; i < np; ++i)
        if (!blocks.points[i].allFinite())
            throw InvalidInput(name + ": point " + std::to_string(i) + " has a non-finite coordinate");
    for (int b = 0; b < static_cast<int>(blocks.blocks.size()); ++b) {
        Hex sorted = blocks.blocks[b];
        for (int v : sorted)
            if (v < 0 || v >= np)
                throw InvalidInput(name + ": block " + std::to_string(b) + " refers to point " + std::to_string(v) +
                                   ", but there are " + std::to_string(np));
        std::sort(sorted.begin(), sorted.end());
        if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
            throw InvalidInput(name + ": block " + std::to_string(b) + " uses a vertex twice (collapsed block)");
    }
    if (!blocks.seeds.empty() && blocks.seeds.size() != blocks.blocks.size())
        throw InvalidInput(name + ": Mesh_Seed has " + std::to_string(blocks.seeds.size()) + " tuples for " +
                           std::to_string(blocks.blocks.size()) + " blocks");

    for (int b = 0; b < static_cast<int>(blocks.blocks.size()); ++b) {
        const auto c = hex::corners_of(blocks.points, blocks.blocks[b]);
        if (options.reorder_inside_out) {
            const auto alpha = hex_corner_jacobians(c);
            if (std::all_of(alpha.begin(), alpha.end(), [](double a) { return a < 0; })) {
                // Mirror the local r axis: swaps 0<->1, 3<->2, 4<->5, 7<->6; the seed is unchanged
                // since every axis keeps its node count.
                Hex& h = blocks.blocks[b];
                h = Hex{h[1], h[0], h[3], h[2], h[5], h[4], h[7], h[6]};
                r.reordered_blocks.push_back(b);
            }
        }
    }
    try {
        (void)hex_topology(blocks.blocks, np);
    } catch (const InvalidInput& e) {
        throw InvalidInput(name + ": " + e.what());
    }
    r.inverted_blocks = blocks_below(blocks.points, blocks.blocks, 0.0);
    r.min_scaled_jacobian = min_scaled_jacobian(blocks.points, blocks.blocks);
    if (!r.reordered_blocks.empty())
        r.warnings.push_back(name + ": " + std::to_string(r.reordered_blocks.size()) +
                             " inside-out block(s) reordered into VTK order");
    if (!r.inverted_blocks.empty()) {
        std::string ids;
        for (size_t i = 0; i < r.inverted_blocks.size() && i < 20; ++i)
            ids += (i ? ", " : "") + std::to_string(r.inverted_blocks[i]);
        r.warnings.push_back(name + ": " + std::to_string(r.inverted_blocks.size()) +
                             " block(s) have a corner with negative or zero Jacobian: " + ids +
                             (options.reorder_inside_out ? "" : " (--reorder-blocks turns wholly inside-out blocks)"));
    }
    return r;
}

} // namespace hexmap
