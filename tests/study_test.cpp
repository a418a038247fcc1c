// Studies: regions picked by shapes, the template's frame carried onto a subject by the node
// ids, study files read and refused, nodal forces and the CalculiX deck.
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMetaImageWriter.h>
#include <vtkNew.h>
#include <vtkPointData.h>

#include "cli_runner.h"
#include "fe_test_util.h"
#include "hexmap/algorithms/pipeline.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/algorithms/registration/mirror.h"
#include "hexmap/algorithms/templates/voxel_blocks.h"
#include "hexmap/io/io.h"
#include "hexmap/algorithms/study/frame.h"
#include "hexmap/algorithms/study/regions.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/hex.h"
#include "hexmap/workflow/calculix.h"
#include "hexmap/workflow/study.h"
#include "test_data.h"

namespace {

using hexmap::HexMesh;
using hexmap::Mat3;
using hexmap::RegionShape;
using hexmap::Vec3;
using nlohmann::json;

HexMesh bar() { return hexmap::test::make_grid_mesh(2, 2, 10, Vec3(0, 0, 0), Vec3(10, 10, 100)); }

TEST(RegionTest, EndOfTheMeshAlongAnAxis)
{
    const HexMesh m = bar();
    RegionShape s;
    s.kind = RegionShape::Kind::end;
    s.axis = Vec3(0, 0, 2); // any length
    s.length = 24;          // nodes at z = 0, 10, 20
    const auto low = hexmap::select_region(m, "LOW", s);
    EXPECT_EQ(low.nodes.size(), 27u);
    EXPECT_EQ(low.elements.size(), 8u); // centroids at z = 5, 15
    for (int n : low.nodes)
        EXPECT_LE(m.points[static_cast<std::size_t>(n)].z(), 24.0);
    // Boundary faces with their centroid in: the bottom (4), the sides of the two lowest layers (16).
    EXPECT_EQ(low.faces.size(), 20u);
    s.at_max = true;
    const auto high = hexmap::select_region(m, "HIGH", s, hexmap::RegionNodes::surface);
    // Boundary nodes at z = 80, 90, 100: the 9 of the top face, and the ring of 8 of each layer below.
    EXPECT_EQ(high.nodes.size(), 9u + 8u + 8u);
}

TEST(RegionTest, ShapesAndRefusals)
{
    const HexMesh m = bar();
    RegionShape sphere;
    sphere.kind = RegionShape::Kind::sphere;
    sphere.center = Vec3(5, 5, 50);
    sphere.radius = 0.5;
    EXPECT_EQ(hexmap::select_region(m, "MID", sphere).nodes.size(), 1u);
    RegionShape half;
    half.kind = RegionShape::Kind::half_space;
    half.point = Vec3(0, 0, 95);
    half.normal = Vec3(0, 0, 1);
    EXPECT_EQ(hexmap::select_region(m, "TOP", half).nodes.size(), 9u);
    RegionShape box;
    box.kind = RegionShape::Kind::box;
    box.min = Vec3(-1, -1, -1);
    box.max = Vec3(11, 11, 101);
    const auto all = hexmap::select_region(m, "ALL_OF_IT", box);
    EXPECT_EQ(all.nodes.size(), m.points.size());
    EXPECT_EQ(all.elements.size(), m.elements.size());

    EXPECT_THROW(hexmap::select_region(m, "1BAD", box), hexmap::InvalidInput);
    EXPECT_THROW(hexmap::select_region(m, "has space", box), hexmap::InvalidInput);
    sphere.radius = 0;
    EXPECT_THROW(hexmap::select_region(m, "S", sphere), hexmap::InvalidInput);
    half.normal = Vec3::Zero();
    EXPECT_THROW(hexmap::select_region(m, "H", half), hexmap::InvalidInput);
    box.min = Vec3(20, 0, 0);
    EXPECT_THROW(hexmap::select_region(m, "B", box), hexmap::InvalidInput);
}

Mat3 rotation_about(const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(); }

TEST(SubjectFrameTest, RotatedScaledAndMirroredCopiesGiveTheirFrame)
{
    const HexMesh m = hexmap::test::make_grid_mesh(3, 2, 5, Vec3(0, 0, 0), Vec3(30, 20, 80));
    const Mat3 r = rotation_about(Vec3(1, 2, 3), 0.7);
    const Vec3 t(5, -7, 12);
    struct Case {
        const char* name;
        Mat3 map;
        double scale;
        bool mirrored;
    };
    const Mat3 mirror_x = Vec3(-1, 1, 1).asDiagonal();
    for (const Case& c : {Case{"rotation", r, 1.0, false}, Case{"scaled_rotation", r, 1.3, false},
                          Case{"mirror_image", r * mirror_x, 0.9, true}}) {
        std::vector<Vec3> subject;
        for (const Vec3& p : m.points)
            subject.push_back(c.scale * (c.map * p) + t);
        const auto f = hexmap::fit_subject_frame(m.points, subject);
        EXPECT_EQ(f.mirrored, c.mirrored) << c.name;
        EXPECT_NEAR(f.scale, c.scale, 1e-9) << c.name;
        EXPECT_LT((f.rotation - c.map).norm(), 1e-9) << c.name;
        EXPECT_LT(f.rms_residual, 1e-9) << c.name;
        EXPECT_LT((f.direction(Vec3::UnitZ()) - c.map * Vec3::UnitZ()).norm(), 1e-9) << c.name;
    }
    EXPECT_THROW(hexmap::fit_subject_frame(m.points, std::vector<Vec3>(3)), hexmap::InvalidInput);
    const std::vector<Vec3> line{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)};
    EXPECT_THROW(hexmap::fit_subject_frame(line, line), hexmap::InvalidInput);
}

