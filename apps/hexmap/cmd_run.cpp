// hexmap run: template + subject surface -> FE-ready mesh, report and pictures in one command;
// hexmap figures: the pictures alone (run calls it under xvfb-run when there is no display).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include <unistd.h>

#include "cli.h"
#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/registration/mirror.h"
#include "hexmap/algorithms/pipeline.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/io.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/render/figures.h"
#include "hexmap/version.h"

namespace hexmap::cli {

namespace {

const char* const result_files[] = {"blocks.vtk",  "mesh.vtu",        "mesh.inp",         "report.json",
                                    "report.md",   "run-failed.json", "failed-mesh.vtu", "failed-blocks.vtk"};

std::string checksum(const fs::path& p)
{
    // FNV-1a, 64 bit: enough to tell whether an input changed.
    std::ifstream in(p, std::ios::binary);
    unsigned long long h = 1469598103934665603ull;
    char buf[65536];
    while (in) {
        in.read(buf, sizeof buf);
        for (std::streamsize i = 0; i < in.gcount(); ++i)
            h = (h ^ static_cast<unsigned char>(buf[i])) * 1099511628211ull;
    }
    char out[32];
    std::snprintf(out, sizeof out, "fnv1a64:%016llx", h);
    return out;
}

std::string shell_quote(const std::string& s)
{
    std::string q = "'";
    for (char c : s)
        q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

struct FiguresArgs {
    fs::path target, blocks, mesh, report, output;
};

int run_figures(const FiguresArgs& a, const Console& con)
{
    const TriangleSurface target = load_surface(a.target, con, nullptr);
    const BlockStructure blocks = io::read_blocks(a.blocks);
    const HexMesh mesh = io::read_hex_mesh(a.mesh);
    std::ifstream in(a.report);
    if (!in)
        throw IoError(a.report.string() + ": cannot read");
    json rep;
    try {
        in >> rep;
    } catch (const std::exception& e) {
        throw IoError(a.report.string() + ": not JSON: " + e.what());
    }
    fs::create_directories(a.output);
    render::render_blocks_on_surface(a.output / "a_blocks_on_target.png", target, blocks);
    render::render_mesh_quality(a.output / "b_mesh_scaled_jacobian.png", mesh);
    std::vector<std::string> names;
    std::vector<std::vector<std::size_t>> hist;
    for (const char* key : {"quality_meshed", "quality_improved"})
        if (rep.contains(key)) {
            names.push_back(std::string(key) == "quality_meshed" ? "after meshing" : "after improvement");
            hist.push_back(rep[key]["scaled_jacobian"]["histogram"].get<std::vector<std::size_t>>());
        }
    render::render_histograms(a.output / "c_scaled_jacobian_histogram.png", names, hist);
    // Where the mesh misses the bone; the scale ends at the verdict's 99% goal unless less is missed.
    const SurfaceFidelity fit = surface_fidelity(mesh, SurfaceIndex(target));
    double largest = 0;
    for (double d : fit.vertex_distance)
        largest = std::max(largest, d);
    const double goal = rep.contains("options") && rep["options"].contains("goal_fit_p99_mm")
                            ? rep["options"]["goal_fit_p99_mm"].get<double>()
                            : 1.0;
    render::render_surface_distance(a.output / "d_surface_distance_to_mesh.png", target, fit.vertex_distance,
                                    std::min(largest, goal));
    return ok;
}

struct RunArgs {
    fs::path templ, template_surface, target, outdir;
    double element_size = 0;
    long long elements = 0;
    std::string mode = "affine";
    double target_min_sj = 0.5, goal_min_sj = 0.3;
    double goal_fit_mean = 0.1, goal_fit_p99 = 1.0, goal_max_edge_ratio = 20; ///< mm, mm, dimensionless
    double max_misfit = 4.0; ///< percent of the target's size: the morph residual beyond which a template does not fit
    int improve_rounds = default_improve_rounds();
    bool no_figures = false, force = false, reduced = false, no_morph = false;
    std::string placement = "blocks"; ///< "blocks" or "carried" (NodePlacement)
    bool keep_failed = false; ///< a failed run writes failed-mesh.vtu and failed-blocks.vtk (or the inverted blocks)
    bool no_give_up = false;  ///< improvement runs every round even when the first leaves many elements inverted
    std::string mirror; ///< "", "x", "y" or "z": mirror the target first, the results back
};

std::string markdown_report(const RunArgs& a, const PipelineResult& r, const std::vector<std::string>& verdict)
{
    std::ostringstream o;
    o << "# hexmap run\n\n";
    o << "- template: `" << a.templ.string() << "` (" << r.map.blocks.blocks.size() << " blocks)\n";
    o << "- template surface: `" << a.template_surface.string() << "`\n";
    o << "- target: `" << a.target.string() << "`\n";
    o << "- options: "
      << (a.element_size > 0   ? "element size " + std::to_string(a.element_size) + " mm"
          : a.elements > 0     ? "about " + std::to_string(a.elements) + " elements"
                               : std::string("the template's own seeds"))
      << ", " << a.mode << " registration" << (a.no_morph ? ", no morph" : "") << ", nodes placed by "
      << (r.placement == NodePlacement::carried ? "carrying the template's mesh" : "meshing the mapped blocks")
      << (a.mirror.empty() ? "" : ", target mirrored in " + a.mirror) << ", improvement aiming at min SJ "
      << a.target_min_sj << " in at most " << a.improve_rounds
      << " round(s) (and one with linear-programming moves if elements stay inverted)\n";
    o << "- hexmap " << hexmap::version << ", lengths in mm\n\n";
    o << "## Verdict\n\n";
    if (verdict.empty())
        o << "**pass**: every goal met.\n\n";
    else
        for (const auto& v : verdict)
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
    o << "\n## Registration\n\n";
    o << "- rms " << r.map.registration.rms_forward << " / " << r.map.registration.rms_backward
      << " mm (template to target / target to template), scale " << r.map.registration.scale << ", "
      << (r.map.registration.converged ? "converged" : "not converged") << "\n\n## Time (s)\n\n";
    for (const auto& t : r.timings)
        o << "- " << t.stage << ": " << t.seconds << "\n";
    o << "\n## Files\n\n- `blocks.vtk` mapped building blocks (IA-FEMesh / ParaView)\n- `mesh.vtu` mesh with "
         "`block_id` and `scaled_jacobian` (ParaView)\n- `mesh.inp` Abaqus / CalculiX deck (mesh, sets, outer "
         "surface)\n- `report.json` every figure\n";
    if (!a.no_figures)
        o << "- `figures/` (a) blocks on the target, (b) mesh coloured by scaled Jacobian, (c) histograms, (d) the "
             "bone coloured by its distance to the mesh\n";
    return o.str();
}

int run_run(const RunArgs& a, const Console& con)
{
    const auto started = std::chrono::steady_clock::now();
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

    // The inputs are read before anything in the output directory is touched: a mistyped path
    // does not cost the earlier results that --force would replace.
    json report;
    report["hexmap_version"] = hexmap::version;
    report["units"] = "mm";
    BlockStructure blocks;
    TriangleSurface tsurf, target;
    con(MessageKind::stage, "read");
    int read_code = ok;
    std::string read_error;
    try {
        blocks = load_blocks(a.templ, false, a.element_size, con, &report["template"]);
        tsurf = load_surface(a.template_surface, con, &report["template_surface"]);
        target = load_surface(a.target, con, &report["target"]);
    } catch (const IoError& e) {
        read_code = io_error;
        read_error = e.what();
    } catch (const InvalidInput& e) {
        read_code = invalid_input;
        read_error = e.what();
    }
    if (read_code != ok && earlier) {
        std::cerr << "hexmap: run failed at read: " << read_error << " (nothing written; the earlier results in "
                  << a.outdir.string() << " are left as they were)\n";
        return read_code;
    }

    // With --force, the earlier result is cleared first, so that a failure cannot leave it
    // looking like this run's.
    std::error_code ec;
    fs::create_directories(a.outdir, ec);
    if (ec || !fs::is_directory(a.outdir))
        throw IoError(a.outdir.string() + ": cannot create the output directory: " + ec.message());
    for (const char* f : result_files)
        fs::remove(a.outdir / f, ec);
    fs::remove_all(a.outdir / "figures", ec);
    const fs::path stage_dir = a.outdir / (".hexmap-run-" + std::to_string(::getpid()));
    fs::remove_all(stage_dir, ec);
    fs::create_directories(stage_dir);
    struct Cleanup {
        fs::path dir;
        ~Cleanup()
        {
            std::error_code e;
            fs::remove_all(dir, e);
        }
    } cleanup{stage_dir};

    auto fail = [&](int code, const std::string& stage, const std::string& why, const json& details = json::object(),
                    const std::string& kept = std::string()) -> int {
        json j = {{"hexmap_version", hexmap::version}, {"failed_stage", stage}, {"reason", why}};
        j.update(details);
        write_json(a.outdir / "run-failed.json", j);
        if (kept.empty())
            std::cerr << "hexmap: run failed at " << stage << ": " << why << " (nothing written but "
                      << (a.outdir / "run-failed.json").string() << ")\n";
        else
            std::cerr << "hexmap: run failed at " << stage << ": " << why << " (" << kept << "; details in "
                      << (a.outdir / "run-failed.json").string() << ")\n";
        // A right-side template on a left bone maps as a reflection would have to: badly.
        if ((stage == "mapping" || stage == "improvement" || why.find("does not fit") != std::string::npos) &&
            a.mirror.empty())
            std::cerr << "hexmap: if the target is the other side's bone (a left one for a right template), "
                         "mirror it with --mirror-target AXIS (the axis across the body, often x)\n";
        return code;
    };
    if (read_code != ok)
        return fail(read_code, "read", read_error);

    report["inputs"] = {{"template", {{"file", a.templ.string()}, {"checksum", checksum(a.templ)}}},
                        {"template_surface", {{"file", a.template_surface.string()}, {"checksum", checksum(a.template_surface)}}},
                        {"target", {{"file", a.target.string()}, {"checksum", checksum(a.target)}}}};

    PipelineOptions po;
    po.map.registration.mode = registration_mode(a.mode);
    po.map.morph = !a.no_morph;
    po.element_size = a.element_size;
    po.elements = a.elements;
    po.improve.target_min_sj = a.target_min_sj;
    po.improve.restarts = a.improve_rounds - 1;
    po.improve.restart_below_sj = std::min(a.goal_min_sj, a.target_min_sj); // rounds also go on below the goal
    if (a.no_give_up)
        po.improve.give_up_fraction = 0;
    po.placement = a.placement == "carried" ? NodePlacement::carried : NodePlacement::blocks;
    po.max_morph_residual_fraction = a.max_misfit / 100.0;
    PipelineResult r;
    try {
        if (a.mirror.empty()) {
            r = run_pipeline(blocks, &tsurf, target, po, con.callback());
        } else {
            // Map onto the mirrored target, then mirror the results back onto the real one;
            // distances and qualities do not change under a reflection.
            const int axis = a.mirror[0] - 'x';
            r = run_pipeline(blocks, &tsurf, transformed(target, mirror_transform(axis)), po, con.callback());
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
        return fail(invalid_input, "pipeline", e.what());
    }
    switch (r.failed_stage) {
    case PipelineStage::registration:
        return fail(registration_failed, "registration", r.failure);
    case PipelineStage::mapping:
    case PipelineStage::meshing: {
        // Which blocks turned inside out, and where (the worst 100; on request the blocks
        // themselves).
        const BlockStructure& fb = r.failed_blocks;
        std::vector<std::pair<double, int>> bad;
        for (int id : blocks_below(fb.points, fb.blocks, 0.0))
            bad.emplace_back(hex_scaled_jacobian(hex::corners_of(fb.points, fb.blocks[static_cast<size_t>(id)])), id);
        std::sort(bad.begin(), bad.end());
        json blocks_json = json::array();
        for (size_t k = 0; k < std::min<size_t>(bad.size(), 100); ++k) {
            const hex::Corners c = hex::corners_of(fb.points, fb.blocks[static_cast<size_t>(bad[k].second)]);
            Vec3 centre = Vec3::Zero();
            for (const Vec3& p : c)
                centre += p / 8.0;
            blocks_json.push_back({{"block", bad[k].second},
                                   {"scaled_jacobian", bad[k].first},
                                   {"centroid_mm", {centre.x(), centre.y(), centre.z()}}});
        }
        std::string kept;
        if (a.keep_failed && !fb.blocks.empty()) {
            io::write_blocks(a.outdir / "failed-blocks.vtk", fb);
            kept = "wrote " + (a.outdir / "failed-blocks.vtk").string() + " for inspection";
        }
        return fail(goal_missed, r.failed_stage == PipelineStage::mapping ? "mapping" : "meshing", r.failure,
                    {{"inverted_blocks", {{"count", bad.size()}, {"worst", blocks_json}}}}, kept);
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
            io::write_blocks(a.outdir / "failed-blocks.vtk", r.map.blocks);
            io::write_hex_mesh(a.outdir / "failed-mesh.vtu", r.mesh.mesh);
            kept = "wrote " + (a.outdir / "failed-mesh.vtu").string() + " and failed-blocks.vtk for inspection, " +
                   "the cell data scaled_jacobian marking the inverted elements";
        }
        return fail(goal_missed, "improvement", r.failure, details, kept);
    }
    case PipelineStage::none:
        break;
    }

    std::vector<std::string> verdict;
    if (!r.map.registration.converged)
        con(MessageKind::warning, "registration stopped at its iteration limit before meeting its tolerance");
    if (r.quality_improved.min_scaled_jacobian < a.goal_min_sj)
        verdict.push_back("minimum scaled Jacobian " + std::to_string(r.quality_improved.min_scaled_jacobian) +
                          " < " + std::to_string(a.goal_min_sj) + " (worst element, counted from 0, " +
                          std::to_string(r.quality_improved.worst[0].element) + ", block " +
                          std::to_string(r.quality_improved.worst[0].block) + ")");
    if (r.fidelity.mesh_to_surface.max > 1e-3)
        verdict.push_back("a boundary node is " + std::to_string(r.fidelity.mesh_to_surface.max) +
                          " mm off the surface (> 0.001 mm)");
    // The fit is judged by area (triangle centroids weighing by their area), which does not
    // depend on where a surface's vertices happen to lie (a stair-stepped segmentation puts
    // them all on its steps); the per-vertex figures stay in the report.
    const AreaDistanceStats& by_area = r.fidelity.surface_to_mesh_by_area;
    if (by_area.mean > a.goal_fit_mean)
        verdict.push_back("mean distance from the surface to the mesh, by area, " + std::to_string(by_area.mean) +
                          " mm > " + format_mm(a.goal_fit_mean));
    if (by_area.p99 > a.goal_fit_p99)
        verdict.push_back("99% of the surface, by area, is within " + format_mm(by_area.p99) + " of the mesh (goal " +
                          format_mm(a.goal_fit_p99) + "): the mesh misses part of the bone");
    // A nearly collapsed element (an edge of 0.02 mm beside 4 mm ones) has a fine scaled
    // Jacobian and is still useless for FE.
    if (r.quality_improved.max_edge_ratio > a.goal_max_edge_ratio) {
        char text[160];
        std::snprintf(text, sizeof text, "largest edge ratio %.1f > %.1f (a nearly collapsed element)",
                      r.quality_improved.max_edge_ratio, a.goal_max_edge_ratio);
        verdict.push_back(text);
    }

    const auto& reg = r.map.registration;
    report["mirror_target"] = a.mirror.empty() ? json(nullptr) : json(a.mirror);
    // The options that shape the result, so that two reports can be told apart.
    report["options"] = {{"element_size_mm", a.element_size > 0 ? json(a.element_size) : json(nullptr)},
                         {"elements", a.elements > 0 ? json(a.elements) : json(nullptr)},
                         {"seeds", a.element_size > 0 || a.elements > 0 ? "computed on the mapped blocks"
                                                                        : "the template's own"},
                         {"mode", a.mode},
                         {"morph", !a.no_morph},
                         {"placement", a.placement},
                         {"mirror_target", a.mirror.empty() ? json(nullptr) : json(a.mirror)},
                         {"target_min_sj", a.target_min_sj},
                         {"goal_min_sj", a.goal_min_sj},
                         {"goal_fit_mean_mm", a.goal_fit_mean},
                         {"goal_fit_p99_mm", a.goal_fit_p99},
                         {"goal_max_edge_ratio", a.goal_max_edge_ratio},
                         {"max_misfit_percent", a.max_misfit},
                         {"improve_rounds", a.improve_rounds},
                         {"no_give_up", a.no_give_up},
                         {"c3d8r", a.reduced}};
    report["registration"] = {{"mode", a.mode},
                              {"rms_forward_mm", reg.rms_forward},
                              {"rms_backward_mm", reg.rms_backward},
                              {"scale", reg.scale},
                              {"converged", reg.converged},
                              {"iterations", reg.iterations}};
    report["blocks"] = {{"count", r.map.blocks.blocks.size()},
                        {"min_scaled_jacobian", r.map.min_scaled_jacobian},
                        {"max_exterior_distance_mm", r.map.max_exterior_distance},
                        {"pillow_layer_added", r.pillowed}};
    report["nodes"] = r.mesh.mesh.points.size();
    report["elements"] = r.mesh.mesh.elements.size();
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
        report["node_placement"] = placement;
    }
    report["improvement"] = {{"rounds", r.improvement.rounds},
                             {"kept_input", r.improvement.kept_input},
                             {"lp_round_kept", r.improvement.lp_round_kept},
                             {"gap_moves", r.improvement.gap_moves},
                             {"collapse_relief_moves", r.improvement.collapse_relief_moves},
                             {"gave_up_after_first_round", r.improvement.gave_up},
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
    report["quality_meshed"] = quality_json(r.quality_meshed);
    report["quality_improved"] = quality_json(r.quality_improved);
    report["fidelity"] = fidelity_json(r.fidelity);
    for (const auto& t : r.timings)
        report["timings_s"][t.stage] = t.seconds;
    for (const auto& t : r.map.timings)
        report["timings_s"]["map: " + t.stage] = t.seconds;
    report["verdict"] = {{"pass", verdict.empty()}, {"missed", verdict}};

    con(MessageKind::stage, "write");
    io::write_blocks(stage_dir / "blocks.vtk", r.map.blocks);
    io::MeshWriteOptions wo;
    wo.fe.reduced_integration = a.reduced;
    wo.fe.surface_nodes = r.mesh.surface_node;
    io::write_hex_mesh(stage_dir / "mesh.inp", r.mesh.mesh, wo);
    {
        // How far improvement moved each node from where mapping put it (mirroring keeps distances).
        io::CellArray moved{"moved_by_improvement_mm", 1, {}};
        for (size_t i = 0; i < r.mesh.mesh.points.size() && i < r.mapped_nodes.size(); ++i)
            moved.values.push_back((r.mesh.mesh.points[i] - r.mapped_nodes[i]).norm());
        if (moved.values.size() == r.mesh.mesh.points.size())
            wo.point_data.push_back(std::move(moved));
    }
    io::write_hex_mesh(stage_dir / "mesh.vtu", r.mesh.mesh, wo);
    write_json(stage_dir / "report.json", report);
    {
        std::ofstream md(stage_dir / "report.md");
        md << markdown_report(a, r, verdict);
    }
    if (!a.no_figures) {
        con(MessageKind::stage, "figures");
        FiguresArgs fa{a.target, stage_dir / "blocks.vtk", stage_dir / "mesh.vtu", stage_dir / "report.json",
                       stage_dir / "figures"};
        if (render::display_available()) {
            run_figures(fa, con);
        } else if (std::system("command -v xvfb-run >/dev/null 2>&1") == 0) {
            const std::string self = fs::read_symlink("/proc/self/exe").string();
            const std::string cmd = "xvfb-run -a " + shell_quote(self) + " -q figures --target " +
                                    shell_quote(fa.target.string()) + " --blocks " + shell_quote(fa.blocks.string()) +
                                    " --mesh " + shell_quote(fa.mesh.string()) + " --report " +
                                    shell_quote(fa.report.string()) + " -o " + shell_quote(fa.output.string());
            // xvfb-run -a can lose a race for a display number with another one starting at the
            // same moment; a second or third try then gets a free one.
            bool rendered = false;
            for (int attempt = 0; attempt < 3 && !rendered; ++attempt)
                rendered = std::system(cmd.c_str()) == 0;
            if (!rendered)
                con(MessageKind::warning, "the figures could not be rendered (xvfb-run failed)");
        } else {
            con(MessageKind::warning, "no display and no xvfb-run: figures skipped (install xvfb or use --no-figures)");
        }
    }
    // Everything is ready: move it into place.
    for (const char* f : result_files)
        if (fs::exists(stage_dir / f))
            fs::rename(stage_dir / f, a.outdir / f);
    if (fs::exists(stage_dir / "figures"))
        fs::rename(stage_dir / "figures", a.outdir / "figures");

    if (!con.quiet) {
        std::printf("%s", quality_table({"after meshing", "after improvement"}, {r.quality_meshed, r.quality_improved},
                                        {nullptr, &r.fidelity})
                              .c_str());
        double total = 0;
        for (const auto& t : r.timings)
            total += t.seconds;
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
        std::printf("time %.2f s from mapping to quality, %.2f s in all (reading, writing%s); results in %s/ "
                    "(blocks.vtk mesh.vtu mesh.inp report.json report.md%s)\n",
                    total, wall, a.no_figures ? "" : ", figures", a.outdir.string().c_str(), a.no_figures ? "" : " figures/");
    }
    if (verdict.empty()) {
        std::printf("verdict: PASS (valid mesh, min scaled Jacobian %.4f, max edge ratio %.1f, boundary on the "
                    "surface, mesh covers the bone: %.3f mm mean, 99%% within %.2f mm by area)\n",
                    r.quality_improved.min_scaled_jacobian, r.quality_improved.max_edge_ratio,
                    r.fidelity.surface_to_mesh_by_area.mean, r.fidelity.surface_to_mesh_by_area.p99);
    } else {
        std::printf("verdict: valid mesh (no inverted element), but goals missed:\n");
        for (const auto& v : verdict)
            std::printf("  - %s\n", v.c_str());
    }
    return ok;
}

} // namespace

void add_run_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<RunArgs>();
    CLI::App* c = app.add_subcommand("run", "template + subject surface -> mapped blocks, FE mesh, report and pictures");
    c->add_option("--template", a->templ, "template building blocks (.vtk or .vtu)")->required();
    c->add_option("--template-surface", a->template_surface, "the bone surface the template was made on")
        ->required();
    c->add_option("--target", a->target, "the subject's bone surface, mm")->required();
    c->add_option("-o,--output", a->outdir, "output directory")->required();
    auto* es = c->add_option("--element-size", a->element_size, "element size in mm")->check(positive());
    auto* ne = c->add_option("--elements", a->elements, "about this many elements in the mesh (pillow layer included)")->check(positive());
    es->excludes(ne);
    c->add_option("--mode", a->mode, "registration transform")
        ->check(CLI::IsMember({"rigid", "similarity", "affine"}))
        ->capture_default_str();
    c->add_option("--target-min-sj", a->target_min_sj,
                  "minimum scaled Jacobian that improvement aims at (it works on the elements below it)")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    add_improve_rounds(c, a->improve_rounds);
    c->add_flag("--no-give-up", a->no_give_up,
                "run every round of improvement even when the first leaves at least 100 elements and 0.5% of them "
                "inverted (by default the run then stops: the template does not fit this bone well enough)");
    c->add_option("--goal-min-sj", a->goal_min_sj,
                  "minimum scaled Jacobian the verdict asks for (below it: goal missed; rounds of improvement go on)")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    c->add_option("--goal-fit-mean", a->goal_fit_mean,
                  "mean distance (mm) from the surface to the mesh, by area, that the verdict allows")
        ->check(positive())
        ->capture_default_str();
    c->add_option("--goal-fit-p99", a->goal_fit_p99,
                  "distance (mm) from the mesh within which the verdict asks for 99% of the surface, by area")
        ->check(positive())
        ->capture_default_str();
    c->add_option("--goal-max-edge-ratio", a->goal_max_edge_ratio,
                  "largest edge ratio (longest over shortest edge of an element) the verdict allows")
        ->check(CLI::Range(1.0, 1e9))
        ->capture_default_str();
    c->add_option("--max-misfit", a->max_misfit,
                  "stop at once when, after registration and morph, the template's surface is still farther than "
                  "this from the target (two-way RMS, percent of the target's size): the template does not fit "
                  "this bone (good fits: 0.4-1.5%)")
        ->check(CLI::Range(0.01, 1000.0))
        ->capture_default_str();
    c->add_option("--mirror-target", a->mirror,
                  "mirror the target across this axis before mapping (a right-side template onto a left bone); "
                  "the results are mirrored back")
        ->check(CLI::IsMember({"x", "y", "z"}));
    c->add_flag("--no-morph", a->no_morph,
                "after registration, go straight to the enclose and normal mapping steps (default: first deform the "
                "template surface smoothly onto the target, carrying the blocks along)");
    c->add_option("--placement", a->placement,
                  "where the mesh nodes come from: `blocks`, the mapped blocks meshed on the target; `carried`, "
                  "the template meshed on its own surface and carried onto the target by a non-rigid surface "
                  "registration, so that node i lands nearer the same anatomical point on every subject than with "
                  "`blocks` (measured on phalanges; on femurs its meshes are poorer)")
        ->check(CLI::IsMember({"blocks", "carried"}))
        ->capture_default_str();
    c->add_flag("--no-figures", a->no_figures, "skip the pictures");
    c->add_flag("--keep-failed", a->keep_failed,
                "when elements stay inverted after improvement, write the mesh as failed-mesh.vtu (and "
                "failed-blocks.vtk) for inspection, and when blocks invert in mapping (or in the pillowed structure, whose block ids they then are), those blocks as failed-blocks.vtk; run-failed.json lists the worst elements or inverted blocks either way");
    c->add_flag("--c3d8r", a->reduced, "Abaqus: reduced-integration C3D8R elements");
    c->add_flag("-f,--force", a->force, "replace earlier results in the output directory");
    out.push_back({c, [a, &con] { return run_run(*a, con); }});

    auto f = std::make_shared<FiguresArgs>();
    CLI::App* fc = app.add_subcommand("figures", "pictures of a run's outputs (needs a display or xvfb-run)");
    fc->add_option("--target", f->target, "bone surface")->required();
    fc->add_option("--blocks", f->blocks, "mapped blocks")->required();
    fc->add_option("--mesh", f->mesh, "mesh (.vtu or .vtk)")->required();
    fc->add_option("--report", f->report, "report.json of the run (histograms)")->required();
    fc->add_option("-o,--output", f->output, "directory for the PNGs")->required();
    out.push_back({fc, [f, &con] {
                       // `run` starts this command under xvfb-run when there is no display; run
                       // alone, it says how.
                       if (!render::display_available())
                           throw IoError("no display to render on; run this command under xvfb-run "
                                         "(xvfb-run -a hexmap figures ...); nothing written");
                       const int code = run_figures(*f, con);
                       if (!con.quiet)
                           std::printf("wrote         %s/ (a_blocks_on_target.png b_mesh_scaled_jacobian.png "
                                       "c_scaled_jacobian_histogram.png d_surface_distance_to_mesh.png)\n",
                                       f->output.string().c_str());
                       return code;
                   }});
}

} // namespace hexmap::cli
