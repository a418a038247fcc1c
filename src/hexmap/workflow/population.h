#pragma once
/// \file population.h
/// \brief The population outputs of a cohort run: one table of every subject's outcome, charts,
/// and a shape model of the subjects meshed with the same numbering.
///
/// A cohort run's directory DIR holds `plan.json` (the subjects in manifest order, each with its
/// output directory, normally `DIR/subjects/<id>`) and, per subject, the outputs of `hexmap run`
/// plus `run.log` and `exit_code` (0 pass, 7 a valid mesh missing verdict goals, anything else a
/// failure; no `exit_code`: the subject has not run).

#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "hexmap/algorithms/population/shape_model.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"

namespace hexmap {

/// Draws the picture of the first shape mode into `png` from the mean mesh written at
/// `mean_vtu` (with its point data `mode_1`); returns whether it was drawn. Supplied by the
/// caller, so that rendering stays out of the library.
using ModeFigureRenderer = std::function<bool(const std::filesystem::path& mean_vtu, const std::filesystem::path& png)>;

/// Options of write_population.
struct PopulationOptions {
    ShapeAlignment alignment = ShapeAlignment::rigid; ///< Procrustes alignment of the shape model
    int modes = 5;                                    ///< shape modes kept, at most
    bool force = false;       ///< replace the population outputs of an earlier call
    double goal_min_sj = 0.3; ///< the goal line of the scaled-Jacobian chart (dimensionless)
    double goal_fit_mean_mm = 0.1; ///< the goal line of the fit chart, mm
    /// Draws `shape_model/pc1.png`; empty: no picture.
    ModeFigureRenderer mode_figure;
};

/// How a subject's run ended.
enum class SubjectStatus {
    pass,         ///< a valid mesh meeting every verdict goal
    goals_missed, ///< a valid mesh missing some verdict goal
    failed,       ///< no usable mesh (the run failed, or its outputs are unreadable)
    missing,      ///< not run, or killed (no `exit_code`)
};

/// "pass", "goals_missed", "failed" or "missing".
const char* status_name(SubjectStatus s);

/// One subject's row of the population table. Numbers are NaN (counts -1) when unknown.
struct SubjectSummary {
    std::string subject;
    std::filesystem::path outdir;
    SubjectStatus status = SubjectStatus::missing;
    std::optional<int> exit_code;
    std::string failed_stage, reason;
    long long nodes = -1, elements = -1;
    std::string connectivity_hash;   ///< of the mesh on the template's side (mirrored back)
    bool same_numbering = false;     ///< the hash equals the reference (meshed subjects only)
    double min_sj = std::numeric_limits<double>::quiet_NaN();         ///< after improvement
    double max_edge_ratio = std::numeric_limits<double>::quiet_NaN(); ///< after improvement
    double fit_mean_mm = std::numeric_limits<double>::quiet_NaN();    ///< surface to mesh by area, mm
    double fit_p99_mm = std::numeric_limits<double>::quiet_NaN();     ///< surface to mesh by area, mm
    /// How far improvement slid the boundary nodes over the surface, mean, mm: how much it moved
    /// them off where mapping put them, a drift of correspondence (report.json improvement.boundary_slide).
    double boundary_slide_mm = std::numeric_limits<double>::quiet_NaN();
    double time_s = std::numeric_limits<double>::quiet_NaN();         ///< sum of the run's stage timings, s
    std::string mirror;              ///< "x", "y", "z" or empty
    /// The FE study of `hexmap study` (study/results.json), when there is one: "converged",
    /// "not_converged", or empty; its figures NaN otherwise.
    std::string study_status;
    double study_max_displacement_mm = std::numeric_limits<double>::quiet_NaN();
    double study_von_mises_p95_mpa = std::numeric_limits<double>::quiet_NaN();
    double study_balance = std::numeric_limits<double>::quiet_NaN(); ///< |reaction + load| / |load|
    std::vector<std::string> missed; ///< verdict goals missed
    bool in_shape_model = false;
    bool has_thumbnail = false;      ///< figures/b_mesh_scaled_jacobian.png exists
    [[nodiscard]] bool meshed() const
    {
        return status == SubjectStatus::pass || status == SubjectStatus::goals_missed;
    }
};

/// What write_population found and wrote.
struct PopulationResult {
    std::vector<SubjectSummary> subjects; ///< in plan order
    std::string reference_hash;           ///< the numbering most meshed subjects share ("" if none)
    std::size_t meshed = 0, same_numbering = 0;
    std::size_t count(SubjectStatus s) const;
    double total_time_s = 0;              ///< sum over the subjects with a time
    /// The shape model, when at least two meshed subjects share the reference numbering.
    std::optional<ShapeModel> shape_model;
    std::vector<std::string> shape_subjects; ///< its subjects, in plan order
    std::string no_shape_model_reason;       ///< why there is none
    bool mode_figure = false;                ///< shape_model/pc1.png was drawn
    std::vector<std::filesystem::path> written; ///< every file written
};

/// \brief Reads a cohort run's `DIR/plan.json` and every subject's outputs, and writes into DIR:
/// `population.csv` and `population.md` (every subject's outcome, quality, fit, time and
/// numbering), `figures/min_sj.svg` and `figures/fit.svg` (bar charts with the goal lines), and,
/// when two or more meshed subjects share the reference numbering, `shape_model/` (`nodes.npy`:
/// S x N x 3 aligned node coordinates, mm; `subjects.csv`; `nodes.csv`; `mean.vtu`: the mean mesh
/// with point data `mode_k`, one standard deviation of mode k, mm, and `mode_k_magnitude`;
/// `variance.csv`; `pc1.png` when `options.mode_figure` draws it). Mirrored subjects enter the
/// shape model mirrored back onto the template's side. A subject that failed or is missing is
/// listed and never stops the aggregation.
/// \throw IoError when DIR or plan.json cannot be read, or an output exists without `force`
/// (checked before anything is written) or cannot be written; InvalidInput when plan.json is not
/// a plan (no subjects, a subject without an id, an id twice).
PopulationResult write_population(const std::filesystem::path& dir, const PopulationOptions& options = {},
                                  const ProgressCallback& progress = {});

} // namespace hexmap
