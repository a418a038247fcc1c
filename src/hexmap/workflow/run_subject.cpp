#include "hexmap/workflow/run_subject.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <cerrno>
#include <csignal>
#include <cstdlib>

#include <unistd.h>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/quality/connectivity_hash.h"
#include "hexmap/algorithms/registration/mirror.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/meshing/quadratic.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/version.h"
#include "hexmap/workflow/report.h"

namespace hexmap::workflow {

namespace {

const char* const result_files[] = {"blocks.vtk",  "mesh.vtu",        "mesh.inp",        "mesh.feb",
                                    "mesh.msh",    "report.json",     "report.md",       "run-failed.json",
                                    "failed-mesh.vtu", "failed-blocks.vtk"};

const char* const axis_names[] = {"x", "y", "z"};

const char* mode_name(RegistrationMode m)
{
    return m == RegistrationMode::rigid ? "rigid" : m == RegistrationMode::similarity ? "similarity" : "affine";
}

} // namespace

PipelineOptions pipeline_options(const RunOptions& a)
{
    PipelineOptions po;
    po.map.registration.mode = a.mode;
    po.map.morph = a.morph;
    po.element_size = a.element_size;
    po.elements = a.elements;
    po.improve.target_min_sj = a.target_min_sj;
    po.improve.restarts = a.improve_rounds - 1;
    po.improve.restart_below_sj = std::min(a.goals.min_sj, a.target_min_sj); // rounds also go on below the goal
    if (!a.give_up)
        po.improve.give_up_fraction = 0;
    po.placement = a.placement;
    po.max_morph_residual_fraction = a.max_misfit_percent / 100.0;
    return po;
}

/// The verdict's missed goals, one line each (empty: pass).
std::vector<std::string> judge(const PipelineResult& r, const RunGoals& g)
{
    std::vector<std::string> missed;
    char text[320];
    const QualitySummary& q = r.quality_improved;
    if (q.min_scaled_jacobian < g.min_sj) {
        // Element ids as in mesh.inp (from 1); ParaView's cell ids count from 0.
        std::snprintf(text, sizeof text,
                      "minimum scaled Jacobian %.6f < %.3g (worst element %d of mesh.inp, cell %d in ParaView, "
                      "block %d)",
                      q.min_scaled_jacobian, g.min_sj, q.worst[0].element + 1, q.worst[0].element, q.worst[0].block);
        missed.emplace_back(text);
    }
    if (r.fidelity.mesh_to_surface.max > g.max_node_offset) {
        std::snprintf(text, sizeof text, "a boundary node is %.6f mm off the surface (> %.3g mm)",
                      r.fidelity.mesh_to_surface.max, g.max_node_offset);
        missed.emplace_back(text);
    }
    // The fit is judged by area (triangle centroids weighing by their area), which does not
    // depend on where a surface's vertices happen to lie (a stair-stepped segmentation puts
    // them all on its steps); the per-vertex figures stay in the report.
    const AreaDistanceStats& by_area = r.fidelity.surface_to_mesh_by_area;
    if (by_area.mean > g.fit_mean) {
        std::snprintf(text, sizeof text, "mean distance from the surface to the mesh, by area, %.6f mm > %s",
                      by_area.mean, format_mm(g.fit_mean).c_str());
        missed.emplace_back(text);
    }
    if (by_area.p99 > g.fit_p99) {
        std::snprintf(text, sizeof text,
                      "99%% of the surface, by area, is within %.3f mm of the mesh (goal %.3g mm): the mesh misses "
                      "part of the bone",
                      by_area.p99, g.fit_p99);
        missed.emplace_back(text);
    }
    // A nearly collapsed element (an edge of 0.02 mm beside 4 mm ones) has a fine scaled
    // Jacobian and is still useless for FE.
    if (q.max_edge_ratio > g.max_edge_ratio) {
        std::snprintf(text, sizeof text, "largest edge ratio %.1f > %.1f (a nearly collapsed element)",
                      q.max_edge_ratio, g.max_edge_ratio);
        missed.emplace_back(text);
    }
    // An edge far shorter than the mesh's others (0.016 mm in a mesh of 4 mm elements) is a
    // collapse even where the element's edge ratio is modest (all its edges short).
    if (q.near_collapsed_elements.count > 0) {
        std::snprintf(text, sizeof text,
                      "%zu element(s) with a near-collapsed edge, shorter than %.0f%% of the median edge (%.3g mm): "
                      "the shortest, %.3g mm, in element %d of mesh.inp",
                      q.near_collapsed_elements.count, 100 * q.near_collapsed_edge_fraction, q.median_edge_mm,
                      q.min_edge_mm, q.min_edge_element + 1);
        missed.emplace_back(text);
    }
    return missed;
}

namespace {

std::string markdown_report(const RunOptions& a, const PipelineResult& r, const std::vector<std::string>& missed)
{
    std::ostringstream o;
    o << "# hexmap run\n\n";
    o << "- template: `" << a.template_blocks.string() << "` (" << r.map.blocks.blocks.size() << " blocks)\n";
    o << "- template surface: `" << a.template_surface.string() << "`\n";
    o << "- target: `" << a.target.string() << "`\n";
    o << "- options: "
      << (a.element_size > 0 ? "element size " + std::to_string(a.element_size) + " mm"
          : a.elements > 0   ? "about " + std::to_string(a.elements) + " elements"
                             : std::string("the template's own seeds"))
      << ", " << mode_name(a.mode) << " registration" << (a.morph ? "" : ", no morph") << ", nodes placed by "
      << (r.placement == NodePlacement::carried ? "carrying the template's mesh" : "meshing the mapped blocks")
      << (a.mirror_axis < 0 ? "" : std::string(", target mirrored in ") + axis_names[a.mirror_axis])
      << ", improvement aiming at min SJ " << a.target_min_sj << " in at most " << a.improve_rounds
      << " round(s) (and one with linear-programming moves if elements stay inverted)\n";
    o << "- hexmap " << hexmap::version << ", lengths in mm\n\n";
    o << "## Verdict\n\n";
    if (missed.empty())
        o << "**pass**: every goal met.\n\n";
    else
        for (const auto& v : missed)
            o << "- **missed**: " << v << "\n";
    o << "\n## Quality\n\n```\n"
      << quality_table({"after meshing", "after improvement"}, {r.quality_meshed, r.quality_improved},
                       {nullptr, &r.fidelity})
      << "```\n\n## Where the mesh misses the bone most\n\n";
    if (r.fidelity.worst_misses.empty())
        o << "- none: the whole surface lies on the mesh\n";
    for (const SurfaceMiss& m : r.fidelity.worst_misses) {
        char line[160];
        std::snprintf(line, sizeof line, "- %.3f mm at (%.1f, %.1f, %.1f)\n", m.distance, m.point.x(), m.point.y(),
                      m.point.z());
        o << line;
    }
    o << "\n## Elements outside the bone (air the mesh fills)\n\n";
    if (r.fidelity.outside_places.empty())
        o << "- none\n";
    else
        o << "- " << r.fidelity.elements_outside << " element(s); the deepest places:\n";
    for (const SurfaceMiss& m : r.fidelity.outside_places) {
        char line[160];
        std::snprintf(line, sizeof line, "- %.3f mm deep at (%.1f, %.1f, %.1f)\n", m.distance, m.point.x(), m.point.y(),
                      m.point.z());
        o << line;
    }
    o << "\n## Registration\n\n";
    o << "- rms " << r.map.registration.rms_forward << " / " << r.map.registration.rms_backward
      << " mm (template to target / target to template), scale " << r.map.registration.scale << ", "
      << (r.map.registration.converged ? "converged" : "not converged") << "\n\n## Time (s)\n\n";
    for (const auto& t : r.timings)
        o << "- " << t.stage << ": " << t.seconds << "\n";
    o << "\n## Files\n\n- `blocks.vtk` mapped building blocks (IA-FEMesh / ParaView)\n- `mesh.vtu` mesh with "
         "`block_id` and `scaled_jacobian` (ParaView)\n- `mesh.inp` Abaqus / CalculiX deck (mesh, sets, outer "
         "surface)\n- `report.json` every figure\n";
    if (a.figures)
        o << "- `figures/` (a) blocks on the target, (b) mesh coloured by scaled Jacobian, (c) histograms, (d) the "
             "bone coloured by its distance to the mesh\n";
    return o.str();
}

json options_json(const RunOptions& a)
{
    return {{"element_size_mm", a.element_size > 0 ? json(a.element_size) : json(nullptr)},
            {"elements", a.elements > 0 ? json(a.elements) : json(nullptr)},
            {"seeds", a.element_size > 0 || a.elements > 0 ? "computed on the mapped blocks" : "the template's own"},
            {"mode", mode_name(a.mode)},
            {"morph", a.morph},
            {"placement", a.placement == NodePlacement::carried ? "carried" : "blocks"},
            {"mirror_target", a.mirror_axis < 0 ? json(nullptr) : json(axis_names[a.mirror_axis])},
            {"target_min_sj", a.target_min_sj},
            {"goal_min_sj", a.goals.min_sj},
            {"goal_fit_mean_mm", a.goals.fit_mean},
            {"goal_fit_p99_mm", a.goals.fit_p99},
            {"goal_max_edge_ratio", a.goals.max_edge_ratio},
            {"max_misfit_percent", a.max_misfit_percent},
            {"improve_rounds", a.improve_rounds},
            {"no_give_up", !a.give_up},
            {"c3d8r", a.reduced_integration},
            {"element_type", io::abaqus_element_name(a.element_type)},
            {"fe_formats", a.fe_formats}};
}

/// The inverted blocks of a failed mapping or meshing: the worst 100, with where they are.
json inverted_blocks_json(const BlockStructure& fb, std::size_t& count)
{
    std::vector<std::pair<double, int>> bad;
    for (int id : blocks_below(fb.points, fb.blocks, 0.0))
        bad.emplace_back(hex_scaled_jacobian(hex::corners_of(fb.points, fb.blocks[static_cast<size_t>(id)])), id);
    std::sort(bad.begin(), bad.end());
    count = bad.size();
    json worst = json::array();
    for (size_t k = 0; k < std::min<size_t>(bad.size(), 100); ++k) {
        const hex::Corners c = hex::corners_of(fb.points, fb.blocks[static_cast<size_t>(bad[k].second)]);
        Vec3 centre = Vec3::Zero();
        for (const Vec3& p : c)
            centre += p / 8.0;
        worst.push_back({{"block", bad[k].second},
                         {"scaled_jacobian", bad[k].first},
                         {"centroid_mm", {centre.x(), centre.y(), centre.z()}}});
    }
    return worst;
}

} // namespace

int exit_code(RunStatus s)
{
    switch (s) {
    case RunStatus::pass: return 0;
    case RunStatus::goals_missed: return 7;
    case RunStatus::unreadable_input: return 3;
    case RunStatus::invalid_input: return 4;
    case RunStatus::registration_failed: return 5;
    case RunStatus::invalid_mesh: return 6;
    }
    return 1;
}

const char* status_name(RunStatus s)
{
    switch (s) {
    case RunStatus::pass: return "pass";
    case RunStatus::goals_missed: return "goals_missed";
    case RunStatus::unreadable_input: return "unreadable_input";
    case RunStatus::invalid_input: return "invalid_input";
    case RunStatus::registration_failed: return "registration_failed";
    case RunStatus::invalid_mesh: return "invalid_mesh";
    }
    return "internal_error";
}

int mirror_axis_that_fits_better(const TriangleSurface& template_surface, const TriangleSurface& target, double ratio)
{
    RegistrationOptions ro;
    ro.mode = RegistrationMode::similarity;
    auto residual = [&](const std::vector<Vec3>& pts) {
        const RegistrationResult r = register_points(template_surface.points, pts, ro);
        return 0.5 * (r.rms_forward + r.rms_backward);
    };
    const double plain = residual(target.points);
    int best = -1;
    double best_rms = ratio * plain;
    for (int axis = 0; axis < 3; ++axis) {
        std::vector<Vec3> m = target.points;
        for (Vec3& p : m)
            p = mirror_transform(axis).apply(p);
        const double rms = residual(m);
        if (rms < best_rms) {
            best_rms = rms;
            best = axis;
        }
    }
    return best;
}

TemplateSurfaceFit template_surface_fit(const BlockStructure& blocks, const TriangleSurface& surface)
{
    const SurfaceIndex index(surface);
    const HexTopology topo = hex_topology(blocks.blocks, static_cast<int>(blocks.points.size()));
    double sum = 0;
    for (int v : topo.exterior_vertices) {
        const double d = index.closest_point(blocks.points[static_cast<size_t>(v)]).distance;
        sum += d * d;
    }
    TemplateSurfaceFit f;
    f.rms = topo.exterior_vertices.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(topo.exterior_vertices.size()));
    const double diagonal = bounding_box(surface.points).diagonal();
    f.rms_fraction = diagonal > 0 ? f.rms / diagonal : 0.0;
    f.size_ratio = diagonal > 0 ? bounding_box(blocks.points).diagonal() / diagonal : 0.0;
    return f;
}

