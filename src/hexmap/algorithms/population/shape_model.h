#pragma once
/// \file shape_model.h
/// \brief A point distribution model of a population of meshes with the same node ids:
/// generalized Procrustes alignment (Gower 1975; Goodall 1991), then principal component
/// analysis of the aligned coordinates (Cootes et al., "Active shape models", 1995).
///
/// Each shape is N points with the same ids on every subject (node i of one mesh is node i of
/// the others). The fit of one shape onto another is the least-squares rotation (Kabsch 1976),
/// plus translation, plus scale for `similarity` (Umeyama 1991), reflections excluded.

#include <vector>

#include <Eigen/Core>

#include "hexmap/core/types.h"

namespace hexmap {

/// What generalized Procrustes alignment may remove from each shape before the analysis.
enum class ShapeAlignment {
    none,       ///< shapes used as given (their position and orientation are part of the shape)
    rigid,      ///< rotation and translation removed
    similarity, ///< rotation, translation and scale removed
};

/// Options of build_shape_model.
struct ShapeModelOptions {
    ShapeAlignment alignment = ShapeAlignment::rigid;
    /// Modes kept, at most. S shapes have S - 1 modes at most, and modes of negligible variance
    /// (tolerance::negligible_shape_mode; equal shapes have none) are left out.
    int modes = 5;
    /// Alignment stops when the mean moves less than this fraction of its RMS size
    /// (RMS distance of its points to their centroid) from one iteration to the next.
    double relative_tolerance = 1e-9;
    /// Alignment iterations at most.
    int max_iterations = 100;
};

/// A shape model.
struct ShapeModel {
    /// The S shapes after alignment, each N points (mm). The mean is expressed in the frame of
    /// the first shape (with `similarity`, also at its size), so the model stays where the
    /// first subject is.
    std::vector<std::vector<Vec3>> aligned;
    /// Each shape's transform onto the mean frame (aligned[s][i] = transforms[s].apply(shape[i])).
    std::vector<AffineTransform> transforms;
    std::vector<Vec3> mean; ///< N mean points, mm
    /// K unit vectors of length 3N (point i's x, y, z at 3i, 3i+1, 3i+2), by decreasing variance.
    /// Each mode's sign is chosen so that its component of largest magnitude is positive.
    std::vector<Eigen::VectorXd> modes;
    std::vector<double> variances;       ///< K variances along the modes, mm^2 (sample variance, over S - 1)
    std::vector<double> explained;       ///< K fractions of the total variance, in [0, 1]
    double total_variance = 0;           ///< sum of the variances of every mode, mm^2
    std::vector<double> rms_to_mean;     ///< S RMS distances of each aligned shape's points to the mean, mm
    int iterations = 0;                  ///< alignment iterations run (0 for `none`)
    bool converged = true;               ///< the alignment met its tolerance within max_iterations
};

/// \brief Aligns S shapes (generalized Procrustes: each fitted to the current mean, the mean
/// recomputed and put back into the first shape's frame, until the mean moves less than the
/// tolerance), then principal components of the aligned coordinates (thin SVD of the centred
/// S x 3N matrix).
/// \param shapes S >= 2 shapes of N >= 1 points each, mm; point i has the same id on every shape.
/// \throw InvalidInput when S < 2, when the shapes differ in their point counts, when N = 0, when
/// a coordinate is not finite, or (for `similarity`) when a shape has all its points at one place.
[[nodiscard]] ShapeModel build_shape_model(const std::vector<std::vector<Vec3>>& shapes,
                                           const ShapeModelOptions& options = {});

/// \brief The least-squares transform taking `from` onto `to` (point i onto point i): rotation
/// and translation, and a uniform scale when `with_scale` (Umeyama 1991). No reflection.
/// \param from, to the same number of points, mm.
/// \throw InvalidInput when the counts differ or are 0.
[[nodiscard]] AffineTransform procrustes_fit(const std::vector<Vec3>& from, const std::vector<Vec3>& to,
                                             bool with_scale);

} // namespace hexmap
