#pragma once
/// \file mirror.h
/// \brief Mirroring, for mapping a template of one side (a right femur) onto the other side.

#include "hexmap/core/blocks.h"
#include "hexmap/core/surface.h"

namespace hexmap {

/// The reflection x_axis -> -x_axis (axis 0, 1 or 2) through the origin. Its own inverse.
AffineTransform mirror_transform(int axis);

/// Mirrors hexes in place: points reflected, and each hex's vertices reordered (local r axis
/// reversed) so that it stays positively oriented. Node and element ids are unchanged, and so
/// are the node counts per local axis.
void mirror_hexes(std::vector<Vec3>& points, std::vector<Hex>& hexes, int axis);

} // namespace hexmap
