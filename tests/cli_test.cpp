// The command-line tool as a user runs it: exit codes, messages, files left behind.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <sys/wait.h>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>
#include <vtkDataArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/io/io.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "cli_runner.h"
#include "fixtures.h"
#include "test_data.h"

namespace hexmap {
namespace {

namespace fs = std::filesystem;

using Outcome = test::CliOutcome;

class CliTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        dir_ = test::fresh_test_dir("hexmap_cli");
    }
    void TearDown() override { fs::remove_all(dir_); }

    Outcome hexmap(const std::string& args) const { return test::run_hexmap(args, dir_); }

    static std::string ex(const char* f) { return (test::example_dir() / f).string(); }
    std::string map_args(const std::string& target) const
    {
        return "map --blocks " + ex("1P_4Box_Gaus05Hypercube.vtk") + " --template-surface " +
               ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") + " --target " + target;
    }
    std::string run_args(const std::string& target, const fs::path& out) const
    {
        return "run --template " + ex("1P_4Box_Gaus05Hypercube.vtk") + " --template-surface " +
               ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") + " --target " + target + " -o " + out.string();
    }
    fs::path truncated_stl() const
    {
        const fs::path p = dir_ / "truncated.stl";
        std::ifstream in(ex("opensim_mobl_r_index_proximal.stl"), std::ios::binary);
        std::vector<char> bytes(1000);
        in.read(bytes.data(), 1000);
        std::ofstream(p, std::ios::binary).write(bytes.data(), 1000);
        return p;
    }
    fs::path tetra_blocks() const
    {
        const fs::path p = dir_ / "tetra.vtk";
        std::ofstream(p) << "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n"
                            "0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n";
        return p;
    }
    fs::path dir_;
};

TEST_F(CliTest, MapWritesBlocksWithTheirSeeds)
{
    const fs::path out = dir_ / "mapped.vtk";
    const Outcome r = hexmap("-q " + map_args(ex("opensim_mobl_r_index_proximal.stl")) + " -o " + out.string());
    ASSERT_EQ(r.code, 0) << r.err;
    const BlockStructure mapped = io::read_blocks(out);
    const BlockStructure templ = io::read_blocks(ex("1P_4Box_Gaus05Hypercube.vtk"));
    EXPECT_EQ(mapped.blocks, templ.blocks);
    EXPECT_EQ(mapped.seeds, templ.seeds);
    std::ifstream in(out);
    std::string first;
    std::getline(in, first);
    EXPECT_EQ(first, "# vtk DataFile Version 4.2");
}

// --element-type: 20-node elements in every FE format, the boundary mid-edge nodes on the
// surface (report), and --c3d8r refused when it contradicts it.
TEST_F(CliTest, MeshWritesQuadraticElementsAndRefusesContradictoryTypes)
{
    const std::string in = "-q mesh --blocks " + ex("1P_4Box_Gaus05Hypercube.vtk") + " --surface " +
                           ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") + " --element-size 2";
    Outcome r = hexmap(in + " --c3d8r --element-type c3d20 -o " + (dir_ / "x.inp").string());
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("--c3d8r and --element-type c3d20 disagree"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "x.inp"));
    r = hexmap(in + " --element-type C3D20R -o " + (dir_ / "m.inp").string() + " -o " + (dir_ / "m.msh").string() +
               " --report " + (dir_ / "r.json").string());
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json rep = nlohmann::json::parse(test::slurp(dir_ / "r.json"));
    EXPECT_EQ(rep["element_type"], "C3D20R");
    const auto& q = rep["mid_edge_nodes"];
    EXPECT_GT(q["projected"].get<int>(), 0);
    EXPECT_EQ(q["projected"].get<int>() + q["kept_straight"].get<int>(), q["boundary"].get<int>());
    const std::string inp = test::slurp(dir_ / "m.inp");
    EXPECT_NE(inp.find("\n*ELEMENT, TYPE=C3D20R\n"), std::string::npos);
    const std::string msh = test::slurp(dir_ / "m.msh");
    const std::size_t nodes = rep["nodes"].get<std::size_t>() + q["count"].get<std::size_t>();
    EXPECT_NE(msh.find("$Nodes\n" + std::to_string(nodes) + "\n"), std::string::npos);
    EXPECT_NE(msh.find(" 17 2 "), std::string::npos); // 20-node hexahedra
}

