#pragma once
/// \file displacement.h
/// \brief Displacement mapping of the exterior block vertices onto a surface in N steps
/// (the thesis's x_i = x_{i-1} + (i/N) (y_i - x_{i-1})), with the goal y_i recomputed at every
/// step from the current vertex normal, so the steps follow the changing block shape rather
/// than amounting to one projection.

#include <vector>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/progress.h"

namespace hexmap {

/// Options of map_to_surface.
struct DisplacementOptions {
    int steps = 5; ///< N >= 1; the last step puts every vertex on the surface
    /// Along the normal, a hit farther than this multiple of the closest-point distance (plus
    /// 1% of the diagonal) is not trusted and the closest point is taken instead.
    double max_hit_ratio = 3.0;
    /// Goals only on surface facing the way of the vertex's normal (the near side of a notch or
    /// a thin plate; the closest such point when the normal finds none); false: any surface.
    bool facing = true;
};

/// Outcome of map_to_surface.
struct DisplacementResult {
    int vertices = 0;          ///< exterior vertices mapped
    int along_normal = 0;      ///< goals found along the vertex normal in the last step
    int closest_point = 0;     ///< goals taken as the closest point in the last step
    double max_distance = 0;   ///< mm, largest distance of a mapped vertex from the surface afterwards
    double max_move = 0;       ///< mm, largest total move of a vertex
};

/// Moves the exterior vertices of a hex set (in place, mm) onto `surface`.
DisplacementResult map_to_surface(std::vector<Vec3>& points, const HexTopology& topology, const SurfaceIndex& surface,
                                  const DisplacementOptions& options = {}, const ProgressCallback& progress = {});

} // namespace hexmap
