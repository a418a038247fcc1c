#include "hexmap/algorithms/meshing/quadratic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include <Eigen/Dense>

#include "hexmap/core/errors.h"

namespace hexmap {

namespace {

/// Parametric coordinates in [-1, 1] of the corners (VTK order) and of the edge midpoints
/// (hex::edges order).
std::array<std::array<double, 3>, 20> parametric_nodes()
{
    std::array<std::array<double, 3>, 20> p{};
    for (std::size_t k = 0; k < 8; ++k)
        for (std::size_t a = 0; a < 3; ++a)
            p[k][a] = 2.0 * hex::corner_rst[k][a] - 1.0;
    for (std::size_t k = 0; k < 12; ++k)
        for (std::size_t a = 0; a < 3; ++a)
            p[8 + k][a] = 0.5 * (p[static_cast<std::size_t>(hex::edges[k][0])][a] +
                                 p[static_cast<std::size_t>(hex::edges[k][1])][a]);
    return p;
}

/// Jacobian matrix dx/d(xi, eta, zeta) of the serendipity element at a parametric point. Corner
/// i: N = (1 + xi xi_i)(1 + eta eta_i)(1 + zeta zeta_i)(xi xi_i + eta eta_i + zeta zeta_i - 2)/8;
/// a mid-edge node on an edge along axis a: N = (1 - xi_a^2) prod_{b != a} (1 + xi_b xi_b,i)/4.
Eigen::Matrix3d jacobian(const std::array<Vec3, 20>& x, const std::array<double, 3>& q)
{
    static const auto nodes = parametric_nodes();
    Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
    for (std::size_t n = 0; n < 20; ++n) {
        const auto& c = nodes[n];
        Vec3 d;
        if (n < 8) {
            const std::array<double, 3> f{1 + c[0] * q[0], 1 + c[1] * q[1], 1 + c[2] * q[2]};
            const double s = c[0] * q[0] + c[1] * q[1] + c[2] * q[2] - 2;
            for (std::size_t a = 0; a < 3; ++a) {
                const std::size_t b = (a + 1) % 3, e = (a + 2) % 3;
                // d/dq_a of f_a f_b f_e s / 8
                d[static_cast<int>(a)] = c[a] * f[b] * f[e] * (s + f[a]) / 8;
            }
        } else {
            const int axis = hex::edge_axis[n - 8];
            for (std::size_t a = 0; a < 3; ++a) {
                double v = 0.25;
                for (std::size_t b = 0; b < 3; ++b) {
                    const bool along = static_cast<int>(b) == axis;
                    if (b == a)
                        v *= along ? -2 * q[b] : c[b];
                    else
                        v *= along ? 1 - q[b] * q[b] : 1 + c[b] * q[b];
                }
                d[static_cast<int>(a)] = v;
            }
        }
        j += x[n] * d.transpose();
    }
    return j;
}

/// The nodes of element e for quadratic_hex_min_jacobian.
std::array<Vec3, 20> element_points(const HexMesh& mesh, const io::MidEdgeNodes& mid, std::size_t e)
{
    std::array<Vec3, 20> x;
    for (std::size_t k = 0; k < 8; ++k)
        x[k] = mesh.points[static_cast<std::size_t>(mesh.elements[e][k])];
    for (std::size_t k = 0; k < 12; ++k)
        x[8 + k] = mid.points[static_cast<std::size_t>(mid.of_element[e][k])];
    return x;
}

} // namespace

double quadratic_hex_min_jacobian(const std::array<Vec3, 20>& x)
{
    // The corners alone miss a mid-edge node pulled across the element: the edge and face
    // midpoints and the centre (the rest of the 3 x 3 x 3 lattice) catch it.
    const double g = 1.0 / std::sqrt(3.0);
    double lo = std::numeric_limits<double>::infinity();
    for (double a : {-1.0, 0.0, 1.0})
        for (double b : {-1.0, 0.0, 1.0})
            for (double c : {-1.0, 0.0, 1.0})
                lo = std::min(lo, jacobian(x, {a, b, c}).determinant());
    for (double a : {-g, g})
        for (double b : {-g, g})
            for (double c : {-g, g})
                lo = std::min(lo, jacobian(x, {a, b, c}).determinant());
    return lo;
}

MidEdgeResult make_mid_edge_nodes(const HexMesh& mesh, const MidEdgeOptions& options)
{
    const auto np = static_cast<long long>(mesh.points.size());
    for (std::size_t e = 0; e < mesh.elements.size(); ++e)
        for (int v : mesh.elements[e])
            if (v < 0 || v >= np)
                throw InvalidInput("make_mid_edge_nodes: element " + std::to_string(e) + " refers to node " +
                                   std::to_string(v) + ", the mesh has " + std::to_string(np) + " nodes");
    if (!options.surface_nodes.empty() && options.surface_nodes.size() != mesh.points.size())
        throw InvalidInput("make_mid_edge_nodes: surface_nodes has " + std::to_string(options.surface_nodes.size()) +
                           " flags for " + std::to_string(mesh.points.size()) + " nodes");

    MidEdgeResult r;
    io::MidEdgeNodes& mid = r.nodes;
    std::map<std::pair<int, int>, int> number;        // sorted corner pair -> mid-edge node
    std::vector<std::vector<int>> elements_of;        // mid-edge node -> elements holding it
    mid.of_element.resize(mesh.elements.size());
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        const Hex& h = mesh.elements[e];
        for (std::size_t k = 0; k < 12; ++k) {
            const int a = h[static_cast<std::size_t>(hex::edges[k][0])];
            const int b = h[static_cast<std::size_t>(hex::edges[k][1])];
            const auto [it, added] = number.emplace(std::minmax(a, b), static_cast<int>(mid.points.size()));
            if (added) {
                mid.points.push_back(0.5 * (mesh.points[static_cast<std::size_t>(a)] +
                                            mesh.points[static_cast<std::size_t>(b)]));
                elements_of.emplace_back();
            }
            mid.of_element[e][k] = it->second;
            auto& holders = elements_of[static_cast<std::size_t>(it->second)];
            if (holders.empty() || holders.back() != static_cast<int>(e))
                holders.push_back(static_cast<int>(e));
        }
    }
    if (options.surface == nullptr)
        return r;