// `quality` reads every format `mesh` writes and reports the same figures for each.
TEST_F(CliTest, QualityReadsEveryWrittenFormatAlike)
{
    std::string outputs;
    for (const char* f : {"m.vtu", "m.vtk", "m.inp", "m.msh", "m.feb"})
        outputs += " -o " + (dir_ / f).string();
    Outcome r = hexmap("-q mesh --blocks " + ex("1P_4Box_Gaus05Hypercube.vtk") + " --surface " +
                       ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") +
                       " --element-size 2 --no-improve --allow-inverted" + outputs);
    ASSERT_EQ(r.code, 0) << r.err;
    std::vector<nlohmann::json> reports;
    for (const char* f : {"m.vtu", "m.vtk", "m.inp", "m.msh", "m.feb"}) {
        r = hexmap("quality " + (dir_ / f).string() + " --json");
        ASSERT_EQ(r.code, 0) << f << ": " << r.err;
        reports.push_back(nlohmann::json::parse(r.out));
    }
    const nlohmann::json& first = reports.front();
    EXPECT_GT(first["quality"]["elements"].get<int>(), 100);
    for (std::size_t i = 1; i < reports.size(); ++i) {
        EXPECT_EQ(reports[i]["nodes"], first["nodes"]) << i;
        EXPECT_EQ(reports[i]["quality"]["elements"], first["quality"]["elements"]) << i;
        EXPECT_EQ(reports[i]["quality"]["sj_le_0"]["count"], first["quality"]["sj_le_0"]["count"]) << i;
        EXPECT_NEAR(reports[i]["quality"]["scaled_jacobian"]["min"].get<double>(),
                    first["quality"]["scaled_jacobian"]["min"].get<double>(), 1e-9)
            << i;
    }
    // Against its own surface the mesh's volume is the surface's and nothing is said; against
    // the surface in metres, the difference in units is.
    const std::string own = ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl");
    r = hexmap("quality " + (dir_ / "m.vtu").string() + " --surface " + own);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.err.find("same units"), std::string::npos) << r.err;
    TriangleSurface metres = io::read_surface(own);
    for (Vec3& p : metres.points)
        p *= 0.001;
    io::write_stl(dir_ / "metres.stl", metres);
    r = hexmap("quality " + (dir_ / "m.vtu").string() + " --surface " + (dir_ / "metres.stl").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("m.vtu: the mesh's volume is"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("in the same units (mm)?"), std::string::npos) << r.err;
    // Reading it already says that its size is unlike a bone's in mm.
    EXPECT_NE(r.err.find("metres.stl: the surface is 0.0"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(is this surface in metres?)"), std::string::npos) << r.err;
    const fs::path bad = dir_ / "tet.inp";
    std::ofstream(bad) << "*NODE\n1, 0, 0, 0\n*ELEMENT, TYPE=C3D4\n1, 1, 1, 1, 1\n";
    r = hexmap("quality " + bad.string());
    EXPECT_NE(r.code, 0);
    EXPECT_NE(r.err.find("tet.inp: line 3: element type 'C3D4' is not an 8-node hexahedron"), std::string::npos) << r.err;
}

// `quality` names each column by the trailing path parts that tell its file from the others
// (two files called mesh.vtu in folders A and B), numbers a file given twice, and names the
// entries of its JSON alike.
TEST_F(CliTest, QualityColumnsTellFilesOfOneNameApart)
{
    for (const char* d : {"A", "B", "C/x", "a_rather_long_folder_name/x"})
        fs::create_directories(dir_ / d);
    auto write_grid = [&](const fs::path& p, int nx) {
        const BlockStructure b = test::make_box_blocks(nx, 1, 1, Vec3::Zero(), Vec3(nx, 1, 1));
        io::write_hex_mesh(p, HexMesh{b.points, b.blocks, {}});
        return p.string();
    };
    const std::string a = write_grid(dir_ / "A" / "mesh.vtu", 1), b = write_grid(dir_ / "B" / "mesh.vtu", 2),
                      c = write_grid(dir_ / "C" / "x" / "mesh.vtu", 3), d = write_grid(dir_ / "a_rather_long_folder_name" / "x" / "mesh.vtu", 4),
                      single = write_grid(dir_ / "single.vtu", 5);
    auto header = [](const std::string& out) {
        std::istringstream line(out.substr(0, out.find('\n')));
        std::vector<std::string> words;
        for (std::string w; line >> w;)
            words.push_back(w);
        return words;
    };
    using Names = std::vector<std::string>;
    Outcome r = hexmap("quality " + a + " " + b);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(header(r.out), (Names{"A/mesh.vtu", "B/mesh.vtu"})) << r.out;
    r = hexmap("quality " + a + " " + b + " --json");
    ASSERT_EQ(r.code, 0) << r.err;
    nlohmann::json j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j.size(), 2u) << r.out;
    EXPECT_EQ(j[0]["name"], "A/mesh.vtu");
    EXPECT_EQ(j[1]["name"], "B/mesh.vtu");
    EXPECT_EQ(j[0]["file"], a);
    EXPECT_EQ(j[1]["quality"]["elements"].get<int>(), 2);

    // Each file gets as many parts as it needs: both x folders are called x.
    r = hexmap("quality " + single + " " + a + " " + c + " " + d);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(header(r.out), (Names{"single.vtu", "A/mesh.vtu", "C/x/mesh.vtu", "a_rather_long_folder_name/x/mesh.vtu"})) << r.out;
    // Every column lines up under its name, however long.
    std::istringstream lines(r.out);
    std::string first, elements;
    std::getline(lines, first);
    std::getline(lines, elements);
    EXPECT_EQ(elements.size(), first.size()) << r.out;
    EXPECT_EQ(elements.substr(elements.size() - 2), " 4") << r.out;

    // The same file twice, once written otherwise, is numbered.
    const std::string a_again = (dir_ / "A" / "." / "mesh.vtu").string();
    r = hexmap("quality " + a + " " + b + " " + a_again);
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string top = r.out.substr(0, r.out.find('\n'));
    EXPECT_NE(top.find(" A/mesh.vtu (1) "), std::string::npos) << r.out;
    EXPECT_NE(top.find(" B/mesh.vtu "), std::string::npos) << r.out;
    EXPECT_NE(top.find(" A/mesh.vtu (2)"), std::string::npos) << r.out;
    r = hexmap("quality " + single + " " + single + " --json");
    ASSERT_EQ(r.code, 0) << r.err;
    j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j.size(), 2u) << r.out;
    EXPECT_EQ(j[0]["name"], "single.vtu (1)");
    EXPECT_EQ(j[1]["name"], "single.vtu (2)");
}

