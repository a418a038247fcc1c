#pragma once
/// \file surface.h
/// \brief A triangulated surface (the bone), in mm.

#include <vector>

#include "hexmap/core/types.h"

namespace hexmap {

/// An indexed triangle surface. Triangles are counter-clockwise seen from outside once the
/// surface has been checked (see algorithms/surface_check.h).
struct TriangleSurface {
    std::vector<Vec3> points;   ///< #V points, mm
    std::vector<Tri> triangles; ///< #F triangles, indices into `points`
};

/// Bounding box of the surface's points.
inline BoundingBox bounding_box(const TriangleSurface& s) { return bounding_box(s.points); }

/// Unnormalised normal of triangle `f` (twice its area in length), mm^2.
inline Vec3 triangle_normal(const TriangleSurface& s, int f)
{
    const Tri& t = s.triangles[f];
    return (s.points[t[1]] - s.points[t[0]]).cross(s.points[t[2]] - s.points[t[0]]);
}

/// Signed enclosed volume in mm^3 (positive for a closed surface with outward normals).
double signed_volume(const TriangleSurface& s);

/// Unit normal at every point: the area-weighted mean of its triangles' normals (zero for a
/// point in no triangle or where they cancel).
std::vector<Vec3> vertex_normals(const TriangleSurface& s);

/// Surface area in mm^2.
double area(const TriangleSurface& s);

/// Area-weighted centroid of the surface, mm.
Vec3 area_centroid(const TriangleSurface& s);

/// Returns the surface with every point mapped by `t` (triangles reversed when det < 0, so
/// the orientation is kept).
TriangleSurface transformed(const TriangleSurface& s, const AffineTransform& t);

} // namespace hexmap
