#pragma once
/// \file frame.h
/// \brief A subject's anatomical frame: the template's frame carried onto the subject by the
/// node ids. Node i of the subject's mesh is node i of the reference mesh (the template meshed on
/// its own bone), so the least-squares orthogonal map between the two node sets (Kabsch 1976;
/// reflections allowed, since a left bone meshed from a right template is its mirror image)
/// turns a direction given in the template's frame into the same anatomical direction on the
/// subject: "along the shaft" means the same on every subject, whatever the scan's axes.

#include <vector>

#include "hexmap/core/types.h"

namespace hexmap {

/// The reference (template) frame as seen on a subject: x_subject ~ scale * rotation * x_reference + translation.
struct SubjectFrame {
    Mat3 rotation = Mat3::Identity(); ///< orthogonal; determinant -1 when the subject is a mirror image
    Vec3 translation = Vec3::Zero();  ///< mm
    double scale = 1;                 ///< subject size over reference size (RMS about the centroids)
    bool mirrored = false;            ///< determinant of `rotation` is -1
    double rms_residual = 0;          ///< RMS of |scale * R x_ref + t - x_subject| over the nodes, mm

    /// A direction (a force, an axis) of the reference frame in the subject's frame.
    [[nodiscard]] Vec3 direction(const Vec3& v) const { return rotation * v; }
    /// A point of the reference frame in the subject's frame.
    [[nodiscard]] Vec3 point(const Vec3& p) const { return scale * (rotation * p) + translation; }
};

/// \brief Fits the SubjectFrame taking `reference` onto `subject` (point i onto point i).
/// \param reference, subject the same number N >= 3 of points (mm), not all on one line.
/// \throw InvalidInput when the counts differ, N < 3, a coordinate is not finite, or the points
/// span less than a plane.
SubjectFrame fit_subject_frame(const std::vector<Vec3>& reference, const std::vector<Vec3>& subject);

} // namespace hexmap
