#pragma once
/// \file tolerances.h
/// \brief Every tolerance hexmap uses, relative to the model size (bounding-box diagonal) unless
/// its name says otherwise. Kept in one place so no absolute epsilon hides in an algorithm.

namespace hexmap::tolerance {

/// Triangles whose area is below this fraction of diagonal^2 count as degenerate.
inline constexpr double degenerate_triangle_area = 1e-14;
/// Points closer than this fraction of the diagonal count as coincident.
inline constexpr double coincident_points = 1e-9;
/// An ICP residual (RMS, both ways) below this fraction of the diagonal counts as an exact fit.
inline constexpr double icp_negligible_residual = 1e-9;
/// A block is "inverted" when a corner's scaled Jacobian is at or below this value.
inline constexpr double inverted_scaled_jacobian = 0.0;
/// Offset beyond the surface, as a fraction of the diagonal, that enclosed faces are pushed to.
inline constexpr double enclose_margin = 0.01;
/// A shape mode whose standard deviation per point (RMS over the points) is below this fraction
/// of the mean shape's RMS size carries no direction (numerical noise of aligned equal shapes).
inline constexpr double negligible_shape_mode = 1e-9;
/// Element moduli that differ by less than this fraction of the largest are one material (a
/// uniform CT integrates to moduli that differ in their last digits only).
inline constexpr double negligible_modulus_spread = 1e-6;

} // namespace hexmap::tolerance
