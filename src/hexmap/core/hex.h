#pragma once
/// \file hex.h
/// \brief The one hexahedron vertex order used everywhere in hexmap: VTK's (VTK_HEXAHEDRON = 12).
///
/// \verbatim
///            t
///            |
///            7-----------6
///           /|          /|
///          / |         / |
///         4-----------5  |
///         |  |        |  |        local axes:  r along 0->1
///         |  3--------|--2 --- s               s along 0->3
///         | /         | /                      t along 0->4
///         |/          |/
///         0-----------1
///        /
///       r
/// \endverbatim
///
/// Parametric corner coordinates (r, s, t) in [0,1]^3: 0 (0,0,0), 1 (1,0,0), 2 (1,1,0), 3 (0,1,0),
/// 4 (0,0,1), 5 (1,0,1), 6 (1,1,1), 7 (0,1,1). A positively oriented hex has r x s . t > 0.
///
/// IA-FEMesh's `Mesh_Seed` (node counts) is stored as (along s, along t, along r):
/// component 0 counts along edges 0-3, 1-2, 4-7, 5-6; component 1 along 0-4, 1-5, 2-6, 3-7;
/// component 2 along 0-1, 2-3, 4-5, 6-7.

#include <array>

#include "hexmap/core/types.h"

namespace hexmap::hex {

/// Parametric (r, s, t) of each corner.
inline constexpr std::array<std::array<int, 3>, 8> corner_rst{{
    {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1},
}};

/// The 12 edges as corner pairs, in VTK's order.
inline constexpr std::array<std::array<int, 2>, 12> edges{{
    {0, 1}, {1, 2}, {3, 2}, {0, 3}, {4, 5}, {5, 6}, {7, 6}, {4, 7}, {0, 4}, {1, 5}, {3, 7}, {2, 6},
}};

/// Local axis (0 = r, 1 = s, 2 = t) along which each of the 12 edges runs.
inline constexpr std::array<int, 12> edge_axis{0, 1, 0, 1, 0, 1, 0, 1, 2, 2, 2, 2};

/// The 6 faces as corner quadruples, counter-clockwise seen from outside (VTK's order):
/// r = 0, r = 1, s = 0, s = 1, t = 0, t = 1.
inline constexpr std::array<std::array<int, 4>, 6> faces{{
    {0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4}, {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7},
}};

/// For each corner k, the three neighbouring corners (a, b, c) such that
/// det[P_a - P_k, P_b - P_k, P_c - P_k] > 0 for a positively oriented hex (Verdict's order).
inline constexpr std::array<std::array<int, 3>, 8> corner_neighbors{{
    {1, 3, 4}, {2, 0, 5}, {3, 1, 6}, {0, 2, 7}, {7, 5, 0}, {4, 6, 1}, {5, 7, 2}, {6, 4, 3},
}};

/// Index into a Seed (IA-FEMesh `Mesh_Seed`) of the node count along local axis r, s or t.
inline constexpr std::array<int, 3> seed_component_of_axis{2, 0, 1};

/// Node count along local axis `axis` (0 = r, 1 = s, 2 = t) of a block with seed `seed`.
inline int nodes_along(const Seed& seed, int axis) { return seed[seed_component_of_axis[axis]]; }

/// Corner positions of a hex.
using Corners = std::array<Vec3, 8>;

/// Gathers the corner positions of `h` from `points`.
inline Corners corners_of(const std::vector<Vec3>& points, const Hex& h)
{
    Corners c;
    for (int k = 0; k < 8; ++k)
        c[k] = points[h[k]];
    return c;
}

/// Trilinear interpolation of the corners at parametric (r, s, t) in [0,1]^3.
inline Vec3 trilinear(const Corners& c, double r, double s, double t)
{
    const double ro = 1 - r, so = 1 - s, to = 1 - t;
    return to * (so * (ro * c[0] + r * c[1]) + s * (r * c[2] + ro * c[3])) +
           t * (so * (ro * c[4] + r * c[5]) + s * (r * c[6] + ro * c[7]));
}

} // namespace hexmap::hex
