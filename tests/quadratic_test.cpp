// Mid-edge nodes of quadratic elements (algorithms/meshing/quadratic.h): one node per distinct
// edge, numbered as documented, on the midpoints; the 20-node Jacobian against analytic values;
// boundary mid-edge nodes of a sphere mesh on the sphere; projections that would invert an
// element refused.
#include "hexmap/algorithms/meshing/quadratic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fe_test_util.h"
#include "fixtures.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/core/errors.h"

namespace {

using hexmap::HexMesh;
using hexmap::Vec3;

/// The 20 nodes of a straight-sided hex: corners of `m`'s element e, then edge midpoints.
std::array<Vec3, 20> straight_nodes(const HexMesh& m, std::size_t e)
{
    std::array<Vec3, 20> x;
    for (std::size_t k = 0; k < 8; ++k)
        x[k] = m.points[static_cast<std::size_t>(m.elements[e][k])];
    for (std::size_t k = 0; k < 12; ++k)
        x[8 + k] = 0.5 * (x[static_cast<std::size_t>(hexmap::hex::edges[k][0])] +
                          x[static_cast<std::size_t>(hexmap::hex::edges[k][1])]);
    return x;
}

TEST(MidEdgeNodes, SharedEdgesGetOneNodeNumberedInElementOrder)
{
    // Two unit hexes side by side share a face: 12 + 12 - 4 = 20 distinct edges.
    const HexMesh m = hexmap::test::make_grid_mesh(2, 1, 1, Vec3::Zero(), Vec3(2, 1, 1));
    const hexmap::MidEdgeResult r = hexmap::make_mid_edge_nodes(m);
    ASSERT_EQ(r.nodes.points.size(), 20u);
    ASSERT_EQ(r.nodes.of_element.size(), 2u);
    for (std::size_t k = 0; k < 12; ++k) // the first element numbers its edges 0..11 in order
        EXPECT_EQ(r.nodes.of_element[0][k], static_cast<int>(k));
    std::set<int> second;
    for (std::size_t k = 0; k < 12; ++k) {
        const auto& h = m.elements[1];
        const int a = h[static_cast<std::size_t>(hexmap::hex::edges[k][0])];
        const int b = h[static_cast<std::size_t>(hexmap::hex::edges[k][1])];
        const int id = r.nodes.of_element[1][k];
        EXPECT_EQ(r.nodes.points[static_cast<std::size_t>(id)], 0.5 * (m.points[static_cast<std::size_t>(a)] +
                                                                        m.points[static_cast<std::size_t>(b)]))
            << "edge " << k;
        second.insert(id);
        // The shared face x = 1 holds edges 1, 5, 9, 11 of element 0 and 3, 7, 8, 10 of element 1.
        const bool shared = k == 3 || k == 7 || k == 8 || k == 10;
        EXPECT_EQ(id < 12, shared) << "edge " << k << " -> node " << id;
    }
    EXPECT_EQ(second.size(), 12u);
    EXPECT_EQ(r.nodes.of_element[1][3], r.nodes.of_element[0][1]);
    EXPECT_EQ(r.nodes.of_element[1][10], r.nodes.of_element[0][11]);
    // New edges of the second element take 12.. in its edge order: edge 0 is the first new one.
    EXPECT_EQ(r.nodes.of_element[1][0], 12);
    EXPECT_EQ(r.boundary_edges, 0); // no surface given
    EXPECT_EQ(r.projected, 0);

    HexMesh bad = m;
    bad.elements[1][6] = 99;
    EXPECT_THROW(hexmap::make_mid_edge_nodes(bad), hexmap::InvalidInput);
}

TEST(MidEdgeNodes, QuadraticJacobianMatchesAnalyticValues)
{
    const HexMesh cube = hexmap::test::make_grid_mesh(1, 1, 1, Vec3::Zero(), Vec3(2, 3, 4));
    struct Case {
        const char* name;
        std::function<void(std::array<Vec3, 20>&)> change;
        double expected; // NaN: only the sign is known
        bool positive;   // checked when `expected` is NaN
    };
    const std::vector<Case> cases{
        // A box a x b x c maps [-1, 1]^3 with det J = abc / 8 everywhere.
        {"straight box 2 x 3 x 4", [](std::array<Vec3, 20>&) {}, 3.0, true},
        // Mid-edge nodes off the midpoint along their edge by a quarter of its length (the
        // quarter-point element) make dx/dxi vanish at a corner: det J = 0 there.
        {"quarter-point edge", [](std::array<Vec3, 20>& x) { x[8] = Vec3(0.5, 0, 0); }, 0.0, false},
        // Nearer the corner than that, dx/dxi points backwards there: inverted.
        {"beyond the quarter point", [](std::array<Vec3, 20>& x) { x[8] = Vec3(0.4, 0, 0); }, std::nan(""), false},
        // A mid-edge node pulled through the opposite face turns the element inside out.
        {"mid-edge node through the element", [](std::array<Vec3, 20>& x) { x[8 + 4].z() = -3; }, std::nan(""), false},
        // A gentle bulge of one edge keeps it valid.
        {"bulged edge", [](std::array<Vec3, 20>& x) { x[8].y() = -0.2; }, std::nan(""), true},
    };
    for (const Case& c : cases) {
        std::array<Vec3, 20> x = straight_nodes(cube, 0);
        c.change(x);
        const double j = hexmap::quadratic_hex_min_jacobian(x);
        if (!std::isnan(c.expected)) {
            EXPECT_NEAR(j, c.expected, 1e-12) << c.name;
        } else {
            EXPECT_EQ(j > 0, c.positive) << c.name << ": " << j;
        }
    }
}

TEST(MidEdgeNodes, BoundaryMidNodesOfASphereMeshLieOnTheSphere)
{
    // A pillowed cube (a centre block and a layer of six blocks under the faces) fitted into a
    // sphere: no element has two faces on the surface, so none is flat at a corner.
    const double radius = 5;
    const hexmap::TriangleSurface sphere = hexmap::test::make_ellipsoid(radius, radius, radius, 32, 64);
    const hexmap::SurfaceIndex index(sphere);
    hexmap::BlockStructure b =
        hexmap::pillow_blocks(hexmap::test::make_box_blocks(1, 1, 1, Vec3(-3, -3, -3), Vec3(3, 3, 3), {5, 5, 5}));
    const hexmap::HexTopology t = hexmap::hex_topology(b.blocks, static_cast<int>(b.points.size()));
    for (int v : t.exterior_vertices)
        b.points[static_cast<std::size_t>(v)] = index.closest_point(b.points[static_cast<std::size_t>(v)]).point;
    const hexmap::MeshingResult m = hexmap::mesh_blocks(b, &index, {});
    ASSERT_EQ(m.mesh.elements.size(), 64u + 6u * 16u); // 4 x 4 x 4 inside, a 4 x 4 x 1 layer per face

    hexmap::MidEdgeOptions o;
    o.surface = &index;
    o.surface_nodes = m.surface_node;
    const hexmap::MidEdgeResult r = hexmap::make_mid_edge_nodes(m.mesh, o);
    // The exterior is a closed quad mesh of 6 * 4 * 4 faces: twice as many edges.
    EXPECT_EQ(r.boundary_edges, 192);
    EXPECT_EQ(r.projected + r.kept_straight, r.boundary_edges);
    EXPECT_EQ(r.kept_straight, 0);

    // Which mid-edge nodes are on boundary edges, from the mesh's own exterior.
    std::set<int> boundary;
    const auto faces = hexmap::io::boundary_faces(m.mesh);
    for (const auto& [e, f] : faces)
        for (std::size_t k = 0; k < 12; ++k) {
            const auto& ends = hexmap::hex::edges[k];
            const auto& face = hexmap::hex::faces[static_cast<std::size_t>(f)];
            const bool in_face = std::count(face.begin(), face.end(), ends[0]) + std::count(face.begin(), face.end(), ends[1]) == 2;
            if (in_face)
                boundary.insert(r.nodes.of_element[static_cast<std::size_t>(e)][k]);
        }
    ASSERT_EQ(boundary.size(), 192u);
    double worst_on = 0, straight_off = 0, curved_off = 0;
    for (int k : boundary) {
        const Vec3& p = r.nodes.points[static_cast<std::size_t>(k)];
        worst_on = std::max(worst_on, index.closest_point(p).distance);
        curved_off = std::max(curved_off, std::abs(p.norm() - radius));
    }
    // The straight midpoints, for comparison: chords of the sphere lie inside it.
    const hexmap::MidEdgeResult flat = hexmap::make_mid_edge_nodes(m.mesh);
    for (int k : boundary)
        straight_off = std::max(straight_off, std::abs(flat.nodes.points[static_cast<std::size_t>(k)].norm() - radius));
    std::cout << "[ QUAD     ] sphere r = 5 mm, 160 hexes: " << r.projected << " of " << r.boundary_edges
              << " boundary mid-edge nodes projected, largest move " << r.max_move
              << " mm; off the sphere: straight " << straight_off << " mm, projected " << curved_off
              << " mm (triangulation), off the triangles " << worst_on << " mm\n";
    EXPECT_LT(worst_on, 1e-9);
    EXPECT_LT(curved_off, straight_off / 3);
    EXPECT_NEAR(r.max_move, straight_off, 0.5 * straight_off);
    // Interior mid-edge nodes stay at their midpoints.
    for (std::size_t k = 0; k < r.nodes.points.size(); ++k)
        if (!boundary.count(static_cast<int>(k))) {
            EXPECT_EQ(r.nodes.points[k], flat.nodes.points[k]) << "node " << k;
        }
    // And no element is inverted.
    for (std::size_t e = 0; e < m.mesh.elements.size(); ++e) {
        std::array<Vec3, 20> x;
        for (std::size_t k = 0; k < 8; ++k)
            x[k] = m.mesh.points[static_cast<std::size_t>(m.mesh.elements[e][k])];
        for (std::size_t k = 0; k < 12; ++k)
            x[8 + k] = r.nodes.points[static_cast<std::size_t>(r.nodes.of_element[e][k])];
        ASSERT_GT(hexmap::quadratic_hex_min_jacobian(x), 0.0) << "element " << e;
    }
}

TEST(MidEdgeNodes, ProjectionThatWouldInvertAnElementIsRefused)
{
    // One unit cube, every node on the "surface", and a surface: the plane z = -0.5. The top
    // edges' mid-nodes would land below the bottom face: they must stay at their midpoints.
    const HexMesh m = hexmap::test::make_grid_mesh(1, 1, 1, Vec3::Zero(), Vec3::Ones());
    hexmap::TriangleSurface plane;
    plane.points = {Vec3(-10, -10, -0.5), Vec3(10, -10, -0.5), Vec3(10, 10, -0.5), Vec3(-10, 10, -0.5)};
    plane.triangles = {{0, 1, 2}, {0, 2, 3}};
    const hexmap::SurfaceIndex index(plane);
    hexmap::MidEdgeOptions o;
    o.surface = &index;
    const hexmap::MidEdgeResult r = hexmap::make_mid_edge_nodes(m, o);
    EXPECT_EQ(r.boundary_edges, 12);
    EXPECT_EQ(r.projected + r.kept_straight, 12);
    EXPECT_GE(r.kept_straight, 4);
    for (std::size_t k = 4; k < 8; ++k) { // the top edges (4-5, 5-6, 7-6, 4-7)
        const Vec3& p = r.nodes.points[static_cast<std::size_t>(r.nodes.of_element[0][k])];
        EXPECT_DOUBLE_EQ(p.z(), 1.0) << "top edge " << k;
    }
    std::array<Vec3, 20> x;
    for (std::size_t k = 0; k < 8; ++k)
        x[k] = m.points[static_cast<std::size_t>(m.elements[0][k])];
    for (std::size_t k = 0; k < 12; ++k)
        x[8 + k] = r.nodes.points[static_cast<std::size_t>(r.nodes.of_element[0][k])];
    EXPECT_GT(hexmap::quadratic_hex_min_jacobian(x), 0.0);
    std::cout << "[ QUAD     ] cube over the plane z = -0.5: " << r.projected << " projected, " << r.kept_straight
              << " kept straight, largest move " << r.max_move << " mm\n";

    o.surface_nodes.assign(3, 1);
    EXPECT_THROW(hexmap::make_mid_edge_nodes(m, o), hexmap::InvalidInput);
}

} // namespace
