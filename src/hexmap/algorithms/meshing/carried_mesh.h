#pragma once
/// \file carried_mesh.h
/// \brief A mesh that carries anatomy: the template is meshed once on its own bone, and the
/// mesh is moved onto the subject by the registration and the dense deformation field of the
/// non-rigid surface registration (surface_registration.h), so that node i goes where the
/// template point under it went. Projection onto the
/// subject's surface then only removes the residual the morph left, and the interior follows
/// that residual harmonically.
///
/// Meshing the mapped blocks instead puts each boundary node where its block face, spanned by
/// the few block vertices, meets the surface: between block vertices a node slides with the
/// shape of the bone, differently on every subject. Here it moves with the field.

#include <vector>

#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/registration/surface_registration.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"

namespace hexmap {

/// Options of carry_template_mesh.
struct CarryOptions {
    MeshingOptions meshing;    ///< for meshing the template on its own surface
    int harmonic_sweeps = 400; ///< at most, for the interior following the residual
};

/// Outcome of carry_template_mesh.
struct CarriedMesh {
    MeshingResult mesh;            ///< on the subject; numbering as mesh_blocks of the template
    /// mm, boundary nodes where the field put them (before projection), the others as registered
    std::vector<Vec3> carried;
    DistanceStats residual;        ///< mm, of the boundary nodes' projection onto the subject
    int far_side_hits = 0;         ///< boundary nodes projected along their normal (closest point on the far side of a thin wall)
};

/// Meshes `template_blocks` (seeded, already fitted to `template_surface` or within reach of
/// it) on `template_surface`, moves every node by `registration`, the boundary nodes then by
/// `field` (whose samples are on the surface, so it is good on and near it) and onto `target`
/// (closest point, or along the boundary normal when the closest point faces the other way:
/// the far side of a wall thinner than the residual); the other nodes follow the boundary's
/// whole displacement since registration as its harmonic spread (finite-element Laplacian).
/// \throw InvalidInput as mesh_blocks, or for harmonic_sweeps < 1.
CarriedMesh carry_template_mesh(const BlockStructure& template_blocks, const SurfaceIndex& template_surface,
                                const AffineTransform& registration, const DeformationGraph& field,
                                const SurfaceIndex& target,
                                const CarryOptions& options = {}, const ProgressCallback& progress = {});

} // namespace hexmap
