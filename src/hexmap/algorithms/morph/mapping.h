#pragma once
/// \file mapping.h
/// \brief Mapping a template building-block structure onto a subject's bone surface
/// (the thesis's chapter III): register, enclose, map the exterior vertices onto the surface,
/// place the interior by a thin-plate spline, and repair any block the steps turned inside out.

#include <string>
#include <vector>

#include "hexmap/algorithms/morph/displacement.h"
#include "hexmap/algorithms/morph/enclose.h"
#include "hexmap/algorithms/improvement/hex_optimization.h"
#include "hexmap/algorithms/improvement/untangle.h"
#include "hexmap/algorithms/morph/morph.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"

namespace hexmap {

/// Options of map_blocks.
struct MapOptions {
    bool register_first = true; ///< false: the blocks are already in the target's frame
    RegistrationOptions registration;
    /// With a template surface: after registration, deform the template surface smoothly onto
    /// the target and carry the blocks along (morph_onto) before the enclose step.
    bool morph = true;
    MorphOptions morph_options;
    /// Run the enclose step; it is skipped for a template whose exterior vertices lie on its
    /// own surface (within 1e-4 of its diagonal), which would only be pushed out to come back.
    bool enclose = true;
    EncloseOptions enclose_options;
    DisplacementOptions displacement;
    /// Repair of blocks left poor by the mapping: exterior vertices slide on the target, interior
    /// ones move freely, until every block's scaled Jacobian reaches `repair.target_quality`;
    /// no move raises a block's edge ratio above 20 (or above what it was).
    HexOptimizationOptions repair{0.2, 200, 0.25, 15, false, 20.0};
    /// When the template ends in a pillow layer (pillow_layer_start, as `hexmap blocks` makes
    /// it), refit that layer after the fit (refit_pillow_layer, at the template's own median
    /// thickness, the inner vertices leaning more than `pillow_refit_degrees` or thinner than
    /// half of it) and repair again; kept unless it leaves more blocks inverted, or as many and
    /// a worst block below where it was and below the repair's target (`repair`, 0.2). A layer
    /// whose depth the template does not show (under 0.02 of its edges) is left as mapped. The
    /// spline places the layer's inner vertices as it
    /// places the rest of the interior, and the layer, a third of a block thick, comes out
    /// sheared along the surface where the bone differs from the template's: on a cervical
    /// vertebra mapped from another, the median angle of its edges from the surface normal went
    /// from 2 to 16 degrees (99th percentile 29 to 52), and its elements sheared flat in
    /// improvement.
    bool refit_pillow_layer = true;
    /// Degrees, see `refit_pillow_layer`; 0: every inner vertex. Measured with the groups'
    /// templates (verse581 C5 onto 17 cervical vertebrae, verse561 L3 onto 13 lumbar, TLEM2 MRI
    /// right femur onto 14 femurs): 20 took the passes from 8, 13 and 10 to 9, 13 and 10, and
    /// the time of the runs to half; 0 (every vertex) left more elements below 0.5 in the raw
    /// meshes of every femur, and four femur minima fell (ICL 0.50 to 0.10, gait2392 0.50 to
    /// 0.39, MC22 left 0.49 to 0.43, TLEM2 MRI left 0.50 to 0.48).
    double pillow_refit_degrees = 20;
    /// Without a template surface, registration uses points sampled on the exterior block faces:
    /// this many per face side (>= 2).
    int face_samples = 6;
};

/// Wall-clock time of one stage.
struct StageTime {
    std::string stage;
    double seconds = 0;
};

/// Outcome of map_blocks.
struct MapResult {
    BlockStructure blocks;                ///< the mapped structure (seeds kept)
    RegistrationResult registration;
    bool surface_to_surface = false;      ///< registration used the template surface
    bool morphed = false;                 ///< the morph step ran
    MorphResult morph;
    bool enclosed = false;                ///< the enclose step ran
    EncloseResult enclose;
    DisplacementResult displacement;
    double min_scaled_jacobian_after_spline = 0;
    int inverted_after_spline = 0;        ///< blocks with scaled Jacobian <= 0 before repair
    HexOptimizationResult repair;
    /// The template's pillow layer was refitted (MapOptions::refit_pillow_layer)...
    bool pillow_refit_ran = false;
    bool pillow_refitted = false;         ///< ... and the refit was kept
    PillowRefit pillow_refit;             ///< what the refit found, if it ran
    double min_scaled_jacobian = 0;       ///< of the final blocks
    std::vector<int> inverted_blocks;     ///< final blocks with scaled Jacobian <= 0 (should be none)
    int exterior_vertices = 0;
    double max_exterior_distance = 0;     ///< mm, exterior block vertices to the target surface
    double mean_exterior_distance = 0;    ///< mm
    double target_diagonal = 0;           ///< mm
    std::vector<StageTime> timings;
};

/// Options of fit_blocks.
struct FitOptions {
    DisplacementOptions displacement;
    /// Interior vertices follow the exterior displacement as a harmonic field over the block
    /// edges (local) instead of by the thin-plate spline (global), for fine structures whose
    /// exterior displacement changes over short distances.
    bool harmonic_interior = false;
    /// Blocks below this scaled Jacobian after the spline are repaired (exterior vertices slide
    /// on the surface, interior ones move freely).
    HexOptimizationOptions repair{0.2, 200, 0.25};
    /// When the repair leaves blocks inverted, the vertices around them move together
    /// (untangle.h) and the repair runs again, while that lowers the number of inverted blocks.
    bool global_untangling = true;
};

/// Outcome of fit_blocks.
struct FitResult {
    DisplacementResult displacement;
    double min_scaled_jacobian_after_spline = 0;
    int inverted_after_spline = 0;
    /// The repair; after global untangling, its figures `*_after` are those of the final blocks.
    HexOptimizationResult repair;
    int untangling_runs = 0;       ///< global untangling passes (0: the repair left none inverted)
    int inverted_before_untangling = 0;
};

/// Fits a block structure that is already near `surface` onto it, in place: exterior vertices
/// onto the surface by displacement mapping, interior vertices by the thin-plate spline of the
/// exterior displacements, then repair of poor blocks. The last three steps of map_blocks; also
/// the first step of meshing blocks that were not made on this very surface.
/// `spline_from` (may be null; else one position per block vertex): where the vertices were
/// before an earlier step moved the exterior ones (the enclose step); the spline then maps
/// from there, so interior vertices follow the whole exterior displacement, not its last part.
FitResult fit_blocks(BlockStructure& blocks, const SurfaceIndex& surface, const FitOptions& options = {},
                     const ProgressCallback& progress = {}, const std::vector<Vec3>* spline_from = nullptr);

/// Maps `blocks` (the template) onto `target`. `template_surface` (may be null) is the bone the
/// template was made on; with it, registration is surface to surface.
/// \throw InvalidInput for unusable inputs (see hex_topology, register_points).
MapResult map_blocks(const BlockStructure& blocks, const TriangleSurface& target, const TriangleSurface* template_surface,
                     const MapOptions& options = {}, const ProgressCallback& progress = {});

/// Points sampled on the exterior faces of `blocks`: an n-by-n bilinear grid per face.
std::vector<Vec3> sample_exterior_faces(const BlockStructure& blocks, const HexTopology& topology, int n);

} // namespace hexmap