json bar_study()
{
    return json::parse(R"({
      "name": "bar_bending",
      "element_type": "c3d8i",
      "material": {"youngs_modulus": 10000, "poisson_ratio": 0.25},
      "regions": {
        "BASE": {"end": {"axis": [0, 0, 1], "side": "min", "length": 1}},
        "TIP": {"end": {"axis": [0, 0, 1], "side": "max", "length": 1}}
      },
      "boundary": [{"region": "BASE", "fix": "xyz"}],
      "loads": [{"region": "TIP", "force": [100, 0, -50]}]
    })");
}

TEST(StudyFileTest, ReadsAStudy)
{
    const auto s = hexmap::workflow::parse_study(bar_study(), "bar.json");
    EXPECT_EQ(s.name, "bar_bending");
    EXPECT_EQ(s.element_type, hexmap::io::FeElementType::c3d8i);
    EXPECT_DOUBLE_EQ(s.youngs_modulus, 10000);
    ASSERT_EQ(s.regions.size(), 2u);
    ASSERT_EQ(s.boundary.size(), 1u);
    ASSERT_EQ(s.loads.size(), 1u);
    EXPECT_EQ(s.loads[0].force, Vec3(100, 0, -50));
}

TEST(StudyFileTest, RefusesBadStudiesNamingTheKey)
{
    struct Case {
        const char* name;
        const char* pointer; // JSON pointer to change
        json value;          // null: remove
        const char* expected;
    };
    const Case cases[] = {
        {"unknown_key", "/loadz", json(1), "loadz"},
        {"no_regions", "/regions", json(), "regions"},
        {"no_boundary", "/boundary", json::array(), "boundary"},
        {"boundary_on_unknown_region", "/boundary/0/region", json("NOPE"), "NOPE"},
        {"load_on_unknown_region", "/loads/0/region", json("NOPE"), "NOPE"},
        {"force_not_a_vector", "/loads/0/force", json::array({1, 2}), "loads[0].force"},
        {"two_shapes", "/regions/TIP/box", json::parse(R"({"min":[0,0,0],"max":[1,1,1]})"), "exactly one shape"},
        {"bad_side", "/regions/BASE/end/side", json("bottom"), "side"},
        {"bad_element", "/element_type", json("c3d4"), "c3d4"},
        {"quadratic_element", "/element_type", json("c3d20r"), "linear elements"},
        {"typo_in_material", "/material/poison_ratio", json(0.45), "material.poison_ratio"},
        {"typo_in_boundary", "/boundary/0/fixed", json("z"), "boundary[0].fixed"},
        {"typo_in_load", "/loads/0/forse", json::array({1, 2, 3}), "loads[0].forse"},
        {"reserved_region_name", "/regions/BONE", json::parse(R"({"sphere":{"center":[0,0,0],"radius":1}})"), "BONE"},
        {"reserved_numbered_name", "/regions/mat_2", json::parse(R"({"sphere":{"center":[0,0,0],"radius":1}})"), "mat_2"},
        {"negative_modulus", "/material/youngs_modulus", json(-5), "youngs_modulus"},
        {"bad_direction", "/boundary/0/fix", json("xw"), "fix"},
        {"direction_twice", "/boundary/0/fix", json("xyzz"), "each once"},
    };
    for (const Case& c : cases) {
        json j = bar_study();
        const json::json_pointer p(c.pointer);
        if (c.value.is_null())
            j[p.parent_pointer()].erase(p.back());
        else
            j[p] = c.value;
        try {
            hexmap::workflow::parse_study(j, "bar.json");
            ADD_FAILURE() << c.name << ": accepted";
        } catch (const hexmap::InvalidInput& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find("bar.json"), std::string::npos) << c.name << ": " << what;
            EXPECT_NE(what.find(c.expected), std::string::npos) << c.name << ": " << what;
        }
    }
}

