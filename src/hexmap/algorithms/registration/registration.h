#pragma once
/// \file registration.h
/// \brief Iterative closest point registration (Besl & McKay 1992) of a source point set onto a
/// target, rigid, similarity or affine, with k-d tree correspondences in both directions.
///
/// Plain ICP needs a good start and, with one-way residuals, rewards shrinking the source onto
/// part of the target. Here the start is chosen among principal-axis hypotheses (centroids,
/// axes in every order and with every sign that keeps a rotation, 24 in all; scale from the
/// spreads), each refined briefly and scored by the two-way residual; every estimate then uses
/// correspondences both ways (source to target and target to source), trimmed of the worst
/// pairs, and the affine stage starts from the converged similarity with its singular values
/// kept within a band.

#include <vector>

#include "hexmap/core/progress.h"
#include "hexmap/core/types.h"

namespace hexmap {

/// Which transforms the registration may use.
enum class RegistrationMode {
    rigid,      ///< rotation + translation
    similarity, ///< rigid + uniform scale
    affine,     ///< general linear part + translation (reached through rigid and similarity)
};

/// Options of register_points. Defaults suit bones of any size (nothing here is absolute).
struct RegistrationOptions {
    RegistrationMode mode = RegistrationMode::affine;
    int max_iterations = 100;          ///< per stage
    double relative_tolerance = 1e-5;  ///< stop when the two-way mean squared residual changes by less than this fraction
    double trim_fraction = 0.1;        ///< fraction of the worst pairs dropped in each direction [0, 0.5)
    int max_points = 2000;             ///< points used from each set (evenly strided); <= 0 for all
    bool initial_alignment = true;     ///< try principal-axis hypotheses; false starts from `initial`
    AffineTransform initial;           ///< start when initial_alignment is false
    int hypothesis_iterations = 15;    ///< ICP iterations spent on each hypothesis
    int hypothesis_points = 1000;      ///< points used from each set while trying hypotheses
    /// Affine only: singular values of the linear part stay within [s / band, s * band] of the
    /// similarity scale s.
    double affine_band = 2.0;
};

/// Outcome of register_points.
struct RegistrationResult {
    AffineTransform transform;  ///< maps source to target
    double rms_forward = 0;     ///< mm, source points to nearest target points (untrimmed)
    double rms_backward = 0;    ///< mm, target points to nearest mapped source points (untrimmed)
    int iterations = 0;         ///< over all stages
    bool converged = false;     ///< the last stage met relative_tolerance before max_iterations
    int hypothesis = -1;        ///< which initial hypothesis won (-1: `initial` used)
    int hypotheses_tried = 0;
    double scale = 1;           ///< cube root of |det| of the linear part
    Vec3 singular_values = Vec3::Ones(); ///< of the linear part
};

/// Registers `source` onto `target` (both #N by 3, mm).
/// \throw InvalidInput if either set has fewer than 4 points or is degenerate (all on a line).
RegistrationResult register_points(const std::vector<Vec3>& source, const std::vector<Vec3>& target,
                                   const RegistrationOptions& options = {}, const ProgressCallback& progress = {});

/// Principal frame of a point set: centroid, and axes (columns, descending spread, right-handed)
/// with their standard deviations (mm).
struct PrincipalFrame {
    Vec3 centroid = Vec3::Zero();
    Mat3 axes = Mat3::Identity();
    Vec3 sigma = Vec3::Zero();
};

/// Principal frame of `points` (covariance eigen-decomposition).
PrincipalFrame principal_frame(const std::vector<Vec3>& points);

} // namespace hexmap
