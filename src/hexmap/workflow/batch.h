#pragma once
/// \file batch.h
/// \brief A cohort with one template: every subject of a manifest through `hexmap run`, each in a
/// process of its own (a crash or a failure of one never stops the others), at most `jobs` at
/// once, resumable.
///
/// Layout of the output directory DIR:
///   DIR/plan.json                  what runs: per subject the exact `hexmap run` arguments
///   DIR/subjects/<id>/             that run's outputs (run_subject.h), and
///   DIR/subjects/<id>/run.log      its standard output and error
///   DIR/subjects/<id>/exit_code    its exit code (0 pass, 7 goals missed, 3-6 failures)
///   DIR/subjects/<id>/batch-stamp.json  the arguments and input checksums it ran with
/// A subject whose stamp matches (same arguments, same checksums of template, template surface
/// and surface, same hexmap version) and whose outputs are there is skipped when the batch is
/// started again; a subject killed half-way has no stamp and runs again. The Snakemake workflow
/// (workflow/Snakefile) reads plan.json and writes the same files.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hexmap/core/progress.h"
#include "hexmap/workflow/manifest.h"

namespace hexmap::workflow {

namespace fs = std::filesystem;

/// Options of plan_batch and run_batch.
struct BatchOptions {
    fs::path manifest;
    ManifestOptions manifest_options;
    fs::path template_blocks, template_surface;
    fs::path outdir;
    /// `hexmap run` options given to every subject (before the manifest's own options).
    std::vector<std::string> run_options;
    int jobs = 1;              ///< subjects run at once (each run uses one core mostly)
    bool rerun = false;        ///< run every subject again, even those whose stamp matches
    bool retry_failed = false; ///< run again the subjects that failed (3-6) with matching stamps
    fs::path executable;       ///< the hexmap binary that runs each subject
};

/// One subject's outcome in a batch.
struct BatchSubject {
    std::string subject;
    bool skipped = false;  ///< its stamp matched: not run again
    int exit_code = -1;    ///< of its run (or the one recorded), -1 if it did not end
    std::string status;    ///< "pass", "goals_missed", "failed", "crashed"
    std::string summary;   ///< one line: figures or the failure's reason
    double seconds = 0;    ///< wall time of the run (0 when skipped)
};

/// Outcome of run_batch.
struct BatchResult {
    std::vector<BatchSubject> subjects; ///< in manifest order
    int passed = 0, goals_missed = 0, failed = 0, skipped = 0;
    double seconds = 0;
};

/// The plan: the manifest read and, per subject, the `hexmap run` arguments (without the
/// program's name), as written to DIR/plan.json. \throw IoError, InvalidInput (manifest).
nlohmann::json plan_batch(const BatchOptions& options);

/// Writes DIR/plan.json and runs every subject that needs it, reporting a line per subject as it
/// starts and ends (MessageKind::info). \throw IoError, InvalidInput before anything runs.
BatchResult run_batch(const BatchOptions& options, const ProgressCallback& progress = {});

/// The batch's exit code: 0 every subject passed, 7 every subject has a valid mesh but some
/// missed goals, 9 at least one subject failed.
int batch_exit_code(const BatchResult& r);

} // namespace hexmap::workflow
