// hexmap study: one finite-element study (regions, boundary conditions, loads in the template's
// frame, material) solved with CalculiX on one subject or on every subject of a cohort run.
#include <algorithm>
#include <cstdio>

#include "cli.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/render/figures.h"
#include "hexmap/workflow/process.h"
#include "hexmap/workflow/study.h"

namespace hexmap::cli {

namespace {

struct StudyArgs {
    fs::path study, dir, reference, mesh, outdir, ccx, ct;
    std::vector<std::string> subjects;
    int threads = 1;
    double timeout = 0;
    bool force = false, no_population = false, no_figures = false, reference_only = false;
};

struct StudyFigureArgs {
    fs::path results, output;
};

/// Draws results.vtu's point data `von_mises` on the mesh, the scale ending at its 99th
/// percentile (the nodes under a point load or a clamp reach far beyond the rest).
void draw_study_figure(const StudyFigureArgs& a)
{
    const io::HexGrid g = io::read_hex_grid(a.results);
    const io::CellArray* vm = nullptr;
    for (const io::CellArray& p : g.point_data)
        if (p.name == "von_mises")
            vm = &p;
    if (!vm || vm->components != 1 || vm->values.size() != g.points.size())
        throw InvalidInput(a.results.string() + ": no point array von_mises (results.vtu of `hexmap study` has one)");
    std::vector<double> sorted = vm->values;
    std::sort(sorted.begin(), sorted.end());
    const double p99 = sorted.empty() ? 0 : sorted[static_cast<std::size_t>(0.99 * static_cast<double>(sorted.size() - 1))];
    char heading[200];
    std::snprintf(heading, sizeof heading, "von Mises stress, %zu nodes: 99%% below %.1f MPa, max %.1f MPa",
                  g.points.size(), p99, sorted.empty() ? 0.0 : sorted.back());
    render::render_mesh_field(a.output, HexMesh{g.points, g.cells, {}}, vm->values, heading, "von Mises (MPa)", p99);
}

void print_result(const std::string& who, const workflow::StudyResult& r)
{
    if (!r.converged) {
        std::printf("%s: not converged: %s\n", who.c_str(), r.message.c_str());
        return;
    }
    std::printf("%s: converged in %.1f s: max displacement %.4f mm, von Mises p50 / p95 / max %.2f / %.2f / %.2f "
                "MPa, strain energy %.4g mJ, reaction balances the load to %.1e%s\n",
                who.c_str(), r.seconds, r.max_displacement, r.von_mises_p50, r.von_mises_p95, r.von_mises_max,
                r.strain_energy, r.balance, r.frame.mirrored ? " (a mirror image of the reference)" : "");
    for (const auto& g : r.regions)
        std::printf("  region %-12s %6d nodes %6d elements %6d faces   von Mises p95 %.2f MPa, max displacement %.4f mm\n",
                    g.name.c_str(), g.nodes, g.elements, g.faces, g.von_mises_p95, g.max_displacement);
}

int run_study(const StudyArgs& a, const Console& con)
{
    const workflow::Study study = workflow::read_study(a.study);
    workflow::SolveStudyOptions so;
    so.ccx = a.ccx;
    so.threads = a.threads;
    so.timeout = a.timeout;
    so.force = a.force;
    so.ct = a.ct;
    if (!a.no_figures)
        so.picture = study_picture(con);
    if (!a.mesh.empty()) {
        if (!a.dir.empty() || a.reference.empty() || a.outdir.empty())
            throw CommandError(usage_error, "study --mesh needs --reference and -o, and no DIR");
        if (!a.ct.empty() && !study.ct_material)
            con(MessageKind::warning, "--ct " + a.ct.string() + " is not used: " + a.study.string() +
                                          " has a homogeneous material (material.ct takes it from the CT)");
        const HexMesh reference = io::read_hex_mesh(a.reference);
        const HexMesh subject = io::read_hex_mesh(a.mesh);
        workflow::StudyResult r;
        try {
            r = workflow::solve_study(study, reference, subject, a.outdir, so, con.callback());
        } catch (const InvalidInput& e) {
            throw InvalidInput(a.mesh.string() + " (reference " + a.reference.string() + "): " + e.what());
        }
        if (!con.quiet)
            print_result(a.mesh.string(), r);
        std::printf("results in %s\n", (a.outdir / "results.json").string().c_str());
        return r.converged && r.balance <= 1e-3 ? ok : 8;
    }
    if (a.dir.empty())
        throw CommandError(usage_error, "study needs DIR (a cohort run's directory) or --mesh with --reference and -o");
    if (!a.outdir.empty())
        throw CommandError(usage_error, "study DIR writes into DIR/subjects/<id>/study/: -o is for --mesh");
    if (!a.ct.empty())
        throw CommandError(usage_error, "study DIR takes each subject's CT from the manifest's ct column: --ct is for "
                                        "--mesh");
    workflow::CohortStudyOptions co;
    co.solve = so;
    co.reference_mesh = a.reference;
    co.subjects = a.subjects;
    co.reference_only = a.reference_only;
    const workflow::CohortStudyResult r = workflow::run_cohort_study(study, a.dir, co, con.callback());
    std::printf("study %s: %zu subjects: %d converged, %d not converged, %d without a mesh, %d failed; %.1f s; "
                "reference %s\n",
                study.name.c_str(), r.subjects.size(), r.converged, r.not_converged, r.no_mesh, r.failed, r.seconds,
                r.reference.string().c_str());
    if (a.reference_only)
        return ok;
    if (!a.no_population && a.subjects.empty()) {
        // The population table gains the study's columns: the same command batch calls.
        workflow::ProcessOptions po;
        po.log = a.dir / "study" / "population.log";
        fs::create_directories(po.log.parent_path());
        const std::string self = fs::read_symlink("/proc/self/exe").string();
        std::string why;
        try {
            const auto p = workflow::run_process({self, "-q", "population", a.dir.string(), "--force"}, po);
            if (p.exit_code != 0)
                why = "see " + po.log.string();
        } catch (const Error& e) {
            why = e.what();
        }
        // The study's results are written: a population table that could not follow is only a warning.
        if (!why.empty())
            con(MessageKind::warning, "the population's outputs could not be written again (" + why + "; `hexmap "
                                      "population " + a.dir.string() + " --force` writes them)");
        else if (!con.quiet)
            std::printf("population table with the study's figures: %s\n", (a.dir / "population.md").string().c_str());
    }
    return workflow::study_exit_code(r);
}

} // namespace

std::function<bool(const fs::path&, const fs::path&)> study_picture(const Console& con)
{
    return [&con](const fs::path& vtu, const fs::path& png) {
        try {
            const StudyFigureArgs f{vtu, png};
            return render_pictures([&] { draw_study_figure(f); },
                                   {"study-figure", vtu.string(), "-o", png.string(), "--force"}, con);
        } catch (const Error& e) {
            // The results are written: a picture that fails is only a warning.
            con(MessageKind::warning, std::string("the results picture could not be drawn: ") + e.what());
            return false;
        }
    };
}

void add_study_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<StudyArgs>();
    CLI::App* c = app.add_subcommand(
        "study", "a finite-element study (STUDY.json: regions, boundary conditions, loads in the template's frame, "
                 "material) solved with CalculiX on every subject of a cohort run (DIR), or on one mesh (--mesh); "
                 "exit 0 when every solve converged and its reactions balance the loads, 8 otherwise");
    c->add_option("STUDY", a->study, "the study file (JSON; see README)")->required();
    c->add_option("DIR", a->dir, "a cohort run's directory (hexmap batch or the workflow): every meshed subject");
    c->add_option("--reference", a->reference,
                  "the mesh the study's coordinates refer to (the template meshed on its own bone); with DIR, "
                  "default DIR/study/reference/mesh.vtu, made on first use");
    c->add_option("--mesh", a->mesh, "one subject's mesh (with --reference and -o)");
    c->add_option("-o,--output", a->outdir, "with --mesh: the folder of study.inp, results.json, results.vtu");
    c->add_option("--ct", a->ct, "with --mesh: the subject's CT, for a study with CT material (in the mesh's frame, mm)");
    c->add_option("--subject", a->subjects, "with DIR: only these subjects (repeat the option)");
    c->add_option("--ccx", a->ccx, "the CalculiX binary (default: HEXMAP_CCX, else ccx on PATH)");
    c->add_option("--threads", a->threads, "solver threads of each ccx run")->check(CLI::Range(1, 256))->capture_default_str();
    c->add_option("--timeout", a->timeout, "seconds after which a ccx run is stopped (0: none)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    c->add_flag("--reference-only", a->reference_only,
                "with DIR: make the reference (DIR/study/reference/) and pick the regions on it, solve nothing");
    c->add_flag("--no-population", a->no_population, "with DIR: do not write the population table again");
    c->add_flag("--no-figures", a->no_figures, "skip the results picture (von_mises.png) of each subject");
    c->add_flag("-f,--force", a->force, "replace earlier study results");
    out.push_back({c, [a, &con] { return run_study(*a, con); }});

    auto f = std::make_shared<StudyFigureArgs>();
    auto force = std::make_shared<bool>(false);
    CLI::App* fc = app.add_subcommand(
        "study-figure", "picture of a study's results: the mesh coloured by von Mises stress (needs a display or "
                        "xvfb-run; `study` calls it itself)");
    fc->add_option("RESULTS", f->results, "results.vtu of `hexmap study`")->required();
    fc->add_option("-o,--output", f->output, "the PNG to write")->required();
    fc->add_flag("-f,--force", *force, "overwrite the PNG");
    out.push_back({fc, [f, force, &con] {
                       check_outputs({f->output}, *force);
                       if (!render::display_available())
                           throw IoError("no display to render on; run this command under xvfb-run "
                                         "(xvfb-run -a hexmap study-figure ...); nothing written");
                       draw_study_figure(*f);
                       if (!con.quiet)
                           std::printf("wrote         %s\n", f->output.string().c_str());
                       return ok;
                   }});
}

} // namespace hexmap::cli
