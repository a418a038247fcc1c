#include "hexmap/algorithms/templates/voxel_blocks.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>

#include <tbb/parallel_for.h>

#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/improvement/hex_optimization.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/algorithms/morph/morph.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/algorithms/morph/thin_plate_spline.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"

namespace hexmap {

namespace {

/// Neighbourhood patterns of a grid vertex: bit a + 2b + 4c is the cube at offset (a, b, c) of
/// the 2x2x2 cubes around it. The boundary of the filled cubes is a manifold at the vertex when
/// the filled cubes and the empty cubes each form one face-connected set (or none).
bool connected_within(unsigned set)
{
    if (set == 0)
        return true;
    unsigned seen = set & (~set + 1u); // lowest bit
    for (bool grew = true; grew;) {
        grew = false;
        for (unsigned c = 0; c < 8; ++c)
            if ((seen >> c) & 1u)
                for (unsigned axis = 0; axis < 3; ++axis) {
                    const unsigned n = c ^ (1u << axis);
                    if (((set >> n) & 1u) && !((seen >> n) & 1u)) {
                        seen |= 1u << n;
                        grew = true;
                    }
                }
    }
    return seen == set;
}

struct ManifoldTable {
    std::array<bool, 256> ok{};
    ManifoldTable()
    {
        for (unsigned p = 0; p < 256; ++p)
            ok[p] = connected_within(p) && connected_within(~p & 0xffu);
    }
};

class Grid {
public:
    Grid(int nx, int ny, int nz) : n_{nx, ny, nz}, filled_(static_cast<size_t>(nx) * ny * nz, 0) {}
    [[nodiscard]] int size(int axis) const { return n_[axis]; }
    [[nodiscard]] size_t cells() const { return filled_.size(); }
    [[nodiscard]] size_t id(int i, int j, int k) const
    {
        return (static_cast<size_t>(k) * n_[1] + j) * n_[0] + i;
    }
    [[nodiscard]] std::array<int, 3> ijk(size_t c) const
    {
        const int i = static_cast<int>(c % n_[0]);
        const int j = static_cast<int>((c / n_[0]) % n_[1]);
        const int k = static_cast<int>(c / (static_cast<size_t>(n_[0]) * n_[1]));
        return {i, j, k};
    }
    [[nodiscard]] bool in_range(int i, int j, int k) const
    {
        return i >= 0 && j >= 0 && k >= 0 && i < n_[0] && j < n_[1] && k < n_[2];
    }
    std::vector<char>& filled() { return filled_; }
    [[nodiscard]] const std::vector<char>& filled() const { return filled_; }

    /// Face neighbours of cube c.
    template <class F>
    void for_each_neighbour(size_t c, F&& f) const
    {
        const auto [i, j, k] = ijk(c);
        static constexpr int d[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}};
        for (const auto& o : d)
            if (in_range(i + o[0], j + o[1], k + o[2]))
                f(id(i + o[0], j + o[1], k + o[2]));
    }

