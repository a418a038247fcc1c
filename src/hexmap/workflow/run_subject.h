#pragma once
/// \file run_subject.h
/// \brief One subject from files to files: read the template and the subject's surface, run the
/// chain (pipeline.h), judge the mesh against the verdict's goals, and write the results into an
/// output directory. The command-line `run`, `batch` and the Snakemake workflow all go through it.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "hexmap/algorithms/pipeline.h"
#include "hexmap/core/progress.h"
#include "hexmap/io/fe_export.h"

namespace hexmap::workflow {

namespace fs = std::filesystem;

/// The goals of the verdict (all lengths mm).
struct RunGoals {
    double min_sj = 0.3;          ///< minimum scaled Jacobian
    double fit_mean = 0.1;        ///< mean distance from the surface to the mesh, by area, mm
    double fit_p99 = 1.0;         ///< 99% of the surface (by area) within this of the mesh, mm
    double max_edge_ratio = 20;   ///< largest edge ratio of an element (longest over shortest edge)
    double max_node_offset = 1e-3; ///< boundary nodes at most this far off the surface, mm
};

/// What the pictures are drawn from (files in the staging directory).
struct FigureFiles {
    fs::path target, blocks, mesh, report, output_dir;
};

/// Options of run_subject.
struct RunOptions {
    fs::path template_blocks;   ///< template building blocks (.vtk, .vtu)
    fs::path template_surface;  ///< the bone surface the template was made on
    fs::path target;            ///< the subject's surface, mm
    fs::path outdir;            ///< created if absent
    double element_size = 0;    ///< mm; 0: `elements` or the template's own seeds
    long long elements = 0;     ///< about this many elements; 0: see above
    RegistrationMode mode = RegistrationMode::affine;
    bool morph = true;
    NodePlacement placement = NodePlacement::blocks;
    int mirror_axis = -1;       ///< -1 none; 0, 1, 2: mirror the target in x, y, z first, the results back
    double target_min_sj = 0.5; ///< what improvement aims at
    int improve_rounds = ImproveOptions{}.restarts + 1;
    bool give_up = true;        ///< end improvement early when the first round leaves many inverted
    /// PipelineOptions::max_morph_residual_fraction, in percent
    double max_misfit_percent = 100 * PipelineOptions{}.max_morph_residual_fraction;
    RunGoals goals;
    bool reduced_integration = false; ///< Abaqus C3D8R (as element_type = c3d8r)
    /// Element formulation of mesh.inp/.feb/.msh; for the quadratic types the boundary mid-edge
    /// nodes go onto the target (make_mid_edge_nodes).
    io::FeElementType element_type = io::FeElementType::c3d8;
    /// Which finite-element files to write: "inp" (mesh.inp), "feb" (mesh.feb), "msh" (mesh.msh).
    std::vector<std::string> fe_formats{"inp"};
    bool force = false;         ///< replace earlier results in `outdir`
    bool keep_failed = false;   ///< a failed run writes failed-mesh.vtu / failed-blocks.vtk
    /// Draws the pictures into FigureFiles::output_dir; returns false (with a warning through
    /// progress) when it could not. Empty: no pictures.
    std::function<bool(const FigureFiles&)> figures;
};

/// How a run ended. exit_code() gives the tool's exit code for each.
enum class RunStatus {
    pass,                ///< a valid mesh that meets every goal (exit 0)
    goals_missed,        ///< a valid mesh written, some goal missed (exit 7)
    unreadable_input,    ///< an input missing or unreadable (exit 3; nothing written)
    invalid_input,       ///< readable but unusable (exit 4)
    registration_failed, ///< exit 5
    invalid_mesh,        ///< blocks or elements inverted (exit 6)
};

/// The command-line tool's exit code for a status: 0, 7, 3, 4, 5, 6 in the order above.
int exit_code(RunStatus s);
/// "pass", "goals_missed", "unreadable_input", ... (report.json's `verdict.status`).
const char* status_name(RunStatus s);

/// Outcome of run_subject.
struct RunOutcome {
    RunStatus status = RunStatus::pass;
    std::string failed_stage;          ///< "read", "registration", "mapping", ... when failed
    std::string message;               ///< one line: why it failed and what was written
    std::vector<std::string> hints;    ///< what may help (e.g. mirror the target in x)
    std::vector<std::string> missed;   ///< the goals missed, one line each
    PipelineResult result;             ///< the chain's figures (empty when reading failed)
    std::string connectivity_hash;     ///< of the mesh written (template order), or empty
    double seconds = 0;                ///< wall time
    std::vector<fs::path> written;     ///< the files in outdir
};

/// Runs one subject. Results go to `outdir` through a staging directory, moved into place only
/// when complete: `blocks.vtk`, `mesh.vtu`, `mesh.inp` (and/or `mesh.feb`, `mesh.msh`, as
/// `fe_formats` asks), `report.json`, `report.md`, `figures/`; a
/// failure after reading leaves only `run-failed.json` (and on request failed-*.vtk/vtu); a
/// failure to read the inputs leaves nothing (an earlier result stays as it was). Earlier
/// results are refused unless `force`.
/// \throw IoError when `outdir` holds results and `force` is not set, or cannot be written;
/// InvalidInput for an unknown entry of `fe_formats`.
RunOutcome run_subject(const RunOptions& options, const ProgressCallback& progress = {});

/// The chain's options for a run with `options` (run_pipeline), as run_subject uses them.
PipelineOptions pipeline_options(const RunOptions& options);

/// The goals of `goals` that the result misses, one line each; empty: the run passes (a
/// result whose chain failed misses none of them: check `failed_stage` first).
std::vector<std::string> judge(const PipelineResult& result, const RunGoals& goals);

/// How well a template's blocks sit on a surface: a template is made on, or around, its own bone.
struct TemplateSurfaceFit {
    double rms = 0;          ///< RMS distance of the blocks' exterior vertices to the surface, mm
    double rms_fraction = 0; ///< rms over the surface's bounding-box diagonal
    double size_ratio = 1;   ///< the blocks' bounding-box diagonal over the surface's
};
/// Measures TemplateSurfaceFit. 	hrow InvalidInput when the surface has no triangle.
TemplateSurfaceFit template_surface_fit(const BlockStructure& blocks, const TriangleSurface& surface);
/// Beyond these, a surface is not the template's own (run_subject refuses it before any work):
/// templates lie 0-4% of their bone's size from it (fitted voxel templates ~0%, IA-FEMesh's
/// phalanx blocks around the bone a few %).
inline constexpr double max_template_surface_rms_fraction = 0.1;
inline constexpr double max_template_size_ratio = 2.0;

/// Whether the target's mirror image fits the template clearly better than the target does
/// (similarity registration of the template surface onto the target and onto its mirror image
/// in x, y and z, compared by the mean of the two RMS residuals): the axis (0-2) of the best
/// mirror image when its residual is below `ratio` times the unmirrored one, else -1. Measured
/// with a right femur's surface: left femurs 0.37-0.78, right ones mirrored 1.5-1.7.
int mirror_axis_that_fits_better(const TriangleSurface& template_surface, const TriangleSurface& target,
                                 double ratio = 0.85);

} // namespace hexmap::workflow
