// hexmap batch: every subject of a manifest with one template, then the population's outputs.
#include <cerrno>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

#include "cli.h"
#include "hexmap/core/errors.h"
#include "hexmap/workflow/batch.h"
#include "hexmap/workflow/study.h"

namespace hexmap::cli {

namespace {

struct BatchArgs {
    workflow::BatchOptions o;
    std::string template_side, mirror_axis = "x", run_options;
    fs::path study;
    int study_threads = 1;
    bool plan_only = false, no_population = false, force = false;
};

int run_batch_command(BatchArgs& a, const Console& con)
{
    a.o.manifest_options.template_side = a.template_side;
    a.o.manifest_options.side_mirror_axis = a.mirror_axis[0] - 'x';
    a.o.executable = fs::read_symlink("/proc/self/exe");
    std::istringstream words(a.run_options);
    for (std::string w; words >> w;)
        a.o.run_options.push_back(w);
    const json plan = workflow::plan_batch(a.o);
    // Options that `run` would refuse are found now, not once per subject when each runs.
    for (const auto& s : plan["subjects"]) {
        std::vector<std::string> args;
        for (const auto& w : s["run"])
            args.push_back(w.get<std::string>());
        args.erase(args.begin()); // "run"
        const std::string why = run_arguments_error(args);
        if (why.empty())
            continue;
        std::vector<std::string> shared(args.begin(), args.begin() + 8); // the files, then batch's options
        shared.insert(shared.end(), a.o.run_options.begin(), a.o.run_options.end());
        if (!run_arguments_error(shared).empty())
            throw CommandError(usage_error, "--run-options \"" + a.run_options + "\": " + why);
        throw CommandError(usage_error, a.o.manifest.string() + ":" + std::to_string(s["manifest_line"].get<int>()) +
                                            ": options of subject " + s["subject"].get<std::string>() + ": " + why);
    }
    if (a.plan_only) {
        // The plan is a record of what ran: another one replaces it only when asked.
        const fs::path p = a.o.outdir / "plan.json";
        if (fs::exists(p) && !a.force && read_json(p) != plan)
            throw IoError(p.string() + ": holds another plan (another manifest, template or options); use --force "
                                       "to replace it");
        fs::create_directories(a.o.outdir);
        write_json(p, plan);
        if (!con.quiet)
            std::printf("wrote %s (%zu subjects)\n", (a.o.outdir / "plan.json").string().c_str(),
                        plan["subjects"].size());
        return ok;
    }
    // A study file is read before any subject runs, so that a mistake in it costs no meshing.
    std::optional<workflow::Study> study;
    if (!a.study.empty())
        study = workflow::read_study(a.study);
    const workflow::BatchResult r = workflow::run_batch(a.o, con.callback());
    std::printf("batch: %zu subjects, %d passed, %d valid with goals missed, %d failed (%d up to date, not run "
                "again), %.1f s in all\n",
                r.subjects.size(), r.passed, r.goals_missed, r.failed, r.skipped, r.seconds);
    for (const workflow::BatchSubject& s : r.subjects)
        if (s.exit_code != 0 && s.exit_code != 7)
            std::printf("  failed: %s (exit %d): %s\n", s.subject.c_str(), s.exit_code, s.summary.c_str());
    int study_code = 0;
    if (study) {
        workflow::CohortStudyOptions so;
        so.solve.force = true; // the study's results follow the meshes just made
        so.solve.threads = a.study_threads;
        if (a.run_options.find("--no-figures") == std::string::npos)
            so.solve.picture = study_picture(con);
        const workflow::CohortStudyResult sr = workflow::run_cohort_study(*study, a.o.outdir, so, con.callback());
        std::printf("study %s: %d converged, %d not converged, %d without a mesh, %d failed; %.1f s\n",
                    study->name.c_str(), sr.converged, sr.not_converged, sr.no_mesh, sr.failed, sr.seconds);
        study_code = workflow::study_exit_code(sr);
    }
    if (!a.no_population) {
        // The population's outputs, by the same command the workflow's aggregate rule calls.
        std::fflush(stdout);
        const pid_t pid = ::fork();
        if (pid == 0) {
            const std::string self = a.o.executable.string(), dir = a.o.outdir.string();
            const char* loud[] = {self.c_str(), "population", dir.c_str(), "--force", nullptr};
            const char* quiet[] = {self.c_str(), "-q", "population", dir.c_str(), "--force", nullptr};
            ::execv(loud[0], const_cast<char* const*>(con.quiet ? quiet : loud));
            ::_exit(1);
        }
        int status = 0;
        pid_t waited = -1;
        while (pid > 0 && (waited = ::waitpid(pid, &status, 0)) < 0 && errno == EINTR) {
        }
        if (pid < 0 || waited < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
            con(MessageKind::warning, "the population's outputs could not be written (see above; `hexmap population " +
                                          a.o.outdir.string() + "` writes them again from the subjects' results)");
    }
    const int code = workflow::batch_exit_code(r);
    // A failed subject (9) says more than a study that could not be solved on it (8).
    return code == 9 ? code : study_code != 0 ? study_code : code;
}

} // namespace

void add_batch_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<BatchArgs>();
    CLI::App* c = app.add_subcommand(
        "batch", "every subject of a manifest (CSV: subject,surface[,side][,mirror][,options][,ct]) with one template, "
                 "each by `hexmap run` in a process of its own, then the population's outputs; exit 0 all passed, "
                 "7 all valid but goals missed, 9 a subject failed, 8 (with --study) a study not solved");
    c->add_option("manifest", a->o.manifest, "CSV with a header: subject, surface (relative to the manifest), "
                                             "optional side (left|right), mirror (x|y|z), options (more run options), ct (a CT volume, for --study)")
        ->required();
    c->add_option("--template", a->o.template_blocks, "template building blocks (.vtk or .vtu)")->required();
    c->add_option("--template-surface", a->o.template_surface, "the bone surface the template was made on")->required();
    c->add_option("-o,--output", a->o.outdir, "output directory (DIR/subjects/<subject>/ per subject)")->required();
    c->add_option("-j,--jobs", a->o.jobs, "subjects run at once")->check(CLI::Range(1, 256))->capture_default_str();
    c->add_option("--template-side", a->template_side,
                  "the side of the template's bone: subjects of the other side (manifest column `side`) are mirrored")
        ->check(CLI::IsMember({"left", "right"}));
    c->add_option("--mirror-axis", a->mirror_axis, "the axis across the body, in which other-side subjects are mirrored")
        ->check(CLI::IsMember({"x", "y", "z"}))
        ->capture_default_str();
    c->add_option("--run-options", a->run_options,
                  "options given to every `hexmap run` (quoted, e.g. \"--no-figures --improve-rounds 2\")");
    c->add_flag("--plan-only", a->plan_only, "write DIR/plan.json (each subject's run arguments) and stop");
    c->add_flag("--rerun", a->o.rerun, "run every subject again, even those whose results are up to date");
    c->add_flag("--retry-failed", a->o.retry_failed, "run again the subjects that failed (others up to date are kept)");
    c->add_flag("--no-population", a->no_population, "skip the population's outputs (hexmap population DIR)");
    c->add_flag("-f,--force", a->force, "with --plan-only: replace a plan.json that holds another plan");
    c->add_option("--study", a->study,
                  "an FE study (JSON, see `hexmap study`) solved with CalculiX on every meshed subject after the "
                  "runs, into DIR/subjects/<id>/study/; exit 8 when a solve fails")
        ->check(CLI::ExistingFile);
    c->add_option("--study-threads", a->study_threads, "solver threads of each ccx run")
        ->check(CLI::Range(1, 256))
        ->capture_default_str();
    out.push_back({c, [a, &con] { return run_batch_command(*a, con); }});
}

} // namespace hexmap::cli