    /// Face-connected components of the cubes whose filled flag equals `value`.
    [[nodiscard]] std::vector<int> components(char value, int* count) const
    {
        std::vector<int> comp(filled_.size(), -1);
        int n = 0;
        std::deque<size_t> queue;
        for (size_t s = 0; s < filled_.size(); ++s) {
            if (filled_[s] != value || comp[s] >= 0)
                continue;
            comp[s] = n;
            queue.push_back(s);
            while (!queue.empty()) {
                const size_t c = queue.front();
                queue.pop_front();
                for_each_neighbour(c, [&](size_t m) {
                    if (filled_[m] == value && comp[m] < 0) {
                        comp[m] = n;
                        queue.push_back(m);
                    }
                });
            }
            ++n;
        }
        *count = n;
        return comp;
    }

private:
    std::array<int, 3> n_;
    std::vector<char> filled_;
};

/// Fills, at every grid vertex whose neighbourhood is not a manifold, the empty cube most inside
/// the surface, until every vertex is fine. Returns the number of cubes filled.
int make_manifold(Grid& g, const std::vector<double>& winding)
{
    static const ManifoldTable table;
    std::vector<char>& f = g.filled();
    int added = 0;
    for (bool changed = true; changed;) {
        changed = false;
        for (int k = 1; k < g.size(2); ++k)
            for (int j = 1; j < g.size(1); ++j)
                for (int i = 1; i < g.size(0); ++i) {
                    unsigned pattern = 0;
                    std::array<size_t, 8> cube{};
                    for (unsigned b = 0; b < 8; ++b) {
                        cube[b] = g.id(i - 1 + static_cast<int>(b & 1u), j - 1 + static_cast<int>((b >> 1) & 1u),
                                       k - 1 + static_cast<int>((b >> 2) & 1u));
                        if (f[cube[b]])
                            pattern |= 1u << b;
                    }
                    if (table.ok[pattern])
                        continue;
                    size_t best = cube[0];
                    double best_w = -std::numeric_limits<double>::infinity();
                    for (unsigned b = 0; b < 8; ++b)
                        if (!f[cube[b]] && winding[cube[b]] > best_w) {
                            best_w = winding[cube[b]];
                            best = cube[b];
                        }
                    f[best] = 1;
                    ++added;
                    changed = true;
                }
    }
    return added;
}

/// Fills the empty pieces that do not reach the grid's border (cavities). Returns cubes filled.
int fill_cavities(Grid& g)
{
    int count = 0;
    const std::vector<int> comp = g.components(0, &count);
    std::vector<char> outside(static_cast<size_t>(count), 0);
    for (size_t c = 0; c < g.cells(); ++c) {
        const auto [i, j, k] = g.ijk(c);
        if (comp[c] >= 0 && (i == 0 || j == 0 || k == 0 || i == g.size(0) - 1 || j == g.size(1) - 1 || k == g.size(2) - 1))
            outside[static_cast<size_t>(comp[c])] = 1;
    }
    int filled = 0;
    for (size_t c = 0; c < g.cells(); ++c)
        if (comp[c] >= 0 && !outside[static_cast<size_t>(comp[c])]) {
            g.filled()[c] = 1;
            ++filled;
        }
    return filled;
}

/// Keeps the largest face-connected piece of filled cubes. Returns cubes dropped.
int keep_largest_piece(Grid& g)
{
    int count = 0;
    const std::vector<int> comp = g.components(1, &count);
    if (count <= 1)
        return 0;
    std::vector<size_t> size(static_cast<size_t>(count), 0);
    for (int c : comp)
        if (c >= 0)
            ++size[static_cast<size_t>(c)];
    const int keep = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
    int dropped = 0;
    for (size_t c = 0; c < g.cells(); ++c)
        if (comp[c] >= 0 && comp[c] != keep) {
            g.filled()[c] = 0;
            ++dropped;
        }
    return dropped;
}

/// Rounds off the staircase of the cubes' exterior: Taubin smoothing (lambda 0.5, mu -0.53, so
/// without shrinking) of the exterior vertices over the exterior edges, the interior vertices
/// following by the thin-plate spline. Displacement mapping then starts from normals of a smooth
/// shape rather than of steps.
void round_off(BlockStructure& b, int iterations)
{
    const int np = static_cast<int>(b.points.size());
    const HexTopology topo = hex_topology(b.blocks, np);
    std::vector<std::vector<int>> nbr(static_cast<size_t>(np));
    for (const BlockFace& f : topo.exterior_faces)
        for (int k = 0; k < 4; ++k) {
            const int u = f.v[k], w = f.v[(k + 1) % 4];
            nbr[static_cast<size_t>(u)].push_back(w);
            nbr[static_cast<size_t>(w)].push_back(u);
        }
    for (auto& n : nbr) {
        std::sort(n.begin(), n.end());
        n.erase(std::unique(n.begin(), n.end()), n.end());
    }
    const std::vector<Vec3> raw = b.points;
    std::vector<Vec3> next = b.points;
    for (int it = 0; it < 2 * iterations; ++it) {
        const double factor = it % 2 == 0 ? 0.5 : -0.53;
        for (int v : topo.exterior_vertices) {
            const auto& n = nbr[static_cast<size_t>(v)];
            Vec3 mean = Vec3::Zero();
            for (int w : n)
                mean += b.points[static_cast<size_t>(w)];
            mean /= static_cast<double>(n.size());
            next[static_cast<size_t>(v)] = b.points[static_cast<size_t>(v)] + factor * (mean - b.points[static_cast<size_t>(v)]);
        }
        b.points.swap(next);
        next = b.points;
    }
    std::vector<Vec3> from, to;
    for (int v : topo.exterior_vertices) {
        from.push_back(raw[static_cast<size_t>(v)]);
        to.push_back(b.points[static_cast<size_t>(v)]);
    }
    const ThinPlateSpline tps = fit_thin_plate_spline(from, to);
    for (int v = 0; v < np; ++v)
        if (!topo.is_exterior[static_cast<size_t>(v)])
            b.points[static_cast<size_t>(v)] = tps.apply(raw[static_cast<size_t>(v)]);
}

} // namespace

