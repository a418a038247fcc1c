#pragma once
/// \file morph.h
/// \brief A smooth non-rigid deformation of a template surface onto a target surface, coarse
/// to fine, that carries other points (the template's block vertices) along. It takes over
/// where affine registration stops, so that the final mapping along vertex normals only has
/// small distances to cover, even for fine block structures.

#include <vector>

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/types.h"

namespace hexmap {

/// Options of morph_onto.
struct MorphOptions {
    int levels = 4;               ///< widths from initial_width down to final_width, >= 1
    double initial_width = 0.06;  ///< Gaussian width of the first level, fraction of the target's diagonal
    double final_width = 0.015;   ///< ... of the last level
    int iterations = 8;           ///< per level, >= 1
    double step = 0.5;            ///< fraction of the smoothed pull applied per iteration, (0, 1]
    int max_points = 3000;        ///< points used from each surface (evenly strided), >= 10
    /// A step is halved (up to 4 times, then skipped) when it would take the worst carried
    /// block's scaled Jacobian below the smaller of this and half its value at the start (below
    /// the start minus 0.1 when that is not positive).
    double min_block_quality = 0.1;
};

/// Outcome of morph_onto.
struct MorphResult {
    double rms_before = 0; ///< mm, two-way RMS distance between the surfaces' sample points, at the start
    double rms_after = 0;  ///< ... at the end
    int iterations = 0;    ///< iterations that moved the points
    int steps_halved = 0;  ///< step halvings that kept blocks from degrading
    double min_block_quality = 1; ///< worst carried block at the end (1 without blocks)
    std::vector<Vec3> samples;    ///< the source samples, deformed
};

/// Deforms samples of `source` (template surface points, mm; at most `max_points`, evenly
/// strided) towards `target`, and `carried` (in place) with them by the same field. Each
/// iteration pulls the level's samples (fewer at the coarse levels) both ways: to their closest
/// target points, and by the target's points (at most `max_points`, at every level), each of
/// which pulls the sample nearest to its nearest source point p by the part of its offset from
/// p along the target's normal (the rest of it is the spacing of the points), so that a
/// template already on the target stays there. The pulls are smoothed with a normalised Gaussian kernel of the level's
/// width, and all points move by `step` of the smoothed field. `blocks` (may be null) are hexes
/// over `carried`, kept from degrading.
/// \throw InvalidInput for options out of range or fewer than 4 source points.
MorphResult morph_onto(const std::vector<Vec3>& source, const SurfaceIndex& target, std::vector<Vec3>& carried,
                       const std::vector<Hex>* blocks, const MorphOptions& options = {},
                       const ProgressCallback& progress = {});

} // namespace hexmap