// `quality` shows the shortest edge, where it is, the median edge and the elements with a
// near-collapsed edge: one node of a grid of 4 mm cubes moved to leave an edge of 0.016 mm.
TEST_F(CliTest, QualityReportsNearCollapsedEdges)
{
    BlockStructure b = test::make_box_blocks(3, 3, 3, Vec3::Zero(), Vec3(12, 12, 12));
    b.points.back() += Vec3(-3.984, 0, 0); // the far corner, towards its neighbour in the last element
    const fs::path p = dir_ / "m.vtu";
    io::write_hex_mesh(p, HexMesh{b.points, b.blocks, {}});
    Outcome r = hexmap("quality " + p.string() + " --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json q = nlohmann::json::parse(r.out)["quality"];
    EXPECT_NEAR(q["min_edge_mm"].get<double>(), 0.016, 1e-9) << r.out;
    EXPECT_EQ(q["min_edge_element"].get<int>(), 26);
    EXPECT_NEAR(q["median_edge_mm"].get<double>(), 4.0, 1e-9);
    EXPECT_EQ(q["near_collapsed_elements"]["count"].get<int>(), 1);
    EXPECT_DOUBLE_EQ(q["near_collapsed_edge_fraction"].get<double>(), 0.05);
    r = hexmap("quality " + p.string());
    ASSERT_EQ(r.code, 0) << r.err;
    auto row = [&](const std::string& label) {
        const auto at = r.out.find("\n" + label);
        return at == std::string::npos ? std::string() : r.out.substr(at + 1, r.out.find('\n', at + 1) - at - 1);
    };
    EXPECT_NE(row("shortest edge (mm)").find(" 0.016"), std::string::npos) << r.out;
    EXPECT_NE(row("  in element").find(" 26"), std::string::npos) << r.out;
    EXPECT_NE(row("median edge (mm)").find(" 4"), std::string::npos) << r.out;
    EXPECT_NE(row("near-collapsed (edge < 5% median)").find(" 1 (3.70%)"), std::string::npos) << r.out;
}

// --force replaces earlier results only once the new inputs have been read: a mistyped path
// leaves them as they were, and writes no run-failed.json among them.
TEST_F(CliTest, SlowRunWithAMistypedInputKeepsTheEarlierResults)
{
    const fs::path out = dir_ / "run";
    Outcome r = hexmap(run_args(ex("opensim_mobl_r_index_proximal.stl"), out) + " --no-figures --elements 2000");
    ASSERT_EQ(r.code, 0) << r.err;
    auto bytes = [](const fs::path& p) {
        std::ifstream in(p, std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(in), {});
    };
    const std::string mesh = bytes(out / "mesh.vtu");
    ASSERT_FALSE(mesh.empty());
    r = hexmap(run_args((dir_ / "no_such_bone.stl").string(), out) + " --no-figures --force");
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("no_such_bone.stl: cannot open"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("earlier results in"), std::string::npos) << r.err;
    EXPECT_EQ(bytes(out / "mesh.vtu"), mesh);
    for (const char* f : {"mesh.inp", "report.json", "report.md", "blocks.vtk"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    EXPECT_FALSE(fs::exists(out / "run-failed.json"));
    // So does a file that cannot be read as a surface.
    r = hexmap(run_args(truncated_stl().string(), out) + " --no-figures --force");
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_EQ(bytes(out / "mesh.vtu"), mesh);
    // A failure after reading (a target in metres, refused by registration) clears them, so
    // that nothing old looks like this run's.
    TriangleSurface small = io::read_surface(ex("opensim_mobl_r_index_proximal.stl"));
    for (Vec3& p : small.points)
        p *= 0.001;
    io::write_stl(dir_ / "metres.stl", small);
    r = hexmap(run_args((dir_ / "metres.stl").string(), out) + " --no-figures --force");
    EXPECT_EQ(r.code, 5) << r.err;
    EXPECT_FALSE(fs::exists(out / "mesh.vtu"));
    EXPECT_TRUE(fs::exists(out / "run-failed.json"));
}

// A template output that cannot be written is refused before any work is done.
TEST_F(CliTest, BlocksAndMapRefuseAnUnwritableTemplateOutputFirst)
{
    const fs::path out = dir_ / "t.txt";
    Outcome r = hexmap("blocks " + ex("opensim_mobl_r_index_proximal.stl") + " --kind voxel -o " + out.string());
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("t.txt: unknown hex grid file extension '.txt' (expected .vtk or .vtu)"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("[read]"), std::string::npos) << "the bone was read first: " << r.err;
    EXPECT_FALSE(fs::exists(out));
    r = hexmap(map_args(ex("opensim_mobl_r_index_proximal.stl")) + " -o " + out.string());
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("unknown hex grid file extension"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("[registration]"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
}

// blocks says how well a template covers its own bone, and warns when a voxel template leaves
// part of it out: on this femur the default cubes (23 mm) cut off the femoral head.
TEST_F(CliTest, BlocksWarnsWhenTheTemplateLeavesPartOfTheBoneOut)
{
    Outcome r = hexmap("blocks " + ex("opensim_mobl_r_index_proximal.stl") + " --kind voxel -o " + (dir_ / "p.vtk").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("fit           surface to blocks mean"), std::string::npos) << r.out;
    EXPECT_EQ(r.err.find("uncovered"), std::string::npos) << r.err;
    HEXMAP_REQUIRE_SHARED(femur, "femur/sofa_femur_m.stl");
    // Cubes of a twentieth of the femur's size (the default's first try) leave the shaft out.
    r = hexmap("blocks " + femur.string() + " --kind voxel --block-size 22 -o " + (dir_ / "f.vtk").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("sofa_femur_m.stl uncovered: the bone is up to"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("a smaller --block-size"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::exists(dir_ / "f.vtk"));
    // The default size goes down until the bone is covered.
    r = hexmap("blocks " + femur.string() + " --kind voxel -o " + (dir_ / "fd.vtk").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.err.find("uncovered"), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("cube sizes tried from the default"), std::string::npos) << r.out;
    r = hexmap("blocks " + femur.string() + " --kind voxel --block-size 8 -o " + (dir_ / "f8.vtk").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.err.find("uncovered"), std::string::npos) << r.err;
}

// blocks runs its template onto a deformed copy of the bone and onto other bones given, and says
// how the runs went; an unreadable other bone stops it before any work, with nothing written.
TEST_F(CliTest, BlocksRunsItsTemplateOntoTrialTargets)
{
    const fs::path out = dir_ / "t.vtk";
    Outcome r = hexmap("blocks " + ex("opensim_mobl_r_index_proximal.stl") + " --kind voxel --trials 1 --trial-targets " +
                       ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") + " -o " + out.string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("runs onto 1 deformed copy of the bone and 1 other bone:"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("2 of 2 run(s) passed"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("(kept)"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("onto trial 2 of 2"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::exists(out));

    const fs::path bad = dir_ / "bad.stl", out2 = dir_ / "t2.vtk";
    {
        std::ofstream f(bad);
        f << "solid nonsense\n";
    }
    r = hexmap("blocks " + ex("opensim_mobl_r_index_proximal.stl") + " --kind voxel --trial-targets " + bad.string() +
               " -o " + out2.string());
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("bad.stl: line 2"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("[blocks]"), std::string::npos) << "work began: " << r.err;
    EXPECT_FALSE(fs::exists(out2));

    // Trial options where no trials run are named as unused.
    r = hexmap("blocks " + ex("opensim_mobl_r_index_proximal.stl") + " --kind voxel --block-size 4 --trials 2 -o " +
               (dir_ / "t3.vtk").string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("trials run only for a voxel template of the default block size"), std::string::npos) << r.err;
    EXPECT_EQ(r.out.find("runs onto"), std::string::npos) << r.out;
}

// A bone in metres (0.05 units across) is refused by `blocks`: a template made of it would be
// one of a bone a thousand times too small. --allow-small makes one all the same.
TEST_F(CliTest, BlocksRefusesASurfaceInMetres)
{
    TriangleSurface metres = io::read_surface(ex("opensim_mobl_r_index_proximal.stl"));
    for (Vec3& p : metres.points)
        p *= 0.001;
    const fs::path surface = dir_ / "metres.stl", out = dir_ / "t.vtk";
    io::write_stl(surface, metres);
    Outcome r = hexmap("blocks " + surface.string() + " --kind box -o " + out.string());
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("metres.stl: the surface is 0.0"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("looks like metres"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("scale it by 1000"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--allow-small"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("[blocks]"), std::string::npos) << "work began: " << r.err;
    EXPECT_FALSE(fs::exists(out));
    for (const auto& e : fs::directory_iterator(dir_))
        EXPECT_TRUE(e.path().filename() == "metres.stl" || e.path().extension() == ".txt") << e.path();
    r = hexmap("blocks " + surface.string() + " -o " + out.string());
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_FALSE(fs::exists(out));

    r = hexmap("blocks " + surface.string() + " --kind box --allow-small -o " + out.string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.err.find("(is this surface in metres?)"), std::string::npos) << r.err;
    const BlockStructure t = io::read_blocks(out);
    EXPECT_LT(bounding_box(t.points).diagonal(), 0.1);
}

// `correspondence` on two meshes of one template on surfaces with the same triangles: the table,
// the JSON, the error as point data; surfaces that differ are refused with nothing written.
TEST_F(CliTest, CorrespondenceMeasuresAndRefusesWhatCannotBeCompared)
{
    const TriangleSurface a = test::make_ellipsoid(6, 5, 4);
    TriangleSurface b = a;
    for (Vec3& p : b.points)
        p += Vec3(0.5, 0, 0);
    const SurfaceIndex ia(a);
    const HexMesh m = mesh_blocks(test::blocks_on_ellipsoid(ia), &ia).mesh;
    const fs::path sa = dir_ / "a.stl", sb = dir_ / "b.stl", other = dir_ / "other.stl", ma = dir_ / "a.vtu",
                   out = dir_ / "err.vtu";
    io::write_stl(sa, a);
    io::write_stl(sb, b);
    io::write_stl(other, test::make_ellipsoid(6, 5, 4, 30, 60));
    io::write_hex_mesh(ma, m);
    // Mesh A on both: node i of B stays where A's is, 0.5 mm from its right place on B.
    Outcome r = hexmap("correspondence " + ma.string() + " " + sa.string() + " " + ma.string() + " " + sb.string() +
                       " --json -o " + out.string());
    ASSERT_EQ(r.code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_NEAR(j["error"]["mean_mm"].get<double>(), 0.5, 1e-6);
    EXPECT_NEAR(j["error"]["max_mm"].get<double>(), 0.5, 1e-6);
    EXPECT_NE(r.err.find("is that mesh of this surface"), std::string::npos) << r.err; // mesh A is off surface B
    vtkNew<vtkXMLUnstructuredGridReader> reader;
    reader->SetFileName(out.string().c_str());
    reader->Update();
    vtkDataArray* e = reader->GetOutput()->GetPointData()->GetArray("correspondence_error");
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->GetNumberOfTuples(), static_cast<vtkIdType>(m.points.size()));
    EXPECT_NE(reader->GetOutput()->GetPointData()->GetArray("correspondence_offset"), nullptr);
    // Other triangles: no correspondence known, exit 4, no file.
    const fs::path out2 = dir_ / "err2.vtu";
    r = hexmap("correspondence " + ma.string() + " " + sa.string() + " " + ma.string() + " " + other.string() + " -o " +
               out2.string());
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("differ"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out2));
    r = hexmap("correspondence " + ma.string() + " " + sa.string() + " " + (dir_ / "missing.vtu").string() + " " +
               sb.string());
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("missing.vtu"), std::string::npos) << r.err;
}

TEST_F(CliTest, RefusesToOverwriteWithoutForce)
{
    const fs::path out = dir_ / "mapped.vtk";
    std::ofstream(out) << "precious";
    const Outcome r = hexmap(map_args(ex("opensim_mobl_r_index_proximal.stl")) + " -o " + out.string());
    EXPECT_EQ(r.code, 3);
    EXPECT_NE(r.err.find("already exists"), std::string::npos) << r.err;
    std::ifstream in(out);
    std::string s;
    in >> s;
    EXPECT_EQ(s, "precious");
}

TEST_F(CliTest, TruncatedTargetNamesTheFileAndWritesNothing)
{
    const fs::path bad = truncated_stl(), out = dir_ / "mapped.vtk";
    const Outcome r = hexmap(map_args(bad.string()) + " -o " + out.string());
    EXPECT_EQ(r.code, 3);
    EXPECT_NE(r.err.find(bad.string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, NonHexBlocksAreRefused)
{
    const fs::path bad = tetra_blocks(), out = dir_ / "mapped.vtk";
    const Outcome r = hexmap("map --blocks " + bad.string() + " --target " + ex("opensim_mobl_r_index_proximal.stl") +
                         " -o " + out.string());
    EXPECT_EQ(r.code, 3);
    EXPECT_NE(r.err.find("hexahedra"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliTest, RunFaultsHaveTheirOwnCodesAndLeaveNoResult)
{
    struct Fault {
        const char* name;
        std::string target;
        int code;
        const char* words;
        bool after_reading;
    };
    // A target in metres instead of mm: the bundled phalanx scaled by 1/1000.
    TriangleSurface small = io::read_surface(ex("opensim_mobl_r_index_proximal.stl"));
    for (Vec3& p : small.points)
        p *= 0.001;
    const fs::path metres = dir_ / "metres.stl";
    io::write_stl(metres, small);
    // An input that cannot be read leaves nothing at all (not even the output directory); a
    // failure after reading leaves run-failed.json alone.
    const Fault faults[] = {
        {"truncated", truncated_stl().string(), 3, "truncated", false},
        {"mistyped", (dir_ / "no_such_bone.stl").string(), 3, "no_such_bone.stl", false},
        {"folder", test::example_dir().string(), 3, "is a directory, not a surface file", false},
        {"metres", metres.string(), 5, "smaller", true},
    };
    for (const Fault& f : faults) {
        const fs::path out = dir_ / (std::string("out_") + f.name);
        const Outcome r = hexmap(run_args(f.target, out) + " --no-figures");
        EXPECT_EQ(r.code, f.code) << f.name << ": " << r.err;
        EXPECT_NE(r.err.find(f.words), std::string::npos) << f.name << ": " << r.err;
        EXPECT_FALSE(fs::exists(out / "mesh.vtu")) << f.name;
        EXPECT_FALSE(fs::exists(out / "report.json")) << f.name;
        EXPECT_EQ(fs::exists(out / "run-failed.json"), f.after_reading) << f.name;
        EXPECT_EQ(fs::exists(out), f.after_reading) << f.name;
    }
    const fs::path out = dir_ / "out_tetra";
    const Outcome r = hexmap("run --template " + tetra_blocks().string() + " --template-surface " +
                         ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") + " --target " +
                         ex("opensim_mobl_r_index_proximal.stl") + " -o " + out.string() + " --no-figures");
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("hexahedra"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out / "mesh.vtu"));
}

// A torus's template cannot take a ball's shape: blocks around the hole turn inside out in
// mapping. run-failed.json then lists the worst of them and where they are, and --keep-failed
// writes the blocks as they were; mirrored, in the target's own frame.
TEST_F(CliTest, SlowRunFailingOnInvertedBlocksListsThem)
{
    const fs::path torus = dir_ / "torus.stl", ball = dir_ / "ball.stl", templ = dir_ / "torus.vtk", out = dir_ / "run";
    io::write_stl(torus, test::make_torus(30, 10, 64, 32));
    io::write_stl(ball, test::make_ellipsoid(40, 40, 40));
    // 6 mm cubes without the pillow layer: with it, or with other sizes, the cubes reach the
    // ball well enough for untangling to open them, and the failure below moves to improvement.
    // Unpolished (--polish-sj 0): a polished torus template maps onto the rod below without
    // inverted blocks, and this test needs a run that fails.
    Outcome r = hexmap("blocks " + torus.string() + " --kind voxel --block-size 6 --no-pillow --polish-sj 0 -o " +
                       templ.string());
    ASSERT_EQ(r.code, 0) << r.err;
    r = hexmap("run --template " + templ.string() + " --template-surface " + torus.string() + " --target " +
               ball.string() + " -o " + out.string() + " --no-figures --keep-failed");
    // A torus's template does not fit a ball: the run stops at once, saying so, and that their
    // surfaces differ in topology.
    ASSERT_EQ(r.code, 5) << r.err;
    EXPECT_NE(r.err.find("does not fit"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("the target's surface has genus 0 and the template's 1"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out / "mesh.vtu"));
    {
        nlohmann::json first;
        std::ifstream(out / "run-failed.json") >> first;
        EXPECT_NE(first.value("topology_hint", std::string()).find("genus 0"), std::string::npos) << first.dump();
    }
    // Let it go on (--max-misfit) to the mapping, which then fails on inverted blocks: onto a
    // thin rod, without the morph, which eases the blocks onto a bone far enough for untangling
    // to open them (onto the ball, or a disc, the vertices' goals on their own side of the
    // surface now do that too).
    const fs::path disc = dir_ / "rod.stl";
    io::write_stl(disc, test::make_ellipsoid(40, 6, 6));
    r = hexmap("run --template " + templ.string() + " --template-surface " + torus.string() + " --target " +
               disc.string() + " -o " + out.string() + " --no-figures --keep-failed --max-misfit 100 --no-morph");
    ASSERT_EQ(r.code, 6) << r.out << r.err;
    EXPECT_NE(r.err.find("inverted"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out / "mesh.vtu"));
    nlohmann::json failed;
    std::ifstream(out / "run-failed.json") >> failed;
    // Blocks left inverted by the mapping's repair stop the run at mapping, or at meshing after
    // a warning that they are flat; both list the inverted blocks the same way.
    ASSERT_TRUE(failed["failed_stage"] == "mapping" || failed["failed_stage"] == "meshing") << failed.dump();
    const auto count = failed["inverted_blocks"]["count"].get<std::size_t>();
    const auto& worst = failed["inverted_blocks"]["worst"];
    ASSERT_GT(count, 0u);
    EXPECT_EQ(worst.size(), std::min<std::size_t>(count, 100));
    const BlockStructure kept = io::read_blocks(out / "failed-blocks.vtk");
    double previous = -1e9;
    for (const auto& w : worst) {
        const double sj = w["scaled_jacobian"].get<double>();
        EXPECT_LE(sj, 0.0);
        EXPECT_GE(sj, previous); // worst first
        previous = sj;
        const auto id = w["block"].get<std::size_t>();
        ASSERT_LT(id, kept.blocks.size());
        EXPECT_NEAR(hex_scaled_jacobian(hex::corners_of(kept.points, kept.blocks[id])), sj, 1e-9);
        EXPECT_EQ(w["centroid_mm"].size(), 3u);
    }
    // The rod moved to x = 100 and mirrored across x for mapping: the blocks are reported where
    // the rod is, not where its mirror image was.
    TriangleSurface moved = test::make_ellipsoid(40, 6, 6);
    for (Vec3& p : moved.points)
        p.x() += 100;
    io::write_stl(disc, moved);
    r = hexmap("run --template " + templ.string() + " --template-surface " + torus.string() + " --target " +
               disc.string() + " -o " + out.string() + " --no-figures --keep-failed --force --mirror-target x --max-misfit 100 --no-morph");
    // From this start the repair may open every block: then the mesh lies where the rod is.
    ASSERT_TRUE(r.code == 6 || r.code == 7) << r.err;
    if (r.code == 7) {
        const HexMesh m = io::read_hex_mesh(out / "mesh.vtu");
        Vec3 c = Vec3::Zero();
        for (const Vec3& p : m.points)
            c += p / static_cast<double>(m.points.size());
        EXPECT_NEAR(c.x(), 100.0, 5.0);
        return;
    }
    std::ifstream(out / "run-failed.json") >> failed;
    // Whether the mapping, the meshing (blocks of the pillowed structure inverted) or the
    // improvement fails here depends on the registration's start; whichever it is, what is
    // reported lies where the rod is.
    const bool at_blocks = failed["failed_stage"] == "mapping" || failed["failed_stage"] == "meshing";
    const auto& listed = at_blocks ? failed["inverted_blocks"]["worst"] : failed["quality_improved"]["worst"];
    ASSERT_FALSE(listed.empty()) << failed.dump();
    for (const auto& w : listed)
        EXPECT_GT(w["centroid_mm"][0].get<double>(), 40.0);
    const BlockStructure mirrored = io::read_blocks(out / "failed-blocks.vtk");
    Vec3 mean = Vec3::Zero();
    for (const Vec3& p : mirrored.points)
        mean += p / static_cast<double>(mirrored.points.size());
    EXPECT_NEAR(mean.x(), 100.0, 20.0);
}

// Pixel statistics of a PNG: (number of distinct grey levels, mean).
std::pair<int, double> png_stats(const fs::path& p, std::vector<double>* grey = nullptr)
{
    vtkNew<vtkPNGReader> r;
    r->SetFileName(p.string().c_str());
    r->Update();
    vtkDataArray* a = r->GetOutput()->GetPointData()->GetScalars();
    std::vector<char> seen(256, 0);
    double sum = 0;
    for (vtkIdType i = 0; i < a->GetNumberOfTuples(); ++i) {
        const int g = static_cast<int>(a->GetComponent(i, 0));
        seen[std::clamp(g, 0, 255)] = 1;
        sum += g;
        if (grey)
            grey->push_back(g);
    }
    int distinct = 0;
    for (char c : seen)
        distinct += c;
    return {distinct, sum / static_cast<double>(a->GetNumberOfTuples())};
}

TEST_F(CliTest, SlowRunOnTheBundledExample)
{
    const fs::path out = dir_ / "run";
    const Outcome r = hexmap(run_args(ex("opensim_mobl_r_index_proximal.stl"), out) + " --elements 5000");
    ASSERT_EQ(r.code, 0) << r.err;
    for (const char* f : {"blocks.vtk", "mesh.vtu", "mesh.inp", "report.json", "report.md"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    // The report's figures are those of the written mesh.
    std::ifstream in(out / "report.json");
    nlohmann::json rep;
    in >> rep;
    const HexMesh mesh = io::read_hex_mesh(out / "mesh.vtu");
    const QualitySummary q = summarize_quality(mesh);
    EXPECT_EQ(rep["elements"].get<size_t>(), mesh.elements.size());
    EXPECT_NEAR(rep["quality_improved"]["scaled_jacobian"]["min"].get<double>(), q.min_scaled_jacobian, 1e-9);
    EXPECT_EQ(rep["quality_improved"]["sj_le_0"]["count"].get<size_t>(), q.sj_nonpositive.count);
    EXPECT_EQ(q.sj_nonpositive.count, 0u);
    EXPECT_TRUE(rep["verdict"]["pass"].get<bool>()) << rep["verdict"].dump();
    // Pictures: present, not blank, and (a) differs from (b).
    const fs::path a = out / "figures/a_blocks_on_target.png", b = out / "figures/b_mesh_scaled_jacobian.png",
                   c = out / "figures/c_scaled_jacobian_histogram.png";
    if (!fs::exists(a))
        GTEST_SKIP() << "figures were not rendered here (no display and no xvfb-run)";
    std::vector<double> ga, gb;
    const auto sa = png_stats(a, &ga), sb = png_stats(b, &gb), sc = png_stats(c);
    EXPECT_GT(sa.first, 20);
    EXPECT_GT(sb.first, 20);
    EXPECT_GT(sc.first, 5);
    const fs::path d = out / "figures/d_surface_distance_to_mesh.png";
    ASSERT_TRUE(fs::exists(d));
    EXPECT_GT(png_stats(d).first, 20);
    // The worst places are listed, farthest first.
    const auto& worst = rep["fidelity"]["worst_misses"];
    ASSERT_FALSE(worst.empty());
    EXPECT_GE(worst[0]["distance_mm"].get<double>(), worst[worst.size() - 1]["distance_mm"].get<double>());
    EXPECT_EQ(worst[0]["point_mm"].size(), 3u);
    ASSERT_EQ(ga.size(), gb.size());
    size_t differ = 0;
    for (size_t i = 0; i < ga.size(); ++i)
        differ += ga[i] != gb[i];
    EXPECT_GT(differ, ga.size() / 20);
}

// The thesis's case 2: the proximal-phalanx template onto a distal phalanx.
TEST_F(CliTest, SlowRunOntoADistalPhalanxPasses)
{
    HEXMAP_REQUIRE_SHARED(distal, "phalanx/opensim_mobl_r_index_distal.stl");
    const fs::path out = dir_ / "run";
    const Outcome r = hexmap(run_args(distal.string(), out) + " --elements 5000 --no-figures");
    ASSERT_EQ(r.code, 0) << r.err;
    std::ifstream in(out / "report.json");
    nlohmann::json rep;
    in >> rep;
    EXPECT_TRUE(rep["verdict"]["pass"].get<bool>()) << rep["verdict"].dump();
    EXPECT_EQ(rep["quality_improved"]["sj_le_0"]["count"].get<int>(), 0);
    EXPECT_GE(rep["quality_improved"]["scaled_jacobian"]["min"].get<double>(), 0.3);
    EXPECT_LE(rep["fidelity"]["surface_to_mesh"]["mean_mm"].get<double>(), 0.1);
    EXPECT_LE(rep["fidelity"]["surface_to_mesh"]["max_mm"].get<double>(), 1.0);
    EXPECT_LT(rep["fidelity"]["mesh_to_surface"]["max_mm"].get<double>(), 1e-3);
}

// A left bone with a right-side template: the bundled (right) phalanx mirrored in x, run with
// --mirror-target x, gives a valid mesh that lies on the left bone.
TEST_F(CliTest, SlowRunWithAMirroredTarget)
{
    TriangleSurface left = io::read_surface(ex("opensim_mobl_r_index_proximal.stl"));
    for (Vec3& p : left.points)
        p.x() = -p.x();
    for (Tri& t : left.triangles)
        std::swap(t[1], t[2]);
    const fs::path target = dir_ / "left.stl", out = dir_ / "run";
    io::write_stl(target, left);
    const Outcome r = hexmap(run_args(target.string(), out) + " --elements 3000 --mirror-target x --no-figures");
    ASSERT_EQ(r.code, 0) << r.err;
    std::ifstream in(out / "report.json");
    nlohmann::json rep;
    in >> rep;
    EXPECT_EQ(rep["quality_improved"]["sj_le_0"]["count"].get<int>(), 0);
    // The written mesh is on the left bone, with positive elements.
    const HexMesh mesh = io::read_hex_mesh(out / "mesh.vtu");
    const QualitySummary q = summarize_quality(mesh);
    EXPECT_EQ(q.sj_nonpositive.count, 0u);
    EXPECT_GT(q.total_volume, 0.0);
    BoundingBox b = bounding_box(mesh.points), t = bounding_box(left.points);
    EXPECT_LT((b.center() - t.center()).norm(), 0.05 * t.diagonal());
}

TEST_F(CliTest, VoxelBlocksThatCannotBeMadeLeaveNoFile)
{
    // A ring (tube 8 mm thick, hole 52 mm wide) in 25 mm cubes: the grid is centred on the ring,
    // and no cube has its centre inside the tube. (`blocks`' other refusal, blocks left inverted
    // after fitting, has no known input since the morph stopped squeezing blocks.)
    const fs::path ring = dir_ / "ring.stl", out = dir_ / "t.vtk";
    io::write_stl(ring, test::make_torus(30, 4, 64, 32));
    const Outcome r = hexmap("blocks " + ring.string() + " --kind voxel --block-size 25 -o " + out.string());
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("no cube of 25"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("use a smaller block size"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
}

// A run whose template cannot take the bone's shape (a torus's template forced onto a thin rod,
// without the morph) exits 6 and leaves no result; run-failed.json says at which stage and where
// the worst elements or blocks are, and --keep-failed adds what failed under a name that is not a
// result. (Today blocks invert in mapping or in the pillowed structure fitted for meshing; with
// earlier code the elements stayed inverted after improvement, which gave up after its first
// round: that path of `run` is now tested in improvement_test only, as no CLI input is known to
// reach it. The branches for it below keep this test right should the run fail there again. With
// the morph, and pulls and goals kept to each wall's own side, the torus's template now maps
// onto a ball, or this rod, without an inverted element.)
TEST_F(CliTest, SlowRunThatStaysInvertedWritesOnlyWhatSaysSo)
{
    const fs::path torus = dir_ / "torus.stl", ball = dir_ / "rod.stl", templ = dir_ / "torus.vtk", out = dir_ / "run";
    io::write_stl(torus, test::make_torus(30, 10, 64, 32));
    io::write_stl(ball, test::make_ellipsoid(40, 6, 6));
    // Unpolished (--polish-sj 0): a polished torus template maps onto the rod below without
    // inverted blocks, and this test needs a run that fails.
    Outcome r = hexmap("blocks " + torus.string() + " --kind voxel --block-size 6 --no-pillow --polish-sj 0 -o " +
                       templ.string());
    ASSERT_EQ(r.code, 0) << r.err;
    const std::string run = "run --template " + templ.string() + " --template-surface " + torus.string() +
                            " --target " + ball.string() + " -o " + out.string() +
                            " --no-figures --max-misfit 100 --no-morph";
    r = hexmap(run);
    ASSERT_EQ(r.code, 6) << r.err;
    for (const char* f : {"mesh.vtu", "mesh.inp", "report.json", "report.md", "blocks.vtk", "failed-mesh.vtu",
                          "failed-blocks.vtk"})
        EXPECT_FALSE(fs::exists(out / f)) << f;
    nlohmann::json failed;
    std::ifstream(out / "run-failed.json") >> failed;
    const std::string stage = failed["failed_stage"].get<std::string>();
    ASSERT_TRUE(stage == "mapping" || stage == "meshing" || stage == "improvement") << failed.dump();
    EXPECT_NE(r.err.find("run failed at " + stage), std::string::npos) << r.err;
    const nlohmann::json& worst =
        stage != "improvement" ? failed["inverted_blocks"]["worst"] : failed["quality_improved"]["worst"];
    ASSERT_FALSE(worst.empty()) << failed.dump();
    EXPECT_LE(worst[0]["scaled_jacobian"].get<double>(), 0.0);
    EXPECT_EQ(worst[0]["centroid_mm"].size(), 3u);
    if (stage == "improvement") {
        EXPECT_NE(r.err.find("the template does not fit this bone well enough"), std::string::npos) << r.err;
        EXPECT_EQ(failed["gave_up_after_first_round"], true) << failed.dump();
    }

    r = hexmap(run + " --force --keep-failed");
    ASSERT_EQ(r.code, 6) << r.err;
    EXPECT_FALSE(fs::exists(out / "mesh.vtu"));
    EXPECT_TRUE(fs::exists(out / "failed-blocks.vtk"));
    if (stage == "improvement") {
        const HexMesh kept = io::read_hex_mesh(out / "failed-mesh.vtu");
        EXPECT_EQ(summarize_quality(kept).sj_nonpositive.count,
                  failed["quality_improved"]["sj_le_0"]["count"].get<std::size_t>());
    }
}

// A voxel template of a C5 vertebra run onto the C4 of the same person: a valid mesh (the
// first round of improvement leaves a few elements inverted, the next rounds untangle them).
TEST_F(CliTest, SlowVertebraTemplateOntoTheNextLevelGivesAValidMesh)
{
    HEXMAP_REQUIRE_SHARED(own, "vertebra/spinetoolkit_verse581_C5.stl");
    HEXMAP_REQUIRE_SHARED(target, "vertebra/spinetoolkit_verse581_C4.stl");
    const fs::path templ = dir_ / "c5.vtk", out = dir_ / "run";
    Outcome r = hexmap("blocks " + own.string() + " --kind voxel --block-size 3 -o " + templ.string());
    ASSERT_EQ(r.code, 0) << r.err;
    r = hexmap("run --template " + templ.string() + " --template-surface " + own.string() + " --target " +
               target.string() + " -o " + out.string() + " --no-figures");
    // A valid mesh (its minimum scaled Jacobian and edge ratio are short of the verdict's goals: exit 7).
    ASSERT_TRUE(r.code == 0 || r.code == 7) << r.err;
    const nlohmann::json rep = nlohmann::json::parse(test::slurp(out / "report.json"));
    EXPECT_EQ(rep["verdict"]["pass"].get<bool>(), r.code == 0);
    const HexMesh mesh = io::read_hex_mesh(out / "mesh.vtu");
    const QualitySummary q = summarize_quality(mesh);
    EXPECT_EQ(q.sj_nonpositive.count, 0u);
    EXPECT_GT(q.min_scaled_jacobian, 0.0);
    EXPECT_GT(mesh.elements.size(), 10000u);
}

// A voxel template made on one phalanx, run onto another person's phalanx.
TEST_F(CliTest, SlowVoxelTemplateOfOnePhalanxOntoAnother)
{
    HEXMAP_REQUIRE_SHARED(target, "phalanx/openhands_index_mean_proximal.stl");
    const fs::path templ = dir_ / "voxel.vtk", out = dir_ / "run";
    const std::string own = ex("opensim_mobl_r_index_proximal.stl");
    Outcome r = hexmap("blocks " + own + " --kind voxel --block-size 2 -o " + templ.string());
    ASSERT_EQ(r.code, 0) << r.err;
    const BlockStructure t = io::read_blocks(templ);
    EXPECT_FALSE(pillow_need(t).needed());
    r = hexmap("run --template " + templ.string() + " --template-surface " + own + " --target " + target.string() +
               " -o " + out.string() + " --no-figures");
    ASSERT_EQ(r.code, 0) << r.err;
    std::ifstream in(out / "report.json");
    nlohmann::json rep;
    in >> rep;
    EXPECT_TRUE(rep["verdict"]["pass"].get<bool>()) << rep["verdict"].dump();
    EXPECT_FALSE(rep["blocks"]["pillow_layer_added"].get<bool>());
    EXPECT_EQ(rep["elements"].get<long long>(), element_count(t.seeds)); // the template's own seeds
}


// A surface that is not the template's own is refused at once, naming it, before any work.
TEST_F(CliTest, RunRefusesATemplateSurfaceThatIsNotTheTemplatesOwn)
{
    TriangleSurface far = io::read_surface(ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl"));
    for (Vec3& p : far.points)
        p += Vec3(200, 0, 0);
    const fs::path wrong = dir_ / "elsewhere.stl", out = dir_ / "run";
    io::write_stl(wrong, far);
    const Outcome r = hexmap("run --template " + ex("1P_4Box_Gaus05Hypercube.vtk") + " --template-surface " +
                             wrong.string() + " --target " + ex("opensim_mobl_r_index_proximal.stl") + " -o " +
                             out.string() + " --no-figures");
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("elsewhere.stl: not the surface of the template"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
}

// A valid mesh that misses a goal has its own exit code (7), and report.json says so; element
// ids in messages are those of mesh.inp.
TEST_F(CliTest, RunMissingAGoalExitsSevenAndNamesTheElementAsInTheDeck)
{
    const fs::path out = dir_ / "run";
    const Outcome r = hexmap(run_args(ex("opensim_mobl_r_index_proximal.stl"), out) +
                             " --elements 1500 --improve-rounds 1 --goal-min-sj 0.98 --no-figures");
    ASSERT_EQ(r.code, 7) << r.err;
    const nlohmann::json rep = nlohmann::json::parse(test::slurp(out / "report.json"));
    EXPECT_EQ(rep["exit_code"].get<int>(), 7);
    EXPECT_EQ(rep["verdict"]["status"].get<std::string>(), "goals_missed");
    EXPECT_FALSE(rep["verdict"]["pass"].get<bool>());
    const auto& worst = rep["quality_improved"]["worst"][0];
    EXPECT_EQ(worst["inp_element"].get<int>(), worst["element"].get<int>() + 1);
    const std::string named = "worst element " + std::to_string(worst["inp_element"].get<int>()) + " of mesh.inp";
    EXPECT_NE(r.out.find(named), std::string::npos) << r.out;
    // That element of the deck is the worst one: its nodes are those of the mesh's element.
    const HexMesh mesh = io::read_hex_mesh(out / "mesh.inp");
    const QualitySummary q = summarize_quality(mesh);
    EXPECT_NEAR(q.scaled_jacobian[worst["element"].get<size_t>()], q.min_scaled_jacobian, 1e-9);
    // Same-side bone, no mirror hint.
    EXPECT_EQ(r.out.find("mirror"), std::string::npos) << r.out;
    EXPECT_EQ(r.err.find("mirror"), std::string::npos) << r.err;
}

// The mirror hint comes only when a mirrored trial would help: a template that does not fit a
// bone of its own side gets none.
TEST_F(CliTest, RunGivesNoMirrorHintOnABoneOfTheTemplatesSide)
{
    const fs::path out = dir_ / "run";
    const Outcome r = hexmap(run_args(ex("opensim_mobl_r_index_proximal.stl"), out) +
                             " --elements 1500 --max-misfit 0.05 --no-figures");
    EXPECT_EQ(r.code, 5) << r.err;
    EXPECT_NE(r.err.find("does not fit"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("--mirror-target"), std::string::npos) << r.err;
}

// Seeds computed per subject give each subject its own numbering: said, with what to do instead.
TEST_F(CliTest, RunWarnsThatAnElementSizeGivesEachSubjectItsOwnNumbering)
{
    const fs::path out = dir_ / "run";
    const Outcome r = hexmap(run_args(ex("opensim_mobl_r_index_proximal.stl"), out) +
                             " --elements 1500 --improve-rounds 1 --no-figures");
    EXPECT_TRUE(r.code == 0 || r.code == 7) << r.err;
    EXPECT_NE(r.err.find("different node and element numberings"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("hexmap blocks --element-size"), std::string::npos) << r.err;
}


// The mirror hint where it helps: a left femur onto a right femur's template gets it (with the
// axis), a right femur does not. The runs are stopped early by a misfit limit no femur meets.
TEST_F(CliTest, SlowRunHintsAtMirroringOnlyForABoneOfTheOtherSide)
{
    HEXMAP_REQUIRE_SHARED(templ_surface, "femur/staple_TLEM2_MRI_femur_r.stl");
    HEXMAP_REQUIRE_SHARED(left, "femur/staple_JIA_MRI_femur_l.stl");
    HEXMAP_REQUIRE_SHARED(right, "femur/staple_JIA_MRI_femur_r.stl");
    const fs::path templ = dir_ / "femur.vtk";
    ASSERT_EQ(hexmap("-q blocks " + templ_surface.string() + " -o " + templ.string()).code, 0);
    auto run = [&](const fs::path& target, const char* name) {
        return hexmap("run --template " + templ.string() + " --template-surface " + templ_surface.string() +
                      " --target " + target.string() + " -o " + (dir_ / name).string() +
                      " --max-misfit 0.1 --no-figures");
    };
    const Outcome l = run(left, "left"), r = run(right, "right");
    EXPECT_EQ(l.code, 5) << l.err;
    EXPECT_EQ(r.code, 5) << r.err;
    EXPECT_NE(l.err.find("mirror it with --mirror-target x"), std::string::npos) << l.err;
    EXPECT_EQ(r.err.find("--mirror-target"), std::string::npos) << r.err;
    const nlohmann::json failed = nlohmann::json::parse(test::slurp(dir_ / "left/run-failed.json"));
    EXPECT_EQ(failed["mirror_hint"].get<std::string>(), "x");
}

} // namespace
} // namespace hexmap