TEST(StudyDeckTest, ForcesSpreadByAreaSumToTheLoadTurnedIntoTheSubjectsFrame)
{
    const HexMesh ref = bar();
    const auto study = hexmap::workflow::parse_study(bar_study(), "bar.json");
    const auto regions = hexmap::workflow::pick_regions(study, ref);
    // The subject: the bar turned and mirrored; its tip force must turn with it.
    const Mat3 map = rotation_about(Vec3(0, 1, 0), 0.5) * Mat3(Vec3(-1, 1, 1).asDiagonal());
    HexMesh subject = ref;
    for (Vec3& p : subject.points)
        p = map * p + Vec3(1, 2, 3);
    const auto frame = hexmap::fit_subject_frame(ref.points, subject.points);
    ASSERT_TRUE(frame.mirrored);
    const auto forces = hexmap::workflow::nodal_forces(study.loads[0], regions[1], subject, frame);
    Vec3 sum = Vec3::Zero();
    for (const auto& [n, f] : forces)
        sum += f;
    EXPECT_LT((sum - map * Vec3(100, 0, -50)).norm(), 1e-9);
    // The tip region's faces are the 4 of the top (the sides' centroids lie 5 mm lower): the
    // centre node of the top takes a quarter of each, a quarter of the load; a corner 1/16.
    ASSERT_EQ(forces.size(), 9u);
    for (const auto& [n, f] : forces) {
        const int centre = 1 + 3 * (1 + 3 * 10), corner = 0 + 3 * (0 + 3 * 10);
        if (n == centre) {
            EXPECT_LT((f - map * Vec3(25, 0, -12.5)).norm(), 1e-9);
        }
        if (n == corner) {
            EXPECT_LT((f - map * Vec3(100, 0, -50) / 16.0).norm(), 1e-9);
        }
    }

    const std::string deck = hexmap::workflow::study_deck(study, regions, subject, frame);
    for (const char* needle : {"*ELEMENT, TYPE=C3D8I", "*NSET, NSET=BASE", "*NSET, NSET=TIP", "*MATERIAL, NAME=BONE",
                               "*SOLID SECTION", "*STEP", "*STATIC", "BASE, 1, 1", "BASE, 3, 3", "*CLOAD",
                               "*NSET, NSET=STUDY_HELD", "*NODE PRINT, NSET=STUDY_HELD, TOTALS=ONLY", "mirror image", "*END STEP"})
        EXPECT_NE(deck.find(needle), std::string::npos) << needle;

    HexMesh other = subject;
    other.points.pop_back();
    EXPECT_THROW(hexmap::workflow::study_deck(study, regions, other, frame), hexmap::InvalidInput);
}

} // namespace

