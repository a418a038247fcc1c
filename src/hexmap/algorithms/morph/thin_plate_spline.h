#pragma once
/// \file thin_plate_spline.h
/// \brief 3D thin-plate spline (Bookstein 1989) with the kernel U(r) = r, the biharmonic
/// kernel of three dimensions: f(x) = A x + b + sum_i w_i |x - p_i|.

#include <vector>

#include <Eigen/Core>

#include "hexmap/core/types.h"

namespace hexmap {

/// Options of fit_thin_plate_spline.
struct ThinPlateSplineOptions {
    /// Smoothing (mm): 0 interpolates the landmarks exactly; larger values trade exactness for
    /// smoothness (added to the kernel's diagonal).
    double regularization = 0;
};

/// A fitted spline. Evaluate with apply().
struct ThinPlateSpline {
    std::vector<Vec3> sources;          ///< #L landmark positions before, mm
    Eigen::Matrix<double, Eigen::Dynamic, 3> weights; ///< #L by 3 kernel weights
    Eigen::Matrix<double, 4, 3> affine; ///< rows: constant, x, y, z

    /// The mapped position of `x`, mm.
    [[nodiscard]] Vec3 apply(const Vec3& x) const;
};

/// Fits the spline taking `from[i]` to `to[i]` (#L landmarks, L >= 4 and not all coplanar).
/// Landmarks that coincide are merged (their targets averaged).
/// \throw InvalidInput if the sizes differ, there are too few landmarks, or the system is singular
/// (all landmarks coplanar).
ThinPlateSpline fit_thin_plate_spline(const std::vector<Vec3>& from, const std::vector<Vec3>& to,
                                      const ThinPlateSplineOptions& options = {});

} // namespace hexmap
