#include "hexmap/algorithms/morph/mapping.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/morph/harmonic.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/algorithms/morph/thin_plate_spline.h"
#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

class StageClock {
public:
    StageClock(MapResult& r, const ProgressCallback& p) : r_(r), p_(p) {}
    void start(const std::string& name)
    {
        stop();
        name_ = name;
        t0_ = std::chrono::steady_clock::now();
        report(p_, MessageKind::stage, name);
    }
    void stop()
    {
        if (name_.empty())
            return;
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
        r_.timings.push_back({name_, s});
        name_.clear();
    }

private:
    MapResult& r_;
    const ProgressCallback& p_;
    std::string name_;
    std::chrono::steady_clock::time_point t0_;
};

} // namespace

std::vector<Vec3> sample_exterior_faces(const BlockStructure& blocks, const HexTopology& topology, int n)
{
    n = std::max(n, 2);
    std::vector<Vec3> out;
    out.reserve(topology.exterior_faces.size() * static_cast<size_t>(n * n));
    for (const BlockFace& f : topology.exterior_faces) {
        const Vec3 &a = blocks.points[f.v[0]], &b = blocks.points[f.v[1]], &c = blocks.points[f.v[2]],
                   &d = blocks.points[f.v[3]];
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                const double u = (i + 0.5) / n, v = (j + 0.5) / n;
                out.push_back((1 - u) * (1 - v) * a + u * (1 - v) * b + u * v * c + (1 - u) * v * d);
            }
    }
    return out;
}

FitResult fit_blocks(BlockStructure& blocks, const SurfaceIndex& surface, const FitOptions& options,
                     const ProgressCallback& progress, const std::vector<Vec3>* spline_from)
{
    FitResult r;
    const int np = static_cast<int>(blocks.points.size());
    const HexTopology topo = hex_topology(blocks.blocks, np);
    std::vector<Vec3>& pts = blocks.points;
    if (spline_from && spline_from->size() != pts.size())
        throw InvalidInput("fit_blocks: spline_from needs one position per block vertex");
    const std::vector<Vec3> before = spline_from ? *spline_from : pts;
    r.displacement = map_to_surface(pts, topo, surface, options.displacement, progress);

    if (options.harmonic_interior) {
        std::vector<Vec3> d(static_cast<size_t>(np), Vec3::Zero());
        for (int v : topo.exterior_vertices)
            d[v] = pts[v] - before[v];
        spread_harmonically(d, hex_edge_neighbours(blocks.blocks, np), topo.is_exterior);
        for (int v = 0; v < np; ++v)
            if (!topo.is_exterior[v])
                pts[v] = before[v] + d[v];
    } else {
        std::vector<Vec3> from, to;
        for (int v : topo.exterior_vertices) {
            from.push_back(before[v]);
            to.push_back(pts[v]);
        }
        const ThinPlateSpline tps = fit_thin_plate_spline(from, to);
        for (int v = 0; v < np; ++v)
            if (!topo.is_exterior[v])
                pts[v] = tps.apply(before[v]);
    }
    r.min_scaled_jacobian_after_spline = min_scaled_jacobian(pts, blocks.blocks);
    r.inverted_after_spline = static_cast<int>(blocks_below(pts, blocks.blocks, 0.0).size());

    std::vector<VertexRole> roles(np, VertexRole::free);
    for (int v : topo.exterior_vertices)
        roles[v] = VertexRole::on_surface;
    r.repair = optimize_hexes(pts, blocks.blocks, roles, &surface, options.repair, progress);
    // Per-vertex repair locks where every move of a vertex would invert a neighbour; then the
    // vertices around the inverted blocks move together, and the repair raises the minimum
    // from there, while the number of inverted blocks falls.
    r.inverted_before_untangling = r.repair.inverted_after;
    for (int pass = 0; options.global_untangling && pass < 4 && r.repair.inverted_after > 0; ++pass) {
        const std::vector<Vec3> kept = pts;
        untangle_hexes(pts, blocks.blocks, roles, &surface, {}, progress);
        const HexOptimizationResult again = optimize_hexes(pts, blocks.blocks, roles, &surface, options.repair, progress);
        ++r.untangling_runs;
        report(progress, MessageKind::info,
               "blocks: global untangling " + std::to_string(r.repair.inverted_after) + " -> " +
                   std::to_string(again.inverted_after) + " inverted block(s)");
        const bool fewer = again.inverted_after < r.repair.inverted_after ||
                           (again.inverted_after == r.repair.inverted_after &&
                            again.min_quality_after > r.repair.min_quality_after + 1e-9);
        if (!fewer) {
            pts = kept;
            break;
        }
        r.repair.inverted_after = again.inverted_after;
        r.repair.min_quality_after = again.min_quality_after;
        r.repair.target_reached = again.target_reached;
        r.repair.sweeps += again.sweeps;
        r.repair.moves += again.moves;
    }
    return r;
}

