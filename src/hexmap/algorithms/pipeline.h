#pragma once
/// \file pipeline.h
/// \brief The whole chain for one subject: map the template, mesh, improve, measure.

#include <string>
#include <vector>

#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/improvement/improvement.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/registration/surface_registration.h"

namespace hexmap {

/// Where the mesh's nodes come from.
enum class NodePlacement {
    /// The template meshed on its own surface and carried onto the target by the registration
    /// and a non-rigid surface registration (carried_mesh.h, surface_registration.h), so node i
    /// lands nearer where its anatomy went; needs the template's surface and registration
    /// (else as `blocks`, with a warning).
    carried,
    /// The mapped blocks meshed on the target: boundary nodes where the block faces meet it.
    blocks,
};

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
    /// Default `blocks`: on femurs the carried meshes are poorer (a femur template onto the
    /// MC22 and JIA left femurs: minimum scaled Jacobian 0.002, or an element left inverted).
    /// With `carried`, improvement spreads no nodes over the surface (coverage_passes is set to
    /// 0), since the field has spread them and relaxation would slide them off their anatomy.
    NodePlacement placement = NodePlacement::blocks;
    /// With NodePlacement::carried: the non-rigid registration of the template surface onto
    /// the target whose field carries the nodes.
    SurfaceRegistrationOptions surface_registration;
    ImproveOptions improve;
    double min_plausible_scale = 0.05; ///< registration scales outside [min, 1/min] are refused
    /// Registration residuals (RMS, either way) above this fraction of the target's diagonal are refused.
    double max_residual_fraction = 0.1;
    /// A morph that leaves the template surface this far (two-way RMS, fraction of the target's
    /// diagonal) from the target means a template that does not fit the bone: the chain stops
    /// at once rather than after minutes of improvement. Good fits leave 0.2-1.8% (a template onto
    /// the other bones of its group: femurs 0.2-0.4%, lumbar vertebrae 0.35-1.3%, cervical
    /// 0.37-1.42%, phalanges 0.66-1.74%); a phalanx template onto lumbar vertebrae leaves
    /// 3.2-4.5%.
    double max_morph_residual_fraction = 0.025;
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
    NodePlacement placement = NodePlacement::blocks; ///< how the nodes were placed
    /// With NodePlacement::carried: the boundary nodes' projection from where the field put
    /// them onto the target (mm), and how many went along their normal to a wall's near side.
    DistanceStats carried_residual;
    SurfaceRegistrationResult surface_registration; ///< whose field carried the nodes
    int carried_far_side_hits = 0;
    /// Per node: where mapping put it before improvement (carried and projected, or meshed on
    /// the mapped blocks), to tell how far improvement moved it.
    std::vector<Vec3> mapped_nodes;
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
