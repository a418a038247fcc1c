// End to end: a hex mesh written by write_abaqus, given a material and an axial load, solved by
// CalculiX (`ccx`), and its displacements compared with F L / (E A); a cantilever in bending per
// element type (C3D8, C3D8I, C3D20R) against Timoshenko beam theory. Skipped when ccx is not on
// PATH. run_calculix_axial takes any HexMesh, so it serves for mapped bone meshes as well.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>

#include "fe_test_util.h"
#include "hexmap/algorithms/meshing/quadratic.h"
#include "hexmap/algorithms/pipeline.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/io/fe_export.h"
#include "hexmap/io/io.h"
#include "test_data.h"

namespace hexmap::test {

namespace fs = std::filesystem;

/// An axial load case: nodes at the lowest z fixed in x, y, z; nodes at the highest z sharing a
/// force along z equally.
struct CalculixAxialCase {
    double youngs_modulus = 17000; ///< MPa (cortical bone)
    double poisson_ratio = 0.3;
    double total_force_z = -1000; ///< N, sum over the loaded nodes
    /// Nodes within this distance of the lowest / highest z form the fixed / loaded end, mm;
    /// <= 0: 1e-6 of the z extent (the end faces of a beam).
    double end_band = 0;
    bool reduced_integration = false; ///< C3D8R instead of C3D8
    /// Pressure on the exported `*SURFACE` OUTER (every boundary face), MPa; 0: none.
    double outer_pressure = 0;
};

/// What came out of a CalculiX run.
struct CalculixRun {
    std::string skipped;                ///< non-empty: why ccx did not run
    int exit_code = -1;                 ///< of ccx
    std::string log;                    ///< ccx's standard output and error
    std::vector<int> fixed, loaded;     ///< 0-based node indices
    std::map<int, Vec3> displacement;   ///< of the loaded nodes, by 0-based index, mm
    Vec3 reaction = Vec3::Constant(std::nan("")); ///< total reaction force on the fixed nodes, N
};

namespace detail {

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Appends a node set, 16 ids a line.
void append_nset(std::string& out, const std::string& name, const std::vector<int>& nodes)
{
    out += "*NSET, NSET=" + name + "\n";
    for (std::size_t i = 0; i < nodes.size(); ++i)
        out += std::to_string(nodes[i] + 1) + ((i + 1) % 16 == 0 || i + 1 == nodes.size() ? "\n" : ", ");
}

/// Parses the blocks of a ccx `.dat` file that start with a line containing `header`: each
/// following line "id v1 v2 v3" until a blank line after the first value line.
std::vector<std::pair<long long, Vec3>> dat_block(const std::string& dat, const std::string& header)
{
    std::vector<std::pair<long long, Vec3>> out;
    std::stringstream in(dat);
    std::string line;
    bool inside = false;
    while (std::getline(in, line)) {
        if (line.find(header) != std::string::npos) {
            inside = true;
            continue;
        }
        if (!inside)
            continue;
        std::stringstream fields(line);
        std::vector<std::string> t;
        for (std::string s; fields >> s;)
            t.push_back(s);
        if (t.empty()) {
            if (!out.empty())
                inside = false;
            continue;
        }
        const bool totals = t.size() == 3;
        if (!totals && t.size() != 4) {
            inside = false;
            continue;
        }
        const std::size_t o = totals ? 0 : 1;
        out.emplace_back(totals ? -1 : std::stoll(t[0]),
                         Vec3(std::stod(t[o]), std::stod(t[o + 1]), std::stod(t[o + 2])));
    }
    return out;
}

} // namespace detail

/// Writes `mesh` to `dir`/axial.inp with write_abaqus, appends an elastic material, fixes the
/// lowest-z nodes, loads the highest-z nodes, runs `ccx -i axial` in `dir` and reads the loaded
/// nodes' displacements and the total reaction from axial.dat.
CalculixRun run_calculix_axial(const HexMesh& mesh, const fs::path& dir, const CalculixAxialCase& c = {})
{
    CalculixRun r;
    int status = 0;
    if (run_command("command -v ccx 2>/dev/null", status).empty() || status != 0) {
        r.skipped = "ccx (CalculiX) is not on PATH";
        return r;
    }
    const BoundingBox box = bounding_box(mesh.points);
    const double band = c.end_band > 0 ? c.end_band : 1e-6 * (box.max.z() - box.min.z());
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        if (mesh.points[i].z() <= box.min.z() + band)
            r.fixed.push_back(static_cast<int>(i));
        if (mesh.points[i].z() >= box.max.z() - band)
            r.loaded.push_back(static_cast<int>(i));
    }
    if (r.fixed.empty() || r.loaded.empty()) {
        r.skipped = "no node at one end of the mesh";
        return r;
    }

