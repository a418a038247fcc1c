#pragma once
/// \file fidelity.h
/// \brief How well a hex mesh's boundary matches a bone surface: distances both ways and volume.

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/blocks.h"

namespace hexmap {

/// Distance statistics, mm.
struct DistanceStats {
    double mean = 0;
    double p95 = 0; ///< 95th percentile
    double max = 0;
    int samples = 0;
};

/// Distances from a surface to a mesh, each surface triangle's centroid weighing by the
/// triangle's area: far less dependent than the per-vertex figures on where the surface's
/// vertices lie (a segmentation's contours, for instance, put every vertex on an edge), though
/// a large triangle across a rim is sampled at its centroid only. 0 for a surface of no area.
struct AreaDistanceStats {
    double mean = 0; ///< mm, area-weighted
    double p99 = 0;  ///< mm, 99% of the surface's area is at most this far
};

/// A place where the mesh misses the surface.
struct SurfaceMiss {
    Vec3 point = Vec3::Zero(); ///< mm, a triangle centroid of the surface
    double distance = 0;       ///< mm, from there to the mesh boundary
};

/// Surface fidelity of a mesh.
struct SurfaceFidelity {
    DistanceStats mesh_to_surface; ///< boundary nodes of the mesh to the surface
    DistanceStats surface_to_mesh; ///< surface vertices to the mesh boundary (catches parts the mesh misses)
    AreaDistanceStats surface_to_mesh_by_area; ///< surface triangles' centroids to the mesh boundary, by area
    double mesh_volume = 0;        ///< mm^3, enclosed by the mesh boundary
    double surface_volume = 0;     ///< mm^3, enclosed by the surface
    double volume_ratio = 0;       ///< mesh_volume / surface_volume
    /// The places farthest from the mesh, farthest first: at most 10 triangle centroids off the
    /// mesh (by more than 1e-6 of the surface's size), each at least 2% of that size from those
    /// before it (so one pit is listed once).
    std::vector<SurfaceMiss> worst_misses;
    /// Elements whose centroid lies outside the surface (generalised winding number below 1/2):
    /// air that the mesh fills, where the template has bone the bone does not (a bar across a
    /// notch, a tunnel the template lacks).
    int elements_outside = 0;
    /// Where they are, deepest first: at most 10 centroids, each at least 2% of the surface's
    /// size from those before it, with their distance (mm) from the surface.
    std::vector<SurfaceMiss> outside_places;
    /// mm, per surface vertex: distance to the mesh boundary (-1 for a vertex of no triangle).
    std::vector<double> vertex_distance;
};

/// Measures `mesh` against `surface`.
/// \throw InvalidInput for an empty mesh.
SurfaceFidelity surface_fidelity(const HexMesh& mesh, const SurfaceIndex& surface);

/// Statistics of a set of distances (mm).
DistanceStats distance_stats(std::vector<double> d);

} // namespace hexmap
