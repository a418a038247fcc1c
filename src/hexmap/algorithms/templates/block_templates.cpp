#include "hexmap/algorithms/templates/block_templates.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <numbers>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/harmonic.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/core/errors.h"

namespace hexmap {

BlockStructure make_ogrid_blocks(const TriangleSurface& surface, const OgridOptions& options)
{
    if (surface.points.size() < 4)
        throw InvalidInput("an O-grid template needs a surface");
    if (options.slabs < 1 || !(options.inner_fraction > 0 && options.inner_fraction < 1) || options.elements < 1)
        throw InvalidInput("O-grid: slabs must be >= 1, inner_fraction in (0, 1) and elements >= 1");
    const PrincipalFrame f = principal_frame(surface.points);
    // Local coordinates (u along the long axis, v, w across), right-handed.
    std::vector<Vec3> local;
    local.reserve(surface.points.size());
    for (const Vec3& p : surface.points)
        local.push_back(f.axes.transpose() * (p - f.centroid));
    double umin = std::numeric_limits<double>::infinity(), umax = -umin;
    for (const Vec3& q : local) {
        umin = std::min(umin, q.x());
        umax = std::max(umax, q.x());
    }
    const int k = options.slabs;
    const double h = (umax - umin) / k;
    BlockStructure b;
    for (int s = 0; s <= k; ++s) {
        const double u = umin + s * h;
        // Section box from the points within half a slab of this station.
        double vlo = std::numeric_limits<double>::infinity(), vhi = -vlo, wlo = vlo, whi = -vlo;
        for (const Vec3& q : local)
            if (std::abs(q.x() - u) <= 0.5 * h) {
                vlo = std::min(vlo, q.y());
                vhi = std::max(vhi, q.y());
                wlo = std::min(wlo, q.z());
                whi = std::max(whi, q.z());
            }
        if (!(vhi > vlo && whi > wlo))
            throw InvalidInput("O-grid: a section of the surface holds too few points; use fewer slabs");
        const double vc = 0.5 * (vlo + vhi), wc = 0.5 * (wlo + whi);
        const double hv = 0.5 * (vhi - vlo), hw = 0.5 * (whi - wlo);
        const double sv[4] = {-1, 1, 1, -1}, sw[4] = {-1, -1, 1, 1};
        for (int ring = 0; ring < 2; ++ring) { // inner, then outer
            const double scale = ring == 0 ? options.inner_fraction : 1.0;
            for (int c = 0; c < 4; ++c) {
                const Vec3 q(u, vc + scale * sv[c] * hv, wc + scale * sw[c] * hw);
                b.points.push_back(f.centroid + f.axes * q);
            }
        }
    }
    auto inner = [](int s, int c) { return 8 * s + (c % 4); };
    auto outer = [](int s, int c) { return 8 * s + 4 + (c % 4); };
    for (int s = 0; s < k; ++s) {
        // Bottom quads counter-clockwise in (v, w), so r x s . t > 0 with t along u.
        std::vector<std::array<int, 4>> quads;
        quads.push_back({inner(s, 0), inner(s, 1), inner(s, 2), inner(s, 3)});
        for (int c = 0; c < 4; ++c)
            quads.push_back({inner(s, c), outer(s, c), outer(s, c + 1), inner(s, c + 1)});
        for (const auto& q : quads)
            b.blocks.push_back({q[0], q[1], q[2], q[3], q[0] + 8, q[1] + 8, q[2] + 8, q[3] + 8});
    }
    // A count rather than a size by default: the bounding box's diagonal says little of a bone's
    // volume (diagonal / 60 gives 17k elements on a femur but 51k on a stubby distal phalanx).
    b.seeds = options.element_size > 0 ? seeds_from_element_size(b, options.element_size)
                                       : seeds_for_element_count(b, options.elements);
    return b;
}

BlockStructure make_box_block(const TriangleSurface& surface, double element_size)
{
    if (surface.points.size() < 4)
        throw InvalidInput("a box template needs a surface");
    const PrincipalFrame f = principal_frame(surface.points);
    BoundingBox box;
    for (const Vec3& p : surface.points)
        box.extend(f.axes.transpose() * (p - f.centroid));
    BlockStructure b;
    for (const auto& c : hex::corner_rst) {
        const Vec3 q(c[0] ? box.max.x() : box.min.x(), c[1] ? box.max.y() : box.min.y(), c[2] ? box.max.z() : box.min.z());
        b.points.push_back(f.centroid + f.axes * q);
    }
    b.blocks.push_back({0, 1, 2, 3, 4, 5, 6, 7});
    b.seeds = seeds_from_element_size(b, element_size > 0 ? element_size : bounding_box(surface).diagonal() / 30.0);
    return b;
}

} // namespace hexmap