namespace {

/// Inverted and poor blocks (VoxelOptions::poor_block_sj; inverted ones are poor too), the
/// smallest scaled Jacobian and the largest edge ratio of a structure.
struct BlockCounts {
    int inverted = 0;
    int poor = 0;
    double min_scaled_jacobian = 1; ///< as min_scaled_jacobian (block_topology.h)
    double max_edge_ratio = 0;
};

BlockCounts count_blocks(const BlockStructure& b, const VoxelOptions& options)
{
    BlockCounts n;
    for (const Hex& hx : b.blocks) {
        const hex::Corners c = hex::corners_of(b.points, hx);
        const double sj = hex_scaled_jacobian(c), ratio = hex_edge_ratio(c);
        n.min_scaled_jacobian = std::min(n.min_scaled_jacobian, sj);
        n.max_edge_ratio = std::max(n.max_edge_ratio, ratio);
        n.inverted += sj <= 0 ? 1 : 0;
        n.poor += sj <= 0 || sj < options.poor_block_sj || ratio > options.poor_block_edge_ratio ? 1 : 0;
    }
    return n;
}

/// One attempt: the grid shifted by `shift` (fractions of a cube along the principal axes).
VoxelBlocksResult build_voxel_blocks(const TriangleSurface& surface, const SurfaceIndex& index, const VoxelOptions& options,
                                     const Vec3& shift, const ProgressCallback& progress)
{
    const double h = options.block_size > 0 ? options.block_size : index.diagonal() / 20.0;

    // The grid lies in the principal frame, centred on the surface's box there.
    PrincipalFrame frame = principal_frame(surface.points);
    if (frame.axes.determinant() < 0)
        frame.axes.col(2) *= -1.0;
    BoundingBox box;
    for (const Vec3& p : surface.points)
        box.extend(frame.axes.transpose() * (p - frame.centroid));
    std::array<int, 3> n{};
    Vec3 origin;
    for (int a = 0; a < 3; ++a) {
        const double extent = box.max[a] - box.min[a];
        const int unshifted = static_cast<int>(std::ceil(extent / h)) + 2; // one empty cube either side
        const int extra = shift[a] != 0 ? 1 : 0; // a shifted grid keeps a whole empty cube either side
        n[a] = unshifted + 2 * extra;
        origin[a] = 0.5 * (box.min[a] + box.max[a]) - (0.5 * unshifted + extra - shift[a]) * h;
    }
    const double max_cells = 4e6;
    if (static_cast<double>(n[0]) * n[1] * n[2] > max_cells)
        throw InvalidInput("voxel template: block size " + std::to_string(h) + " mm gives more than " +
                           std::to_string(static_cast<long long>(max_cells)) + " grid cubes; use a larger block size");
    Grid g(n[0], n[1], n[2]);
    auto vertex_position = [&](int i, int j, int k) {
        return Vec3(frame.centroid + frame.axes * (origin + h * Vec3(i, j, k)));
    };

    report(progress, MessageKind::stage, "occupancy");
    std::vector<double> winding(g.cells(), 0.0);
    VoxelBlocksResult r;
    tbb::parallel_for(size_t(0), g.cells(), [&](size_t c) {
        const auto [i, j, k] = g.ijk(c);
        winding[c] = index.winding_number(frame.centroid + frame.axes * (origin + h * Vec3(i + 0.5, j + 0.5, k + 0.5)));
        g.filled()[c] = winding[c] > 0.5 ? 1 : 0;
    });
    r.cells_inside = static_cast<int>(std::count(g.filled().begin(), g.filled().end(), 1));
    if (r.cells_inside == 0)
        throw InvalidInput("voxel template: no cube of " + std::to_string(h) + " mm has its centre inside the surface; use a smaller block size");
    for (bool changed = true; changed;) {
        r.cells_dropped += keep_largest_piece(g);
        const int added = fill_cavities(g) + make_manifold(g, winding);
        r.cells_added += added;
        changed = added > 0;
    }

    // Blocks from the kept cubes; vertices numbered in grid order, so the result is deterministic.
    BlockStructure b;
    std::vector<int> vertex_id(static_cast<size_t>(n[0] + 1) * (n[1] + 1) * (n[2] + 1), -1);
    auto vid = [&](int i, int j, int k) -> int {
        const size_t key = (static_cast<size_t>(k) * (n[1] + 1) + j) * (n[0] + 1) + i;
        if (vertex_id[key] < 0) {
            vertex_id[key] = static_cast<int>(b.points.size());
            b.points.push_back(vertex_position(i, j, k));
        }
        return vertex_id[key];
    };
    for (size_t c = 0; c < g.cells(); ++c) {
        if (!g.filled()[c])
            continue;
        const auto [i, j, k] = g.ijk(c);
        Hex hx{};
        for (int v = 0; v < 8; ++v)
            hx[v] = vid(i + hex::corner_rst[v][0], j + hex::corner_rst[v][1], k + hex::corner_rst[v][2]);
        b.blocks.push_back(hx);
    }
    r.core_blocks = static_cast<int>(b.blocks.size());
    const double element_size = options.element_size > 0 ? options.element_size : 0.5 * h;
    b.seeds = seeds_from_element_size(b, element_size);

    report(progress, MessageKind::stage, "fit");
    round_off(b, 10);
    if (options.pillow) {
        // The layer goes in before fitting, so that no cube ever has faces on the surface.
        PillowOptions po;
        po.thickness = options.pillow_thickness;
        b = pillow_blocks(b, po);
        r.pillow_blocks = static_cast<int>(b.blocks.size()) - r.core_blocks;
    }
    // The rounded staircase goes most of the way by a smooth morph (no crossing normals in
    // pits and thin parts), then onto the surface by displacement mapping.
    {
        const HexTopology topo = hex_topology(b.blocks, static_cast<int>(b.points.size()));
        MorphOptions mo;
        mo.levels = 3;
        mo.initial_width = 3.0 * h / index.diagonal();
        mo.final_width = 0.75 * h / index.diagonal();
        mo.max_points = 6000;
        // The default templates of every bone were made and checked with one step for all and
        // these points.
        mo.local_step_control = false;
        mo.sample_spacing = 0;
        const MorphResult m = morph_onto(sample_exterior_faces(b, topo, 2), index, b.points, &b.blocks, mo, progress);
        report(progress, MessageKind::info,
               "morph onto the surface: two-way RMS " + std::to_string(m.rms_before) + " -> " +
                   std::to_string(m.rms_after) + " mm, " + std::to_string(m.iterations) + " iterations, " +
                   std::to_string(m.steps_halved) + " step(s) halved, worst block " + std::to_string(m.min_block_quality));
    }
    FitOptions fo;
    fo.harmonic_interior = true;
    fo.global_untangling = options.untangle_blocks;
    // Blocks on their own bone, after the morph: the nearest surface is theirs. Goals facing the
    // crude normals of a staircase's corners only (DisplacementOptions::facing) left a 4 mm L3
    // template with inverted blocks that the untangling no longer opened.
    fo.displacement.facing = false;
    fit_blocks(b, index, fo, progress);
    if (options.pillow) {
        // Where the fit moved the surface vertices farther than the layer is thick, the layer
        // collapsed: put it back, and repair the blocks from there (kept unless more invert).
        const std::vector<Vec3> fitted = b.points;
        const BlockCounts before = count_blocks(b, options);
        PillowOptions po;
        po.thickness = options.pillow_thickness;
        const PillowRefit pr = refit_pillow_layer(b, r.core_blocks, index, po);
        if (pr.inner_vertices > 0) {
            std::vector<VertexRole> roles(b.points.size(), VertexRole::free);
            const HexTopology topo = hex_topology(b.blocks, static_cast<int>(b.points.size()));
            for (int v : topo.exterior_vertices)
                roles[v] = VertexRole::on_surface;
            optimize_hexes(b.points, b.blocks, roles, &index, fo.repair, progress);
            const BlockCounts after = count_blocks(b, options);
            // Kept unless more blocks are inverted, or as many and more are poor.
            const bool worse = after.inverted > before.inverted ||
                               (after.inverted == before.inverted && after.poor > before.poor);
            char text[320];
            std::snprintf(text, sizeof text,
                          "pillow layer refitted: at its thinnest %.2f of its thickness (< 0: folded), %d of %d "
                          "inner vertices under half of it, %d left (no room); blocks inverted %d -> %d, poor %d -> "
                          "%d%s",
                          pr.thinnest_before, pr.thin, pr.inner_vertices, pr.kept, before.inverted, after.inverted,
                          before.poor, after.poor, worse ? "; not kept" : "");
            report(progress, MessageKind::info, text);
            if (worse)
                b.points = fitted;
        }
    }
    b.seeds = seeds_from_element_size(b, element_size);
    const BlockCounts counts = count_blocks(b, options);
    r.min_scaled_jacobian = counts.min_scaled_jacobian;
    r.inverted_blocks = counts.inverted;
    r.poor_blocks = counts.poor;
    r.max_edge_ratio = counts.max_edge_ratio;
    r.blocks = std::move(b);
    r.grid_shift = shift;
    r.block_size = h;
    return r;
}

} // namespace

