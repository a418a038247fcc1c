#pragma once
/// \file quality.h
/// \brief Hexahedron quality metrics with Verdict's definitions (Knupp, "The Verdict Geometric
/// Quality Library", SAND2007-1751; Knupp 2000/2003) and a mesh quality summary with
/// IA-FEMesh's "distorted element" rule (Grosland et al., "IA-FEMesh: an open-source,
/// interactive, multiblock approach to anatomic finite element model development", 2009).
///
/// All metrics are pure functions of the 8 corners of one hex in VTK's order (hex.h).
/// Coordinates are in mm. The corner Jacobian of corner k is the determinant of the three edge
/// vectors leaving k towards hex::corner_neighbors[k] (Verdict's order; positive for a
/// right-handed hex). The centre Jacobian uses the principal axes
/// X1 = (P1-P0)+(P2-P3)+(P5-P4)+(P6-P7), X2 = (P3-P0)+(P2-P1)+(P7-P4)+(P6-P5),
/// X3 = (P4-P0)+(P5-P1)+(P6-P2)+(P7-P3).
///
/// Degenerate input never reads as good. Verdict and vtkMeshQuality return 1e30 for a collapsed
/// edge; here every metric maps degenerate input to a documented bad value instead:
/// - an edge is *collapsed* when it is shorter than `collapsed_edge_tolerance` times the longest
///   edge of the hex (a hex collapsed to a point has all edges collapsed);
/// - a hex with a non-finite (NaN or infinite) coordinate is *non-finite*.

#include <array>
#include <cstddef>
#include <limits>
#include <vector>

#include "hexmap/core/blocks.h"
#include "hexmap/core/hex.h"
#include "hexmap/core/types.h"

