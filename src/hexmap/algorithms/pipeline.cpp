#include "hexmap/algorithms/pipeline.h"

#include <chrono>
#include <cmath>

#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/meshing/carried_mesh.h"
#include "hexmap/algorithms/meshing/seeding.h"

namespace hexmap {

PipelineResult run_pipeline(const BlockStructure& blocks, const TriangleSurface* template_surface,
                            const TriangleSurface& target, const PipelineOptions& options,
                            const ProgressCallback& progress)
{
    PipelineResult r;
    auto t0 = std::chrono::steady_clock::now();
    auto lap = [&](const std::string& stage) {
        const auto now = std::chrono::steady_clock::now();
        r.timings.push_back({stage, std::chrono::duration<double>(now - t0).count()});
        t0 = now;
    };

    report(progress, MessageKind::stage, "map");
    r.map = map_blocks(blocks, target, template_surface, options.map, progress);
    lap("map");
    const RegistrationResult& reg = r.map.registration;
    if (options.map.register_first) {
        if (!(reg.scale >= options.min_plausible_scale && reg.scale <= 1.0 / options.min_plausible_scale)) {
            r.failed_stage = PipelineStage::registration;
            r.failure = "registration scaled the template by " + std::to_string(reg.scale) +
                        ": the target is far " + (reg.scale < 1 ? "smaller" : "larger") +
                        " than the template (are both in mm?)";
            return r;
        }
        // Not meeting the convergence tolerance within the iteration limit is no failure by
        // itself (ICP creeps along long bones); a residual that is a large part of the bone is.
        const double rms = std::max(reg.rms_forward, reg.rms_backward), diag = bounding_box(target).diagonal();
        if (rms > options.max_residual_fraction * diag) {
            r.failed_stage = PipelineStage::registration;
            r.failure = "registration left a residual of " + std::to_string(rms) + " mm, " +
                        std::to_string(100 * rms / diag) + "% of the target's size: the template does not fit this bone";
            return r;
        }
    }
    if (r.map.morphed) {
        const double diag = bounding_box(target).diagonal(), rms = r.map.morph.rms_after;
        if (rms > options.max_morph_residual_fraction * diag) {
            r.failed_stage = PipelineStage::registration;
            r.failure = "the template does not fit this bone: after registration and morph its surface is still " +
                        std::to_string(rms) + " mm (RMS, " + std::to_string(100 * rms / diag) +
                        "% of the target's size) from the target, more than " +
                        std::to_string(100 * options.max_morph_residual_fraction) +
                        "%; use a template of this kind of bone";
            return r;
        }
    }
    if (!r.map.inverted_blocks.empty()) {
        // Blocks that are only just flat may still mesh into elements that improvement can make
        // valid (it has many more nodes to move); blocks turned inside out cannot.
        if (r.map.min_scaled_jacobian < -options.max_block_flatness) {
            r.failed_stage = PipelineStage::mapping;
            r.failure = std::to_string(r.map.inverted_blocks.size()) + " block(s) inverted after mapping (worst scaled Jacobian " +
                        std::to_string(r.map.min_scaled_jacobian) + ")";
            r.failed_blocks = r.map.blocks;
            return r;
        }
        report(progress, MessageKind::warning,
               std::to_string(r.map.inverted_blocks.size()) + " block(s) flat after mapping (worst scaled Jacobian " +
                   std::to_string(r.map.min_scaled_jacobian) + "); meshing them and leaving the rest to improvement");
    }

    report(progress, MessageKind::stage, "mesh");
    const SurfaceIndex index(target);
    BlockStructure b = r.map.blocks;
    const PillowNeed need = pillow_need(b);
    r.pillowed = options.pillow && need.needed();
    if (options.element_size > 0)
        b.seeds = seeds_from_element_size(b, options.element_size);
    else if (options.elements > 0)
        b.seeds = r.pillowed ? seeds_for_pillowed_count(b, options.elements) : seeds_for_element_count(b, options.elements);
    const std::vector<Seed> seeds = b.seeds; // before any pillow layer
    report(progress, MessageKind::info, "pillow need: " + std::to_string(need.blocks_with_two_exterior_faces) +
                                            " block(s) with two exterior faces, " + std::to_string(need.creases) + " of " +
                                            std::to_string(need.exterior_edges) + " exterior edges at creases; " +
                                            (r.pillowed ? "pillow layer added" : "no pillow layer"));
    if (r.pillowed) {
        b = pillow_blocks(b);
        report(progress, MessageKind::info, "pillow layer: " + std::to_string(b.blocks.size() - r.map.blocks.blocks.size()) + " blocks");
        const FitResult fit = fit_blocks(b, index, {}, progress);
        if (fit.repair.inverted_after > 0) {
            r.failed_stage = PipelineStage::meshing;
            r.failure = std::to_string(fit.repair.inverted_after) +
                        " block(s) of the pillowed structure inverted after fitting it to the target";
            r.failed_blocks = std::move(b);
            return r;
        }
    }
    r.placement = NodePlacement::blocks;
    if (options.placement == NodePlacement::carried && !(template_surface && options.map.register_first))
        report(progress, MessageKind::warning,
               "carried placement needs the template's surface and registration: meshing the mapped blocks instead");
    if (options.placement == NodePlacement::carried && template_surface && options.map.register_first) {
        // The template with the same seeds (and layer), on its own bone, carried onto this one.
        BlockStructure tb{blocks.points, blocks.blocks, seeds, {}};
        const SurfaceIndex own(*template_surface);
        bool usable = true;
        if (r.pillowed) {
            tb = pillow_blocks(tb);
            usable = fit_blocks(tb, own, {}, progress).repair.inverted_after == 0;
        }
        if (!usable)
            report(progress, MessageKind::warning,
                   "the pillowed template does not fit its own surface: meshing the mapped blocks instead");
        if (usable) {
            // A registration of its own, free of the blocks (which only need to stay valid):
            // non-rigid, all the way onto the target.
            const TriangleSurface source = transformed(*template_surface, r.map.registration.transform);
            r.surface_registration = register_surface_nonrigid(source, index, options.surface_registration, progress);
            report(progress, MessageKind::info,
                   "non-rigid surface registration for the nodes: RMS " + std::to_string(r.surface_registration.rms_before) +
                       " -> " + std::to_string(r.surface_registration.rms_after) + " mm (" +
                       std::to_string(r.surface_registration.field.nodes.size()) + " nodes)");
            const SurfaceRegistrationResult& sr = r.surface_registration;
            // A registration that paired few samples, or got no nearer, carries nothing.
            if (sr.accepted_fraction < 0.5 || sr.rms_after > sr.rms_before + 1e-9 * index.diagonal()) {
                usable = false;
                report(progress, MessageKind::warning,
                       "the non-rigid surface registration did not fit (" +
                           std::to_string(static_cast<int>(100 * sr.accepted_fraction)) +
                           "% of its samples paired): meshing the mapped blocks instead");
            }
        }
        if (usable) {
            CarryOptions co;
            co.meshing = options.meshing;
            CarriedMesh cm = carry_template_mesh(tb, own, r.map.registration.transform, r.surface_registration.field, index, co,
                                                 progress);
            r.mesh = std::move(cm.mesh);
            r.carried_residual = cm.residual;
            r.carried_far_side_hits = cm.far_side_hits;
            r.placement = NodePlacement::carried;
        }
    }
    if (r.placement == NodePlacement::blocks)
        r.mesh = mesh_blocks(b, &index, options.meshing, progress);
    r.mapped_nodes = r.mesh.mesh.points;
    lap("mesh");
    r.quality_meshed = summarize_quality(r.mesh.mesh);
    lap("quality");

    report(progress, MessageKind::stage, "improve");
    ImproveOptions io = options.improve;
    if (r.placement == NodePlacement::carried)
        io.coverage_passes = 0; // the field spread the nodes; relaxation would slide them off their anatomy
    r.improvement = improve_mesh(r.mesh.mesh, index, r.mesh.surface_node, io, progress);
    lap("improve");
    r.quality_improved = summarize_quality(r.mesh.mesh);
    r.fidelity = surface_fidelity(r.mesh.mesh, index);
    lap("quality after");
    if (r.quality_improved.sj_nonpositive.count > 0) {
        r.failed_stage = PipelineStage::improvement;
        r.failure = std::to_string(r.quality_improved.sj_nonpositive.count) +
                    " element(s) still inverted after improvement (worst: element, counted from 0, " +
                    std::to_string(r.quality_improved.worst.empty() ? -1 : r.quality_improved.worst[0].element) +
                    ", block " + std::to_string(r.quality_improved.worst.empty() ? -1 : r.quality_improved.worst[0].block) +
                    ")";
        if (r.improvement.gave_up)
            r.failure += "; the first round left so many that the others were skipped: the template does not fit this "
                         "bone well enough (a template made on a bone more like it, or with smaller blocks, may)";
    }
    return r;
}

} // namespace hexmap