namespace {

/// Polishes the chosen template's blocks (VoxelOptions::polish_sj): the interior vertices move,
/// the exterior ones stay on the bone where the fit put them (sliding, they leave the rims and
/// creases that the mapping needs them on); the seeds are left as they are. Kept unless more
/// blocks are inverted or poor, or the minimum falls.
void polish_blocks(VoxelBlocksResult& r, const SurfaceIndex& index, const VoxelOptions& options,
                   const ProgressCallback& progress)
{
    BlockStructure& b = r.blocks;
    if (options.polish_sj <= 0 || b.blocks.empty())
        return;
    const std::vector<Vec3> fitted = b.points;
    const BlockCounts before = count_blocks(b, options);
    std::vector<VertexRole> roles(b.points.size(), VertexRole::free);
    const HexTopology topo = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    for (int v : topo.exterior_vertices)
        roles[v] = VertexRole::fixed;
    HexOptimizationOptions po = FitOptions{}.repair;
    po.target_quality = options.polish_sj;
    po.max_edge_ratio = options.poor_block_edge_ratio;
    optimize_hexes(b.points, b.blocks, roles, &index, po, progress);
    const BlockCounts after = count_blocks(b, options);
    const bool worse = after.inverted > before.inverted || after.poor > before.poor ||
                       after.min_scaled_jacobian < before.min_scaled_jacobian;
    char text[200];
    std::snprintf(text, sizeof text, "blocks polished towards a scaled Jacobian of %.2f: worst %.3f -> %.3f%s",
                  options.polish_sj, before.min_scaled_jacobian, after.min_scaled_jacobian, worse ? "; not kept" : "");
    report(progress, MessageKind::info, text);
    if (worse) {
        b.points = fitted;
        return;
    }
    r.min_scaled_jacobian = after.min_scaled_jacobian;
    r.inverted_blocks = after.inverted;
    r.poor_blocks = after.poor;
    r.max_edge_ratio = after.max_edge_ratio;
}

/// make_voxel_blocks at one block size (options.block_size > 0).
VoxelBlocksResult voxel_blocks_at_size(const TriangleSurface& surface, const SurfaceIndex& index,
                                       const VoxelOptions& options, const ProgressCallback& progress)
{
    // Which cubes a bone's thin parts fill depends on where the grid lies; a fit that leaves
    // blocks poor is tried again on grids shifted by half a cube, and the best kept (fewest
    // inverted blocks, then fewest poor ones, then the highest minimum scaled Jacobian; the
    // first of equals).
    const std::vector<Vec3> all{Vec3(0, 0, 0), Vec3(0.5, 0, 0), Vec3(0, 0.5, 0), Vec3(0, 0, 0.5), Vec3(0.5, 0.5, 0.5)};
    const std::vector<Vec3> shifts = options.grid >= 0          ? std::vector<Vec3>{all[static_cast<size_t>(options.grid)]}
                                     : options.try_shifted_grids ? all
                                                                 : std::vector<Vec3>{all[0]};
    const auto better = [](const VoxelBlocksResult& a, const VoxelBlocksResult& b) {
        if (a.inverted_blocks != b.inverted_blocks)
            return a.inverted_blocks < b.inverted_blocks;
        if (a.poor_blocks != b.poor_blocks)
            return a.poor_blocks < b.poor_blocks;
        return a.min_scaled_jacobian > b.min_scaled_jacobian;
    };
    VoxelBlocksResult best;
    for (size_t i = 0; i < shifts.size(); ++i) {
        VoxelBlocksResult r;
        try {
            r = build_voxel_blocks(surface, index, options, shifts[i], progress);
        } catch (const InvalidInput&) {
            if (i == 0)
                throw;
            best.attempts = static_cast<int>(i) + 1; // no cube inside on that grid: not a candidate
            continue;
        }
        if (r.poor_blocks > 0 && i + 1 < shifts.size()) {
            char where[80] = "first grid";
            if (i > 0)
                std::snprintf(where, sizeof where, "grid shifted by (%.1f, %.1f, %.1f) cube", shifts[i].x(),
                              shifts[i].y(), shifts[i].z());
            char text[240];
            std::snprintf(text, sizeof text,
                          "%s: %d block(s) inverted and %d poor after fitting (min scaled Jacobian %.3f, largest "
                          "edge ratio %.1f); trying another",
                          where, r.inverted_blocks, r.poor_blocks - r.inverted_blocks, r.min_scaled_jacobian,
                          r.max_edge_ratio);
            report(progress, MessageKind::info, text);
        }
        if (i == 0 || better(r, best))
            best = std::move(r);
        best.attempts = static_cast<int>(i) + 1;
        if (best.poor_blocks == 0)
            break;
    }
    return best;
}

} // namespace

