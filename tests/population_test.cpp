// Population outputs of a cohort run: a directory laid out as the batch run leaves it, built here
// from small meshes (library tests) and from real `hexmap run` outputs (command-line tests).
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "fixtures.h"
#include "hexmap/algorithms/quality/connectivity_hash.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/registration/mirror.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/workflow/population.h"
#include "test_data.h"

namespace hexmap {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void spit(const fs::path& p, const std::string& text)
{
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
}

/// population.csv as rows of fields by column name (no quoted commas in these tests' values
/// except where a test looks at the raw text).
std::vector<std::map<std::string, std::string>> read_csv(const fs::path& p)
{
    std::istringstream in(slurp(p));
    std::string line;
    std::vector<std::string> header;
    std::vector<std::map<std::string, std::string>> rows;
    auto split = [](const std::string& l) {
        std::vector<std::string> f;
        std::string cur;
        bool quoted = false;
        for (std::size_t i = 0; i < l.size(); ++i) {
            const char c = l[i];
            if (quoted) {
                if (c == '"' && i + 1 < l.size() && l[i + 1] == '"') {
                    cur += '"';
                    ++i;
                } else if (c == '"') {
                    quoted = false;
                } else {
                    cur += c;
                }
            } else if (c == '"') {
                quoted = true;
            } else if (c == ',') {
                f.push_back(cur);
                cur.clear();
            } else {
                cur += c;
            }
        }
        f.push_back(cur);
        return f;
    };
    std::getline(in, line);
    header = split(line);
    while (std::getline(in, line)) {
        const auto f = split(line);
        std::map<std::string, std::string> row;
        for (std::size_t k = 0; k < header.size() && k < f.size(); ++k)
            row[header[k]] = f[k];
        rows.push_back(row);
    }
    return rows;
}

bool numpy_available() { return std::system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") == 0; }

/// A 3x2x2 box mesh, 8 x 4 x 4 mm, stretched along x by `stretch` (a factor).
HexMesh box_mesh(double stretch, int nx = 3)
{
    const BlockStructure b = test::make_box_blocks(nx, 2, 2, Vec3(-4, -2, -2), Vec3(4, 2, 2));
    HexMesh m{b.points, b.blocks, std::vector<int>(b.blocks.size(), 0)};
    for (Vec3& p : m.points)
        p.x() *= stretch;
    return m;
}

json report_json(const HexMesh& m, bool pass, const std::string& mirror)
{
    json r;
    r["nodes"] = m.points.size();
    r["elements"] = m.elements.size();
    r["quality_improved"] = {{"scaled_jacobian", {{"min", pass ? 0.8 : 0.25}}}, {"max_edge_ratio", 2.5}};
    r["fidelity"] = {{"surface_to_mesh_by_area", {{"mean_mm", 0.05}, {"p99_mm", 0.4}}}};
    r["timings_s"] = {{"mapping", 0.5}, {"meshing", 0.25}, {"map: icp", 0.25}};
    r["mirror_target"] = mirror.empty() ? json(nullptr) : json(mirror);
    r["verdict"] = {{"pass", pass}, {"missed", pass ? json::array() : json::array({"minimum scaled Jacobian 0.25 < 0.3"})}};
    return r;
}

class PopulationTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        dir_ = fs::temp_directory_path() /
               ("hexmap_population_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    /// A subject that ran `hexmap run` to the end with exit code `code`; `mirror` as the run's
    /// --mirror-target (its mesh is then written mirrored, as `run` writes it).
    void meshed(const std::string& id, HexMesh m, int code, bool pass, const std::string& mirror = "",
                const std::string& hash = "")
    {
        const fs::path d = dir_ / "subjects" / id;
        fs::create_directories(d);
        if (!mirror.empty())
            mirror_hexes(m.points, m.elements, mirror == "x" ? 0 : mirror == "y" ? 1 : 2);
        io::write_hex_mesh(d / "mesh.vtu", m);
        json r = report_json(m, pass, mirror);
        if (!hash.empty())
            r["connectivity_hash"] = hash;
        spit(d / "report.json", r.dump(2));
        spit(d / "exit_code", std::to_string(code) + "\n");
        spit(d / "run.log", "hexmap: [map]\n");
        plan_.push_back({{"subject", id}, {"mirror", mirror.empty() ? json(nullptr) : json(mirror)},
                         {"outdir", (dir_ / "subjects" / id).string()}});
    }
    void failed(const std::string& id, int code, const std::string& stage, const std::string& reason,
                const std::string& log = "")
    {
        const fs::path d = dir_ / "subjects" / id;
        fs::create_directories(d);
        if (!stage.empty())
            spit(d / "run-failed.json", json{{"failed_stage", stage}, {"reason", reason}}.dump());
        spit(d / "exit_code", std::to_string(code));
        spit(d / "run.log", log);
        plan_.push_back({{"subject", id}, {"mirror", nullptr}, {"outdir", d.string()}});
    }
    void missing(const std::string& id)
    {
        fs::create_directories(dir_ / "subjects" / id);
        spit(dir_ / "subjects" / id / "run.log", "hexmap: [map]\n");
        plan_.push_back({{"subject", id}, {"mirror", nullptr}, {"outdir", (dir_ / "subjects" / id).string()}});
    }
    void write_plan()
    {
        spit(dir_ / "plan.json", json{{"hexmap_version", "test"}, {"manifest", "/m.csv"}, {"template", "/T.vtk"},
                                      {"template_surface", "/TS.stl"}, {"subjects", plan_}}
                                     .dump(2));
    }
    fs::path dir_;
    json plan_ = json::array();
};

TEST_F(PopulationTest, TableStatusesNumberingAndShapeModel)
{
    meshed("A", box_mesh(1.0), 0, true);
    meshed("B", box_mesh(1.1), 7, false);
    meshed("C", box_mesh(1.3), 0, true, "x"); // a left bone mirrored onto the right template
    meshed("D", box_mesh(1.0, 4), 0, true);   // another numbering
    failed("E", 6, "improvement", "3 elements stay inverted, the worst, with SJ -0.2");
    // As `run` says it when it cannot read an input (it then writes no run-failed.json).
    failed("F", 3, "", "", "hexmap: [read]\nhexmap: run failed at read: /data/F.stl: truncated: 12 of 84 triangles "
                           "(nothing written)\n");
    missing("G");
    write_plan();
    PopulationOptions o;
    o.modes = 4;
    const PopulationResult r = write_population(dir_, o);

    ASSERT_EQ(r.subjects.size(), 7u);
    EXPECT_EQ(r.count(SubjectStatus::pass), 3u);
    EXPECT_EQ(r.count(SubjectStatus::goals_missed), 1u);
    EXPECT_EQ(r.count(SubjectStatus::failed), 2u);
    EXPECT_EQ(r.count(SubjectStatus::missing), 1u);
    EXPECT_EQ(r.meshed, 4u);
    EXPECT_EQ(r.same_numbering, 3u);
    EXPECT_EQ(r.reference_hash, connectivity_hash(box_mesh(1.0)));
    EXPECT_NEAR(r.total_time_s, 4.0, 1e-12);

    const auto rows = read_csv(dir_ / "population.csv");
    ASSERT_EQ(rows.size(), 7u);
    const char* statuses[] = {"pass", "goals_missed", "pass", "pass", "failed", "failed", "missing"};
    const char* same[] = {"yes", "yes", "yes", "no", "", "", ""};
    for (std::size_t k = 0; k < 7; ++k) {
        EXPECT_EQ(rows[k].at("status"), statuses[k]) << rows[k].at("subject");
        EXPECT_EQ(rows[k].at("same_numbering"), same[k]) << rows[k].at("subject");
    }
    EXPECT_EQ(rows[0].at("subject"), "A");
    EXPECT_EQ(rows[1].at("exit_code"), "7");
    EXPECT_EQ(rows[2].at("mirror"), "x");
    EXPECT_EQ(rows[2].at("connectivity_hash"), rows[0].at("connectivity_hash")) << "mirrored back before hashing";
    EXPECT_EQ(rows[0].at("nodes"), "36");
    EXPECT_EQ(rows[0].at("elements"), "12");
    EXPECT_EQ(rows[0].at("min_sj"), "0.8");
    EXPECT_EQ(rows[0].at("fit_mean_mm"), "0.05");
    EXPECT_EQ(rows[0].at("time_s"), "1.000");
    EXPECT_EQ(rows[4].at("failed_stage"), "improvement");
    EXPECT_EQ(rows[4].at("reason"), "3 elements stay inverted, the worst, with SJ -0.2");
    EXPECT_NE(slurp(dir_ / "population.csv").find("\"3 elements stay inverted, the worst, with SJ -0.2\""),
              std::string::npos) << "a reason with commas is quoted";
    EXPECT_EQ(rows[5].at("reason"), "run failed at read: /data/F.stl: truncated: 12 of 84 triangles (nothing written)")
        << "from run.log";
    EXPECT_EQ(rows[6].at("exit_code"), "");
    EXPECT_EQ(rows[6].at("nodes"), "");

    // The shape model: A, B and C (D is numbered otherwise), C mirrored back.
    ASSERT_TRUE(r.shape_model.has_value());
    EXPECT_EQ(r.shape_subjects, (std::vector<std::string>{"A", "B", "C"}));
    const ShapeModel& sm = *r.shape_model;
    ASSERT_EQ(sm.mean.size(), 36u);
    ASSERT_EQ(sm.modes.size(), 1u) << "the three differ by a stretch along x only";
    for (std::size_t i = 0; i < 36; ++i)
        EXPECT_NEAR(sm.mean[i].x(), box_mesh(1.0).points[i].x() * (1.0 + 1.1 + 1.3) / 3, 1e-9);
    const HexMesh mean = io::read_hex_mesh(dir_ / "shape_model" / "mean.vtu");
    EXPECT_EQ(mean.elements, box_mesh(1.0).elements) << "numbered as on the template's side";
    for (const Hex& h : mean.elements)
        EXPECT_GT(hex_scaled_jacobian(hex::corners_of(mean.points, h)), 0.99);
    const io::HexGrid g = io::read_hex_grid(dir_ / "shape_model" / "mean.vtu");
    std::map<std::string, const io::CellArray*> pd;
    for (const io::CellArray& a : g.point_data)
        pd[a.name] = &a;
    ASSERT_TRUE(pd.count("mode_1") && pd.count("mode_1_magnitude"));
    EXPECT_FALSE(pd.count("mode_2"));
    EXPECT_EQ(pd["mode_1"]->components, 3);
    // One standard deviation of the stretch: node x * sd(stretch factors) along x.
    const double sd = std::sqrt(((1.0 - 1.1333333333333333) * (1.0 - 1.1333333333333333) +
                                 (1.1 - 1.1333333333333333) * (1.1 - 1.1333333333333333) +
                                 (1.3 - 1.1333333333333333) * (1.3 - 1.1333333333333333)) / 2);
    const HexMesh base = box_mesh(1.0);
    for (std::size_t i = 0; i < 36; ++i) {
        EXPECT_NEAR(std::abs(pd["mode_1"]->values[3 * i]), std::abs(base.points[i].x()) * sd, 1e-9);
        EXPECT_NEAR(pd["mode_1"]->values[3 * i + 1], 0, 1e-9);
        EXPECT_NEAR(pd["mode_1_magnitude"]->values[i], std::abs(base.points[i].x()) * sd, 1e-9);
    }
    const std::string subjects = slurp(dir_ / "shape_model" / "subjects.csv");
    EXPECT_EQ(subjects.rfind("index,subject,mirrored,rms_to_mean_mm\n0,A,no,", 0), 0u) << subjects;
    EXPECT_NE(subjects.find("\n2,C,x,"), std::string::npos) << subjects;
    const std::string variance = slurp(dir_ / "shape_model" / "variance.csv");
    EXPECT_EQ(variance.rfind("mode,variance_mm2,explained,cumulative\n1,", 0), 0u) << variance;
    const std::string nodes = slurp(dir_ / "shape_model" / "nodes.csv");
    EXPECT_EQ(nodes.rfind("node,A_x,A_y,A_z,B_x,B_y,B_z,C_x,C_y,C_z\n0,", 0), 0u);
    EXPECT_EQ(std::count(nodes.begin(), nodes.end(), '\n'), 37);
    if (numpy_available()) {
        const std::string check = "/usr/bin/python3 -c \"import numpy as np; a = np.load('" +
                                  (dir_ / "shape_model" / "nodes.npy").string() +
                                  "'); assert a.shape == (3, 36, 3), a.shape\"";
        EXPECT_EQ(std::system(check.c_str()), 0);
    }

    // population.md: counts, the numbering, failures, charts and the model.
    const std::string md = slurp(dir_ / "population.md");
    EXPECT_NE(md.find("7: 3 pass, 1 goals missed, 2 failed, 1 missing"), std::string::npos) << md;
    EXPECT_NE(md.find("3 of 4 meshed subjects share the numbering"), std::string::npos) << md;
    EXPECT_NE(md.find("figures/min_sj.svg"), std::string::npos);
    EXPECT_NE(md.find("stage improvement: 3 elements stay inverted"), std::string::npos) << md;
    EXPECT_NE(md.find("subjects: 3 (A, B, C)"), std::string::npos) << md;
    EXPECT_EQ(md.find("pc1.png"), std::string::npos) << "no picture was asked for";
    const std::string chart = slurp(dir_ / "figures" / "min_sj.svg");
    EXPECT_NE(chart.find(">goal 0.3<"), std::string::npos);
    EXPECT_NE(chart.find("<title>B: 0.25</title>"), std::string::npos);
    EXPECT_NE(slurp(dir_ / "figures" / "fit.svg").find(">goal 0.1 mm<"), std::string::npos);
}

// The reports' own hash is used when present; without it the mesh is hashed (mirrored back).
TEST_F(PopulationTest, ReportHashPreferredOverTheMeshs)
{
    meshed("A", box_mesh(1.0), 0, true, "", "fnv1a64:00000000000000aa");
    meshed("B", box_mesh(1.2), 0, true, "", "fnv1a64:00000000000000bb");
    write_plan();
    const PopulationResult r = write_population(dir_);
    EXPECT_EQ(r.subjects[0].connectivity_hash, "fnv1a64:00000000000000aa");
    EXPECT_EQ(r.same_numbering, 1u);
    EXPECT_FALSE(r.shape_model.has_value());
    EXPECT_NE(slurp(dir_ / "population.md").find("No shape model: fewer than 2"), std::string::npos);
}

TEST_F(PopulationTest, FewerThanTwoMeshesGiveNoShapeModelAndAnEarlierOneIsRemoved)
{
    meshed("A", box_mesh(1.0), 0, true);
    meshed("B", box_mesh(1.2), 0, true);
    write_plan();
    (void)write_population(dir_);
    ASSERT_TRUE(fs::exists(dir_ / "shape_model" / "mean.vtu"));
    // Without --force nothing is overwritten, and nothing is written.
    const std::string before = slurp(dir_ / "population.csv");
    fs::remove(dir_ / "subjects" / "B" / "exit_code");
    try {
        (void)write_population(dir_);
        FAIL() << "overwrote without force";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("population.csv: already exists"), std::string::npos) << e.what();
    }
    EXPECT_EQ(slurp(dir_ / "population.csv"), before);
    PopulationOptions o;
    o.force = true;
    const PopulationResult r = write_population(dir_, o);
    EXPECT_EQ(r.count(SubjectStatus::missing), 1u);
    EXPECT_FALSE(r.shape_model.has_value());
    EXPECT_FALSE(fs::exists(dir_ / "shape_model" / "mean.vtu")) << "a model of other subjects is not left behind";
    EXPECT_FALSE(fs::exists(dir_ / "shape_model" / "nodes.npy"));
    EXPECT_NE(slurp(dir_ / "population.md").find("No shape model: fewer than 2 meshed subjects (1)"), std::string::npos);
}

TEST_F(PopulationTest, EveryoneFailedStillGivesTheTable)
{
    failed("A", 5, "mapping", "the template does not fit");
    missing("B");
    write_plan();
    const PopulationResult r = write_population(dir_);
    EXPECT_EQ(r.count(SubjectStatus::failed), 1u);
    EXPECT_EQ(r.count(SubjectStatus::missing), 1u);
    EXPECT_TRUE(fs::exists(dir_ / "population.csv"));
    EXPECT_TRUE(fs::exists(dir_ / "figures" / "fit.svg"));
    EXPECT_NE(slurp(dir_ / "population.md").find("No shape model: no subject was meshed"), std::string::npos);
}

// A subject whose exit code says meshed but whose files are unusable is a failure, not an abort.
TEST_F(PopulationTest, UnreadableOutputsOfAMeshedRunCountAsFailed)
{
    meshed("A", box_mesh(1.0), 0, true);
    meshed("B", box_mesh(1.1), 0, true);
    spit(dir_ / "subjects" / "B" / "mesh.vtu", "<VTKFile type=\"UnstructuredGrid\"><oops");
    meshed("C", box_mesh(1.2), 0, true);
    fs::remove(dir_ / "subjects" / "C" / "report.json");
    meshed("D", box_mesh(1.3), 0, true);
    spit(dir_ / "subjects" / "D" / "exit_code", "zero\n");
    write_plan();
    const PopulationResult r = write_population(dir_);
    EXPECT_EQ(r.subjects[1].status, SubjectStatus::failed);
    EXPECT_NE(r.subjects[1].reason.find("mesh.vtu"), std::string::npos) << r.subjects[1].reason;
    EXPECT_EQ(r.subjects[2].status, SubjectStatus::failed);
    EXPECT_NE(r.subjects[2].reason.find("report.json: cannot open"), std::string::npos) << r.subjects[2].reason;
    EXPECT_EQ(r.subjects[3].status, SubjectStatus::failed);
    EXPECT_NE(r.subjects[3].reason.find("does not hold one integer"), std::string::npos);
}

TEST_F(PopulationTest, BadDirectoriesAndPlansAreRefused)
{
    EXPECT_THROW((void)write_population(dir_ / "none"), IoError);
    EXPECT_THROW((void)write_population(dir_), IoError) << "no plan.json";
    spit(dir_ / "plan.json", "{\"subjects\": [");
    EXPECT_THROW((void)write_population(dir_), IoError);
    spit(dir_ / "plan.json", "{\"subjects\": []}");
    EXPECT_THROW((void)write_population(dir_), InvalidInput);
    spit(dir_ / "plan.json", "{\"subjects\": [{\"surface\": \"/a.stl\"}]}");
    EXPECT_THROW((void)write_population(dir_), InvalidInput);
    spit(dir_ / "plan.json", "{\"subjects\": [{\"subject\": \"../up\"}]}");
    EXPECT_THROW((void)write_population(dir_), InvalidInput);
    spit(dir_ / "plan.json", "{\"subjects\": [{\"subject\": \"A\"}, {\"subject\": \"A\"}]}");
    EXPECT_THROW((void)write_population(dir_), InvalidInput);
    spit(dir_ / "plan.json", "{\"subjects\": [{\"subject\": \"A\", \"mirror\": \"w\"}]}");
    EXPECT_THROW((void)write_population(dir_), InvalidInput);
    EXPECT_FALSE(fs::exists(dir_ / "population.csv"));
}

// ------------------------------------------------------------------ the command-line tool

struct Outcome {
    int code = -1;
    std::string err, out;
};

Outcome hexmap_cli(const std::string& args, const fs::path& scratch)
{
    const fs::path err = scratch / "stderr.txt", out = scratch / "stdout.txt";
    const std::string cmd = std::string(HEXMAP_CLI) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(err), slurp(out)};
}