namespace hexmap
{

/// An edge shorter than this fraction of the longest edge of its hex counts as collapsed.
inline constexpr double collapsed_edge_tolerance = 1e-12;

/// The window outside which IA-FEMesh counts an element as distorted.
struct DistortionLimits {
    double min_angle_deg = 45.0;  ///< smallest acceptable corner edge-pair angle, degrees
    double max_angle_deg = 135.0; ///< largest acceptable corner edge-pair angle, degrees
    double max_skew = 0.5;        ///< largest acceptable hex_skew (dimensionless)
};

/// \brief Verdict's hex scaled Jacobian: the minimum over the 8 corners and the centre of
/// det[a, b, c] / (|a| |b| |c|), with a, b, c the corner's edge vectors (or the principal axes).
/// \param c corners in mm, VTK order.
/// \return dimensionless, in [-1, 1]; 1 for any box, -1 for a mirrored box. A corner with a
/// collapsed edge (or a centre with a vanishing principal axis) contributes 0, so a collapsed
/// hex scores <= 0 (Verdict returns 1e30). A non-finite hex scores -1.
[[nodiscard]] double hex_scaled_jacobian(const hex::Corners& c);

/// \brief The 8 corner Jacobians: det[P_a - P_k, P_b - P_k, P_c - P_k] with (a, b, c) =
/// hex::corner_neighbors[k] (Verdict's corner Jacobians, the Jacobian of the map from [0,1]^3).
/// \param c corners in mm, VTK order.
/// \return mm^3 per corner, in corner order; equal to the volume for a box. NaN propagates.
[[nodiscard]] std::array<double, 8> hex_corner_jacobians(const hex::Corners& c);

/// \brief Verdict's hex Jacobian (vtkMeshQuality::HexJacobian): the minimum of the 8 corner
/// Jacobians and det[X1, X2, X3] / 64, all the Jacobian of the trilinear map from [0,1]^3.
/// \param c corners in mm, VTK order.
/// \return mm^3; equal to the volume for a box; -infinity for a non-finite hex.
[[nodiscard]] double hex_jacobian(const hex::Corners& c);

/// \brief Signed volume: the integral of det J over [0,1]^3 by 2x2x2 Gauss quadrature, exact for
/// a trilinear hex. Positive for a right-handed hex. (vtkMeshQuality in VTK 9.1 returns
/// det[X1, X2, X3] / 64, the centre Jacobian, which is exact only for parallelepipeds.)
/// \param c corners in mm, VTK order.
/// \return mm^3; NaN for a non-finite hex.
[[nodiscard]] double hex_volume(const hex::Corners& c);

/// \brief Verdict's hex skew: the largest |cos| of the angles between the principal axes X1, X2,
/// X3 (vtkMeshQuality::HexSkew).
/// \param c corners in mm, VTK order.
/// \return dimensionless, in [0, 1]; 0 for a box. 1 (the worst) when a principal axis vanishes
/// (Verdict returns 1e30) or the hex is non-finite.
[[nodiscard]] double hex_skew(const hex::Corners& c);

/// \brief Verdict's hex edge ratio: longest over shortest of the 12 edges. (VTK 9.1's
/// vtkMeshQuality::HexEdgeRatio takes the longest of edges 0-5 only, so it can be smaller.)
/// \param c corners in mm, VTK order.
/// \return dimensionless, >= 1; +infinity with a collapsed edge or a non-finite hex.
[[nodiscard]] double hex_edge_ratio(const hex::Corners& c);

/// \brief hex_edge_ratio from the hex's 12 edge lengths (mm, in hex::edges order), for callers
/// that have measured them already.
[[nodiscard]] double hex_edge_ratio_of_lengths(const std::array<double, 12>& lengths);

/// \brief Smallest of the 24 corner edge-pair angles (3 pairs of edges at each of 8 corners).
/// \param c corners in mm, VTK order.
/// \return degrees, in [0, 180]; 90 for a box; 0 with a collapsed edge or a non-finite hex.
[[nodiscard]] double hex_min_angle(const hex::Corners& c);

/// \brief Largest of the 24 corner edge-pair angles.
/// \param c corners in mm, VTK order.
/// \return degrees, in [0, 180]; 90 for a box; 180 with a collapsed edge or a non-finite hex.
[[nodiscard]] double hex_max_angle(const hex::Corners& c);

/// \brief IA-FEMesh's distorted-element rule: distorted when the volume or the Jacobian
/// (hex_jacobian) is not positive, hex_skew > limits.max_skew, an edge is collapsed, or any of the
/// 24 corner edge-pair angles lies outside [limits.min_angle_deg, limits.max_angle_deg].
/// \param c corners in mm, VTK order. A non-finite hex is distorted.
[[nodiscard]] bool hex_is_distorted(const hex::Corners& c, const DistortionLimits& limits = {});

/// All metrics of one hex, computed together (same values as the single functions).
struct HexQuality {
    double scaled_jacobian = -1;                                 ///< dimensionless, [-1, 1]
    double jacobian = 0;                                         ///< mm^3
    double volume = 0;                                           ///< mm^3, signed
    double skew = 1;                                             ///< dimensionless, [0, 1]
    double edge_ratio = std::numeric_limits<double>::infinity(); ///< dimensionless, >= 1
    double min_angle = 0;                                        ///< degrees
    double max_angle = 180;                                      ///< degrees
    double min_edge = 0; ///< mm, the shortest of the 12 edges; NaN for a non-finite hex
    bool collapsed_edge = false;                                 ///< some edge is collapsed
    bool finite = true;                                          ///< every coordinate is finite
    bool angle_out_of_bounds = false; ///< some corner angle is outside the limits' window
    bool distorted = false;           ///< IA-FEMesh's rule (hex_is_distorted)
};

/// \brief Every metric of one hex. \param c corners in mm, VTK order.
/// \param limits the window for `angle_out_of_bounds` and `distorted`.
[[nodiscard]] HexQuality hex_quality(const hex::Corners& c, const DistortionLimits& limits = {});

/// Options of summarize_quality.
struct QualityOptions {
    int histogram_bins = 20;                   ///< equal bins of the scaled Jacobian over [-1, 1], >= 1
    int worst_count = 10;                      ///< how many lowest-SJ elements to list, >= 0
    DistortionLimits limits{};                 ///< IA-FEMesh's window for angles and skew
    /// An element with an edge shorter than this fraction of the mesh's median edge length has a
    /// near-collapsed edge (dimensionless, >= 0): 0.016 mm in a mesh of 4 mm elements is 0.004.
    /// Such an element may keep a fine scaled Jacobian and still be useless for analysis.
    double near_collapsed_edge_fraction = 0.05;
    std::size_t parallel_min_elements = 20000; ///< meshes this large are evaluated with TBB
};

/// A number of elements and its fraction of all elements.
struct ElementCount {
    std::size_t count = 0;
    double fraction = 0; ///< count / elements; 0 for an empty mesh
};

/// One of the lowest-quality elements.
struct WorstElement {
    int element = -1;             ///< index into HexMesh::elements
    int block = -1;               ///< HexMesh::block_of, or -1 when unknown
    double scaled_jacobian = 0;   ///< dimensionless
    Vec3 centroid = Vec3::Zero(); ///< mean of the 8 corners, mm
};

/// Quality of a hex mesh. For an empty mesh the statistics are NaN, the counts and total_volume 0.
struct QualitySummary {
    std::size_t elements = 0;
    std::vector<double> scaled_jacobian; ///< #E hex_scaled_jacobian per element
    double min_scaled_jacobian = 0;
    double mean_scaled_jacobian = 0;
    double max_scaled_jacobian = 0;
    /// Percentiles 1, 5 and 50 of the scaled Jacobian, linear between order statistics.
    double p1_scaled_jacobian = 0, p5_scaled_jacobian = 0, p50_scaled_jacobian = 0;
    ElementCount sj_nonpositive;      ///< SJ <= 0
    ElementCount sj_below_0_2;        ///< SJ < 0.2
    ElementCount sj_below_0_5;        ///< SJ < 0.5 (outside Verdict's acceptable range)
    ElementCount angle_out_of_bounds; ///< a corner angle outside the options' window
    ElementCount distorted;           ///< IA-FEMesh's rule (hex_is_distorted)
    ElementCount collapsed;           ///< a collapsed edge
    ElementCount non_finite;          ///< a non-finite coordinate (left out of the statistics below)
    double total_volume = 0;          ///< mm^3, sum of signed hex_volume
    double min_volume = 0;            ///< mm^3
    double max_volume = 0;            ///< mm^3
    double min_jacobian = 0;          ///< mm^3, hex_jacobian
    double max_edge_ratio = 0;        ///< dimensionless (+infinity with a collapsed edge)
    double max_skew = 0;              ///< dimensionless
    /// mm, the shortest edge of the mesh (non-finite elements left out); NaN when there is none.
    double min_edge_mm = 0;
    int min_edge_element = -1; ///< the element with that edge (the lowest index on ties); -1 when none
    /// mm, the median length of the mesh's edges, each edge shared by elements counted once
    /// (edges of non-finite elements left out; the mean of the two middle ones for an even count).
    double median_edge_mm = 0;
    /// The options' near_collapsed_edge_fraction with which near_collapsed_elements was counted.
    double near_collapsed_edge_fraction = 0;
    /// Finite elements with an edge shorter than near_collapsed_edge_fraction × median_edge_mm
    /// ("near-collapsed edges"; collapsed edges among them).
    ElementCount near_collapsed_elements;
    /// Counts of SJ in histogram_bins equal bins over [-1, 1]; bin i covers
    /// [-1 + i w, -1 + (i + 1) w) with w = 2 / bins, the last bin includes 1.
    std::vector<std::size_t> sj_histogram;
    /// The worst_count elements of lowest SJ, ascending (ties by element index).
    std::vector<WorstElement> worst;
};

/// \brief Evaluates every element of `mesh` (in parallel with TBB when it has at least
/// options.parallel_min_elements elements; the result does not depend on it).
/// \param mesh nodes in mm, hexes in VTK order; block_of empty or one entry per element.
/// \throw InvalidInput for an element index out of range, a block_of of the wrong size, or
/// histogram_bins < 1, worst_count < 0 or a near_collapsed_edge_fraction that is negative or NaN.
[[nodiscard]] QualitySummary summarize_quality(const HexMesh& mesh, const QualityOptions& options = {});

} // namespace hexmap