MapResult map_blocks(const BlockStructure& blocks, const TriangleSurface& target, const TriangleSurface* template_surface,
                     const MapOptions& options, const ProgressCallback& progress)
{
    MapResult r;
    StageClock clock(r, progress);
    const int np = static_cast<int>(blocks.points.size());

    clock.start("topology");
    const HexTopology topo = hex_topology(blocks.blocks, np);
    if (topo.exterior_vertices.size() < 4)
        throw InvalidInput("the block structure has fewer than 4 exterior vertices");
    r.exterior_vertices = static_cast<int>(topo.exterior_vertices.size());
    const SurfaceIndex target_index(target);
    r.target_diagonal = target_index.diagonal();

    r.surface_to_surface = template_surface != nullptr;
    if (options.register_first) {
        clock.start("registration");
        const std::vector<Vec3> source =
            template_surface ? template_surface->points : sample_exterior_faces(blocks, topo, options.face_samples);
        r.registration = register_points(source, target.points, options.registration, progress);
    } else {
        r.registration.converged = true;
    }
    std::vector<Vec3> pts(blocks.points.size());
    for (int i = 0; i < np; ++i)
        pts[i] = r.registration.transform.apply(blocks.points[i]);
    // A mirroring transform would turn every block inside out; registration never mirrors,
    // so the block orientation is kept.

    if (options.morph && template_surface && options.register_first) {
        clock.start("morph");
        std::vector<Vec3> source(template_surface->points.size());
        for (size_t i = 0; i < source.size(); ++i)
            source[i] = r.registration.transform.apply(template_surface->points[i]);
        // The template surface's own normals, as registration turned it: they keep each sample's
        // pull to the target's surface on its side.
        const std::vector<Vec3> normals = vertex_normals(transformed(*template_surface, r.registration.transform));
        r.morph = morph_onto(source, target_index, pts, &blocks.blocks, options.morph_options, progress, normals);
        report(progress, MessageKind::info, "morph: two-way RMS " + std::to_string(r.morph.rms_before) + " -> " +
                                                std::to_string(r.morph.rms_after) + " mm, worst block " +
                                                std::to_string(r.morph.min_block_quality) + ", " +
                                                std::to_string(r.morph.steps_halved) + " step(s) halved");
        r.morphed = true;
    }
    const std::vector<Vec3> registered = pts;
    bool enclose = options.enclose;
    if (enclose && template_surface) {
        const SurfaceIndex own(*template_surface);
        double worst = 0;
        for (int v : topo.exterior_vertices)
            worst = std::max(worst, own.closest_point(blocks.points[v]).distance);
        enclose = worst > 1e-4 * own.diagonal();
        if (!enclose)
            report(progress, MessageKind::info, "enclose: skipped, the template's exterior vertices lie on its surface");
    }
    if (enclose) {
        r.enclosed = true;
        clock.start("enclose");
        r.enclose = enclose_surface(pts, blocks.blocks, topo, target_index, options.enclose_options, progress);
    }

    clock.start("fit");
    BlockStructure moved{std::move(pts), blocks.blocks, {}, {}};
    FitOptions fo;
    fo.displacement = options.displacement;
    fo.repair = options.repair;
    const FitResult fit = fit_blocks(moved, target_index, fo, progress, &registered);
    pts = std::move(moved.points);
    r.displacement = fit.displacement;
    r.min_scaled_jacobian_after_spline = fit.min_scaled_jacobian_after_spline;
    r.inverted_after_spline = fit.inverted_after_spline;
    r.repair = fit.repair;

    const int first_pillow = options.refit_pillow_layer ? pillow_layer_start(blocks) : -1;
    // A layer whose depth cannot be measured on the template (folded there) is left as mapped.
    const double pillow_depth = first_pillow >= 0 ? pillow_layer_thickness(blocks, first_pillow) : 0.0;
    if (first_pillow >= 0 && pillow_depth >= 0.02) {
        const int first = first_pillow;
        clock.start("pillow refit");
        r.pillow_refit_ran = true;
        PillowOptions po;
        po.thickness = std::min(pillow_depth, 0.45);
        po.refit_beyond_degrees = options.pillow_refit_degrees;
        BlockStructure refit{pts, blocks.blocks, {}, {}};
        const double min_before = min_scaled_jacobian(pts, blocks.blocks);
        const auto inverted_before = blocks_below(pts, blocks.blocks, 0.0).size();
        r.pillow_refit = refit_pillow_layer(refit, first, target_index, po);
        std::vector<VertexRole> roles(np, VertexRole::free);
        for (int v : topo.exterior_vertices)
            roles[v] = VertexRole::on_surface;
        const HexOptimizationResult again =
            optimize_hexes(refit.points, blocks.blocks, roles, &target_index, options.repair, progress);
        const double min_after = min_scaled_jacobian(refit.points, blocks.blocks);
        const auto inverted_after = blocks_below(refit.points, blocks.blocks, 0.0).size();
        // Kept unless more blocks invert, or as many and the worst block ends below where it
        // was and below the repair's target.
        r.pillow_refitted = inverted_after < inverted_before ||
                            (inverted_after == inverted_before && min_after >= std::min(min_before, options.repair.target_quality));
        char text[300];
        std::snprintf(text, sizeof text,
                      "pillow layer refitted (%.2f of the exterior edges deep): at its thinnest %.2f of that, %d of %d "
                      "inner vertices under half, %d upright left, %d left (no room); blocks inverted %zu -> %zu, worst "
                      "%.3f -> %.3f%s",
                      po.thickness, r.pillow_refit.thinnest_before, r.pillow_refit.thin, r.pillow_refit.inner_vertices,
                      r.pillow_refit.upright, r.pillow_refit.kept, inverted_before, inverted_after, min_before, min_after,
                      r.pillow_refitted ? "" : "; not kept");
        report(progress, MessageKind::info, text);
        if (r.pillow_refitted) {
            pts = std::move(refit.points);
            r.repair.sweeps += again.sweeps;
            r.repair.moves += again.moves;
            r.repair.min_quality_after = again.min_quality_after;
            r.repair.inverted_after = again.inverted_after;
            r.repair.target_reached = again.target_reached;
        }
    }

    clock.start("checks");
    r.min_scaled_jacobian = min_scaled_jacobian(pts, blocks.blocks);
    r.inverted_blocks = blocks_below(pts, blocks.blocks, 0.0);
    double sum = 0;
    for (int v : topo.exterior_vertices) {
        const double d = target_index.closest_point(pts[v]).distance;
        sum += d;
        r.max_exterior_distance = std::max(r.max_exterior_distance, d);
    }
    r.mean_exterior_distance = sum / static_cast<double>(topo.exterior_vertices.size());
    clock.stop();

    r.blocks.points = std::move(pts);
    r.blocks.blocks = blocks.blocks;
    r.blocks.seeds = blocks.seeds;
    return r;
}

} // namespace hexmap
