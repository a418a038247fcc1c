#include <algorithm>
#include <utility>

#include <gtest/gtest.h>

#include "fixtures.h"
#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/improvement/hex_optimization.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/improvement/untangle.h"
#include "hexmap/core/errors.h"

namespace hexmap {
namespace {

HexMesh box_mesh(int n, double size)
{
    const BlockStructure b = test::make_box_blocks(1, 1, 1, Vec3(0, 0, 0), Vec3(size, size, size), {n + 1, n + 1, n + 1});
    return mesh_blocks(b, nullptr, {Projection::none}).mesh;
}

int inverted_count(const std::vector<Vec3>& p, const std::vector<Hex>& hexes)
{
    return static_cast<int>(std::count_if(hexes.begin(), hexes.end(), [&](const Hex& h) {
        return hex_scaled_jacobian(hex::corners_of(p, h)) <= 0;
    }));
}

HexMesh scrambled(int n, unsigned seed, double amplitude)
{
    HexMesh m = box_mesh(n, n);
    test::scramble_interior(m, seed, amplitude);
    return m;
}

/// The surface of the cube [0, n]^3, two triangles per side.
TriangleSurface cube_surface(double n) { return test::box_surface(Vec3(0, 0, 0), Vec3(n, n, n)); }

// The cause: a mesh whose interior is scrambled so far that the per-vertex optimiser locks
// with elements still inverted (each of its moves would invert a neighbour). Moving all the
// vertices at once untangles it.
TEST(UntangleTest, hex_scrambled_interior_that_locks_the_per_vertex_optimiser)
{
    for (unsigned seed : {1u, 3u}) {
        const HexMesh m = scrambled(6, seed, 4.0);
        const HexTopology t = hex_topology(m.elements, static_cast<int>(m.points.size()));
        std::vector<VertexRole> roles(m.points.size(), VertexRole::free);
        for (int v : t.exterior_vertices)
            roles[v] = VertexRole::fixed;
        std::vector<Vec3> a = m.points;
        const HexOptimizationResult o = optimize_hexes(a, m.elements, roles, nullptr);
        ASSERT_GT(o.inverted_after, 0) << seed; // 96 and 66: the optimiser alone is stuck

        std::vector<Vec3> b = m.points;
        const UntangleResult u = untangle_hexes(b, m.elements, roles, nullptr);
        EXPECT_GT(u.inverted_before, 150) << seed;
        EXPECT_EQ(u.inverted_after, 0) << seed;
        EXPECT_EQ(inverted_count(b, m.elements), 0) << seed;
        EXPECT_GT(u.min_sj_after, 0.3) << seed; // 0.63 and 0.54
        EXPECT_FALSE(u.kept_input);
        for (int v : t.exterior_vertices)
            EXPECT_EQ(b[v], m.points[v]) << "fixed vertex " << v << " moved";
    }
}

// Surface vertices slide: boundary nodes shuffled along the cube's faces and the interior
// scrambled; after untangling every element is valid and every boundary node is on the surface.
TEST(UntangleTest, hex_tangled_with_boundary_on_the_surface)
{
    HexMesh m = scrambled(6, 2, 3.2);
    const HexTopology t = hex_topology(m.elements, static_cast<int>(m.points.size()));
    const TriangleSurface cube = cube_surface(6);
    const SurfaceIndex idx(cube);
    std::vector<VertexRole> roles(m.points.size(), VertexRole::free);
    unsigned state = 99;
    auto rnd = [&state] {
        state = state * 1103515245u + 12345u;
        return ((state >> 8) & 0xffff) / 65535.0 - 0.5;
    };
    for (int v : t.exterior_vertices) {
        roles[v] = VertexRole::on_surface;
        // Along the face only: coordinates strictly inside (0, 6) move, those on 0 or 6 do not.
        Vec3& p = m.points[v];
        for (int a = 0; a < 3; ++a)
            if (p[a] > 0.5 && p[a] < 5.5)
                p[a] += 0.8 * rnd();
    }
    ASSERT_GT(inverted_count(m.points, m.elements), 100);
    const UntangleResult u = untangle_hexes(m.points, m.elements, roles, &idx);
    EXPECT_EQ(u.inverted_after, 0);
    EXPECT_GT(u.min_sj_after, 0.3);
    for (int v : t.exterior_vertices)
        EXPECT_LT(idx.closest_point(m.points[v]).distance, 1e-9) << v;
}

// A valid mesh has nothing to untangle: it comes back as it was.
TEST(UntangleTest, hex_valid_mesh_is_left_alone)
{
    const HexMesh m = box_mesh(3, 3.0);
    std::vector<Vec3> p = m.points;
    const UntangleResult u = untangle_hexes(p, m.elements, {}, nullptr);
    EXPECT_EQ(u.region_elements, 0);
    EXPECT_EQ(u.inverted_after, 0);
    EXPECT_EQ(p, m.points);
}

// A valid mesh whose interior is scrambled a little (min SJ about 0.2, nothing inverted):
// smoothing as a barrier (barrier_when_valid, the samples' energy to the 4th power) raises the
// minimum and inverts nothing; the fixed boundary stays where it was.
TEST(UntangleTest, hex_valid_but_poor_smoothed_as_a_barrier)
{
    HexMesh m;
    double before = 1;
    for (unsigned seed = 1; seed < 200; ++seed) {
        m = scrambled(4, seed, 0.9);
        before = 1;
        for (const Hex& h : m.elements)
            before = std::min(before, hex_scaled_jacobian(hex::corners_of(m.points, h)));
        if (before > 0.02 && before < 0.25)
            break;
    }
    ASSERT_GT(before, 0.02);
    ASSERT_LT(before, 0.25);
    std::vector<Vec3> p = m.points;
    UntangleOptions o;
    o.seed_below_sj = 0.5;
    o.own_shape_above_sj = 0.55;
    o.rings = 2;
    o.max_outer = 1;
    o.barrier_when_valid = true;
    o.power = 4;
    const HexTopology t = hex_topology(m.elements, static_cast<int>(m.points.size()));
    std::vector<VertexRole> roles(p.size(), VertexRole::free);
    for (int v : t.exterior_vertices)
        roles[v] = VertexRole::fixed;
    std::vector<Vec3> plain = m.points;
    UntangleOptions po = o;
    po.barrier_when_valid = false;
    po.power = 1;
    const UntangleResult up = untangle_hexes(plain, m.elements, roles, nullptr, po);
    const UntangleResult u = untangle_hexes(p, m.elements, roles, nullptr, o);
    // The worst samples weigh most: the minimum ends higher than with the plain energy (0.685
    // against 0.653 when measured).
    EXPECT_GT(u.min_sj_after, up.min_sj_after);
    EXPECT_FALSE(u.kept_input);
    EXPECT_EQ(u.inverted_after, 0);
    EXPECT_EQ(inverted_count(p, m.elements), 0);
    EXPECT_GT(u.min_sj_after, before + 0.1) << before << " -> " << u.min_sj_after;
    for (int v : t.exterior_vertices)
        EXPECT_EQ(p[v], m.points[v]);
}

// Bad options and inputs are refused with a message, not a crash.
TEST(UntangleTest, BadInputIsRefused)
{
    const HexMesh m = box_mesh(2, 2.0);
    std::vector<Vec3> p = m.points;
    const std::vector<std::pair<const char*, void (*)(UntangleOptions&)>> bad_options = {
        {"rings 0", [](UntangleOptions& o) { o.rings = 0; }},
        {"theta 1.5", [](UntangleOptions& o) { o.theta = 1.5; }},
        {"power 0.5", [](UntangleOptions& o) { o.power = 0.5; }},
        {"seed_above_edge_ratio 0.5", [](UntangleOptions& o) { o.seed_above_edge_ratio = 0.5; }},
        {"own_shape_max_edge_ratio 0", [](UntangleOptions& o) { o.own_shape_max_edge_ratio = 0; }},
    };
    for (const auto& [name, set] : bad_options) {
        UntangleOptions o;
        set(o);
        EXPECT_THROW(untangle_hexes(p, m.elements, {}, nullptr, o), InvalidInput) << name;
    }
    std::vector<VertexRole> roles(p.size(), VertexRole::on_surface);
    EXPECT_THROW(untangle_hexes(p, m.elements, roles, nullptr), InvalidInput);
    roles.pop_back();
    EXPECT_THROW(untangle_hexes(p, m.elements, roles, nullptr), InvalidInput);
    std::vector<Hex> bad = m.elements;
    bad[0][3] = 1000;
    EXPECT_THROW(untangle_hexes(p, bad, {}, nullptr), InvalidInput);
}

} // namespace
} // namespace hexmap
