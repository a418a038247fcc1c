#pragma once
/// \file surface_check.h
/// \brief Checking and repairing a target surface before it is used.

#include <string>
#include <vector>

#include "hexmap/core/surface.h"

namespace hexmap {

/// Options of prepare_surface.
struct SurfaceCheckOptions {
    bool remove_degenerate = true; ///< drop triangles with a repeated vertex or ~zero area
    bool fix_orientation = true;   ///< make neighbouring triangles agree and normals point outward
};

/// What prepare_surface found and did.
struct SurfaceCheckResult {
    int triangles_in = 0;
    int degenerate_removed = 0;     ///< triangles dropped (repeated vertex or area ~ 0)
    int unreferenced_points = 0;    ///< points no triangle uses (kept, harmless)
    int boundary_edges = 0;         ///< edges used by one triangle: holes
    int non_manifold_edges = 0;     ///< edges used by more than two triangles
    int components = 0;             ///< edge-connected components
    int triangles_flipped = 0;      ///< triangles reversed to agree with their neighbours / point outward
    /// V - E + F over the points that triangles use, after repair.
    int euler_characteristic = 0;
    /// Handles of the surface, summed over its components (a femur 0, a lumbar vertebra 1 for
    /// its vertebral foramen, a cervical one 3 with both transverse foramina): (2 components -
    /// euler_characteristic) / 2 for a closed surface whose edges are all manifold; -1 when the
    /// surface is open or has a non-manifold edge, where it is not defined.
    int genus = -1;
    bool orientation_consistent = true; ///< false when a Moebius-like patch made agreement impossible
    double signed_volume = 0;       ///< mm^3 after repair (positive: outward normals)
    double diagonal = 0;            ///< bounding-box diagonal, mm
    std::vector<std::string> warnings; ///< human-readable remarks (holes, flips...)
};

/// Checks `surface` and repairs what can be repaired, in place: degenerate triangles removed,
/// orientation made consistent per component, and each closed-enough component turned so its
/// normals point outward. `name` (a file name) starts every warning.
/// \throw InvalidInput if the surface is empty, has a non-finite coordinate or an index out of
/// range, or has no triangle left after the degenerate ones are removed.
SurfaceCheckResult prepare_surface(TriangleSurface& surface, const std::string& name,
                                   const SurfaceCheckOptions& options = {});

} // namespace hexmap