namespace {

namespace fs = std::filesystem;

/// A mirror image of a mesh: points mirrored in x, each element's nodes in mirrored local order
/// (as `run --mirror-target` writes a mirrored subject), so that its volume stays positive.
HexMesh mirrored(const HexMesh& m, const Mat3& turn)
{
    HexMesh out = m;
    for (Vec3& p : out.points)
        p = turn * Vec3(-p.x(), p.y(), p.z());
    for (hexmap::Hex& h : out.elements)
        h = {h[1], h[0], h[3], h[2], h[5], h[4], h[7], h[6]};
    return out;
}

TEST(StudyDeckTest, RegionsCarriedOntoAMirroredSubjectKeepTheirFaces)
{
    const HexMesh ref = bar();
    const auto study = hexmap::workflow::parse_study(bar_study(), "bar.json");
    const auto regions = hexmap::workflow::pick_regions(study, ref);
    const HexMesh subject = mirrored(ref, Mat3::Identity());
    const auto carried = hexmap::workflow::carry_regions(regions, ref, subject);
    ASSERT_EQ(carried.size(), regions.size());
    for (std::size_t r = 0; r < regions.size(); ++r) {
        EXPECT_EQ(carried[r].nodes, regions[r].nodes);
        ASSERT_EQ(carried[r].faces.size(), regions[r].faces.size());
        for (std::size_t k = 0; k < regions[r].faces.size(); ++k) {
            const auto [e, f] = regions[r].faces[k];
            const auto [e2, f2] = carried[r].faces[k];
            EXPECT_EQ(e, e2);
            std::array<int, 4> a{}, b{};
            for (int i = 0; i < 4; ++i) {
                a[static_cast<std::size_t>(i)] = ref.elements[static_cast<std::size_t>(e)][static_cast<std::size_t>(hexmap::hex::faces[static_cast<std::size_t>(f)][static_cast<std::size_t>(i)])];
                b[static_cast<std::size_t>(i)] = subject.elements[static_cast<std::size_t>(e2)][static_cast<std::size_t>(hexmap::hex::faces[static_cast<std::size_t>(f2)][static_cast<std::size_t>(i)])];
            }
            std::sort(a.begin(), a.end());
            std::sort(b.begin(), b.end());
            EXPECT_EQ(a, b);
        }
    }
    HexMesh other = subject;
    std::swap(other.elements[0][0], other.elements[1][7]);
    EXPECT_THROW(hexmap::workflow::carry_regions(regions, ref, other), hexmap::InvalidInput);
}

class StudySolveTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        if (hexmap::workflow::find_calculix().empty())
            GTEST_SKIP() << "ccx (CalculiX) is not on PATH: skipped";
        dir_ = fs::temp_directory_path() / ("hexmap_study_test_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

// The bar as a cantilever: 100 N across its tip, C3D8I. Beam theory (Timoshenko): P L^3 / (3 E I)
// + P L / (k G A) = 4.0 + 0.03 mm. The same study on a turned mirror image of the bar must give
// the same figures, since the load turns with the template's frame.
TEST_F(StudySolveTest, CantileverBarMatchesBeamTheoryInAnyFrame)
{
    const HexMesh ref = bar();
    json j = bar_study();
    j["loads"][0]["force"] = json::array({100, 0, 0});
    const auto study = hexmap::workflow::parse_study(j, "bar.json");
    const auto r = hexmap::workflow::solve_study(study, ref, ref, dir_ / "same");
    ASSERT_TRUE(r.converged) << r.message;
    const double expected = 4.0 + 0.03;
    std::cout << "[ STUDY    ] cantilever C3D8I: max displacement " << r.max_displacement << " mm, beam theory "
              << expected << " mm; reaction balance " << r.balance << "; von Mises p95 " << r.von_mises_p95 << " MPa\n";
    EXPECT_NEAR(r.max_displacement, expected, 0.03 * expected);
    EXPECT_LT(r.balance, 1e-6);
    EXPECT_LT((r.reaction + Vec3(100, 0, 0)).norm(), 1e-4);
    EXPECT_GT(r.strain_energy, 0.0);
    // Strain energy equals the work of the load, P * (mean tip deflection) / 2, which is close to P d / 2.
    EXPECT_NEAR(r.strain_energy, 0.5 * 100 * r.max_displacement, 0.05 * 0.5 * 100 * r.max_displacement);
    for (const char* f : {"study.inp", "results.json", "results.vtu"})
        EXPECT_TRUE(fs::exists(dir_ / "same" / f)) << f;

    const HexMesh subject = mirrored(ref, rotation_about(Vec3(1, 1, 0), 1.1));
    const auto m = hexmap::workflow::solve_study(study, ref, subject, dir_ / "mirrored");
    ASSERT_TRUE(m.converged) << m.message;
    EXPECT_TRUE(m.frame.mirrored);
    EXPECT_NEAR(m.max_displacement, r.max_displacement, 1e-6 * r.max_displacement);
    EXPECT_NEAR(m.von_mises_p95, r.von_mises_p95, 1e-5 * r.von_mises_p95);
    EXPECT_LT(m.balance, 1e-6);

    // A region held twice (in z, then in x and y) is the same clamp: its reaction is counted once.
    json twice = j;
    twice["boundary"] = json::parse(R"([{"region": "BASE", "fix": "z"}, {"region": "BASE", "fix": "xy"}])");
    const auto t = hexmap::workflow::solve_study(hexmap::workflow::parse_study(twice, "bar.json"), ref, ref, dir_ / "twice");
    ASSERT_TRUE(t.converged) << t.message;
    EXPECT_LT(t.balance, 1e-6);
    EXPECT_NEAR(t.max_displacement, r.max_displacement, 1e-9 * r.max_displacement);

    // A solve that does not converge (ccx stopped at once) has no figures, not zeros.
    hexmap::workflow::SolveStudyOptions quick;
    quick.timeout = 1e-3;
    const auto stopped = hexmap::workflow::solve_study(study, ref, ref, dir_ / "stopped", quick);
    EXPECT_FALSE(stopped.converged);
    const json sj = json::parse(hexmap::test::slurp(dir_ / "stopped" / "results.json"));
    EXPECT_FALSE(sj["converged"].get<bool>());
    EXPECT_TRUE(sj["max_displacement_mm"].is_null());
    EXPECT_TRUE(sj["balance"].is_null());
    EXPECT_FALSE(fs::exists(dir_ / "stopped" / "results.vtu"));

    // No CalculiX: refused before anything is written.
    hexmap::workflow::SolveStudyOptions none;
    none.ccx = dir_ / "no-such-ccx";
    EXPECT_THROW(hexmap::workflow::solve_study(study, ref, ref, dir_ / "none", none), hexmap::IoError);
    EXPECT_FALSE(fs::exists(dir_ / "none"));

    // Results are not replaced unless asked.
    EXPECT_THROW(hexmap::workflow::solve_study(study, ref, ref, dir_ / "same"), hexmap::IoError);
    hexmap::workflow::SolveStudyOptions again;
    again.force = true;
    EXPECT_TRUE(hexmap::workflow::solve_study(study, ref, ref, dir_ / "same", again).converged);
}

} // namespace


namespace {

hexmap::TriangleSurface load_bone(const std::filesystem::path& p)
{
    hexmap::TriangleSurface s = hexmap::io::read_surface(p);
    hexmap::prepare_surface(s, p.string());
    return s;
}

/// Least-squares sphere through points (algebraic fit), refined on the points within 2 mm of it.
std::pair<Vec3, double> fit_sphere(std::vector<Vec3> pts)
{
    Vec3 c = Vec3::Zero();
    double radius = 0;
    for (int round = 0; round < 4; ++round) {
        Eigen::MatrixXd a(static_cast<Eigen::Index>(pts.size()), 4);
        Eigen::VectorXd b(static_cast<Eigen::Index>(pts.size()));
        for (std::size_t i = 0; i < pts.size(); ++i) {
            const auto k = static_cast<Eigen::Index>(i);
            a.row(k) << 2 * pts[i].x(), 2 * pts[i].y(), 2 * pts[i].z(), 1.0;
            b(k) = pts[i].squaredNorm();
        }
        const Eigen::Vector4d x = a.colPivHouseholderQr().solve(b);
        c = x.head<3>();
        radius = std::sqrt(x(3) + c.squaredNorm());
        std::vector<Vec3> near;
        for (const Vec3& p : pts)
            if (std::abs((p - c).norm() - radius) < 2.0)
                near.push_back(p);
        if (near.size() < 20)
            break;
        pts = near;
    }
    return {c, radius};
}

// The example study's HEAD and DISTAL regions, picked once on the TLEM2 template meshed on its own
// bone, land on the head and the distal end of every other femur (the left ones meshed mirrored):
// the head found on each subject's own surface by a sphere fit, the distal end by its long axis.
// The study is then solved on one of them.
TEST(StudySlow, FemurRegionsSitOnEverySubjectsHeadAndDistalEnd)
{
    HEXMAP_REQUIRE_SHARED(tlem, "femur/staple_TLEM2_MRI_femur_r.stl");
    const auto study = hexmap::workflow::read_study(fs::path(HEXMAP_SOURCE_DIR) / "examples/studies/femur_head_load.json");
    const hexmap::TriangleSurface ts = load_bone(tlem);
    hexmap::VoxelOptions vo;
    vo.block_size = 8;
    const auto t = hexmap::make_voxel_blocks(ts, vo);
    ASSERT_EQ(t.inverted_blocks, 0);
    const auto ref = hexmap::run_pipeline(t.blocks, &ts, ts);
    ASSERT_EQ(ref.failed_stage, hexmap::PipelineStage::none) << ref.failure;
    const HexMesh& reference = ref.mesh.mesh;
    const auto regions = hexmap::workflow::pick_regions(study, reference);
    ASSERT_EQ(regions.size(), 2u);
    const auto& distal = regions[0].name == "DISTAL" ? regions[0] : regions[1];
    const auto& head = regions[0].name == "HEAD" ? regions[0] : regions[1];
    ASSERT_GT(head.nodes.size(), 10u);
    ASSERT_GT(distal.nodes.size(), 100u);

    // Every other femur of the folder, the left ones (named *_l) mirrored onto the template's side.
    std::vector<fs::path> files;
    for (const auto& f : fs::directory_iterator(tlem.parent_path()))
        if (f.path().extension() == ".stl" && f.path() != tlem)
            files.push_back(f.path());
    std::sort(files.begin(), files.end());
    ASSERT_GE(files.size(), 2u);
    HexMesh solved;
    for (const fs::path& file : files) {
        const bool left = file.stem().string().size() > 2 && file.stem().string().substr(file.stem().string().size() - 2) == "_l";
        // A left femur is meshed mirrored, and its mesh mirrored back, as `run --mirror-target x`
        // writes it: a mirror image of the template, each element's nodes in mirrored order.
        const hexmap::TriangleSurface s = load_bone(file);
        const auto run = hexmap::run_pipeline(t.blocks, &ts, left ? hexmap::transformed(s, hexmap::mirror_transform(0)) : s);
        ASSERT_EQ(run.failed_stage, hexmap::PipelineStage::none) << file << ": " << run.failure;
        HexMesh m = run.mesh.mesh;
        if (left)
            hexmap::mirror_hexes(m.points, m.elements, 0);
        ASSERT_EQ(m.points.size(), reference.points.size());
        // The subject's own long axis (first principal axis of its surface), pointing to the head.
        Vec3 c = Vec3::Zero();
        for (const Vec3& p : s.points)
            c += p;
        c /= static_cast<double>(s.points.size());
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const Vec3& p : s.points)
            cov += (p - c) * (p - c).transpose();
        Vec3 axis = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(2);
        Vec3 head_centroid = Vec3::Zero();
        for (int n : head.nodes)
            head_centroid += m.points[static_cast<std::size_t>(n)];
        head_centroid /= static_cast<double>(head.nodes.size());
        if ((head_centroid - c).dot(axis) < 0)
            axis = -axis;
        double lo = 1e300, hi = -1e300;
        for (const Vec3& p : s.points) {
            lo = std::min(lo, (p - c).dot(axis));
            hi = std::max(hi, (p - c).dot(axis));
        }
        const double length = hi - lo;
        // The head: a sphere fitted to the subject's surface about the region's nodes.
        std::vector<Vec3> around;
        for (const Vec3& p : s.points)
            if ((p - head_centroid).norm() < 30)
                around.push_back(p);
        const auto [centre, radius] = fit_sphere(around);
        double off = 0;
        for (int n : head.nodes)
            off = std::max(off, std::abs((m.points[static_cast<std::size_t>(n)] - centre).norm() - radius));
        double distal_top = -1e300;
        for (int n : distal.nodes)
            distal_top = std::max(distal_top, (m.points[static_cast<std::size_t>(n)] - c).dot(axis) - lo);
        std::printf("[ STUDY    ] %s: HEAD: %zu nodes at most %.2f mm off the head's sphere (radius %.1f mm), %.0f%% up "
                    "the bone; DISTAL: %zu nodes up to %.0f mm (%.0f%%) from the distal end\n",
                    file.stem().string().c_str(), head.nodes.size(), off, radius, 100 * ((head_centroid - c).dot(axis) - lo) / length,
                    distal.nodes.size(), distal_top, 100 * distal_top / length);
        EXPECT_GT(radius, 17.0) << file;
        EXPECT_LT(radius, 30.0) << file;
        EXPECT_LT(off, 2.0) << file;
        EXPECT_GT((head_centroid - c).dot(axis) - lo, 0.9 * length) << file;
        EXPECT_LT(distal_top, 0.15 * length) << file;
        // The head load, along the template's shaft towards the knee, is along this femur's shaft.
        const auto frame = hexmap::fit_subject_frame(reference.points, m.points);
        EXPECT_EQ(frame.mirrored, left) << file;
        const Vec3 load = frame.direction(study.loads[0].force);
        EXPECT_LT(load.normalized().dot(axis), -0.95) << file << ": the load is "
                                                       << std::acos(-load.normalized().dot(axis)) * 180 / M_PI
                                                       << " degrees off the shaft";
        solved = m;
    }
    if (hexmap::workflow::find_calculix().empty())
        GTEST_SKIP() << "ccx (CalculiX) is not on PATH: the solve is skipped";
    const fs::path dir = fs::temp_directory_path() / ("hexmap_study_femur_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    const auto r = hexmap::workflow::solve_study(study, reference, solved, dir);
    fs::remove_all(dir);
    ASSERT_TRUE(r.converged) << r.message;
    EXPECT_LT(r.balance, 1e-3);
    EXPECT_NEAR(r.applied_force.norm(), 2000, 1.0);
    EXPECT_GT(r.max_displacement, 0.0);
    EXPECT_LT((r.applied_force - hexmap::fit_subject_frame(reference.points, solved.points).direction(study.loads[0].force)).norm(), 1e-9);
    std::printf("[ STUDY    ] femur (the last one): max displacement %.2f mm, von Mises p95 %.1f MPa, "
                "balance %.1e, ccx %.1f s\n",
                r.max_displacement, r.von_mises_p95, r.balance, r.seconds);
}

} // namespace


namespace {

/// A CT over the bar (10 x 10 x 100 mm and a margin) as a MetaImage file, HU = hu(z).
void write_bar_ct(const fs::path& file, const std::function<double(double)>& hu)
{
    const int nx = 13, ny = 13, nz = 105;
    vtkNew<vtkImageData> img;
    img->SetDimensions(nx, ny, nz);
    img->SetOrigin(-1.5, -1.5, -2);
    img->SetSpacing(1.0, 1.0, 1.0);
    vtkNew<vtkFloatArray> a;
    a->SetNumberOfTuples(static_cast<vtkIdType>(nx) * ny * nz);
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                a->SetValue(i + nx * (j + static_cast<vtkIdType>(ny) * k), static_cast<float>(hu(-2.0 + k)));
    img->GetPointData()->SetScalars(a);
    vtkNew<vtkMetaImageWriter> w;
    w->SetFileName(file.string().c_str());
    w->SetInputData(img);
    w->Write();
}

// Bone material from CT in a study: a uniform CT whose calibration and power law give the
// homogeneous study's modulus bends the bar exactly as that study does; a ramp along the bar
// gives several materials, and the bar bends more than with the stiffest of them alone.
TEST_F(StudySolveTest, MaterialFromTheSubjectsCt)
{
    const HexMesh ref = bar();
    json j = bar_study();
    j["loads"][0]["force"] = json::array({100, 0, 0});
    const auto homogeneous = hexmap::workflow::parse_study(j, "bar.json");
    j["material"] = json::parse(R"({"ct": {"calibration": [0, 0.001], "power": [10000, 1], "bins": 5,
                                           "poisson_ratio": 0.25}})");
    const auto from_ct = hexmap::workflow::parse_study(j, "bar.json");
    ASSERT_TRUE(from_ct.ct_material.has_value());
    fs::create_directories(dir_);
    write_bar_ct(dir_ / "uniform.mha", [](double) { return 1000.0; }); // rho 1 g/cm^3, E 10000 MPa
    write_bar_ct(dir_ / "ramp.mha", [](double z) { return 500.0 + 5.0 * z; }); // E 5000..10000 along the bar