    const fs::path inp = dir / "axial.inp";
    io::FeExportOptions o;
    o.reduced_integration = c.reduced_integration;
    io::write_abaqus(inp, mesh, o);

    std::string deck;
    char num[64];
    deck += "*MATERIAL, NAME=BONE\n*ELASTIC\n";
    std::snprintf(num, sizeof num, "%.9g, %.9g\n", c.youngs_modulus, c.poisson_ratio);
    deck += num;
    deck += "*SOLID SECTION, ELSET=ALL, MATERIAL=BONE\n";
    detail::append_nset(deck, "FIXED", r.fixed);
    detail::append_nset(deck, "LOADED", r.loaded);
    deck += "*STEP\n*STATIC\n*BOUNDARY\nFIXED, 1, 3\n";
    if (c.total_force_z != 0) {
        deck += "*CLOAD\n";
        for (int n : r.loaded) {
            std::snprintf(num, sizeof num, "%d, 3, %.12g\n", n + 1,
                          c.total_force_z / static_cast<double>(r.loaded.size()));
            deck += num;
        }
    }
    if (c.outer_pressure != 0) {
        std::snprintf(num, sizeof num, "*DSLOAD\nOUTER, P, %.12g\n", c.outer_pressure);
        deck += num;
    }
    deck += "*NODE PRINT, NSET=LOADED\nU\n*NODE PRINT, NSET=FIXED, TOTALS=ONLY\nRF\n";
    deck += "*NODE FILE\nU\n*EL FILE\nS\n*END STEP\n";
    {
        std::ofstream out(inp, std::ios::app);
        out << deck;
    }

    r.log = run_command("cd '" + dir.string() + "' && OMP_NUM_THREADS=1 ccx -i axial 2>&1", status);
    r.exit_code = status;
    const std::string dat = detail::slurp(dir / "axial.dat");
    for (const auto& [id, u] : detail::dat_block(dat, "displacements (vx,vy,vz) for set LOADED"))
        r.displacement[static_cast<int>(id) - 1] = u;
    const auto rf = detail::dat_block(dat, "total force (fx,fy,fz) for set FIXED");
    if (!rf.empty())
        r.reaction = rf.front().second;
    return r;
}


/// A cantilever along x: clamped at x = 0 (every node, every dof), a shear force along z at
/// x = L spread over the end face as a uniform traction by consistent nodal loads.
struct CantileverCase {
    io::FeElementType type = io::FeElementType::c3d8;
    int nx = 20, ny = 2, nz = 2;       ///< elements along the beam, across, through the thickness
    double length = 100, width = 10, height = 10; ///< mm
    double youngs_modulus = 17000;     ///< MPa
    double poisson_ratio = 0.3;
    double force = 100;                ///< N, along +z
};

/// The result of a cantilever run.
struct CantileverRun {
    std::string skipped;
    int exit_code = -1;
    std::string log;
    std::size_t tip_nodes = 0;
    double mean_tip_deflection = std::nan(""); ///< mean u_z over the end face's nodes, mm
    double timoshenko = 0;                     ///< P L^3 / (3 E I) + P L / (k G A), k = 5/6, mm
    Vec3 reaction = Vec3::Constant(std::nan(""));
    double applied = 0;                        ///< sum of the nodal loads, N
};

