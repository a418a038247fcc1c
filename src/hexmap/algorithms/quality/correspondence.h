#pragma once
/// \file correspondence.h
/// \brief How well node i of two meshes of one template lands on the same anatomical point.
///
/// Measured on two surfaces whose correspondence is known because they have the same triangles
/// (vertex v of one matches vertex v of the other: the instances of a statistical shape model,
/// or a surface and a smooth deformation of it). Each boundary node of mesh A is located on its
/// closest triangle of surface A (barycentric coordinates); the same triangle and coordinates on
/// surface B give the point where node i of mesh B should be. The error of node i is the
/// distance, mm, between that point and node i of mesh B.

#include <vector>

#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"

namespace hexmap {

/// Per-node correspondence errors between two meshes and their statistics.
struct CorrespondenceResult {
    std::vector<int> nodes;      ///< the nodes measured: boundary nodes of mesh A, ascending
    std::vector<double> error;   ///< mm, one per node of the meshes; -1 where not measured
    /// mm, per node: node i of mesh B minus where it should be (zero where not measured)
    std::vector<Vec3> offset;
    DistanceStats stats;         ///< of the measured errors, mm
    /// mm, farthest boundary node of mesh A from surface A (large: the mesh is not of that surface)
    double max_locate_distance = 0;
    double max_locate_distance_b = 0; ///< mm, the same of mesh B's boundary nodes from surface B
};

/// Measures the correspondence of `mesh_b` to `mesh_a` (see the file comment).
/// \throw InvalidInput when the meshes differ in node count or connectivity, or the surfaces
/// differ in vertex count or triangles (then their correspondence is unknown).
CorrespondenceResult measure_correspondence(const HexMesh& mesh_a, const TriangleSurface& surface_a,
                                            const HexMesh& mesh_b, const TriangleSurface& surface_b);

/// Where the baseline of correspondence puts the boundary nodes of `mesh_a` on `surface_b`:
/// `surface_a` registered onto `surface_b` (ICP with `registration`, rigid, similarity or
/// affine), the nodes moved by that transform and then to their closest points of `surface_b`.
/// Returns a copy of `mesh_a` with those nodes moved (interior nodes by the transform only), for
/// measure_correspondence against mesh A.
HexMesh closest_point_baseline(const HexMesh& mesh_a, const TriangleSurface& surface_a,
                               const TriangleSurface& surface_b, const RegistrationOptions& registration = {},
                               const ProgressCallback& progress = {});

/// The boundary nodes of a hex mesh (nodes of faces used by one element), ascending.
/// \throw InvalidInput for a non-manifold mesh (see hex_topology).
std::vector<int> boundary_nodes(const HexMesh& mesh);

} // namespace hexmap