RunOutcome run_subject(const RunOptions& a, const ProgressCallback& progress)
{
    for (const std::string& f : a.fe_formats)
        if (f != "inp" && f != "feb" && f != "msh")
            throw InvalidInput("unknown finite-element format '" + f + "' (use inp, feb or msh)");
    const auto started = std::chrono::steady_clock::now();
    RunOutcome out;
    auto finish = [&]() -> RunOutcome {
        out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        return std::move(out);
    };
    // Refuse to mix with an earlier result unless asked. An earlier failure's run-failed.json
    // is a record, not a result: it is replaced without asking.
    bool earlier = false;
    for (const char* f : result_files)
        if (fs::exists(a.outdir / f) && std::string(f) != "run-failed.json") {
            if (!a.force)
                throw IoError((a.outdir / f).string() + ": already exists (use --force to replace the results in " +
                              a.outdir.string() + ")");
            earlier = true;
        }
    if (a.element_size > 0 || a.elements > 0)
        report(progress, MessageKind::warning,
               "with --element-size or --elements the seeds are computed on each subject's mapped blocks, so "
               "subjects get different node and element numberings; for one numbering across a population, seed "
               "the template once (`hexmap blocks --element-size`) and run without these options");

    // The inputs are read before anything in the output directory is touched: a mistyped path
    // leaves no trace, and does not cost the earlier results that --force would replace.
    json rep;
    rep["hexmap_version"] = hexmap::version;
    rep["units"] = "mm";
    BlockStructure blocks;
    TriangleSurface tsurf, target;
    auto read_failed = [&](RunStatus status, const std::string& why) {
        out.status = status;
        out.failed_stage = "read";
        out.message = why + (earlier ? " (nothing written; the earlier results in " + a.outdir.string() +
                                           " are left as they were)"
                                     : std::string(" (nothing written)"));
        return finish();
    };
    report(progress, MessageKind::stage, "read");
    try {
        blocks = load_blocks(a.template_blocks, false, a.element_size, progress, &rep["template"]);
        tsurf = load_surface(a.template_surface, progress, &rep["template_surface"]);
        target = load_surface(a.target, progress, &rep["target"]);
        rep["inputs"] = {
            {"template", {{"file", a.template_blocks.string()}, {"checksum", file_checksum(a.template_blocks)}}},
            {"template_surface",
             {{"file", a.template_surface.string()}, {"checksum", file_checksum(a.template_surface)}}},
            {"target", {{"file", a.target.string()}, {"checksum", file_checksum(a.target)}}}};
        // A surface given for the template that is not its own sends registration astray and
        // fails minutes later as "blocks inverted": say so now. A template made by `blocks`
        // records its surface's checksum; another file may still be the same surface saved
        // again, so the blocks' distance to it decides.
        const std::string surface_sum = rep["inputs"]["template_surface"]["checksum"];
        if (!blocks.surface_checksum.empty() && blocks.surface_checksum != surface_sum)
            report(progress, MessageKind::warning,
                   a.template_surface.string() + " is not the file " + a.template_blocks.string() +
                       " was made from (checksum " + surface_sum + ", the template records " +
                       blocks.surface_checksum + ")");
        const TemplateSurfaceFit fit = template_surface_fit(blocks, tsurf);
        rep["template_surface"]["blocks_rms_distance_mm"] = fit.rms;
        if (fit.rms_fraction > max_template_surface_rms_fraction || fit.size_ratio > max_template_size_ratio ||
            fit.size_ratio < 1.0 / max_template_size_ratio) {
            char text[400];
            std::snprintf(text, sizeof text,
                          ": not the surface of the template %s: its blocks lie %.1f mm from it (RMS, %.0f%% of the "
                          "surface's size; a template's blocks lie on or around their own bone, within %.0f%%) and "
                          "are %.2f times its size",
                          a.template_blocks.string().c_str(), fit.rms, 100 * fit.rms_fraction,
                          100 * max_template_surface_rms_fraction, fit.size_ratio);
            throw InvalidInput(a.template_surface.string() + text);
        }
    } catch (const IoError& e) {
        return read_failed(RunStatus::unreadable_input, e.what());
    } catch (const InvalidInput& e) {
        return read_failed(RunStatus::invalid_input, e.what());
    }

    // The output directory is touched only when this run has something to write: a run
    // interrupted on its way leaves it as it was. Then the earlier result is cleared first, so
    // that a failure cannot leave it looking like this run's.
    bool prepared = false;
    auto prepare_outdir = [&] {
        if (prepared)
            return;
        prepared = true;
        std::error_code ec;
        fs::create_directories(a.outdir, ec);
        if (ec || !fs::is_directory(a.outdir))
            throw IoError(a.outdir.string() + ": cannot create the output directory: " + ec.message());
        for (const char* f : result_files)
            fs::remove(a.outdir / f, ec);
        fs::remove_all(a.outdir / "figures", ec);
        // Staging directories of runs that were killed are left-overs: clear them (not those of
        // runs still alive).
        const std::string prefix = ".hexmap-run-";
        for (const auto& entry : fs::directory_iterator(a.outdir, ec)) {
            const std::string name = entry.path().filename().string();
            if (!entry.is_directory() || name.rfind(prefix, 0) != 0)
                continue;
            const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
            if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)
                fs::remove_all(entry.path(), ec);
        }
    };

    const TriangleSurface* mirrored_from = &target;
    auto fail = [&](RunStatus status, const std::string& stage, const std::string& why,
                    const json& details = json::object(), const std::string& kept = std::string()) -> RunOutcome {
        prepare_outdir();
        out.status = status;
        out.failed_stage = stage;
        json j = {{"hexmap_version", hexmap::version},
                  {"failed_stage", stage},
                  {"reason", why},
                  {"exit_code", exit_code(status)},
                  {"status", status_name(status)}};
        j.update(details);
        // A template of one side on a bone of the other maps as a reflection would have to:
        // badly. Said only when the mirror image does fit clearly better.
        if (a.mirror_axis < 0 && stage != "read") {
            try {
                const int axis = mirror_axis_that_fits_better(tsurf, *mirrored_from);
                if (axis >= 0) {
                    out.hints.push_back(std::string("the target's mirror image fits the template better: if it is "
                                                    "the other side's bone, mirror it with --mirror-target ") +
                                        axis_names[axis]);
                    j["mirror_hint"] = axis_names[axis];
                }
            } catch (const InvalidInput&) {
            }
        }
        if (stage != "read") {
            const std::string h = topology_hint(rep["template_surface"].value("genus", -1),
                                                rep["target"].value("genus", -1), nullptr, 0);
            if (!h.empty()) {
                out.hints.push_back(h);
                j["topology_hint"] = h;
            }
        }
        write_json(a.outdir / "run-failed.json", j);
        out.written = {a.outdir / "run-failed.json"};
        out.message = why + " (" + (kept.empty() ? "nothing written but " + (a.outdir / "run-failed.json").string()
                                                 : kept + "; details in " + (a.outdir / "run-failed.json").string()) +
                      ")";
        return finish();
    };

    const PipelineOptions po = pipeline_options(a);
    PipelineResult& r = out.result;
    try {
        if (a.mirror_axis < 0) {
            r = run_pipeline(blocks, &tsurf, target, po, progress);
            out.connectivity_hash = connectivity_hash(r.mesh.mesh);
        } else {
            // Map onto the mirrored target, then mirror the results back onto the real one;
            // distances and qualities do not change under a reflection.
            const int axis = a.mirror_axis;
            r = run_pipeline(blocks, &tsurf, transformed(target, mirror_transform(axis)), po, progress);
            // The numbering is that of the template's order, before the mirror turns each
            // element's local order round: the same hash on either side.
            out.connectivity_hash = connectivity_hash(r.mesh.mesh);
            mirror_hexes(r.map.blocks.points, r.map.blocks.blocks, axis);
            mirror_hexes(r.mesh.mesh.points, r.mesh.mesh.elements, axis);
            for (Vec3& p : r.mapped_nodes)
                p = mirror_transform(axis).apply(p);
            for (SurfaceMiss& m : r.fidelity.worst_misses)
                m.point = mirror_transform(axis).apply(m.point);
            for (QualitySummary* q : {&r.quality_meshed, &r.quality_improved})
                for (WorstElement& w : q->worst)
                    w.centroid = mirror_transform(axis).apply(w.centroid);
            mirror_hexes(r.failed_blocks.points, r.failed_blocks.blocks, axis);
        }
    } catch (const InvalidInput& e) {
        return fail(RunStatus::invalid_input, "pipeline", e.what());
    }
    switch (r.failed_stage) {
    case PipelineStage::registration:
        return fail(RunStatus::registration_failed, "registration", r.failure);
    case PipelineStage::mapping:
    case PipelineStage::meshing: {
        const BlockStructure& fb = r.failed_blocks;
        std::size_t count = 0;
        const json worst = inverted_blocks_json(fb, count);
        std::string kept;
        if (a.keep_failed && !fb.blocks.empty()) {
            prepare_outdir();
            io::write_blocks(a.outdir / "failed-blocks.vtk", fb);
            kept = "wrote " + (a.outdir / "failed-blocks.vtk").string() + " for inspection";
        }
        return fail(RunStatus::invalid_mesh, r.failed_stage == PipelineStage::mapping ? "mapping" : "meshing",
                    r.failure, {{"inverted_blocks", {{"count", count}, {"worst", worst}}}}, kept);
    }
    case PipelineStage::improvement: {
        // Where the elements are that could not be made valid, and on request the mesh itself,
        // under names that do not look like a result.
        const json details = {{"quality_improved", quality_json(r.quality_improved)},
                              {"gave_up_after_first_round", r.improvement.gave_up},
                              {"global_untangling",
                               {{"runs", r.improvement.untangling_runs},
                                {"inverted_before", r.improvement.untangling.inverted_before},
                                {"inverted_after", r.improvement.untangling.inverted_after}}}};
        std::string kept;
        if (a.keep_failed) {
            prepare_outdir();
            io::write_blocks(a.outdir / "failed-blocks.vtk", r.map.blocks);
            io::write_hex_mesh(a.outdir / "failed-mesh.vtu", r.mesh.mesh);
            kept = "wrote " + (a.outdir / "failed-mesh.vtu").string() + " and failed-blocks.vtk for inspection, " +
                   "the cell data scaled_jacobian marking the inverted elements";
        }
        return fail(RunStatus::invalid_mesh, "improvement", r.failure, details, kept);
    }
    case PipelineStage::none:
        break;
    }

    out.missed = judge(r, a.goals);
    out.status = out.missed.empty() ? RunStatus::pass : RunStatus::goals_missed;
    if (!r.map.registration.converged)
        report(progress, MessageKind::warning, "registration stopped at its iteration limit before meeting its tolerance");
    if (!out.missed.empty() && a.mirror_axis < 0) {
        // A wrongly sided bone can still give a valid mesh, only a poor one.
        const int axis = mirror_axis_that_fits_better(tsurf, target);
        if (axis >= 0)
            out.hints.push_back(std::string("the target's mirror image fits the template better: if it is the other "
                                            "side's bone, mirror it with --mirror-target ") +
                                axis_names[axis]);
    }

    if (!out.missed.empty()) {
        const std::string h = topology_hint(rep["template_surface"].value("genus", -1),
                                            rep["target"].value("genus", -1), &r.fidelity,
                                            r.mesh.mesh.elements.size());
        if (!h.empty())
            out.hints.push_back(h);
    }
    rep["topology"] = {{"template_surface_genus", rep["template_surface"].value("genus", -1)},
                       {"target_genus", rep["target"].value("genus", -1)}};
    rep["hints"] = out.hints;

    const auto& reg = r.map.registration;
    rep["mirror_target"] = a.mirror_axis < 0 ? json(nullptr) : json(axis_names[a.mirror_axis]);
    rep["options"] = options_json(a);
    rep["registration"] = {{"mode", mode_name(a.mode)},
                           {"rms_forward_mm", reg.rms_forward},
                           {"rms_backward_mm", reg.rms_backward},
                           {"scale", reg.scale},
                           {"converged", reg.converged},
                           {"iterations", reg.iterations}};
    rep["blocks"] = {{"count", r.map.blocks.blocks.size()},
                     {"min_scaled_jacobian", r.map.min_scaled_jacobian},
                     {"max_exterior_distance_mm", r.map.max_exterior_distance},
                     {"pillow_layer_added", r.pillowed},
                     {"pillow_layer_refit",
                      r.map.pillow_refit_ran
                          ? json{{"kept", r.map.pillow_refitted},
                                 {"inner_vertices", r.map.pillow_refit.inner_vertices},
                                 {"upright_left", r.map.pillow_refit.upright},
                                 {"left_no_room_or_normal", r.map.pillow_refit.kept}}
                          : json(nullptr)}};
    rep["nodes"] = r.mesh.mesh.points.size();
    rep["elements"] = r.mesh.mesh.elements.size();
    rep["connectivity_hash"] = out.connectivity_hash;
    {
        json placement = {{"method", r.placement == NodePlacement::carried ? "carried" : "blocks"}};
        if (r.placement == NodePlacement::carried) {
            const SurfaceRegistrationResult& sr = r.surface_registration;
            placement["surface_registration"] = {{"rms_before_mm", sr.rms_before},
                                                 {"rms_after_mm", sr.rms_after},
                                                 {"backward_rms_after_mm", sr.backward_rms_after},
                                                 {"graph_nodes", sr.field.nodes.size()},
                                                 {"samples", sr.samples},
                                                 {"target_samples", sr.target_samples},
                                                 {"iterations", sr.iterations}};
            placement["boundary_residual"] = distance_json(r.carried_residual);
            placement["far_side_projections"] = r.carried_far_side_hits;
        }
        rep["node_placement"] = placement;
    }
    rep["improvement"] = {{"rounds", r.improvement.rounds},
                          {"kept_input", r.improvement.kept_input},
                          {"lp_round_kept", r.improvement.lp_round_kept},
                          {"gap_moves", r.improvement.gap_moves},
                          {"collapse_relief_moves", r.improvement.collapse_relief_moves},
                          {"gave_up_after_first_round", r.improvement.gave_up},
                          {"global_smoothing_kept", r.improvement.smoothing_kept},
                          {"global_untangling",
                           {{"runs", r.improvement.untangling_runs},
                            {"kept", r.improvement.untangling_kept},
                            {"region_elements", r.improvement.untangling.region_elements},
                            {"moving_vertices", r.improvement.untangling.moving_vertices},
                            {"inverted_before", r.improvement.untangling.inverted_before},
                            {"inverted_after", r.improvement.untangling.inverted_after},
                            {"released_surface_nodes", r.improvement.released_nodes},
                            {"released_off_surface_mm", r.improvement.released_off_surface}}},
                          {"boundary_slide", distance_json(r.improvement.boundary_slide)}};
    rep["quality_meshed"] = quality_json(r.quality_meshed);
    rep["quality_improved"] = quality_json(r.quality_improved);
    rep["fidelity"] = fidelity_json(r.fidelity);
    for (const auto& t : r.timings)
        rep["timings_s"][t.stage] = t.seconds;
    for (const auto& t : r.map.timings)
        rep["timings_s"]["map: " + t.stage] = t.seconds;
    rep["verdict"] = {{"pass", out.missed.empty()}, {"status", status_name(out.status)}, {"missed", out.missed}};
    rep["exit_code"] = exit_code(out.status);

    report(progress, MessageKind::stage, "write");
    prepare_outdir();
    const fs::path stage_dir = a.outdir / (".hexmap-run-" + std::to_string(::getpid()));
    fs::create_directories(stage_dir);
    struct Cleanup {
        fs::path dir;
        ~Cleanup()
        {
            std::error_code e;
            fs::remove_all(dir, e);
        }
    } cleanup{stage_dir};
    r.map.blocks.surface_checksum.clear(); // the mapped blocks lie on the target, not on the template's surface
    io::write_blocks(stage_dir / "blocks.vtk", r.map.blocks);
    io::MeshWriteOptions wo;
    wo.fe.reduced_integration = a.reduced_integration;
    wo.fe.element_type = a.element_type;
    wo.fe.surface_nodes = r.mesh.surface_node;
    if (io::is_quadratic(a.element_type)) {
        const SurfaceIndex on_target(target);
        MidEdgeOptions qo;
        qo.surface = &on_target;
        qo.surface_nodes = r.mesh.surface_node;
        MidEdgeResult q = make_mid_edge_nodes(r.mesh.mesh, qo);
        rep["mid_edge_nodes"] = {{"count", q.nodes.points.size()}, {"boundary", q.boundary_edges},
                                 {"projected", q.projected},       {"kept_straight", q.kept_straight},
                                 {"max_move_mm", q.max_move}};
        wo.fe.mid_edge = std::move(q.nodes);
    }
    for (const std::string& f : a.fe_formats)
        io::write_hex_mesh(stage_dir / ("mesh." + f), r.mesh.mesh, wo);
    {
        // How far improvement moved each node from where mapping put it (mirroring keeps distances).
        io::CellArray moved{"moved_by_improvement_mm", 1, {}};
        for (size_t i = 0; i < r.mesh.mesh.points.size() && i < r.mapped_nodes.size(); ++i)
            moved.values.push_back((r.mesh.mesh.points[i] - r.mapped_nodes[i]).norm());
        if (moved.values.size() == r.mesh.mesh.points.size())
            wo.point_data.push_back(std::move(moved));
    }
    io::write_hex_mesh(stage_dir / "mesh.vtu", r.mesh.mesh, wo);
    write_json(stage_dir / "report.json", rep);
    {
        std::ofstream md(stage_dir / "report.md");
        md << markdown_report(a, r, out.missed);
        if (!out.hints.empty()) {
            md << "\n## Hints\n\n";
            for (const std::string& h : out.hints)
                md << "- " << h << "\n";
        }
        if (!md)
            throw IoError((stage_dir / "report.md").string() + ": cannot write");
    }
    if (a.figures) {
        report(progress, MessageKind::stage, "figures");
        a.figures(FigureFiles{a.target, stage_dir / "blocks.vtk", stage_dir / "mesh.vtu", stage_dir / "report.json",
                              stage_dir / "figures"});
    }
    // Everything is ready: move it into place.
    for (const char* f : result_files)
        if (fs::exists(stage_dir / f)) {
            fs::rename(stage_dir / f, a.outdir / f);
            out.written.push_back(a.outdir / f);
        }
    if (fs::exists(stage_dir / "figures")) {
        fs::rename(stage_dir / "figures", a.outdir / "figures");
        out.written.push_back(a.outdir / "figures");
    }
    return finish();
}

} // namespace hexmap::workflow