/// Writes the cantilever with abaqus_text (material and node sets through FeExportOptions),
/// appends the step, runs ccx in `dir`.
CantileverRun run_calculix_cantilever(const CantileverCase& c, const fs::path& dir)
{
    CantileverRun r;
    int status = 0;
    if (run_command("command -v ccx 2>/dev/null", status).empty() || status != 0) {
        r.skipped = "ccx (CalculiX) is not on PATH";
        return r;
    }
    const HexMesh mesh = make_grid_mesh(c.nx, c.ny, c.nz, Vec3(0, -c.width / 2, -c.height / 2),
                                        Vec3(c.length, c.width / 2, c.height / 2));
    io::FeExportOptions o;
    o.element_type = c.type;
    if (io::is_quadratic(c.type))
        o.mid_edge = make_mid_edge_nodes(mesh).nodes;
    io::FeMaterial steel{"BEAM", c.youngs_modulus, c.poisson_ratio, 0, {}};
    for (std::size_t e = 0; e < mesh.elements.size(); ++e)
        steel.elements.push_back(static_cast<int>(e));
    o.materials = {steel};
    io::FeRegion fixed{"FIXED", {}, {}, {}}, tip{"TIP", {}, {}, {}};
    const double band = 1e-9 * c.length;
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        if (mesh.points[i].x() < band)
            fixed.nodes.push_back(static_cast<int>(i));
        if (mesh.points[i].x() > c.length - band)
            tip.nodes.push_back(static_cast<int>(i));
    }
    o.regions = {fixed, tip};

    // Consistent nodal loads of a uniform traction t on each end face of area a: a t / 4 at the
    // corners of a 4-node face; -a t / 12 at the corners and a t / 3 at the mid-sides of an 8-node
    // face (the integrals of the serendipity shape functions over the face).
    const double traction = c.force / (c.width * c.height);
    std::map<long long, double> load; // 1-based node -> force along z, N
    const long long n = static_cast<long long>(mesh.points.size());
    for (const auto& [e, f] : io::boundary_faces(mesh)) {
        const Hex& h = mesh.elements[static_cast<std::size_t>(e)];
        const auto& local = hex::faces[static_cast<std::size_t>(f)];
        bool at_tip = true;
        for (int k : local)
            at_tip = at_tip && mesh.points[static_cast<std::size_t>(h[static_cast<std::size_t>(k)])].x() > c.length - band;
        if (!at_tip)
            continue;
        const Vec3 p0 = mesh.points[static_cast<std::size_t>(h[static_cast<std::size_t>(local[0])])];
        const Vec3 p2 = mesh.points[static_cast<std::size_t>(h[static_cast<std::size_t>(local[2])])];
        const double share = traction * std::abs((p2 - p0).y() * (p2 - p0).z()); // the faces are rectangles in y, z
        for (std::size_t k = 0; k < 4; ++k) {
            const long long corner = h[static_cast<std::size_t>(local[k])] + 1;
            if (!io::is_quadratic(c.type)) {
                load[corner] += share / 4;
                continue;
            }
            load[corner] -= share / 12;
            const int a = local[k], b = local[(k + 1) % 4];
            for (std::size_t edge = 0; edge < 12; ++edge)
                if ((hex::edges[edge][0] == a && hex::edges[edge][1] == b) ||
                    (hex::edges[edge][0] == b && hex::edges[edge][1] == a))
                    load[n + o.mid_edge.of_element[static_cast<std::size_t>(e)][edge] + 1] += share / 3;
        }
    }

    std::string deck = io::abaqus_text(mesh, o, "cantilever.inp");
    deck += "*STEP\n*STATIC\n*BOUNDARY\nFIXED, 1, 3\n*CLOAD\n";
    char num[64];
    for (const auto& [id, fz] : load) {
        std::snprintf(num, sizeof num, "%lld, 3, %.15g\n", id, fz);
        deck += num;
        r.applied += fz;
    }
    deck += "*NODE PRINT, NSET=TIP\nU\n*NODE PRINT, NSET=FIXED, TOTALS=ONLY\nRF\n*END STEP\n";
    {
        std::ofstream out(dir / "cantilever.inp");
        out << deck;
    }
    r.log = run_command("cd '" + dir.string() + "' && OMP_NUM_THREADS=1 ccx -i cantilever 2>&1", status);
    r.exit_code = status;
    const std::string dat = detail::slurp(dir / "cantilever.dat");
    const auto u = detail::dat_block(dat, "displacements (vx,vy,vz) for set TIP");
    double sum = 0;
    for (const auto& [id, d] : u)
        sum += d.z();
    r.tip_nodes = u.size();
    if (!u.empty())
        r.mean_tip_deflection = sum / static_cast<double>(u.size());
    const auto rf = detail::dat_block(dat, "total force (fx,fy,fz) for set FIXED");
    if (!rf.empty())
        r.reaction = rf.front().second;
    const double inertia = c.width * std::pow(c.height, 3) / 12, area = c.width * c.height;
    const double shear_modulus = c.youngs_modulus / (2 * (1 + c.poisson_ratio));
    r.timoshenko = c.force * std::pow(c.length, 3) / (3 * c.youngs_modulus * inertia) +
                   c.force * c.length / (5.0 / 6.0 * shear_modulus * area);
    return r;
}

} // namespace hexmap::test

