#include "hexmap/algorithms/material/bone_material.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include <Eigen/Dense>

#include "hexmap/core/errors.h"
#include "hexmap/core/tolerances.h"
#include "hexmap/core/hex.h"

namespace hexmap {

namespace {

void check_options(const BoneMaterialOptions& o)
{
    auto bad = [](const std::string& what) { throw InvalidInput("bone material: " + what); };
    if (!std::isfinite(o.calibration_a) || !std::isfinite(o.calibration_b))
        bad("the calibration (a, b) must be finite");
    if (!(o.power_c > 0 && std::isfinite(o.power_c)) || !(o.power_d > 0 && std::isfinite(o.power_d)))
        bad("the power law E = c rho^d needs c > 0 and d > 0");
    if (!(o.min_youngs_modulus > 0 && std::isfinite(o.min_youngs_modulus)))
        bad("the minimum Young's modulus must be > 0 MPa");
    if (!(o.poisson_ratio > -1 && o.poisson_ratio < 0.5))
        bad("the Poisson ratio must be in (-1, 0.5)");
    if (o.gauss_points < 1 || o.gauss_points > 10)
        bad("Gauss points per axis must be 1 to 10, got " + std::to_string(o.gauss_points));
    if (o.bins < 1 || o.bins > 1000)
        bad("the number of material bins must be 1 to 1000, got " + std::to_string(o.bins));
    if (!(o.max_outside_fraction >= 0 && o.max_outside_fraction <= 1))
        bad("the largest share of integration points outside the CT must be in [0, 1]");
}

std::string box_text(const BoundingBox& b)
{
    std::ostringstream s;
    s.precision(4);
    s << "[" << b.min.x() << ", " << b.max.x() << "] x [" << b.min.y() << ", " << b.max.y() << "] x ["
      << b.min.z() << ", " << b.max.z() << "] mm";
    return s.str();
}

/// Derivatives of the trilinear map of `c` with respect to (r, s, t) at a point.
Mat3 jacobian(const hex::Corners& c, double r, double s, double t)
{
    const double ro = 1 - r, so = 1 - s, to = 1 - t;
    const Vec3 dr = to * (so * (c[1] - c[0]) + s * (c[2] - c[3])) + t * (so * (c[5] - c[4]) + s * (c[6] - c[7]));
    const Vec3 ds = to * (ro * (c[3] - c[0]) + r * (c[2] - c[1])) + t * (ro * (c[7] - c[4]) + r * (c[6] - c[5]));
    const Vec3 dt = so * (ro * (c[4] - c[0]) + r * (c[5] - c[1])) + s * (ro * (c[7] - c[3]) + r * (c[6] - c[2]));
    Mat3 j;
    j << dr, ds, dt;
    return j;
}

} // namespace

void gauss_legendre_unit(int n, std::vector<double>& points, std::vector<double>& weights)
{
    if (n < 1 || n > 10)
        throw InvalidInput("Gauss-Legendre rule: 1 to 10 points, got " + std::to_string(n));
    points.assign(static_cast<std::size_t>(n), 0);
    weights.assign(static_cast<std::size_t>(n), 0);
    // P_n(x) and P_n'(x) by the three-term recurrence.
    const auto legendre = [n](double x, double& dp) {
        double p0 = 1, p1 = x;
        for (int k = 2; k <= n; ++k) {
            const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
            p0 = p1;
            p1 = p2;
        }
        dp = n * (x * p1 - p0) / (x * x - 1);
        return p1;
    };
    // The roots of P_n by Newton's method from the usual cosine estimates, mapped from [-1, 1]
    // to [0, 1].
    const double pi = std::acos(-1.0);
    for (int i = 0; i < n; ++i) {
        double x = std::cos(pi * (i + 0.75) / (n + 0.5)), dp = 1;
        for (int it = 0; it < 100; ++it) {
            const double dx = legendre(x, dp) / dp;
            x -= dx;
            if (std::abs(dx) < 1e-15)
                break;
        }
        legendre(x, dp);
        points[static_cast<std::size_t>(n - 1 - i)] = 0.5 * (x + 1);
        weights[static_cast<std::size_t>(n - 1 - i)] = 1 / ((1 - x * x) * dp * dp);
    }
}

BoneMaterialResult assign_bone_material(const HexMesh& mesh, const io::ScalarImage& ct,
                                        const BoneMaterialOptions& o)
{
    check_options(o);
    if (mesh.elements.empty())
        throw InvalidInput("bone material: the mesh has no element");
    const std::size_t nvox = static_cast<std::size_t>(ct.dims[0]) * static_cast<std::size_t>(ct.dims[1]) *
                             static_cast<std::size_t>(ct.dims[2]);
    if (ct.dims[0] < 2 || ct.dims[1] < 2 || ct.dims[2] < 2 || ct.values.size() != nvox)
        throw InvalidInput("bone material: the CT is not a 3D image with one value per voxel");
    const int npts = static_cast<int>(mesh.points.size());
    for (std::size_t e = 0; e < mesh.elements.size(); ++e)
        for (int v : mesh.elements[e])
            if (v < 0 || v >= npts)
                throw InvalidInput("bone material: element " + std::to_string(e) + " refers to point " +
                                   std::to_string(v) + ", the mesh has " + std::to_string(npts));

    std::vector<double> gp, gw;
    gauss_legendre_unit(o.gauss_points, gp, gw);
    const int g = o.gauss_points;
    const auto rho_of = [&](double hu) { return std::max(0.0, o.calibration_a + o.calibration_b * hu); };
    const auto e_of = [&](double rho) { return o.power_c * std::pow(rho, o.power_d); };

    const std::size_t ne = mesh.elements.size();
    BoneMaterialResult r;
    r.youngs_modulus.assign(ne, o.min_youngs_modulus);
    r.density.assign(ne, 0);
    r.hounsfield.assign(ne, 0);
    long long inside = 0, total = 0;
    for (std::size_t e = 0; e < ne; ++e) {
        const hex::Corners c = hex::corners_of(mesh.points, mesh.elements[e]);
        double vol = 0, sum_e = 0, sum_rho = 0, sum_hu = 0;
        for (int a = 0; a < g; ++a)
            for (int b = 0; b < g; ++b)
                for (int k = 0; k < g; ++k) {
                    const double rr = gp[a], ss = gp[b], tt = gp[k];
                    const double w = gw[a] * gw[b] * gw[k] * std::abs(jacobian(c, rr, ss, tt).determinant());
                    bool in = false;
                    const double hu = ct.value_at(hex::trilinear(c, rr, ss, tt), &in);
                    ++total;
                    if (!in)
                        continue;
                    ++inside;
                    const double rho = rho_of(hu);
                    vol += w;
                    sum_hu += w * hu;
                    sum_rho += w * rho;
                    if (o.integrate == MaterialIntegration::youngs_modulus)
                        sum_e += w * e_of(rho);
                }
        if (!(vol > 0))
            continue; // no point inside the CT (or a degenerate element): the minimum modulus
        r.hounsfield[e] = sum_hu / vol;
        if (o.integrate == MaterialIntegration::youngs_modulus) {
            r.density[e] = sum_rho / vol;
            r.youngs_modulus[e] = std::max(o.min_youngs_modulus, sum_e / vol);
        } else {
            r.density[e] = rho_of(r.hounsfield[e]);
            r.youngs_modulus[e] = std::max(o.min_youngs_modulus, e_of(r.density[e]));
        }
    }
    r.inside_fraction = total > 0 ? double(inside) / double(total) : 0;
    if (1 - r.inside_fraction > o.max_outside_fraction) {
        std::ostringstream s;
        s.precision(3);
        s << "the CT does not cover the mesh: " << 100 * (1 - r.inside_fraction)
          << "% of the integration points are outside it (at most " << 100 * o.max_outside_fraction
          << "% allowed); CT " << box_text(ct.bounds()) << ", mesh " << box_text(bounding_box(mesh.points))
          << " (the CT must be in the mesh's frame)";
        throw InvalidInput(s.str());
    }

    // Equal-width bins in E between the extreme element moduli.
    const auto [lo_it, hi_it] = std::minmax_element(r.youngs_modulus.begin(), r.youngs_modulus.end());
    const double lo = *lo_it, hi = *hi_it;
    const double width = hi - lo > tolerance::negligible_modulus_spread * hi ? (hi - lo) / o.bins : 0.0;
    std::vector<MaterialBin> bins(static_cast<std::size_t>(o.bins));
    std::vector<int> raw_bin(ne, 0);
    for (std::size_t e = 0; e < ne; ++e) {
        int b = width > 0 ? static_cast<int>(std::floor((r.youngs_modulus[e] - lo) / width)) : 0;
        b = std::clamp(b, 0, o.bins - 1);
        raw_bin[e] = b;
        MaterialBin& bin = bins[static_cast<std::size_t>(b)];
        bin.elements.push_back(static_cast<int>(e));
        bin.youngs_modulus += r.youngs_modulus[e];
        bin.density += r.density[e];
    }
    std::vector<int> renumber(static_cast<std::size_t>(o.bins), -1);
    for (std::size_t b = 0; b < bins.size(); ++b) {
        if (bins[b].elements.empty())
            continue;
        const double n = static_cast<double>(bins[b].elements.size());
        bins[b].youngs_modulus /= n;
        bins[b].density /= n;
        renumber[b] = static_cast<int>(r.bins.size());
        r.bins.push_back(std::move(bins[b]));
    }
    r.bin_of.resize(ne);
    for (std::size_t e = 0; e < ne; ++e)
        r.bin_of[e] = renumber[static_cast<std::size_t>(raw_bin[e])];
    for (std::size_t b = 0; b < r.bins.size(); ++b) {
        io::FeMaterial m;
        m.name = "MAT_" + std::to_string(b + 1);
        m.youngs_modulus = r.bins[b].youngs_modulus;
        m.poisson_ratio = o.poisson_ratio;
        m.density = r.bins[b].density * 1e-9; // g/cm^3 -> t/mm^3
        m.elements = r.bins[b].elements;
        r.materials.push_back(std::move(m));
    }
    return r;
}

} // namespace hexmap
