#pragma once
/// \file enclose.h
/// \brief Pushing the exterior faces of a block structure outward until the blocks enclose a
/// surface (the thesis's "enclose" step, made monotone: faces only ever move outward).

#include <vector>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/progress.h"

namespace hexmap {

/// Options of enclose_surface.
struct EncloseOptions {
    int max_iterations = 20;
    /// Clearance beyond the surface that pushed faces get, as a fraction of the target's
    /// bounding-box diagonal.
    double margin = 0.01;
    int max_samples = 6000; ///< target points tested (evenly strided from its vertices)
};

/// Outcome of enclose_surface.
struct EncloseResult {
    double inside_before = 0; ///< fraction of tested target points inside the blocks at the start
    double inside_after = 0;  ///< ... at the end
    int iterations = 0;
    int vertices_moved = 0;   ///< exterior vertices that moved
    double max_push = 0;      ///< mm, largest move of one vertex
};

/// Moves exterior vertices of `blocks` (in place, `points` in mm) outward along their vertex
/// normals until every sampled target point lies inside the block structure and no exterior
/// vertex lies inside the target. Never moves a vertex inward.
EncloseResult enclose_surface(std::vector<Vec3>& points, const std::vector<Hex>& blocks, const HexTopology& topology,
                              const SurfaceIndex& target, const EncloseOptions& options = {},
                              const ProgressCallback& progress = {});

/// The exterior faces of a hex set as a closed triangle surface (each quad split into four
/// triangles around its centre), and for each triangle the exterior face it came from.
TriangleSurface exterior_surface(const std::vector<Vec3>& points, const HexTopology& topology,
                                 std::vector<int>* face_of_triangle = nullptr);

} // namespace hexmap
