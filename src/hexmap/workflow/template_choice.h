#pragma once
/// \file template_choice.h
/// \brief Choosing a voxel template by trial: a template is mapped and meshed, as `run` does
/// it (defaults, improvement included), onto smoothly deformed copies of its own bone and
/// judged by `run`'s verdict; when the first one misses a goal in a run, or ends below the
/// improvement's aim (a scaled Jacobian of 0.5), templates of other block sizes are tried the
/// same way and the one whose runs do best is kept.
///
/// A template is made once and then deformed onto other bones. Whether it survives that is not
/// seen on its own bone, where every template fits, and it depends on the block size (and the
/// grid) in no simple way: `hexmap blocks` templates of bc11701 C5 mapped onto the 17 other
/// cervical vertebrae gave 4 passing meshes from 2.1 mm cubes (the default of make_voxel_blocks),
/// 10 from 2.40 mm (on a grid shifted by half a cube) and 1 from 2.7 mm; 2.41 mm templates on
/// that grid and one other left blocks inverted, and on two others passed none of three of them.
/// Trials measure it instead:
/// - with the three deformed copies only, bc11701 C5 kept 1.77 mm cubes (its group: 6 of 17
///   passed instead of 4) and verse561 L3 3.32 mm (13 of 13, as before); the
///   templates of verse581 C5, artisynth L3, the TLEM2 MRI right femur and a phalanx passed
///   their copies and are unchanged;
/// - with three other vertebrae of the same level as trial targets (and no copies), verse581 C5
///   kept 2.33 mm cubes (10 of 17 instead of 8) and artisynth L3 3.66 mm (12 of 13 instead of
///   9); bc11701 C5 kept its first template.
#include <vector>

#include "hexmap/algorithms/templates/voxel_blocks.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"
#include "hexmap/workflow/run_subject.h"

namespace hexmap::workflow {

/// Options of choose_voxel_template.
struct TemplateTrialOptions {
    int trials = 3; ///< deformed copies of the bone a template is run onto; 0: no trials
    /// Each copy moves the bone's surface by a sum of this many Gaussian bumps, centred on
    /// surface vertices picked by a fixed pseudo-random sequence (the same copies every time).
    int bumps = 12;
    /// Displacement of a bump at its centre, a fraction of the bone's bounding-box diagonal,
    /// in a random direction; (0, 0.1]. 0.03 moves a cervical vertebra by up to about 4 mm
    /// and folds no triangle; after registration, other vertebrae of a group differ from it by
    /// 1.5-2.8 mm (RMS).
    double amplitude = 0.03;
    double width = 0.12; ///< a bump's Gaussian width (sigma), fraction of the diagonal, (0, 1]
    /// Block sizes tried when the first template misses a goal in a run or ends below 0.5, as multiples of its
    /// block size, in this order: each on the best of its grids (make_voxel_blocks at that
    /// size), skipping one that leaves blocks inverted or gives more than
    /// VoxelOptions::max_blocks blocks. Each > 0. (About 1.15 times the first size did better
    /// on 3 of 4 vertebra templates; much coarser cubes leave processes out.)
    std::vector<double> factors = {1.16, 1.08, 0.92, 1.25, 0.85};
    RunGoals goals; ///< what a trial's run is judged by (`run`'s defaults)
    /// A run still going after this many seconds (wall time) is stopped at its next progress
    /// report (within seconds on a vertebra) and counts as stopped
    /// (one run of a cervical template took 450 s where the others took 10-25 s). The choice
    /// then depends on the machine's speed; 0: no limit (the choice is deterministic). >= 0.
    double max_run_seconds = 0;
    /// Other bones of the cohort (mm, the same side as the bone, e.g. lefts mirrored), run onto
    /// after the copies: real differences between bones (a process longer, a foramen wider) are
    /// what a template has to survive, and smooth bumps do not make them. With any, trials
    /// also run when `trials` is 0.
    std::vector<TriangleSurface> targets;
};

/// One template tried.
struct TemplateTrial {
    double block_size = 0;   ///< mm
    bool usable = false;     ///< no inverted block and not too many blocks; else not run
    int blocks = 0;          ///< of the template
    int runs = 0;            ///< runs made (see `cut`)
    bool cut = false;        ///< the runs ended once this template could no longer pass as many as the best so far
    int passed = 0;          ///< runs that met every goal
    int stopped = 0;         ///< runs whose chain stopped before a mesh, refused the target or took too long
    /// Sum over the runs of the final minimum scaled Jacobian, each capped at the run's aim
    /// (0.5) and counted as 0 for a run that stopped or left an element inverted.
    double score = 0;
    double worst = 0;        ///< lowest final minimum scaled Jacobian of the runs (-1: one stopped)
    double seconds = 0;      ///< wall time of the runs
};

/// Outcome of choose_voxel_template.
struct TemplateChoice {
    VoxelBlocksResult chosen;
    std::vector<TemplateTrial> tried; ///< the first template first; empty when no trial ran
    int chosen_index = 0;             ///< into `tried`
};

/// A smoothly deformed copy of `surface` (see TemplateTrialOptions), the same for the same
/// `seed`. \throw InvalidInput for options out of range or an empty surface.
TriangleSurface deformed_copy(const TriangleSurface& surface, unsigned seed, const TemplateTrialOptions& options = {});

/// Makes the voxel template of `bone` with `voxel` (make_voxel_blocks) and, when its block size
/// is the default (voxel.block_size 0) and trials are asked for, runs it onto the deformed
/// copies (then onto options.targets). If a run misses a goal or ends below the improvement's
/// aim (0.5), the templates of the other sizes (see `factors`) are run the
/// same way, in order, until one passes every copy at the improvement's aim; the best is kept:
/// more runs passed, then a higher score, then the first. A template's runs end once it can no
/// longer pass as many as the best so far. Deterministic when options.max_run_seconds is 0.
/// Progress reports one line per run. A template with inverted blocks or more than
/// VoxelOptions::max_blocks blocks (make_voxel_blocks keeps one when no smaller size was valid)
/// is not run and loses to any that is.
/// \throw InvalidInput as make_voxel_blocks, or for options out of range.
TemplateChoice choose_voxel_template(const TriangleSurface& bone, const VoxelOptions& voxel,
                                     const TemplateTrialOptions& options = {}, const ProgressCallback& progress = {});

} // namespace hexmap::workflow