VoxelBlocksResult make_voxel_blocks(const TriangleSurface& surface, const VoxelOptions& options,
                                    const ProgressCallback& progress)
{
    if (surface.points.size() < 4 || surface.triangles.empty())
        throw InvalidInput("a voxel template needs a surface");
    if (options.block_size < 0 || options.element_size < 0 ||
        !(options.pillow_thickness > 0 && options.pillow_thickness < 0.5) || options.size_attempts < 1 ||
        !(options.coverage > 0) || !(options.sag > 0) || options.max_blocks < 1 ||
        !(options.poor_block_sj >= 0 && options.poor_block_sj < 1) || !(options.poor_block_edge_ratio >= 1) ||
        !(options.polish_sj >= 0 && options.polish_sj < 1) || options.grid < -1 || options.grid > 4)
        throw InvalidInput("voxel template: sizes must not be negative, the pillow thickness must be in (0, 0.5), "
                           "size_attempts and max_blocks >= 1, coverage > 0, sag > 0, poor_block_sj and polish_sj in "
                           "[0, 1), poor_block_edge_ratio >= 1 and grid in [-1, 4]");
    const SurfaceIndex index(surface);
    // What the blocks leave out, and the seeds: the element size asked for or the default
    // (see VoxelOptions::element_size).
    const auto measure = [&](VoxelBlocksResult& r) {
        const SurfaceFidelity f = surface_fidelity(HexMesh{r.blocks.points, r.blocks.blocks, {}}, index);
        r.uncovered = f.surface_to_mesh.max;
        const double h = r.block_size;
        r.element_size = options.element_size;
        if (r.element_size <= 0) {
            const double m = f.surface_to_mesh_by_area.mean;
            r.element_size = 0.5 * h;
            if (m > 0)
                r.element_size = std::min(r.element_size, std::max(h / 6.0, h * std::sqrt(options.sag / m)));
        }
        r.blocks.seeds = seeds_from_element_size(r.blocks, r.element_size);
    };
    if (options.block_size > 0) {
        VoxelBlocksResult r = voxel_blocks_at_size(surface, index, options, progress);
        measure(r);
        polish_blocks(r, index, options, progress);
        return r;
    }
    // The default size, and smaller ones while blocks stay poor or the surface lies far
    // from them: a part thinner than the cubes (a lamina, a process, a shaft) or more curved
    // than they follow is what does both, and smaller cubes follow it.
    const auto covering = [&](const VoxelBlocksResult& r) { return r.uncovered <= options.coverage * r.block_size; };
    const auto covers = [&](const VoxelBlocksResult& r) { return r.poor_blocks == 0 && covering(r); };
    const auto better = [&](const VoxelBlocksResult& a, const VoxelBlocksResult& b) {
        if (a.inverted_blocks != b.inverted_blocks)
            return a.inverted_blocks < b.inverted_blocks;
        if (covering(a) != covering(b))
            return covering(a);
        // Both cover: the fewer poor blocks. Neither does: the closer cover (a part of the bone
        // left out is no success either), then the fewer poor blocks.
        const bool closer = a.uncovered < b.uncovered - 1e-9, farther = a.uncovered > b.uncovered + 1e-9;
        if (!covering(a) && (closer || farther))
            return closer;
        if (a.poor_blocks != b.poor_blocks)
            return a.poor_blocks < b.poor_blocks;
        if (closer || farther)
            return closer;
        return a.min_scaled_jacobian > b.min_scaled_jacobian;
    };
    VoxelBlocksResult best;
    VoxelOptions o = options;
    o.block_size = index.diagonal() / 20.0;
    int attempts = 0;
    for (int k = 0; k < options.size_attempts; ++k, o.block_size *= 0.8) {
        if (k > 0) {
            char text[200];
            if (best.inverted_blocks > 0)
                std::snprintf(text, sizeof text, "%d block(s) still inverted: trying %.2f mm cubes", best.inverted_blocks,
                              o.block_size);
            else if (best.poor_blocks > 0 && covering(best))
                std::snprintf(text, sizeof text,
                              "%d block(s) still poor (min scaled Jacobian %.3f, largest edge ratio %.1f): trying "
                              "%.2f mm cubes",
                              best.poor_blocks, best.min_scaled_jacobian, best.max_edge_ratio, o.block_size);
            else
                std::snprintf(text, sizeof text,
                              "the bone's surface lies up to %.2f mm from the blocks: trying %.2f mm cubes",
                              best.uncovered, o.block_size);
            report(progress, MessageKind::info, text);
        }
        VoxelBlocksResult r;
        try {
            r = voxel_blocks_at_size(surface, index, o, progress);
        } catch (const InvalidInput&) {
            if (k == 0)
                throw;
            break; // no grid at this size: keep the best so far
        }
        measure(r);
        attempts += r.attempts;
        const bool too_many = k > 0 && static_cast<int>(r.blocks.blocks.size()) > options.max_blocks;
        if (too_many && best.inverted_blocks == 0) {
            char text[200];
            std::snprintf(text, sizeof text,
                          "%.2f mm cubes give %zu blocks (more than %d): keeping %.2f mm, the surface up to %.2f mm "
                          "from the blocks",
                          o.block_size, r.blocks.blocks.size(), options.max_blocks, best.block_size, best.uncovered);
            report(progress, MessageKind::info, text);
            best.attempts = attempts;
            best.sizes_tried = k + 1;
            break;
        }
        if (k == 0 || better(r, best))
            best = std::move(r);
        best.attempts = attempts;
        best.sizes_tried = k + 1;
        if (covers(best) || too_many)
            break;
    }
    polish_blocks(best, index, options, progress);
    return best;
}

} // namespace hexmap