    const auto faces = io::boundary_faces(mesh);
    std::vector<char> on_surface = options.surface_nodes;
    if (on_surface.empty()) {
        on_surface.assign(mesh.points.size(), 0);
        for (const auto& [e, f] : faces)
            for (int c : hex::faces[static_cast<std::size_t>(f)])
                on_surface[static_cast<std::size_t>(mesh.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(c)])] = 1;
    }
    std::vector<char> boundary(mid.points.size(), 0);
    for (const auto& [e, f] : faces) {
        const Hex& h = mesh.elements[static_cast<std::size_t>(e)];
        const auto& local = hex::faces[static_cast<std::size_t>(f)];
        for (std::size_t k = 0; k < 4; ++k) {
            const int a = h[static_cast<std::size_t>(local[k])], b = h[static_cast<std::size_t>(local[(k + 1) % 4])];
            if (on_surface[static_cast<std::size_t>(a)] != 0 && on_surface[static_cast<std::size_t>(b)] != 0)
                boundary[static_cast<std::size_t>(number.at(std::minmax(a, b)))] = 1;
        }
    }
    for (std::size_t k = 0; k < mid.points.size(); ++k) {
        if (boundary[k] == 0)
            continue;
        ++r.boundary_edges;
        const Vec3 before = mid.points[k];
        const ClosestPoint cp = options.surface->closest_point(before);
        mid.points[k] = cp.point;
        const bool valid = std::all_of(elements_of[k].begin(), elements_of[k].end(), [&](int e) {
            return quadratic_hex_min_jacobian(element_points(mesh, mid, static_cast<std::size_t>(e))) > 0;
        });
        if (valid) {
            ++r.projected;
            r.max_move = std::max(r.max_move, (cp.point - before).norm());
        } else {
            mid.points[k] = before;
            ++r.kept_straight;
        }
    }
    return r;
}

} // namespace hexmap
