#pragma once
/// \file spatial.h
/// \brief Spatial queries: nearest points (k-d tree, nanoflann), closest points on triangles and
/// ray hits (bounding-volume hierarchy), inside/outside by the generalised winding number
/// (Jacobson et al. 2013) evaluated hierarchically (Barill et al. 2018), which tolerates the
/// small holes of real segmentations.
///
/// The indices copy what they need, so the inputs may go out of scope. Queries are const and
/// thread-safe.

#include <memory>
#include <optional>
#include <vector>

#include "hexmap/core/surface.h"
#include "hexmap/core/types.h"

namespace hexmap {

/// A k-d tree over a point set, for nearest-neighbour queries.
class PointIndex {
public:
    /// Builds the tree over `points` (copied). \throw InvalidInput if `points` is empty.
    explicit PointIndex(const std::vector<Vec3>& points);
    ~PointIndex();
    PointIndex(PointIndex&&) noexcept;
    PointIndex& operator=(PointIndex&&) noexcept;

    /// Index of the point nearest to `q`; its squared distance (mm^2) in `*squared_distance`.
    [[nodiscard]] int nearest(const Vec3& q, double* squared_distance = nullptr) const;
    [[nodiscard]] const std::vector<Vec3>& points() const;
    /// Indices and squared distances (mm^2) of the `k` points nearest to `q` (all points when
    /// there are fewer), nearest first.
    [[nodiscard]] std::vector<std::pair<size_t, double>> nearest_k(const Vec3& q, size_t k) const;
    /// Indices and squared distances (mm^2) of the points within `radius` mm of `q`, nearest first.
    [[nodiscard]] std::vector<std::pair<size_t, double>> within(const Vec3& q, double radius) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The closest point of a surface to a query point.
struct ClosestPoint {
    Vec3 point = Vec3::Zero(); ///< mm
    int triangle = -1;         ///< triangle the point lies on
    double distance = 0;       ///< mm
};

/// A hit of a line with a surface.
struct RayHit {
    Vec3 point = Vec3::Zero(); ///< mm
    int triangle = -1;
    double t = 0; ///< signed parameter along the direction (mm when the direction is a unit vector)
};

/// A bounding-volume hierarchy over the triangles of a surface.
class SurfaceIndex {
public:
    /// Builds the hierarchy over `surface` (copied). \throw InvalidInput if it has no triangle.
    explicit SurfaceIndex(const TriangleSurface& surface);
    ~SurfaceIndex();
    SurfaceIndex(SurfaceIndex&&) noexcept;
    SurfaceIndex& operator=(SurfaceIndex&&) noexcept;

    /// Closest point on the surface to `q`.
    [[nodiscard]] ClosestPoint closest_point(const Vec3& q) const;

    /// Closest point to `q` among the triangles that face `direction`: whose unit normal n has
    /// n . direction / |direction| > `min_cos`. The side of a thin wall or of a narrow notch that a
    /// node belongs to faces the way the node's own outward normal does; the plain closest point
    /// may lie on the other side. Nothing when no triangle faces that way; the plain closest point
    /// when `direction` is zero.
    [[nodiscard]] std::optional<ClosestPoint> closest_point_facing(const Vec3& q, const Vec3& direction,
                                                                   double min_cos = 0.0) const;

    /// The hit of the line `origin + t * direction` with the smallest |t| <= `max_t`, looking both
    /// ways along the line; nothing when no triangle is hit within that range. With `facing`,
    /// only triangles whose normal points the way of `direction` count (the near side of a wall
    /// for a node whose outward normal is `direction`).
    [[nodiscard]] std::optional<RayHit> nearest_line_hit(const Vec3& origin, const Vec3& direction,
                                                         double max_t, bool facing = false) const;

    /// Generalised winding number of the surface at `q`: about 1 inside, 0 outside a closed
    /// outward-oriented surface, smoothly in between near holes. Far clusters of triangles are
    /// replaced by their dipole (accuracy parameter beta = 3).
    [[nodiscard]] double winding_number(const Vec3& q) const;

    /// True when winding_number(q) > 0.5.
    [[nodiscard]] bool inside(const Vec3& q) const { return winding_number(q) > 0.5; }

    /// Unit normal of triangle `f` (zero for a degenerate triangle).
    [[nodiscard]] Vec3 triangle_unit_normal(int f) const;

    [[nodiscard]] const TriangleSurface& surface() const;
    /// Bounding-box diagonal of the surface, mm.
    [[nodiscard]] double diagonal() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

} // namespace hexmap
