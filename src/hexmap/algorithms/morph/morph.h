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
    int max_points = 3000; ///< points used from each surface (evenly strided), >= 10
    /// When > 0, more points where the surfaces need them: as many as the target's area holds
    /// at a spacing of this fraction of the final kernel width, up to `point_limit` (never fewer
    /// than `max_points`). Thin parts (vertebral laminae and processes, about as thick as the
    /// kernel is wide) are otherwise pulled by too few points; on a femur, whose final kernel is
    /// some 7 mm wide, `max_points` is already that dense. 0: `max_points`.
    double sample_spacing = 0.7;
    int point_limit = 8000; ///< >= max_points when sample_spacing > 0
    /// Carried blocks are kept from falling below the smaller of this and half the worst block's
    /// scaled Jacobian at the start (below that start minus 0.1 when it is not positive).
    double min_block_quality = 0.1;
    /// How: true, where a step would take a block below that floor (and lower than it is), the
    /// block's vertices take half the step, again for the blocks still falling, and after four
    /// halvings those vertices stay, while the rest of the field goes on converging (each source
    /// sample takes the step of its nearest carried point); false, the whole step is halved (up
    /// to 4 times, then skipped) while the worst block would fall below the floor, so that one
    /// block stops the morph everywhere.
    bool local_step_control = true;
};

/// Outcome of morph_onto.
struct MorphResult {
    double rms_before = 0; ///< mm, two-way RMS distance between the surfaces' sample points, at the start
    double rms_after = 0;  ///< ... at the end
    int iterations = 0;    ///< iterations that moved the points
    int steps_halved = 0;  ///< step halvings (local: rounds of them) that kept blocks from degrading
    double min_block_quality = 1; ///< worst carried block at the end (1 without blocks)
    std::vector<Vec3> samples;    ///< the source samples, deformed
};

/// Deforms samples of `source` (template surface points, mm; at most `max_points`, or more by
/// `sample_spacing`, evenly strided) towards `target`, and `carried` (in place) with them by the same field. Each
/// iteration pulls the level's samples (fewer at the coarse levels) both ways: to their closest
/// target points, and by the target's points (as many, at every level), each of
/// which pulls the sample nearest to its nearest source point p by the part of its offset from
/// p along the target's normal (the rest of it is the spacing of the points), so that a
/// template already on the target stays there. The pulls are smoothed with a normalised Gaussian kernel of the level's
/// width, and all points move by `step` of the smoothed field. `blocks` (may be null) are hexes
/// over `carried`, kept from degrading (min_block_quality, local_step_control).
/// `source_normals` (unit outward normals at the source points, as they are at the start; may be
/// empty) keep the pulls to one side of every wall: a sample is pulled to the closest target
/// point on surface that faces its way, and a target point pulls no sample whose normal is more
/// than 90 degrees from its own, so the walls of a narrow notch or a thin plate are not pulled
/// onto each other.
/// \throw InvalidInput for options out of range or fewer than 4 source points.
MorphResult morph_onto(const std::vector<Vec3>& source, const SurfaceIndex& target, std::vector<Vec3>& carried,
                       const std::vector<Hex>* blocks, const MorphOptions& options = {},
                       const ProgressCallback& progress = {}, const std::vector<Vec3>& source_normals = {});

} // namespace hexmap
