#include "hexmap/algorithms/registration/mirror.h"

#include "hexmap/core/errors.h"

namespace hexmap {

AffineTransform mirror_transform(int axis)
{
    if (axis < 0 || axis > 2)
        throw InvalidInput("mirror axis must be x, y or z");
    AffineTransform t;
    t.linear(axis, axis) = -1;
    return t;
}

void mirror_hexes(std::vector<Vec3>& points, std::vector<Hex>& hexes, int axis)
{
    const AffineTransform m = mirror_transform(axis);
    for (Vec3& p : points)
        p = m.apply(p);
    for (Hex& h : hexes)
        h = Hex{h[1], h[0], h[3], h[2], h[5], h[4], h[7], h[6]};
}

} // namespace hexmap