/// A cohort directory from two real runs of the bundled phalanx (the second on a mirrored,
/// enlarged copy, run with --mirror-target x), a failed and a missing subject; built once
/// (about 5 s).
class PopulationCliTest : public ::testing::Test {
protected:
    static void SetUpTestSuite()
    {
        // ctest runs each test in its own process, some side by side: one directory per process.
        root_ = fs::temp_directory_path() / ("hexmap_population_cli_" + std::to_string(::getpid()));
        fs::remove_all(root_);
        fs::create_directories(root_ / "cohort" / "subjects");
        const fs::path ex = test::example_dir();
        const fs::path right = ex / "opensim_mobl_r_index_proximal.stl";
        TriangleSurface left = io::read_surface(right);
        const Vec3 c = bounding_box(left.points).center();
        for (Vec3& p : left.points) {
            p = c + 1.08 * (p - c);
            p.x() = -p.x();
        }
        std::reverse(left.triangles.begin(), left.triangles.end());
        for (Tri& t : left.triangles)
            std::swap(t[1], t[2]); // outward again after the reflection
        io::write_stl(root_ / "left.stl", left);
        // The template's own seeds: every subject gets the same numbering (with --elements the
        // seeds follow each subject's mapped blocks). The two runs go side by side.
        json subjects = json::array();
        const std::pair<std::string, fs::path> runs[2] = {{"R", right}, {"L", root_ / "left.stl"}};
        std::string script;
        for (const auto& [id, target] : runs) {
            const fs::path out = root_ / "cohort" / "subjects" / id;
            const std::string mirror = id == "L" ? " --mirror-target x" : "";
            const std::string args = "-q run --template " + (ex / "1P_4Box_Gaus05Hypercube.vtk").string() +
                                     " --template-surface " +
                                     (ex / "iafemesh_1P-SC05030303R_hexmesh_boundary.stl").string() + " --target " +
                                     target.string() + " --no-figures" + mirror + " -o " + out.string();
            script += "(" + std::string(HEXMAP_CLI) + " " + args + " >" + (root_ / (id + ".log")).string() +
                      " 2>&1; echo $? >" + (root_ / (id + ".code")).string() + ") & ";
            subjects.push_back({{"subject", id}, {"surface", target.string()},
                                {"mirror", id == "L" ? json("x") : json(nullptr)}, {"outdir", out.string()}});
        }
        script += "wait";
        (void)std::system(script.c_str());
        for (const auto& [id, target] : runs) {
            const fs::path out = root_ / "cohort" / "subjects" / id;
            fs::create_directories(out);
            fs::copy_file(root_ / (id + ".log"), out / "run.log", fs::copy_options::overwrite_existing);
            const std::string code = slurp(root_ / (id + ".code"));
            spit(out / "exit_code", code);
            run_codes_.push_back(code.empty() ? -1 : std::stoi(code));
        }
        spit(root_ / "cohort" / "subjects" / "F" / "run-failed.json",
             json{{"failed_stage", "mapping"}, {"reason", "the template does not fit this bone"}}.dump());
        spit(root_ / "cohort" / "subjects" / "F" / "exit_code", "5\n");
        spit(root_ / "cohort" / "subjects" / "F" / "run.log", "hexmap: [map]\n");
        subjects.push_back({{"subject", "F"}, {"mirror", nullptr}});
        subjects.push_back({{"subject", "M"}, {"mirror", nullptr}}); // never started
        spit(root_ / "cohort" / "plan.json", json{{"hexmap_version", "test"}, {"subjects", subjects}}.dump(2));
    }
    static void TearDownTestSuite() { fs::remove_all(root_); }
    void SetUp() override
    {
        for (int code : run_codes_)
            ASSERT_TRUE(code == 0 || code == 7) << "a phalanx run failed: " << slurp(root_ / "R.log")
                                                << slurp(root_ / "L.log");
        // Each test starts from the cohort without population outputs.
        for (const char* f : {"population.csv", "population.md", "figures", "shape_model"})
            fs::remove_all(cohort() / f);
    }
    static fs::path cohort() { return root_ / "cohort"; }
    static fs::path root_;
    static std::vector<int> run_codes_;
};

