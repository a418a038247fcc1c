// Bone material from a CT: element moduli against closed-form integrals of the power law over a
// linear HU field, the HU mode, bins, a CT that does not cover the mesh, a cortical-shell phantom
// made from a real phalanx, CalculiX on a beam with binned materials, and the `material` command.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkImplicitPolyDataDistance.h>
#include <vtkMetaImageWriter.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include "cli_runner.h"
#include "fe_test_util.h"
#include "hexmap/algorithms/material/bone_material.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/io.h"
#include "hexmap/io/mesh_io.h"
#include "test_data.h"

namespace {

namespace fs = std::filesystem;
using hexmap::BoneMaterialOptions;
using hexmap::BoneMaterialResult;
using hexmap::HexMesh;
using hexmap::MaterialIntegration;
using hexmap::Mat3;
using hexmap::Vec3;
using hexmap::io::ScalarImage;

/// An axis-aligned CT over [lo, hi] (voxel centres), `spacing` mm, values hu(world).
ScalarImage make_ct(const Vec3& lo, const Vec3& hi, double spacing, const std::function<double(const Vec3&)>& hu)
{
    ScalarImage ct;
    ct.origin = lo;
    ct.spacing = Vec3::Constant(spacing);
    for (int a = 0; a < 3; ++a)
        ct.dims[a] = static_cast<int>(std::ceil((hi[a] - lo[a]) / spacing)) + 1;
    ct.values.resize(static_cast<std::size_t>(ct.dims[0]) * ct.dims[1] * ct.dims[2]);
    for (int k = 0; k < ct.dims[2]; ++k)
        for (int j = 0; j < ct.dims[1]; ++j)
            for (int i = 0; i < ct.dims[0]; ++i)
                ct.values[static_cast<std::size_t>(i) + ct.dims[0] * (j + static_cast<std::size_t>(ct.dims[1]) * k)] =
                    static_cast<float>(hu(ct.world_of(Vec3(i, j, k))));
    return ct;
}

TEST(BoneMaterial, GaussLegendreRuleIsExactToDegree2nMinus1)
{
    for (int n = 1; n <= 10; ++n) {
        std::vector<double> x, w;
        hexmap::gauss_legendre_unit(n, x, w);
        ASSERT_EQ(x.size(), static_cast<std::size_t>(n));
        double sum = 0, moment = 0;
        for (int i = 0; i < n; ++i) {
            EXPECT_GT(x[i], 0);
            EXPECT_LT(x[i], 1);
            sum += w[i];
            moment += w[i] * std::pow(x[i], 2 * n - 1);
        }
        EXPECT_NEAR(sum, 1, 1e-13) << n;
        EXPECT_NEAR(moment, 1.0 / (2 * n), 1e-13) << n;
    }
    std::vector<double> x, w;
    EXPECT_THROW(hexmap::gauss_legendre_unit(0, x, w), hexmap::InvalidInput);
    EXPECT_THROW(hexmap::gauss_legendre_unit(11, x, w), hexmap::InvalidInput);
}

struct RampCase {
    const char* name;
    double a, b, c, d;
    MaterialIntegration mode;
};

class BoneMaterialRamp : public ::testing::TestWithParam<RampCase> {};

/// HU = 200 + 50 x over a 5 x 2 x 2 grid of 5 mm cubes: rho = alpha + beta x along x, and the
/// mean of c rho^d over [x0, x1] is c [(alpha + beta x)^(d+1)] / (beta (d+1) (x1 - x0)).
TEST_P(BoneMaterialRamp, EveryElementMatchesTheClosedForm)
{
    const RampCase& rc = GetParam();
    const HexMesh mesh = hexmap::test::make_grid_mesh(5, 2, 2, Vec3(0, 0, 0), Vec3(25, 10, 10));
    const double h0 = 200, g = 50; // HU, HU/mm
    const ScalarImage ct = make_ct(Vec3(-1, -1, -1), Vec3(26, 11, 11), 0.5, [&](const Vec3& p) { return h0 + g * p.x(); });
    BoneMaterialOptions o;
    o.calibration_a = rc.a;
    o.calibration_b = rc.b;
    o.power_c = rc.c;
    o.power_d = rc.d;
    o.integrate = rc.mode;
    const BoneMaterialResult r = hexmap::assign_bone_material(mesh, ct, o);
    ASSERT_EQ(r.youngs_modulus.size(), mesh.elements.size());
    EXPECT_DOUBLE_EQ(r.inside_fraction, 1);
    const double alpha = rc.a + rc.b * h0, beta = rc.b * g;
    double worst = 0;
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        const hexmap::hex::Corners corners = hexmap::hex::corners_of(mesh.points, mesh.elements[e]);
        const hexmap::BoundingBox box = hexmap::bounding_box(std::vector<Vec3>(corners.begin(), corners.end()));
        const double x0 = box.min.x(), x1 = box.max.x(), xc = 0.5 * (x0 + x1);
        double expected = 0;
        if (rc.mode == MaterialIntegration::youngs_modulus)
            expected = rc.c * (std::pow(alpha + beta * x1, rc.d + 1) - std::pow(alpha + beta * x0, rc.d + 1)) /
                       (beta * (rc.d + 1) * (x1 - x0));
        else
            expected = rc.c * std::pow(alpha + beta * xc, rc.d);
        const double rel = std::abs(r.youngs_modulus[e] - expected) / expected;
        worst = std::max(worst, rel);
        EXPECT_LT(rel, 0.01) << "element " << e << ": " << r.youngs_modulus[e] << " MPa, expected " << expected;
        EXPECT_NEAR(r.density[e], alpha + beta * xc, 1e-6 * (alpha + beta * xc)) << e;
        EXPECT_NEAR(r.hounsfield[e], h0 + g * xc, 1e-6 * (h0 + g * xc)) << e;
    }
    std::printf("[ %s ] worst relative error of the element moduli: %.2e\n", rc.name, worst);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BoneMaterialRamp,
    ::testing::Values(RampCase{"default_E", 0, 0.0008, 6850, 1.49, MaterialIntegration::youngs_modulus},
                      RampCase{"default_HU", 0, 0.0008, 6850, 1.49, MaterialIntegration::hounsfield},
                      RampCase{"calibrated_E", 0.1, 0.0007, 8000, 1.8, MaterialIntegration::youngs_modulus},
                      RampCase{"cubic_E", 0.05, 0.001, 3000, 3.0, MaterialIntegration::youngs_modulus}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

/// A frustum (a square of side 6 mm at height 0 narrowing to 2 mm at height 5, so |det J| varies
/// through the element), turned by `rot`, with HU linear along its axis: its modulus is the
/// area-weighted mean of E along the axis, integrated here by Simpson's rule.
TEST(BoneMaterial, FrustumElementMatchesAreaWeightedIntegral)
{
    for (const Mat3& rot : {Mat3(Mat3::Identity()),
                            Mat3(Eigen::AngleAxisd(0.7, Vec3(1, 2, 0.5).normalized()).toRotationMatrix())}) {
        HexMesh m;
        const double hgt = 5, bottom = 6, top = 2;
        for (int c = 0; c < 8; ++c) {
            const auto& q = hexmap::hex::corner_rst[static_cast<std::size_t>(c)];
            const double side = q[2] ? top : bottom;
            m.points.push_back(rot * Vec3((q[0] - 0.5) * side, (q[1] - 0.5) * side, q[2] * hgt));
        }
        m.elements.push_back({0, 1, 2, 3, 4, 5, 6, 7});
        const auto hu = [&](const Vec3& p) { return 300 + 150 * (rot.transpose() * p).z(); };
        const hexmap::BoundingBox box = hexmap::bounding_box(m.points);
        const ScalarImage ct = make_ct(box.min - Vec3::Constant(1), box.max + Vec3::Constant(1), 0.25, hu);
        BoneMaterialOptions o;
        const BoneMaterialResult r = hexmap::assign_bone_material(m, ct, o);
        double num = 0, den = 0;
        const int n = 2000;
        for (int i = 0; i <= n; ++i) {
            const double z = hgt * i / n, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
            const double side = bottom + (top - bottom) * z / hgt;
            const double rho = o.calibration_b * (300 + 150 * z);
            num += w * side * side * o.power_c * std::pow(rho, o.power_d);
            den += w * side * side;
        }
        const double expected = num / den;
        EXPECT_NEAR(r.youngs_modulus[0], expected, 0.01 * expected);
        // An unweighted parametric mean would miss by far more than 1%.
        EXPECT_GT(std::abs(o.power_c * std::pow(o.calibration_b * (300 + 150 * hgt / 2), o.power_d) - expected),
                  0.05 * expected);
    }
}

TEST(BoneMaterial, BinsHoldEveryElementOnceWithTheirMeanModulus)
{
    const HexMesh mesh = hexmap::test::make_grid_mesh(5, 2, 2, Vec3(0, 0, 0), Vec3(25, 10, 10));
    const ScalarImage ct = make_ct(Vec3(-1, -1, -1), Vec3(26, 11, 11), 0.5, [](const Vec3& p) { return 200 + 50 * p.x(); });
    for (int nbins : {1, 3, 10}) {
        BoneMaterialOptions o;
        o.bins = nbins;
        const BoneMaterialResult r = hexmap::assign_bone_material(mesh, ct, o);
        const auto [lo, hi] = std::minmax_element(r.youngs_modulus.begin(), r.youngs_modulus.end());
        const double w = (*hi - *lo) / nbins;
        std::map<int, std::vector<int>> expected; // raw bin -> elements
        for (std::size_t e = 0; e < mesh.elements.size(); ++e)
            expected[std::min(nbins - 1, static_cast<int>((r.youngs_modulus[e] - *lo) / w))].push_back(static_cast<int>(e));
        ASSERT_EQ(r.bins.size(), expected.size()) << nbins << " bins";
        ASSERT_EQ(r.materials.size(), r.bins.size());
        std::vector<int> seen(mesh.elements.size(), 0);
        std::size_t b = 0;
        std::printf("[ %d bins ]", nbins);
        for (const auto& [raw, elements] : expected) {
            EXPECT_EQ(r.bins[b].elements, elements) << "bin " << raw;
            double mean = 0, rho = 0;
            for (int e : elements) {
                mean += r.youngs_modulus[static_cast<std::size_t>(e)] / static_cast<double>(elements.size());
                rho += r.density[static_cast<std::size_t>(e)] / static_cast<double>(elements.size());
                ++seen[static_cast<std::size_t>(e)];
                EXPECT_EQ(r.bin_of[static_cast<std::size_t>(e)], static_cast<int>(b));
            }
            EXPECT_NEAR(r.bins[b].youngs_modulus, mean, 1e-9 * mean);
            const hexmap::io::FeMaterial& m = r.materials[b];
            EXPECT_EQ(m.name, "MAT_" + std::to_string(b + 1));
            EXPECT_DOUBLE_EQ(m.youngs_modulus, r.bins[b].youngs_modulus);
            EXPECT_NEAR(m.density, rho * 1e-9, 1e-12 * rho);
            EXPECT_DOUBLE_EQ(m.poisson_ratio, 0.3);
            EXPECT_EQ(m.elements, elements);
            if (b > 0) {
                EXPECT_GT(r.bins[b].youngs_modulus, r.bins[b - 1].youngs_modulus);
            }
            std::printf(" %s %.0f MPa x %zu", m.name.c_str(), m.youngs_modulus, m.elements.size());
            ++b;
        }
        std::printf("\n");
        for (int s : seen)
            EXPECT_EQ(s, 1);
    }
}

TEST(BoneMaterial, ACtThatDoesNotCoverTheMeshIsRefused)
{
    // Four 5 mm elements along x; the CT's voxels cover x up to 10 mm: half the mesh.
    const HexMesh mesh = hexmap::test::make_grid_mesh(4, 1, 1, Vec3(0, 0, 0), Vec3(20, 5, 5));
    const ScalarImage ct = make_ct(Vec3(-0.75, -0.75, -0.75), Vec3(9.75, 5.75, 5.75), 0.5, [](const Vec3&) { return 1000.0; });
    try {
        (void)hexmap::assign_bone_material(mesh, ct);
        ADD_FAILURE() << "a CT covering half the mesh was accepted";
    } catch (const hexmap::InvalidInput& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("does not cover"), std::string::npos) << msg;
        EXPECT_NE(msg.find("50%"), std::string::npos) << msg;
        EXPECT_NE(msg.find("CT [-1, 10]"), std::string::npos) << msg;
        EXPECT_NE(msg.find("mesh [0, 20]"), std::string::npos) << msg;
    }
    // Allowed to stick out: the covered elements get the CT's modulus, the others the minimum.
    BoneMaterialOptions o;
    o.max_outside_fraction = 0.6;
    const BoneMaterialResult r = hexmap::assign_bone_material(mesh, ct, o);
    EXPECT_DOUBLE_EQ(r.inside_fraction, 0.5);
    const double e1000 = o.power_c * std::pow(0.8, o.power_d);
    EXPECT_NEAR(r.youngs_modulus[0], e1000, 1e-6 * e1000);
    EXPECT_NEAR(r.youngs_modulus[1], e1000, 1e-6 * e1000);
    EXPECT_DOUBLE_EQ(r.youngs_modulus[2], o.min_youngs_modulus);
    EXPECT_DOUBLE_EQ(r.youngs_modulus[3], o.min_youngs_modulus);
}

TEST(BoneMaterial, AirGetsTheMinimumModulusAndBadOptionsAreRefused)
{
    const HexMesh mesh = hexmap::test::make_grid_mesh(2, 1, 1, Vec3(0, 0, 0), Vec3(2, 1, 1));
    const ScalarImage ct = make_ct(Vec3(-1, -1, -1), Vec3(3, 2, 2), 0.5, [](const Vec3&) { return -1000.0; });
    BoneMaterialOptions o;
    o.min_youngs_modulus = 5;
    const BoneMaterialResult r = hexmap::assign_bone_material(mesh, ct, o);
    EXPECT_DOUBLE_EQ(r.youngs_modulus[0], 5);
    EXPECT_DOUBLE_EQ(r.density[0], 0);
    ASSERT_EQ(r.bins.size(), 1u);
    EXPECT_EQ(r.bins[0].elements.size(), 2u);
    EXPECT_DOUBLE_EQ(r.materials[0].density, 0);
    for (const std::function<void(BoneMaterialOptions&)>& spoil :
         std::vector<std::function<void(BoneMaterialOptions&)>>{
             [](BoneMaterialOptions& b) { b.gauss_points = 0; }, [](BoneMaterialOptions& b) { b.bins = 0; },
             [](BoneMaterialOptions& b) { b.power_d = -1; }, [](BoneMaterialOptions& b) { b.poisson_ratio = 0.5; },
             [](BoneMaterialOptions& b) { b.min_youngs_modulus = 0; },
             [](BoneMaterialOptions& b) { b.max_outside_fraction = 2; }}) {
        BoneMaterialOptions bad;
        spoil(bad);
        EXPECT_THROW((void)hexmap::assign_bone_material(mesh, ct, bad), hexmap::InvalidInput);
    }
    EXPECT_THROW((void)hexmap::assign_bone_material(HexMesh{}, ct), hexmap::InvalidInput);
}

/// A CT of a real phalanx: 1500 HU within 2 mm inside its surface (cortex), 300 HU deeper
/// (trabecular bone), -100 HU outside, by the signed distance to the surface; a grid of hexes
/// over the bone's box.
TEST(BoneMaterialSlow, CorticalShellPhantomOfARealPhalanx)
{
    HEXMAP_REQUIRE_SHARED(stl, "phalanx/opensim_mobl_r_index_proximal.stl");
    const hexmap::TriangleSurface s = hexmap::io::read_surface(stl);
    vtkNew<vtkPoints> pts;
    for (const Vec3& p : s.points)
        pts->InsertNextPoint(p.x(), p.y(), p.z());
    vtkNew<vtkCellArray> tris;
    for (const hexmap::Tri& t : s.triangles) {
        const vtkIdType ids[3] = {t[0], t[1], t[2]};
        tris->InsertNextCell(3, ids);
    }
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(pts);
    pd->SetPolys(tris);
    vtkNew<vtkImplicitPolyDataDistance> dist;
    dist->SetInput(pd);
    const double shell = 2, cortical = 1500, trabecular = 300, outside = -100;
    const auto zone = [&](double sd) { return sd > 0 ? outside : sd >= -shell ? cortical : trabecular; };
    const hexmap::BoundingBox box = hexmap::bounding_box(s.points);
    const ScalarImage ct = make_ct(box.min - Vec3::Constant(1.5), box.max + Vec3::Constant(1.5), 0.4,
                                   [&](const Vec3& p) { return zone(dist->EvaluateFunction(p.x(), p.y(), p.z())); });
    const Vec3 extent = box.max - box.min;
    const double h = 0.6;
    const HexMesh mesh = hexmap::test::make_grid_mesh(static_cast<int>(extent.x() / h), static_cast<int>(extent.y() / h),
                                                      static_cast<int>(extent.z() / h), box.min, box.max);
    BoneMaterialOptions o;
    o.gauss_points = 3;
    const BoneMaterialResult r = hexmap::assign_bone_material(mesh, ct, o);
    const auto e_of = [&](double hu) {
        return std::max(o.min_youngs_modulus, o.power_c * std::pow(std::max(0.0, o.calibration_b * hu), o.power_d));
    };

    // Elements near the surface against deep ones, by the signed distance of their centres.
    double near_sum = 0, deep_sum = 0;
    int near_n = 0, deep_n = 0;
    // Elements whose every integration point is interpolated from voxels of one zone.
    std::map<double, int> pure;
    std::map<double, double> pure_worst;
    std::vector<double> gp, gw;
    hexmap::gauss_legendre_unit(o.gauss_points, gp, gw);
    for (std::size_t e = 0; e < mesh.elements.size(); ++e) {
        const hexmap::hex::Corners c = hexmap::hex::corners_of(mesh.points, mesh.elements[e]);
        const Vec3 centre = hexmap::hex::trilinear(c, 0.5, 0.5, 0.5);
        const double sd = dist->EvaluateFunction(centre.x(), centre.y(), centre.z());
        if (sd < -0.3 && sd > -shell + 0.3) {
            near_sum += r.youngs_modulus[e];
            ++near_n;
        } else if (sd < -shell - 1) {
            deep_sum += r.youngs_modulus[e];
            ++deep_n;
        }
        std::set<float> seen;
        for (double a : gp)
            for (double b : gp)
                for (double k : gp) {
                    const Vec3 u = ct.index_of(hexmap::hex::trilinear(c, a, b, k));
                    int i0[3];
                    for (int d = 0; d < 3; ++d)
                        i0[d] = std::clamp(static_cast<int>(std::floor(u[d])), 0, ct.dims[d] - 2);
                    for (int q = 0; q < 8; ++q)
                        seen.insert(ct.at(i0[0] + (q & 1), i0[1] + (q >> 1 & 1), i0[2] + (q >> 2 & 1)));
                }
        if (seen.size() == 1) {
            const double hu = *seen.begin();
            ++pure[hu];
            pure_worst[hu] = std::max(pure_worst[hu], std::abs(r.youngs_modulus[e] - e_of(hu)) / e_of(hu));
        }
    }
    ASSERT_GT(near_n, 20);
    ASSERT_GT(deep_n, 20);
    const double near_mean = near_sum / near_n, deep_mean = deep_sum / deep_n;
    std::printf("%zu elements, %zu materials; near the surface (%d) %.0f MPa, deep (%d) %.0f MPa; zones E %.0f / %.0f MPa\n",
                mesh.elements.size(), r.bins.size(), near_n, near_mean, deep_n, deep_mean, e_of(cortical),
                e_of(trabecular));
    EXPECT_GT(near_mean, 2 * deep_mean);
    for (double hu : {cortical, trabecular, outside}) {
        EXPECT_GT(pure[hu], 10) << hu << " HU";
        EXPECT_LT(pure_worst[hu], 0.01) << hu << " HU";
        std::printf("  %5.0f HU: %d elements entirely in the zone, worst relative error %.1e\n", hu, pure[hu],
                    pure_worst[hu]);
    }
}

/// Node ids (0-based) of the nodes at z = value.
std::vector<int> nodes_at_z(const HexMesh& m, double z)
{
    std::vector<int> r;
    for (std::size_t i = 0; i < m.points.size(); ++i)
        if (std::abs(m.points[i].z() - z) < 1e-9)
            r.push_back(static_cast<int>(i));
    return r;
}

/// A beam 4 x 4 x 40 mm of 2 x 2 x 10 hexes, HU rising linearly along it, on rollers at z = 0
/// (only z fixed there, plus two nodes against rigid motion), pulled at z = 40: the end moves by
/// the sum over slices of F dz / (E A), E the modulus of the slice's material bin.
TEST(BoneMaterialCcxSlow, BeamWithBinnedMaterialsStretchesByItsSlicesCompliance)
{
    int status = 0;
    if (hexmap::test::run_command("command -v ccx 2>/dev/null", status).empty() || status != 0)
        GTEST_SKIP() << "ccx (CalculiX) is not on PATH: skipped";
    const fs::path dir = hexmap::test::fresh_test_dir("hexmap_material_ccx");
    const double len = 40, side = 4, force = 200;
    const HexMesh mesh = hexmap::test::make_grid_mesh(2, 2, 10, Vec3(0, 0, 0), Vec3(side, side, len));
    const ScalarImage ct = make_ct(Vec3(-1, -1, -1), Vec3(side + 1, side + 1, len + 1), 0.5,
                                   [](const Vec3& p) { return 200 + 30 * p.z(); });
    BoneMaterialOptions o;
    o.bins = 4;
    const BoneMaterialResult r = hexmap::assign_bone_material(mesh, ct, o);
    ASSERT_EQ(r.bins.size(), 4u);

    hexmap::io::FeExportOptions fo;
    fo.materials = r.materials;
    hexmap::io::write_abaqus(dir / "beam.inp", mesh, fo);
    std::string deck;
    const std::vector<int> fixed = nodes_at_z(mesh, 0), loaded = nodes_at_z(mesh, len);
    auto nset = [&](const std::string& name, const std::vector<int>& ids) {
        deck += "*NSET, NSET=" + name + "\n";
        for (std::size_t i = 0; i < ids.size(); ++i)
            deck += std::to_string(ids[i] + 1) + ((i + 1) % 8 == 0 || i + 1 == ids.size() ? "\n" : ", ");
    };
    nset("BOTTOM", fixed);
    nset("TOP", loaded);
    // Node 1 is (0, 0, 0), node 3 is (side, 0, 0).
    deck += "*STEP\n*STATIC\n*BOUNDARY\nBOTTOM, 3, 3\n1, 1, 2\n3, 2, 2\n*CLOAD\n";
    for (int n : loaded)
        deck += std::to_string(n + 1) + ", 3, " + std::to_string(force / static_cast<double>(loaded.size())) + "\n";
    deck += "*NODE PRINT, NSET=TOP\nU\n*END STEP\n";
    std::ofstream(dir / "beam.inp", std::ios::app) << deck;
    const std::string log =
        hexmap::test::run_command("cd '" + dir.string() + "' && OMP_NUM_THREADS=1 ccx -i beam 2>&1", status);
    ASSERT_EQ(status, 0) << log;
    ASSERT_EQ(log.find("*ERROR"), std::string::npos) << log;

    // The loaded nodes' z displacements from the .dat file.
    std::ifstream dat(dir / "beam.dat");
    std::string line;
    bool in_block = false;
    double uz_sum = 0;
    int uz_n = 0;
    while (std::getline(dat, line)) {
        if (line.find("displacements (vx,vy,vz) for set TOP") != std::string::npos) {
            in_block = true;
            continue;
        }
        std::istringstream f(line);
        long long id = 0;
        double ux = 0, uy = 0, uz = 0;
        if (in_block && (f >> id >> ux >> uy >> uz)) {
            uz_sum += uz;
            ++uz_n;
        }
    }
    ASSERT_EQ(uz_n, static_cast<int>(loaded.size())) << log;
    const double uz = uz_sum / uz_n;
    // Slice k holds elements 4k..4k+3, all in one bin (E depends on z only).
    double expected = 0;
    for (int k = 0; k < 10; ++k)
        expected += force * (len / 10) / (r.bins[static_cast<std::size_t>(r.bin_of[static_cast<std::size_t>(4 * k)])].youngs_modulus *
                                          side * side);
    std::printf("end displacement %.6g mm, sum of the slices' compliance %.6g mm\n", uz, expected);
    EXPECT_NEAR(uz, expected, 0.03 * expected);
    fs::remove_all(dir);
}

TEST(BoneMaterialCli, WritesTheMeshWithItsMaterialsAndRefusesAnUncoveredMesh)
{
    const fs::path dir = hexmap::test::fresh_test_dir("hexmap_material_cli");
    const HexMesh mesh = hexmap::test::make_grid_mesh(6, 1, 1, Vec3(0, 0, 0), Vec3(30, 5, 5));
    hexmap::io::write_hex_mesh(dir / "mesh.vtu", mesh);
    // The CT as a MetaImage file.
    const ScalarImage ct = make_ct(Vec3(-1, -1, -1), Vec3(31, 6, 6), 0.5, [](const Vec3& p) { return 100 + 40 * p.x(); });
    vtkNew<vtkImageData> img;
    img->SetDimensions(ct.dims[0], ct.dims[1], ct.dims[2]);
    img->SetOrigin(ct.origin.x(), ct.origin.y(), ct.origin.z());
    img->SetSpacing(0.5, 0.5, 0.5);
    vtkNew<vtkFloatArray> a;
    a->SetNumberOfTuples(static_cast<vtkIdType>(ct.values.size()));
    for (std::size_t i = 0; i < ct.values.size(); ++i)
        a->SetValue(static_cast<vtkIdType>(i), ct.values[i]);
    img->GetPointData()->SetScalars(a);
    vtkNew<vtkMetaImageWriter> w;
    w->SetFileName((dir / "ct.mha").string().c_str());
    w->SetInputData(img);
    w->Write();

    const hexmap::test::CliOutcome ok = hexmap::test::run_hexmap(
        "material " + (dir / "mesh.vtu").string() + " --ct " + (dir / "ct.mha").string() + " --bins 3 -o " +
            (dir / "out.vtu").string() + " -o " + (dir / "out.inp").string() + " --report " + (dir / "materials.json").string(),
        dir);
    ASSERT_EQ(ok.code, 0) << ok.err;
    EXPECT_NE(ok.out.find("MAT_3"), std::string::npos) << ok.out;
    std::printf("%s", ok.out.c_str());
    const nlohmann::json j = nlohmann::json::parse(hexmap::test::slurp(dir / "materials.json"));
    ASSERT_EQ(j["materials"].size(), 3u);
    std::size_t count = 0;
    for (const auto& m : j["materials"])
        count += m["elements"].get<std::size_t>();
    EXPECT_EQ(count, mesh.elements.size());
    const hexmap::io::HexGrid g = hexmap::io::read_hex_grid(dir / "out.vtu");
    const auto it = std::find_if(g.cell_data.begin(), g.cell_data.end(),
                                 [](const hexmap::io::CellArray& c) { return c.name == "youngs_modulus"; });
    ASSERT_NE(it, g.cell_data.end());
    ASSERT_EQ(it->values.size(), mesh.elements.size());
    EXPECT_LT(it->values.front(), it->values.back());
    const std::string inp = hexmap::test::slurp(dir / "out.inp");
    for (int m = 1; m <= 3; ++m)
        EXPECT_NE(inp.find("*SOLID SECTION, ELSET=MAT_" + std::to_string(m) + ", MATERIAL=MAT_" + std::to_string(m)),
                  std::string::npos)
            << m;

    // A mesh away from the CT: invalid input (4), nothing written.
    HexMesh far = mesh;
    for (Vec3& p : far.points)
        p.x() += 100;
    hexmap::io::write_hex_mesh(dir / "far.vtu", far);
    const hexmap::test::CliOutcome bad = hexmap::test::run_hexmap(
        "material " + (dir / "far.vtu").string() + " --ct " + (dir / "ct.mha").string() + " -o " +
            (dir / "far.inp").string(),
        dir);
    EXPECT_EQ(bad.code, 4) << bad.err;
    EXPECT_NE(bad.err.find("does not cover"), std::string::npos) << bad.err;
    EXPECT_FALSE(fs::exists(dir / "far.inp"));
    const hexmap::test::CliOutcome missing = hexmap::test::run_hexmap(
        "material " + (dir / "mesh.vtu").string() + " --ct " + (dir / "nothing.mha").string() + " -o " +
            (dir / "m.inp").string(),
        dir);
    EXPECT_EQ(missing.code, 3) << missing.err;
    EXPECT_NE(missing.err.find("nothing.mha"), std::string::npos) << missing.err;
    EXPECT_FALSE(fs::exists(dir / "m.inp"));
    fs::remove_all(dir);
}

} // namespace