    const auto h = hexmap::workflow::solve_study(homogeneous, ref, ref, dir_ / "homogeneous");
    EXPECT_THROW(hexmap::workflow::solve_study(from_ct, ref, ref, dir_ / "no_ct"), hexmap::InvalidInput);
    hexmap::workflow::SolveStudyOptions o;
    o.ct = dir_ / "uniform.mha";
    const auto u = hexmap::workflow::solve_study(from_ct, ref, ref, dir_ / "uniform", o);
    ASSERT_TRUE(h.converged && u.converged) << h.message << u.message;
    EXPECT_EQ(u.materials, 1);
    EXPECT_NEAR(u.max_displacement, h.max_displacement, 1e-4 * h.max_displacement);
    // A solve asked to replace these results, whose CT cannot be read, leaves them as they were.
    hexmap::workflow::SolveStudyOptions broken = o;
    broken.force = true;
    broken.ct = dir_ / "no-such-ct.mha";
    EXPECT_THROW(hexmap::workflow::solve_study(from_ct, ref, ref, dir_ / "uniform", broken), hexmap::IoError);
    for (const char* f : {"results.json", "results.vtu", "study.inp", "study.frd"})
        EXPECT_TRUE(fs::exists(dir_ / "uniform" / f)) << f << " of the earlier solve is gone";
    o.ct = dir_ / "ramp.mha";
    const auto r = hexmap::workflow::solve_study(from_ct, ref, ref, dir_ / "ramp", o);
    ASSERT_TRUE(r.converged) << r.message;
    EXPECT_EQ(r.materials, 5);
    EXPECT_GT(r.max_displacement, 1.05 * h.max_displacement);
    EXPECT_LT(r.balance, 1e-6);
    std::cout << "[ STUDY    ] CT material: uniform " << u.max_displacement << " mm (homogeneous " << h.max_displacement
              << "), ramp " << r.max_displacement << " mm with " << r.materials << " materials\n";
    const std::string deck = hexmap::test::slurp(dir_ / "ramp" / "study.inp");
    EXPECT_NE(deck.find("*MATERIAL, NAME=MAT_5"), std::string::npos);
}

} // namespace
