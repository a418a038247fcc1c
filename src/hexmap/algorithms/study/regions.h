#pragma once
/// \file regions.h
/// \brief Named regions of a hex mesh picked by simple shapes (box, sphere, half-space, the end
/// of the mesh along an axis), for loads and boundary conditions.
///
/// Regions are picked once, on the reference mesh (the template meshed on its own bone, in the
/// template's frame). Every subject meshed from the same template has the same node, element and
/// face ids, so the same ids are the same region on every subject: nothing is picked again.

#include <string>
#include <vector>

#include "hexmap/core/blocks.h"
#include "hexmap/io/fe_export.h"

namespace hexmap {

/// The shape a region is picked by; all coordinates in mm, in the reference mesh's frame.
struct RegionShape {
    enum class Kind {
        box,        ///< min <= x <= max componentwise
        sphere,     ///< |x - center| <= radius
        half_space, ///< (x - point) . normal >= 0
        end,        ///< within `length` of the mesh's lowest (side min) or highest (side max) node along `axis`
    };
    Kind kind = Kind::box;
    Vec3 min = Vec3::Zero(), max = Vec3::Zero(); ///< box
    Vec3 center = Vec3::Zero();                  ///< sphere
    double radius = 0;                           ///< sphere, mm
    Vec3 point = Vec3::Zero();                   ///< half_space: a point of the plane
    Vec3 normal = Vec3::UnitZ();                 ///< half_space: points into the region (any length > 0)
    Vec3 axis = Vec3::UnitZ();                   ///< end (any length > 0)
    bool at_max = false;                         ///< end: the highest end instead of the lowest
    double length = 0;                           ///< end, mm
};

/// Which nodes a region keeps.
enum class RegionNodes {
    all,     ///< every node inside the shape
    surface, ///< only nodes of the mesh's boundary faces
};

/// \brief Picks a region: the nodes inside the shape (all, or those on the boundary), the
/// elements whose centroid is inside, and the boundary faces whose centroid is inside.
/// \param mesh the reference mesh (mm).
/// \param name the region's name in FE files (a letter, then letters, digits or '_').
/// \throw InvalidInput for a bad name, a shape with a non-positive radius or length, a zero
/// normal or axis, a box with min > max, or a mesh without elements.
io::FeRegion select_region(const HexMesh& mesh, const std::string& name, const RegionShape& shape,
                           RegionNodes nodes = RegionNodes::all);

/// Whether `p` lies in the shape (for `end`, `extreme` is the mesh's lowest (or highest) value of
/// x . axis/|axis|, which select_region computes).
bool inside(const RegionShape& shape, const Vec3& p, double extreme = 0);

} // namespace hexmap