namespace {

namespace fs = std::filesystem;
using hexmap::Vec3;

class CalculixSlow : public ::testing::Test {
protected:
    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               ("hexmap_ccx_test_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

/// A beam standing in for a long bone: 10 x 10 x 60 mm, 4 x 4 x 20 hexes, in two blocks.
hexmap::HexMesh beam()
{
    hexmap::HexMesh m = hexmap::test::make_grid_mesh(4, 4, 20, Vec3(-5, -5, 0), Vec3(5, 5, 60));
    for (std::size_t e = 0; e < m.elements.size(); ++e)
        m.block_of.push_back(e < m.elements.size() / 2 ? 0 : 1);
    return m;
}

void expect_axial_shortening(const hexmap::HexMesh& m, const fs::path& dir, bool reduced)
{
    hexmap::test::CalculixAxialCase c;
    c.reduced_integration = reduced;
    const auto r = hexmap::test::run_calculix_axial(m, dir, c);
    if (!r.skipped.empty())
        GTEST_SKIP() << r.skipped << ": skipped";
    ASSERT_EQ(r.exit_code, 0) << r.log;
    EXPECT_EQ(r.log.find("*ERROR"), std::string::npos) << r.log;
    ASSERT_EQ(r.loaded.size(), 25u);
    ASSERT_EQ(r.fixed.size(), 25u);
    ASSERT_EQ(r.displacement.size(), r.loaded.size()) << hexmap::test::detail::slurp(dir / "axial.dat");

    const double length = 60, area = 100;
    const double expected = std::abs(c.total_force_z) * length / (c.youngs_modulus * area);
    double mean = 0, lo = 0, hi = -1e300;
    lo = 1e300;
    for (const auto& [n, u] : r.displacement) {
        EXPECT_LT(u.z(), 0.0) << "node " << n + 1;
        mean += u.z();
        lo = std::min(lo, u.z());
        hi = std::max(hi, u.z());
    }
    mean /= static_cast<double>(r.displacement.size());
    std::cout << "[ CCX      ] " << (reduced ? "C3D8R" : "C3D8") << ": loaded end u_z mean " << mean << " mm (min "
              << lo << ", max " << hi << "), F L/(E A) = " << expected << " mm, ratio " << -mean / expected
              << "; reaction " << r.reaction.transpose() << " N\n";
    EXPECT_GT(-mean, expected / 2);
    EXPECT_LT(-mean, expected * 2);
    // The fixed end carries the load back.
    EXPECT_NEAR(r.reaction.z(), -c.total_force_z, 1e-6 * std::abs(c.total_force_z));
    EXPECT_NEAR(r.reaction.x(), 0.0, 1e-6 * std::abs(c.total_force_z));
}

TEST_F(CalculixSlow, BeamShortensByFLOverEA)
{
    expect_axial_shortening(beam(), dir_, false);
}

TEST_F(CalculixSlow, BeamShortensByFLOverEAReducedIntegration)
{
    expect_axial_shortening(beam(), dir_, true);
}

TEST_F(CalculixSlow, PressureOnOuterSurfaceCompressesTheBeam)
{
    // Checks the exported face labels inside CalculiX: a pressure p on every face of *SURFACE
    // OUTER is a hydrostatic load, so the beam shortens by about p (1 - 2 nu) L / E (exactly so
    // without the fixed end's lateral restraint). CalculiX reports as reaction the internal force
    // at the fixed nodes, which balances the pressure on the other end: (0, 0, p A).
    hexmap::test::CalculixAxialCase c;
    c.total_force_z = 0;
    c.outer_pressure = 10;
    const auto r = hexmap::test::run_calculix_axial(beam(), dir_, c);
    if (!r.skipped.empty())
        GTEST_SKIP() << r.skipped << ": skipped";
    ASSERT_EQ(r.exit_code, 0) << r.log;
    EXPECT_EQ(r.log.find("*ERROR"), std::string::npos) << r.log;
    ASSERT_EQ(r.displacement.size(), r.loaded.size());
    const double expected = c.outer_pressure * (1 - 2 * c.poisson_ratio) * 60 / c.youngs_modulus;
    double mean = 0;
    for (const auto& [n, u] : r.displacement) {
        EXPECT_LT(u.z(), 0.0) << "node " << n + 1;
        mean += u.z();
    }
    mean /= static_cast<double>(r.displacement.size());
    std::cout << "[ CCX      ] pressure " << c.outer_pressure << " MPa on OUTER: loaded end u_z mean " << mean
              << " mm, p (1 - 2 nu) L / E = " << expected << " mm, ratio " << -mean / expected << "; reaction "
              << r.reaction.transpose() << " N\n";
    EXPECT_GT(-mean, expected / 2);
    EXPECT_LT(-mean, expected * 2);
    const double end_force = c.outer_pressure * 100; // N, on the 10 x 10 mm end face
    EXPECT_NEAR(r.reaction.z(), end_force, 1e-6 * end_force);
    EXPECT_NEAR(r.reaction.x(), 0.0, 1e-6 * end_force);
    EXPECT_NEAR(r.reaction.y(), 0.0, 1e-6 * end_force);
}

TEST_F(CalculixSlow, InvertedElementsAreRejectedByCalculix)
{
    // The run above passes only if the exported node order is the one CalculiX expects: a
    // mirrored mesh (every element inside out) must fail.
    hexmap::HexMesh m = beam();
    for (Vec3& q : m.points)
        q.x() = -q.x();
    const auto r = hexmap::test::run_calculix_axial(m, dir_);
    if (!r.skipped.empty())
        GTEST_SKIP() << r.skipped << ": skipped";
    const bool failed = r.exit_code != 0 || r.log.find("*ERROR") != std::string::npos;
    EXPECT_TRUE(failed) << r.log;
    EXPECT_NE(r.log.find("jacobian"), std::string::npos) << r.log;
    const auto at = r.log.find("*ERROR");
    if (at != std::string::npos)
        std::cout << "[ CCX      ] mirrored mesh, exit " << r.exit_code << ": "
                  << r.log.substr(at, r.log.find('\n', at) - at) << "\n";
    EXPECT_TRUE(r.displacement.empty());
}

// A real bone mesh: the IA-FEMesh template mapped onto the bundled phalanx, meshed and improved
// by hexmap, exported to Abaqus, compressed along its long axis by CalculiX.
TEST_F(CalculixSlow, MappedPhalanxMeshSolvesInCompression)
{
    namespace t = hexmap::test;
    hexmap::BlockStructure blocks = hexmap::io::read_blocks(t::example_dir() / "1P_4Box_Gaus05Hypercube.vtk");
    hexmap::TriangleSurface tsurf =
        hexmap::io::read_surface(t::example_dir() / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    hexmap::TriangleSurface target = hexmap::io::read_surface(t::example_dir() / "opensim_mobl_r_index_proximal.stl");
    hexmap::prepare_surface(tsurf, "template surface");
    hexmap::prepare_surface(target, "target");
    hexmap::PipelineOptions o;
    o.elements = 3000;
    const hexmap::PipelineResult r = hexmap::run_pipeline(blocks, &tsurf, target, o);
    ASSERT_EQ(r.failed_stage, hexmap::PipelineStage::none) << r.failure;
    // Long axis along z, so the load case's ends are the bone's ends.
    hexmap::HexMesh m = r.mesh.mesh;
    const hexmap::PrincipalFrame f = hexmap::principal_frame(m.points);
    hexmap::Mat3 to_local;
    to_local.row(0) = f.axes.col(1).transpose();
    to_local.row(1) = f.axes.col(2).transpose();
    to_local.row(2) = f.axes.col(0).transpose(); // a cyclic permutation keeps the orientation
    double zmin = 1e300, zmax = -1e300;
    for (hexmap::Vec3& p : m.points) {
        p = to_local * (p - f.centroid);
        zmin = std::min(zmin, p.z());
        zmax = std::max(zmax, p.z());
    }
    t::CalculixAxialCase c;
    c.end_band = 1.0; // mm of each end
    const auto run = t::run_calculix_axial(m, dir_, c);
    if (!run.skipped.empty())
        GTEST_SKIP() << run.skipped << ": skipped";
    ASSERT_EQ(run.exit_code, 0) << run.log;
    EXPECT_EQ(run.log.find("*ERROR"), std::string::npos) << run.log;
    ASSERT_FALSE(run.displacement.empty());
    double mean = 0;
    for (const auto& [n, u] : run.displacement)
        mean += u.z();
    mean /= static_cast<double>(run.displacement.size());
    const double length = zmax - zmin, area = r.quality_improved.total_volume / length;
    const double estimate = std::abs(c.total_force_z) * length / (c.youngs_modulus * area);
    std::cout << "[ CCX      ] mapped phalanx, " << m.elements.size() << " elements: loaded end u_z mean " << mean
              << " mm, F L/(E A_mean) = " << estimate << " mm; reaction " << run.reaction.transpose() << " N\n";
    EXPECT_LT(mean, 0.0); // compressed
    // A bone is no prism (ends wider than the shaft, load spread over an end band): the order of
    // magnitude is what can be asserted.
    EXPECT_GT(-mean, estimate / 5);
    EXPECT_LT(-mean, estimate * 5);
    EXPECT_NEAR(run.reaction.z(), -c.total_force_z, 1e-6 * std::abs(c.total_force_z));
}

// A cantilever, L = 100 mm, 10 x 10 mm section, tip shear force: C3D8 locks in bending (too
// stiff), C3D8I and C3D20R come within 2% of Timoshenko beam theory.
TEST_F(CalculixSlow, CantileverTipDeflectionByElementType)
{
    namespace t = hexmap::test;
    using hexmap::io::FeElementType;
    struct Case {
        const char* name;
        FeElementType type;
        int nx, ny, nz;
        double max_error; // relative to Timoshenko; negative: must be stiffer by more than -max_error
    };
    const std::vector<Case> cases{
        {"C3D8", FeElementType::c3d8, 20, 2, 2, -0.05},
        {"C3D8I", FeElementType::c3d8i, 20, 2, 2, 0.02},
        {"C3D20R", FeElementType::c3d20r, 10, 1, 2, 0.02},
        {"C3D20", FeElementType::c3d20, 10, 1, 2, 0.02},
    };
    for (const Case& k : cases) {
        t::CantileverCase c;
        c.type = k.type;
        c.nx = k.nx;
        c.ny = k.ny;
        c.nz = k.nz;
        const fs::path dir = dir_ / k.name;
        fs::create_directories(dir);
        const t::CantileverRun r = t::run_calculix_cantilever(c, dir);
        if (!r.skipped.empty())
            GTEST_SKIP() << r.skipped << ": skipped";
        ASSERT_EQ(r.exit_code, 0) << k.name << "\n" << r.log;
        EXPECT_EQ(r.log.find("*ERROR"), std::string::npos) << k.name << "\n" << r.log;
        // End-face nodes: (ny + 1)(nz + 1) corners, plus ny (nz + 1) + nz (ny + 1) mid-sides.
        const std::size_t corners = static_cast<std::size_t>((k.ny + 1) * (k.nz + 1));
        const std::size_t mids = hexmap::io::is_quadratic(k.type)
                                     ? static_cast<std::size_t>(k.ny * (k.nz + 1) + k.nz * (k.ny + 1))
                                     : 0;
        ASSERT_EQ(r.tip_nodes, corners + mids) << k.name;
        const double error = r.mean_tip_deflection / r.timoshenko - 1;
        std::cout << "[ CCX      ] cantilever " << k.name << ", " << k.nx << " x " << k.ny << " x " << k.nz
                  << " elements: mean tip deflection " << r.mean_tip_deflection << " mm, Timoshenko "
                  << r.timoshenko << " mm, error " << 100 * error << "%; reaction z " << r.reaction.z()
                  << " N of " << r.applied << " N\n";
        EXPECT_NEAR(r.applied, c.force, 1e-9 * c.force) << k.name;
        EXPECT_NEAR(r.reaction.z(), -c.force, 1e-6 * c.force) << k.name;
        if (k.max_error > 0) {
            EXPECT_LT(std::abs(error), k.max_error) << k.name;
        } else {
            EXPECT_LT(error, k.max_error) << k.name << " should lock (be too stiff) in bending";
        }
    }
}

} // namespace