#include "hexmap/algorithms/meshing/block_topology.h"

namespace hexmap {

namespace {

/// Per vertex: the summed length (mm) and the number of the exterior edges at it.
struct ExteriorEdges {
    std::vector<double> sum;
    std::vector<int> count;
    /// `fraction` of the mean length at vertex v (0 off the exterior).
    [[nodiscard]] double mean_times(double fraction, int v) const { return fraction * sum[v] / std::max(1, count[v]); }
};

ExteriorEdges exterior_edges(const std::vector<Vec3>& points, const HexTopology& topo)
{
    std::vector<double> sum(points.size(), 0.0);
    std::vector<int> count(points.size(), 0);
    for (const BlockFace& f : topo.exterior_faces)
        for (int k = 0; k < 4; ++k) {
            const int a = f.v[k], b = f.v[(k + 1) % 4];
            const double l = (points[a] - points[b]).norm();
            sum[a] += l;
            sum[b] += l;
            ++count[a];
            ++count[b];
        }
    return {std::move(sum), std::move(count)};
}

} // namespace

BlockStructure pillow_blocks(const BlockStructure& blocks, const PillowOptions& options)
{
    if (!(options.thickness > 0 && options.thickness < 0.5) || options.layer_nodes < 2)
        throw InvalidInput("pillowing: thickness must be in (0, 0.5) and layer_nodes >= 2");
    if (blocks.seeds.size() != blocks.blocks.size())
        throw InvalidInput("pillowing needs seeds for every block");
    const int np = static_cast<int>(blocks.points.size());
    const HexTopology topo = hex_topology(blocks.blocks, np);
    const std::vector<Vec3> normals = exterior_vertex_normals(blocks.points, topo);
    const ExteriorEdges edges = exterior_edges(blocks.points, topo);
    BlockStructure out;
    out.points = blocks.points;
    std::vector<int> inner(np, -1);
    for (int v : topo.exterior_vertices) {
        inner[v] = static_cast<int>(out.points.size());
        const double h = edges.mean_times(options.thickness, v);
        out.points.push_back(blocks.points[v] - h * normals[v]);
    }
    // The old blocks now use the inner copies.
    out.blocks = blocks.blocks;
    for (Hex& h : out.blocks)
        for (int& v : h)
            if (inner[v] >= 0)
                v = inner[v];
    out.seeds = blocks.seeds;
    // Node count along the local edge from corner a to corner b of a block.
    auto count_along = [](const Seed& seed, int ca, int cb) {
        for (int axis = 0; axis < 3; ++axis)
            if (hex::corner_rst[ca][axis] != hex::corner_rst[cb][axis])
                return hex::nodes_along(seed, axis);
        return 2;
    };
    for (const BlockFace& f : topo.exterior_faces) {
        const auto& lf = hex::faces[f.local_face];
        const Seed& s = blocks.seeds[f.block];
        // Bottom (inner) face first, in the face's outward counter-clockwise order: r along
        // v0 -> v1, s along v0 -> v3, t outward.
        out.blocks.push_back({inner[f.v[0]], inner[f.v[1]], inner[f.v[2]], inner[f.v[3]], f.v[0], f.v[1], f.v[2], f.v[3]});
        Seed ns{};
        ns[hex::seed_component_of_axis[0]] = count_along(s, lf[0], lf[1]);
        ns[hex::seed_component_of_axis[1]] = count_along(s, lf[0], lf[3]);
        ns[hex::seed_component_of_axis[2]] = options.layer_nodes;
        out.seeds.push_back(ns);
    }
    return out;
}

PillowRefit refit_pillow_layer(BlockStructure& blocks, int first_pillow_block, const SurfaceIndex& surface,
                               const PillowOptions& options)
{
    if (!(options.thickness > 0 && options.thickness < 0.5))
        throw InvalidInput("pillow refit: thickness must be in (0, 0.5)");
    if (!(options.refit_beyond_degrees >= 0 && options.refit_beyond_degrees < 90))
        throw InvalidInput("pillow refit: refit_beyond_degrees must be in [0, 90), got " +
                           std::to_string(options.refit_beyond_degrees));
    const int np = static_cast<int>(blocks.points.size());
    const int nb = static_cast<int>(blocks.blocks.size());
    if (first_pillow_block < 0 || first_pillow_block > nb)
        throw InvalidInput("pillow refit: first pillow block " + std::to_string(first_pillow_block) + " of " +
                           std::to_string(nb) + " blocks");
    const HexTopology topo = hex_topology(blocks.blocks, np);
    std::vector<Vec3>& pts = blocks.points;
    const std::vector<Vec3> normals = exterior_vertex_normals(pts, topo);
    const ExteriorEdges edges = exterior_edges(pts, topo);
    // The outer vertex of each inner one (the same for every pillow block around it).
    std::vector<int> outer(np, -1);
    for (int e = first_pillow_block; e < nb; ++e)
        for (int k = 0; k < 4; ++k) {
            const int in = blocks.blocks[e][k], out = blocks.blocks[e][k + 4];
            if (topo.is_exterior[in] || !topo.is_exterior[out])
                throw InvalidInput("pillow refit: block " + std::to_string(e) +
                                   " is not a pillow block (inner face first, outer face on the surface)");
            outer[in] = out;
        }
    PillowRefit r;
    r.thinnest_before = std::numeric_limits<double>::infinity();
    std::vector<Vec3> d(np, Vec3::Zero());
    std::vector<char> fixed = topo.is_exterior;
    for (int v = 0; v < np; ++v) {
        if (outer[v] < 0)
            continue;
        const int o = outer[v];
        ++r.inner_vertices;
        fixed[v] = 1;
        const double depth = edges.mean_times(options.thickness, o);
        if (!(depth > 0) || normals[o].squaredNorm() < 0.25) {
            ++r.kept; // collapsed edges or no normal there: nothing to measure from
            continue;
        }
        const double now = (pts[o] - pts[v]).dot(normals[o]) / depth;
        r.thinnest_before = std::min(r.thinnest_before, now);
        if (now < 0.5)
            ++r.thin;
        if (options.refit_beyond_degrees > 0 && now >= 0.5 &&
            (pts[o] - pts[v]).normalized().dot(normals[o].normalized()) >=
                std::cos(options.refit_beyond_degrees * std::numbers::pi / 180.0)) {
            ++r.upright;
            continue; // deep enough and upright: stays
        }
        bool placed = false;
        for (double t = depth; !placed && t > depth * 0.1; t *= 0.6) {
            const Vec3 q = pts[o] - t * normals[o];
            if (surface.inside(q) && surface.closest_point(q).distance >= 0.5 * t) {
                d[v] = q - pts[v];
                placed = true;
            }
        }
        if (!placed)
            ++r.kept;
    }
    if (!std::isfinite(r.thinnest_before))
        r.thinnest_before = 0; // nothing measured
    const WeightedNeighbours w = hex_laplacian_neighbours(pts, blocks.blocks);
    spread_harmonically(d, w.neighbours, w.weights, fixed);
    for (int v = 0; v < np; ++v)
        if (!topo.is_exterior[v])
            pts[v] += d[v];
    return r;
}

int pillow_layer_start(const BlockStructure& blocks)
{
    const int nb = static_cast<int>(blocks.blocks.size());
    if (nb == 0)
        return -1;
    const HexTopology topo = hex_topology(blocks.blocks, static_cast<int>(blocks.points.size()));
    const auto touches = [&](const Hex& h) {
        return std::any_of(h.begin(), h.end(), [&](int v) { return topo.is_exterior[v] != 0; });
    };
    int first = nb;
    while (first > 0 && touches(blocks.blocks[first - 1]))
        --first;
    if (first == nb)
        return -1;
    for (int e = 0; e < first; ++e)
        if (touches(blocks.blocks[e]))
            return -1; // an earlier block reaches the exterior: no layer of its own
    for (int e = first; e < nb; ++e)
        for (int k = 0; k < 4; ++k)
            if (topo.is_exterior[blocks.blocks[e][k]] || !topo.is_exterior[blocks.blocks[e][k + 4]])
                return -1;
    return first;
}

double pillow_layer_thickness(const BlockStructure& blocks, int first_pillow_block)
{
    const int nb = static_cast<int>(blocks.blocks.size());
    if (first_pillow_block < 0 || first_pillow_block >= nb)
        return 0;
    const HexTopology topo = hex_topology(blocks.blocks, static_cast<int>(blocks.points.size()));
    const std::vector<Vec3>& pts = blocks.points;
    const std::vector<Vec3> normals = exterior_vertex_normals(pts, topo);
    const ExteriorEdges edges = exterior_edges(pts, topo);
    std::vector<double> depth;
    for (int e = first_pillow_block; e < nb; ++e)
        for (int k = 0; k < 4; ++k) {
            const int in = blocks.blocks[e][k], out = blocks.blocks[e][k + 4];
            const double mean = edges.mean_times(1.0, out);
            if (mean > 0 && normals[out].squaredNorm() >= 0.25)
                depth.push_back((pts[out] - pts[in]).dot(normals[out]) / mean);
        }
    if (depth.empty())
        return 0;
    auto mid = depth.begin() + static_cast<std::ptrdiff_t>(depth.size() / 2);
    std::nth_element(depth.begin(), mid, depth.end());
    return std::max(0.0, *mid);
}

PillowNeed pillow_need(const BlockStructure& blocks, double crease_angle)
{
    const HexTopology topo = hex_topology(blocks.blocks, static_cast<int>(blocks.points.size()));
    PillowNeed need;
    std::vector<int> faces(blocks.blocks.size(), 0);
    for (const BlockFace& f : topo.exterior_faces)
        ++faces[static_cast<size_t>(f.block)];
    need.blocks_with_two_exterior_faces =
        static_cast<int>(std::count_if(faces.begin(), faces.end(), [](int n) { return n >= 2; }));
    // Exterior edges and the normals of the (two) exterior faces on them.
    std::map<std::pair<int, int>, std::vector<Vec3>> edge_normals;
    for (const BlockFace& f : topo.exterior_faces) {
        const auto& p = blocks.points;
        const Vec3 n = (p[f.v[2]] - p[f.v[0]]).cross(p[f.v[3]] - p[f.v[1]]).normalized();
        for (int k = 0; k < 4; ++k) {
            const int a = f.v[k], b = f.v[(k + 1) % 4];
            edge_normals[{std::min(a, b), std::max(a, b)}].push_back(n);
        }
    }
    const double limit = std::cos(crease_angle * std::numbers::pi / 180.0);
    need.exterior_edges = static_cast<int>(edge_normals.size());
    for (const auto& [edge, n] : edge_normals)
        if (n.size() == 2 && n[0].dot(n[1]) < limit)
            ++need.creases;
    return need;
}

std::vector<Seed> seeds_for_pillowed_count(const BlockStructure& blocks, long long elements, const PillowOptions& options)
{
    BlockStructure b = blocks;
    // The fewest elements there can be: one per block, the pillow layer's included.
    b.seeds.assign(blocks.blocks.size(), Seed{2, 2, 2});
    const long long least = element_count(pillow_blocks(b, options).seeds);
    if (elements < least)
        throw InvalidInput("asked for " + std::to_string(elements) + " elements, but the structure has " +
                           std::to_string(blocks.blocks.size()) + " blocks and its pillow layer " +
                           std::to_string(least - static_cast<long long>(blocks.blocks.size())) +
                           " more (one element each at least)");
    std::vector<Seed> best;
    long long best_error = -1;
    double target = static_cast<double>(elements);
    const auto blocks_count = static_cast<long long>(blocks.blocks.size());
    for (int step = 0; step < 3; ++step) {
        b.seeds = seeds_for_element_count(b, std::max(blocks_count, std::llround(target)));
        const long long count = element_count(pillow_blocks(b, options).seeds);
        const long long error = std::llabs(count - elements);
        if (best_error < 0 || error < best_error) {
            best_error = error;
            best = b.seeds;
        }
        if (count <= 0 || error == 0)
            break;
        target *= static_cast<double>(elements) / static_cast<double>(count);
    }
    return best;
}

} // namespace hexmap
