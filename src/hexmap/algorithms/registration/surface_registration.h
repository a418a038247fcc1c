#pragma once
/// \file surface_registration.h
/// \brief Non-rigid registration of a template surface onto a target surface by an embedded
/// deformation graph (Sumner, Schmid and Pauly 2007): nodes spread evenly over the template
/// surface each carry an affine map, any point of space moves by the blend of its nearest
/// nodes' maps, and neighbouring nodes are kept consistent with a stiffness that decreases
/// from nearly one global affine map to a local fit (as in non-rigid ICP, Amberg, Romdhani and
/// Vetter 2007). Each iteration solves a sparse linear least-squares problem: template samples
/// onto their closest target points, target samples onto their nearest deformed template
/// samples (so protrusions of the target pull the template in), and the stiffness terms; pairs
/// whose normals disagree (the two sides of a thin wall) or that lie far apart are left out.
/// The terms weigh the three coordinates alike, so one factorisation serves all three.
///
/// The samples are spread evenly by area on both surfaces, so the result does not depend on
/// how a surface happens to be triangulated. The field is fitted to samples on the surface:
/// it is good on and near it, not deep inside the bone (where a node's affine map is set by
/// the stiffness alone).

#include <vector>

#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"
#include "hexmap/core/types.h"

namespace hexmap {

/// Options of register_surface_nonrigid. Spacings follow from counts and the surfaces' areas,
/// so the defaults suit bones of any size and shape (a long femur as well as a phalanx).
struct SurfaceRegistrationOptions {
    int graph_nodes = 600;        ///< about this many graph nodes over the template, >= 4
    int max_samples = 2500;       ///< about this many samples per surface (evenly by area), >= 100
    /// Stiffness of the graph at each stage, relative (dimensionless, > 0; decreasing, from
    /// nearly one affine map to a local fit).
    std::vector<double> stiffness{100.0, 20.0, 4.0, 1.0};
    int iterations = 3;           ///< per stage (closest points found afresh each time), >= 1
    double backward = 1.0;        ///< weight of the target-to-template term relative to the other way, >= 0
    int node_neighbours = 6;      ///< nodes blended at a point (and graph neighbours), [2, 8]
};

/// A deformation by an embedded graph: nodes with an affine map each.
struct DeformationGraph {
    std::vector<Vec3> nodes;   ///< mm, node positions before deformation
    std::vector<Mat3> linear;  ///< per node
    std::vector<Vec3> shift;   ///< mm, per node
    int neighbours = 6;        ///< nodes blended at a point

    /// Where `p` (mm) goes: the blend, by distance, of its nearest nodes' maps.
    [[nodiscard]] Vec3 apply(const Vec3& p, const PointIndex& node_index) const;
    /// Moves `points` (in place, mm).
    void apply(std::vector<Vec3>& points) const;
};

/// Outcome of register_surface_nonrigid.
struct SurfaceRegistrationResult {
    DeformationGraph field;
    double rms_before = 0;      ///< mm, template samples to the target, at the start
    double rms_after = 0;       ///< mm, deformed template samples to the target
    double backward_rms_after = 0; ///< mm, target samples to the deformed template samples
    int samples = 0;            ///< template samples used
    int target_samples = 0;
    int iterations = 0;
    /// Template samples paired with the target in the last iteration, fraction (small: the
    /// surfaces face different ways, or are far apart; the field then means little).
    double accepted_fraction = 0;
    bool solve_failed = false;  ///< a solve failed; the field is the one before it
};

/// Deforms `source` (the template surface, already registered affinely onto `target`, mm)
/// onto `target`.
/// \throw InvalidInput for options out of range or a surface with no area.
SurfaceRegistrationResult register_surface_nonrigid(const TriangleSurface& source, const SurfaceIndex& target,
                                                    const SurfaceRegistrationOptions& options = {},
                                                    const ProgressCallback& progress = {});

/// Points spread evenly by area over `s`, about `spacing` mm apart (a dense barycentric grid
/// on every triangle, thinned to the point nearest the centre of each cell of a grid of that
/// spacing), with the unit normals of their triangles. Deterministic.
void sample_surface_evenly(const TriangleSurface& s, double spacing, std::vector<Vec3>& points,
                           std::vector<Vec3>& normals);

} // namespace hexmap
