#pragma once
// Helpers of the finite-element export tests: a structured hex grid built in code, the volume of a
// hex from the isoparametric convention shared by Abaqus C3D8, FEBio hex8 and Gmsh type 5, and
// running a shell command for its output.
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <sys/wait.h>

#include <Eigen/Dense>

#include "hexmap/core/blocks.h"

namespace hexmap::test {

/// nx * ny * nz hexes filling [lo, hi], VTK order (positive volume), element (i, j, k) at index
/// i + nx * (j + ny * k); `block_of` left empty.
inline HexMesh make_grid_mesh(int nx, int ny, int nz, const Vec3& lo, const Vec3& hi)
{
    HexMesh m;
    auto vid = [&](int i, int j, int k) { return i + (nx + 1) * (j + (ny + 1) * k); };
    for (int k = 0; k <= nz; ++k)
        for (int j = 0; j <= ny; ++j)
            for (int i = 0; i <= nx; ++i)
                m.points.push_back(lo + Vec3(double(i) / nx, double(j) / ny, double(k) / nz).cwiseProduct(hi - lo));
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                m.elements.push_back({vid(i, j, k), vid(i + 1, j, k), vid(i + 1, j + 1, k), vid(i, j + 1, k),
                                      vid(i, j, k + 1), vid(i + 1, j, k + 1), vid(i + 1, j + 1, k + 1),
                                      vid(i, j + 1, k + 1)});
    return m;
}

/// Volume of an 8-node hexahedron whose nodes are given in the isoparametric order of Abaqus
/// C3D8 (node 1 at (xi, eta, zeta) = (-1,-1,-1), 2 (1,-1,-1), 3 (1,1,-1), 4 (-1,1,-1), 5..8 the
/// same at zeta = +1), computed as the integral of det(dx/dxi) by 2x2x2 Gauss points (exact:
/// det J has degree at most 2 in each variable). Negative when the element is inverted.
inline double isoparametric_volume(const std::array<Vec3, 8>& x)
{
    static constexpr std::array<std::array<double, 3>, 8> corner{{
        {-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1}, {-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1},
    }};
    const double g = 1.0 / std::sqrt(3.0);
    double v = 0;
    for (double a : {-g, g})
        for (double b : {-g, g})
            for (double c : {-g, g}) {
                Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
                for (std::size_t n = 0; n < 8; ++n) {
                    const auto& q = corner[n];
                    const double fa = 1 + q[0] * a, fb = 1 + q[1] * b, fc = 1 + q[2] * c;
                    const Vec3 dn(q[0] * fb * fc / 8, q[1] * fa * fc / 8, q[2] * fa * fb / 8);
                    j += x[n] * dn.transpose();
                }
                v += j.determinant();
            }
    return v;
}

/// Runs `command` through the shell; returns its standard output and sets `status` to its exit
/// status (-1 if it could not be started).
inline std::string run_command(const std::string& command, int& status)
{
    std::string out;
    FILE* p = ::popen(command.c_str(), "r");
    if (p == nullptr) {
        status = -1;
        return out;
    }
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0)
        out.append(buf, n);
    const int rc = ::pclose(p);
    status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    return out;
}

} // namespace hexmap::test
