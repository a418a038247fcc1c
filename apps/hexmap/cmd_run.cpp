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
#include "hexmap/workflow/run_subject.h"

namespace hexmap::cli {

namespace {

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
    double max_misfit = workflow::RunOptions{}.max_misfit_percent; ///< percent of the target's size: the morph residual beyond which a template does not fit
    int improve_rounds = default_improve_rounds();
    bool no_figures = false, force = false, reduced = false, no_morph = false;
    std::string placement = "blocks"; ///< "blocks" or "carried" (NodePlacement)
    bool keep_failed = false; ///< a failed run writes failed-mesh.vtu and failed-blocks.vtk (or the inverted blocks)
    bool no_give_up = false;  ///< improvement runs every round even when the first leaves many elements inverted
    std::string mirror; ///< "", "x", "y" or "z": mirror the target first, the results back
    std::string element_type; ///< empty: c3d8, or c3d8r with --c3d8r
    std::vector<std::string> formats{"inp"}; ///< of the finite-element files: inp, feb, msh
};

bool draw_figures(const workflow::FigureFiles& f, const Console& con)
{
    const FiguresArgs fa{f.target, f.blocks, f.mesh, f.report, f.output_dir};
    return render_pictures([&] { run_figures(fa, con); },
                           {"figures", "--target", fa.target.string(), "--blocks", fa.blocks.string(), "--mesh",
                            fa.mesh.string(), "--report", fa.report.string(), "-o", fa.output.string()},
                           con);
}

int run_run(const RunArgs& a, const Console& con)
{
    workflow::RunOptions o;
    o.template_blocks = a.templ;
    o.template_surface = a.template_surface;
    o.target = a.target;
    o.outdir = a.outdir;
    o.element_size = a.element_size;
    o.elements = a.elements;
    o.mode = registration_mode(a.mode);
    o.morph = !a.no_morph;
    o.placement = a.placement == "carried" ? NodePlacement::carried : NodePlacement::blocks;
    o.mirror_axis = a.mirror.empty() ? -1 : a.mirror[0] - 'x';
    o.target_min_sj = a.target_min_sj;
    o.improve_rounds = a.improve_rounds;
    o.give_up = !a.no_give_up;
    o.max_misfit_percent = a.max_misfit;
    o.goals = {a.goal_min_sj, a.goal_fit_mean, a.goal_fit_p99, a.goal_max_edge_ratio};
    if (a.reduced && !a.element_type.empty() && io::parse_fe_element_type(a.element_type) != io::FeElementType::c3d8r)
        throw CommandError(usage_error, "--c3d8r and --element-type " + a.element_type + " disagree: give one of them");
    o.element_type = a.reduced ? io::FeElementType::c3d8r
                     : a.element_type.empty() ? io::FeElementType::c3d8
                                              : io::parse_fe_element_type(a.element_type);
    o.fe_formats.clear();
    for (const std::string& f : a.formats) // each once, in the order given
        if (std::find(o.fe_formats.begin(), o.fe_formats.end(), f) == o.fe_formats.end())
            o.fe_formats.push_back(f);
    o.force = a.force;
    o.keep_failed = a.keep_failed;
    if (!a.no_figures)
        o.figures = [&con](const workflow::FigureFiles& f) { return draw_figures(f, con); };
    const workflow::RunOutcome r = workflow::run_subject(o, con.callback());
    const int code = workflow::exit_code(r.status);
    if (!r.failed_stage.empty()) {
        std::cerr << "hexmap: run failed at " << r.failed_stage << ": " << r.message << "\n";
        for (const std::string& h : r.hints)
            std::cerr << "hexmap: " << h << "\n";
        return code;
    }
    const PipelineResult& p = r.result;
    std::string fe_files;
    for (const std::string& f : o.fe_formats)
        fe_files += " mesh." + f;
    if (!con.quiet) {
        std::printf("%s", quality_table({"after meshing", "after improvement"}, {p.quality_meshed, p.quality_improved},
                                        {nullptr, &p.fidelity})
                              .c_str());
        double total = 0;
        for (const auto& t : p.timings)
            total += t.seconds;
        std::printf("time %.2f s from mapping to quality, %.2f s in all (reading, writing%s); results in %s/ "
                    "(blocks.vtk mesh.vtu%s report.json report.md%s)\n",
                    total, r.seconds, a.no_figures ? "" : ", figures", a.outdir.string().c_str(),
                    fe_files.c_str(), a.no_figures ? "" : " figures/");
    }
    if (r.status == workflow::RunStatus::pass) {
        std::printf("verdict: PASS (valid mesh, min scaled Jacobian %.4f, max edge ratio %.1f, boundary on the "
                    "surface, mesh covers the bone: %.3f mm mean, 99%% within %.2f mm by area)\n",
                    p.quality_improved.min_scaled_jacobian, p.quality_improved.max_edge_ratio,
                    p.fidelity.surface_to_mesh_by_area.mean, p.fidelity.surface_to_mesh_by_area.p99);
    } else {
        std::printf("verdict: valid mesh (no inverted element), but goals missed (exit %d):\n", code);
        for (const auto& v : r.missed)
            std::printf("  - %s\n", v.c_str());
        for (const std::string& h : r.hints)
            std::printf("hint: %s\n", h.c_str());
    }
    return code;
}

} // namespace

std::string run_arguments_error(const std::vector<std::string>& args)
{
    CLI::App app;
    const Console quiet{true};
    std::vector<Command> commands;
    add_run_command(app, quiet, commands);
    std::vector<std::string> reversed = {"run"};
    reversed.insert(reversed.end(), args.begin(), args.end());
    std::reverse(reversed.begin(), reversed.end());
    try {
        app.parse(reversed);
    } catch (const CLI::ParseError& e) {
        return e.what();
    }
    return {};
}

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
                  "this bone (good fits: 0.2-1.8%)")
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
    c->add_option("--element-type", a->element_type,
                  "element formulation of the finite-element files: c3d8 (default), c3d8r (reduced integration), "
                  "c3d8i (incompatible modes: right in bending), c3d20 or c3d20r (20 nodes, the boundary's "
                  "mid-edge nodes put on the target; mesh.vtu stays linear)")
        ->check(CLI::IsMember({"c3d8", "c3d8r", "c3d8i", "c3d20", "c3d20r"}, CLI::ignore_case));
    c->add_flag("--c3d8r", a->reduced, "same as --element-type c3d8r");
    c->add_option("--format", a->formats,
                  "finite-element files to write, comma-separated: inp (mesh.inp, Abaqus/CalculiX), feb "
                  "(mesh.feb, FEBio), msh (mesh.msh, Gmsh); mesh.vtu is always written")
        ->delimiter(',')
        ->check(CLI::IsMember({"inp", "feb", "msh"}))
        ->capture_default_str();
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