fs::path PopulationCliTest::root_;
std::vector<int> PopulationCliTest::run_codes_;

TEST_F(PopulationCliTest, TableShapeModelAndPictureOfTwoRealRuns)
{
    const Outcome o = hexmap_cli("population " + cohort().string() + " --no-figures", root_);
    ASSERT_EQ(o.code, 0) << o.err;
    EXPECT_NE(o.out.find("population: 4 subjects:"), std::string::npos) << o.out;
    EXPECT_NE(o.out.find("1 failed, 1 missing; numbering shared by 2 of 2 meshed; shape model of 2 subjects"),
              std::string::npos) << o.out;

    const auto rows = read_csv(cohort() / "population.csv");
    ASSERT_EQ(rows.size(), 4u);
    EXPECT_TRUE(rows[0].at("status") == "pass" || rows[0].at("status") == "goals_missed");
    EXPECT_TRUE(rows[1].at("status") == "pass" || rows[1].at("status") == "goals_missed");
    EXPECT_EQ(rows[2].at("status"), "failed");
    EXPECT_EQ(rows[2].at("failed_stage"), "mapping");
    EXPECT_EQ(rows[3].at("status"), "missing");
    EXPECT_EQ(rows[1].at("mirror"), "x");
    EXPECT_FALSE(rows[0].at("connectivity_hash").empty());
    EXPECT_EQ(rows[0].at("connectivity_hash"), rows[1].at("connectivity_hash"))
        << "the mirrored subject is numbered as the other once mirrored back";
    EXPECT_EQ(rows[0].at("same_numbering"), "yes");
    EXPECT_EQ(rows[1].at("same_numbering"), "yes");
    EXPECT_EQ(rows[0].at("nodes"), rows[1].at("nodes"));
    // How far improvement slid the boundary nodes (the runs' report.json): a distance, given for the meshed only.
    for (int k : {0, 1})
        EXPECT_GE(std::stod(rows[static_cast<size_t>(k)].at("boundary_slide_mm")), 0.0) << k;
    EXPECT_TRUE(rows[2].at("boundary_slide_mm").empty());
    // The mirrored run's mesh.vtu, hashed as written, differs: its elements list their nodes in
    // mirrored local order.
    EXPECT_NE(connectivity_hash(io::read_hex_mesh(cohort() / "subjects" / "L" / "mesh.vtu")),
              rows[0].at("connectivity_hash"));

    const long long n = std::stoll(rows[0].at("nodes"));
    if (numpy_available()) {
        const std::string check = "/usr/bin/python3 -c \"import numpy as np; a = np.load('" +
                                  (cohort() / "shape_model" / "nodes.npy").string() + "'); assert a.shape == (2, " +
                                  std::to_string(n) + ", 3), a.shape; assert np.isfinite(a).all()\"";
        EXPECT_EQ(std::system(check.c_str()), 0);
    }
    // mean.vtu as VTK reads it: the mode arrays, one tuple per node.
    vtkNew<vtkXMLUnstructuredGridReader> reader;
    reader->SetFileName((cohort() / "shape_model" / "mean.vtu").string().c_str());
    reader->Update();
    vtkUnstructuredGrid* ug = reader->GetOutput();
    ASSERT_NE(ug, nullptr);
    EXPECT_EQ(ug->GetNumberOfPoints(), n);
    vtkDataArray* mode = ug->GetPointData()->GetArray("mode_1");
    ASSERT_NE(mode, nullptr);
    EXPECT_EQ(mode->GetNumberOfComponents(), 3);
    vtkDataArray* mag = ug->GetPointData()->GetArray("mode_1_magnitude");
    ASSERT_NE(mag, nullptr);
    double largest = 0;
    for (vtkIdType i = 0; i < n; ++i)
        largest = std::max(largest, mag->GetComponent(i, 0));
    EXPECT_GT(largest, 0.1) << "the enlarged copy differs from the other by about 1 mm";
    EXPECT_EQ(ug->GetPointData()->GetArray("mode_2"), nullptr) << "two subjects have one mode";
    // No inverted element in the mean mesh.
    const HexMesh mean = io::read_hex_mesh(cohort() / "shape_model" / "mean.vtu");
    const QualitySummary q = summarize_quality(mean);
    EXPECT_EQ(q.sj_nonpositive.count, 0u);
    EXPECT_GT(q.min_scaled_jacobian, 0.0);
    const std::string md = slurp(cohort() / "population.md");
    EXPECT_NE(md.find("every meshed subject has the same node and element numbering"), std::string::npos) << md;
    EXPECT_NE(md.find("0 inverted elements"), std::string::npos) << md;

    // Again without --force: refused, exit 3; with it, written again.
    const Outcome again = hexmap_cli("population " + cohort().string() + " --no-figures", root_);
    EXPECT_EQ(again.code, 3);
    EXPECT_NE(again.err.find("already exists (use --force to overwrite)"), std::string::npos) << again.err;
    EXPECT_EQ(hexmap_cli("-q population " + cohort().string() + " --no-figures --force --align similarity", root_).code, 0);

    // The picture of the first mode, under xvfb-run when there is no display.
    {
        const bool display = std::getenv("DISPLAY") && *std::getenv("DISPLAY");
        if (!display && std::system("command -v xvfb-run >/dev/null 2>&1") != 0)
            GTEST_SKIP() << "no display and no xvfb-run on this machine: the picture of the first mode is not checked";
        const Outcome drawn = hexmap_cli("population " + cohort().string() + " --modes 1 --force", root_);
        ASSERT_EQ(drawn.code, 0) << drawn.err;
        const fs::path png = cohort() / "shape_model" / "pc1.png";
        ASSERT_TRUE(fs::exists(png)) << drawn.err;
        vtkNew<vtkPNGReader> png_reader;
        png_reader->SetFileName(png.string().c_str());
        png_reader->Update();
        int dims[3];
        png_reader->GetOutput()->GetDimensions(dims);
        EXPECT_EQ(dims[0], 1800);
        EXPECT_EQ(dims[1], 700);
        EXPECT_NE(slurp(cohort() / "population.md").find("(shape_model/pc1.png)"), std::string::npos);
    }
}

TEST_F(PopulationTest, CommandExitsWithFileAndInputCodesOnUnusableDirectories)
{
    const fs::path scratch = dir_;
    Outcome o = hexmap_cli("population " + (scratch / "none").string(), dir_);
    EXPECT_EQ(o.code, 3);
    EXPECT_NE(o.err.find("none: not a directory"), std::string::npos) << o.err;
    o = hexmap_cli("population " + scratch.string(), dir_);
    EXPECT_EQ(o.code, 3);
    EXPECT_NE(o.err.find("plan.json: cannot open"), std::string::npos) << o.err;
    spit(scratch / "plan.json", "{\"subjects\": []}");
    o = hexmap_cli("population " + scratch.string(), dir_);
    EXPECT_EQ(o.code, 4);
    EXPECT_NE(o.err.find("plan.json: the subject list is empty"), std::string::npos) << o.err;
    EXPECT_FALSE(fs::exists(scratch / "population.csv"));
    EXPECT_EQ(hexmap_cli("population " + scratch.string() + " --align affine", dir_).code, 2);
}

} // namespace
} // namespace hexmap
