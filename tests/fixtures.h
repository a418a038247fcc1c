#pragma once
// Small geometric fixtures built in code: an ellipsoid standing in for a bone, box-shaped block
// structures.
#include <cmath>
#include <numbers>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/spatial.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/surface.h"

namespace hexmap::test {

/// A closed, outward-oriented triangulated ellipsoid with semi-axes (a, b, c), centred at `c0`.
inline TriangleSurface make_ellipsoid(double a, double b, double c, int rings = 24, int segments = 48,
                                      const Vec3& c0 = Vec3::Zero())
{
    TriangleSurface s;
    s.points.push_back(c0 + Vec3(0, 0, c));
    for (int i = 1; i < rings; ++i) {
        const double th = std::numbers::pi * i / rings;
        for (int j = 0; j < segments; ++j) {
            const double ph = 2 * std::numbers::pi * j / segments;
            s.points.push_back(c0 + Vec3(a * std::sin(th) * std::cos(ph), b * std::sin(th) * std::sin(ph), c * std::cos(th)));
        }
    }
    s.points.push_back(c0 + Vec3(0, 0, -c));
    const int south = static_cast<int>(s.points.size()) - 1;
    auto id = [&](int ring, int seg) { return 1 + (ring - 1) * segments + (seg % segments); };
    for (int j = 0; j < segments; ++j)
        s.triangles.push_back({0, id(1, j), id(1, j + 1)});
    for (int i = 1; i < rings - 1; ++i)
        for (int j = 0; j < segments; ++j) {
            s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    for (int j = 0; j < segments; ++j)
        s.triangles.push_back({south, id(rings - 1, j + 1), id(rings - 1, j)});
    return s;
}

/// A closed, outward-oriented triangulated torus around the z axis: tube radius `r` at
/// distance `R` from the axis.
inline TriangleSurface make_torus(double R, double r, int rings = 48, int segments = 24)
{
    TriangleSurface s;
    for (int i = 0; i < rings; ++i) {
        const double u = 2 * std::numbers::pi * i / rings;
        for (int j = 0; j < segments; ++j) {
            const double v = 2 * std::numbers::pi * j / segments;
            s.points.push_back(Vec3((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v)));
        }
    }
    auto id = [&](int i, int j) { return (i % rings) * segments + (j % segments); };
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return s;
}

/// A grid of nx * ny * nz box blocks filling [lo, hi], vertices shared, VTK order, seeds `seed`.
inline BlockStructure make_box_blocks(int nx, int ny, int nz, const Vec3& lo, const Vec3& hi, Seed seed = {3, 3, 3})
{
    BlockStructure b;
    auto vid = [&](int i, int j, int k) { return i + (nx + 1) * (j + (ny + 1) * k); };
    for (int k = 0; k <= nz; ++k)
        for (int j = 0; j <= ny; ++j)
            for (int i = 0; i <= nx; ++i)
                b.points.push_back(lo + Vec3(double(i) / nx, double(j) / ny, double(k) / nz).cwiseProduct(hi - lo));
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                b.blocks.push_back({vid(i, j, k), vid(i + 1, j, k), vid(i + 1, j + 1, k), vid(i, j + 1, k),
                                    vid(i, j, k + 1), vid(i + 1, j, k + 1), vid(i + 1, j + 1, k + 1),
                                    vid(i, j + 1, k + 1)});
                b.seeds.push_back(seed);
            }
    return b;
}

/// A 3x3x3 box structure inside the ellipsoid (6, 5, 4) with its exterior vertices moved onto
/// it: blocks already fitted to a smooth bone.
inline BlockStructure blocks_on_ellipsoid(const SurfaceIndex& ellipsoid)
{
    BlockStructure b = make_box_blocks(3, 3, 3, Vec3(-4, -3.5, -3), Vec3(4, 3.5, 3), {4, 4, 4});
    const HexTopology t = hex_topology(b.blocks, static_cast<int>(b.points.size()));
    for (int v : t.exterior_vertices)
        b.points[v] = ellipsoid.closest_point(b.points[v]).point;
    return b;
}

/// The surface of the box [lo, hi], two triangles per side, outward.
inline TriangleSurface box_surface(const Vec3& lo, const Vec3& hi)
{
    TriangleSurface box;
    const BlockStructure b = make_box_blocks(1, 1, 1, lo, hi);
    const HexTopology t = hex_topology(b.blocks, 8);
    box.points = b.points;
    for (const BlockFace& f : t.exterior_faces) {
        box.triangles.push_back({f.v[0], f.v[1], f.v[2]});
        box.triangles.push_back({f.v[0], f.v[2], f.v[3]});
    }
    return box;
}

/// `a` and `b` as one surface (b's points after a's; nothing merged).
inline TriangleSurface joined(TriangleSurface a, const TriangleSurface& b)
{
    const int offset = static_cast<int>(a.points.size());
    a.points.insert(a.points.end(), b.points.begin(), b.points.end());
    for (Tri t : b.triangles) {
        for (int& v : t)
            v += offset;
        a.triangles.push_back(t);
    }
    return a;
}

/// Moves every interior node of `m` by up to `amplitude` / 2 mm per axis, a fixed pseudo-random
/// sequence from `seed`: a tangled mesh whose boundary stays where it was.
inline void scramble_interior(HexMesh& m, unsigned seed, double amplitude)
{
    const HexTopology t = hex_topology(m.elements, static_cast<int>(m.points.size()));
    unsigned state = seed;
    auto rnd = [&state] {
        state = state * 1103515245u + 12345u;
        return ((state >> 8) & 0xffff) / 65535.0 - 0.5;
    };
    for (size_t i = 0; i < m.points.size(); ++i)
        if (!t.is_exterior[i])
            m.points[i] += amplitude * Vec3(rnd(), rnd(), rnd());
}

} // namespace hexmap::test
