#pragma once
/// \file types.h
/// \brief Basic geometric types of hexmap. All coordinates are in millimetres (mm).

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace hexmap {

/// A point or vector in 3D, in mm.
using Vec3 = Eigen::Vector3d;
/// A 3x3 matrix (rotations, linear parts of affine maps).
using Mat3 = Eigen::Matrix3d;

/// A triangle as three vertex indices, counter-clockwise seen from outside.
using Tri = std::array<int, 3>;
/// A hexahedron as eight vertex indices in VTK's order (see hex.h).
using Hex = std::array<int, 8>;
/// Node counts (elements + 1) along the three local axes of a block (see hex.h).
using Seed = std::array<int, 3>;

/// Axis-aligned bounding box.
struct BoundingBox {
    Vec3 min = Vec3::Constant(std::numeric_limits<double>::infinity());
    Vec3 max = Vec3::Constant(-std::numeric_limits<double>::infinity());

    void extend(const Vec3& p)
    {
        min = min.cwiseMin(p);
        max = max.cwiseMax(p);
    }
    [[nodiscard]] bool empty() const { return (max.array() < min.array()).any(); }
    /// Length of the diagonal in mm; 0 for an empty box.
    [[nodiscard]] double diagonal() const { return empty() ? 0.0 : (max - min).norm(); }
    [[nodiscard]] Vec3 center() const { return 0.5 * (min + max); }
};

/// Bounding box of a point set.
inline BoundingBox bounding_box(const std::vector<Vec3>& points)
{
    BoundingBox b;
    for (const Vec3& p : points)
        b.extend(p);
    return b;
}

/// An affine map x -> linear * x + translation.
struct AffineTransform {
    Mat3 linear = Mat3::Identity();
    Vec3 translation = Vec3::Zero();

    [[nodiscard]] Vec3 apply(const Vec3& x) const { return linear * x + translation; }
    /// The map that applies `first`, then this one.
    [[nodiscard]] AffineTransform after(const AffineTransform& first) const
    {
        return {linear * first.linear, linear * first.translation + translation};
    }
    [[nodiscard]] AffineTransform inverse() const
    {
        Mat3 inv = linear.inverse();
        return {inv, -inv * translation};
    }
};

} // namespace hexmap
