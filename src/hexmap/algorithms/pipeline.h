#pragma once
/// \file pipeline.h
/// \brief The whole chain for one subject: map the template, mesh, improve, measure.

#include <string>
#include <vector>

#include "hexmap/algorithms/fidelity.h"
#include "hexmap/algorithms/improvement.h"
#include "hexmap/algorithms/mapping.h"
#include "hexmap/algorithms/meshing.h"
#include "hexmap/algorithms/quality.h"

namespace hexmap {

/// Options of run_pipeline.
struct PipelineOptions {
    MapOptions map;
    double element_size = 0;   ///< mm; 0: use `elements` or the template's seeds
    long long elements = 0;    ///< about this many elements (pillow layer included); 0: see above
    /// A layer of blocks under the surface (pillow_blocks), when the mapped structure needs one
    /// (pillow_need: a block with two exterior faces, or a crease of the exterior); a template
    /// with a pillow layer fitted to its bone gets none.
    bool pillow = true;
    MeshingOptions meshing;
    ImproveOptions improve;
    double min_plausible_scale = 0.05; ///< registration scales outside [min, 1/min] are refused
    /// Registration residuals (RMS, either way) above this fraction of the target's diagonal are refused.
    double max_residual_fraction = 0.1;
    /// Mapped blocks with a scaled Jacobian in [-max_block_flatness, 0] are meshed all the same
    /// (the final check on the elements decides); below that the chain stops.
    double max_block_flatness = 0.05;
};

/// Which stage a pipeline failure belongs to.
enum class PipelineStage { none, registration, mapping, meshing, improvement };

/// Outcome of run_pipeline.
struct PipelineResult {
    MapResult map;               ///< mapped blocks (before pillowing) and mapping figures
    bool pillowed = false;       ///< a pillow layer was added
    MeshingResult mesh;          ///< the final mesh (improved)
    QualitySummary quality_meshed;   ///< before improvement
    QualitySummary quality_improved; ///< after improvement
    ImproveResult improvement;
    SurfaceFidelity fidelity;
    std::vector<StageTime> timings;
    PipelineStage failed_stage = PipelineStage::none; ///< none when every goal was met
    std::string failure;         ///< why, when failed_stage is not none
    /// When mapping or meshing failed on inverted blocks: those blocks as they were then (the
    /// mapped structure, or the pillowed one fitted to the target), for inspection.
    BlockStructure failed_blocks;
};

/// Runs map -> seed -> pillow -> mesh -> improve -> quality for one target. Without
/// `element_size` and `elements` the template's own seeds are used, so every subject of a
/// population gets the same nodes, elements and connectivity; with either, the seeds are
/// computed on this subject's mapped blocks. Goals: registration
/// with a plausible scale and residual, no inverted block, no inverted element after improvement.
/// A missed goal stops the chain and is reported in the result (not thrown).
/// \throw InvalidInput for unusable inputs.
PipelineResult run_pipeline(const BlockStructure& blocks, const TriangleSurface* template_surface,
                            const TriangleSurface& target, const PipelineOptions& options = {},
                            const ProgressCallback& progress = {});

} // namespace hexmap
