// hexmap batch as a user runs it: every subject of a manifest, one failure stopping no other,
// the numbering checked, and a batch started again redoing only what is not done.
#include <chrono>
#include <fstream>
#include <thread>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "hexmap/core/surface.h"
#include "hexmap/io/io.h"
#include "test_data.h"

namespace hexmap {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

class BatchTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        dir_ = test::fresh_test_dir("hexmap_batch");
        fs::create_directories(dir_ / "bones");
        // A right bone (the bundled target) and its mirror image, a left one.
        fs::copy_file(ex("opensim_mobl_r_index_proximal.stl"), dir_ / "bones/right.stl");
        TriangleSurface left = io::read_surface(ex("opensim_mobl_r_index_proximal.stl"));
        for (Vec3& p : left.points)
            p.x() = -p.x();
        for (Tri& t : left.triangles)
            std::swap(t[1], t[2]);
        io::write_stl(dir_ / "bones/left.stl", left);
    }
    void TearDown() override { fs::remove_all(dir_); }

    static std::string ex(const char* f) { return (test::example_dir() / f).string(); }
    fs::path manifest(const std::string& rows) const
    {
        const fs::path m = dir_ / "cohort.csv";
        std::ofstream(m) << "subject,surface,side\n" << rows;
        return m;
    }
    /// The batch's arguments; the template's own seeds, so that every subject has the same numbering.
    std::string batch_args(const fs::path& m, const fs::path& out, const std::string& more = "") const
    {
        return "batch " + m.string() + " --template " + ex("1P_4Box_Gaus05Hypercube.vtk") + " --template-surface " +
               ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") + " --template-side right -o " + out.string() +
               " --no-population --run-options \"--no-figures --improve-rounds 1" + more + "\"";
    }
    test::CliOutcome hexmap(const std::string& args) const { return test::run_hexmap(args, dir_); }
    static json report(const fs::path& subject) { return json::parse(test::slurp(subject / "report.json")); }
    static int exit_code(const fs::path& subject) { return std::stoi(test::slurp(subject / "exit_code")); }
    fs::path dir_;
};

TEST_F(BatchTest, RunsEverySubjectAFailureStopsNoOtherAndTheNumberingIsChecked)
{
    const fs::path m = manifest("right,bones/right.stl,right\nleft,bones/left.stl,left\nabsent,bones/absent.stl,right\n");
    const fs::path out = dir_ / "out";
    const auto r = hexmap(batch_args(m, out));
    EXPECT_EQ(r.code, 9) << r.out << r.err; // a subject failed
    EXPECT_NE(r.out.find("3 subjects"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("failed: absent (exit 3)"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("absent.stl"), std::string::npos) << r.err; // the progress line names the file
    const fs::path right = out / "subjects/right", left = out / "subjects/left", absent = out / "subjects/absent";
    for (const fs::path& s : {right, left}) {
        const int code = exit_code(s);
        EXPECT_TRUE(code == 0 || code == 7) << s << ": " << test::slurp(s / "run.log");
        EXPECT_TRUE(fs::exists(s / "mesh.vtu")) << s;
        EXPECT_EQ(report(s)["exit_code"].get<int>(), code);
        EXPECT_EQ(report(s)["verdict"]["status"].get<std::string>(), code == 0 ? "pass" : "goals_missed");
    }
    // The left bone was mirrored onto the right template, and numbered as the right one.
    EXPECT_EQ(report(left)["mirror_target"].get<std::string>(), "x");
    EXPECT_TRUE(report(right)["mirror_target"].is_null());
    EXPECT_EQ(report(left)["connectivity_hash"], report(right)["connectivity_hash"]);
    EXPECT_EQ(report(left)["elements"], report(right)["elements"]);
    // The failing subject: its exit code and log say why; no result.
    EXPECT_EQ(exit_code(absent), 3);
    EXPECT_NE(test::slurp(absent / "run.log").find("absent.stl"), std::string::npos);
    EXPECT_FALSE(fs::exists(absent / "mesh.vtu"));
    // The plan holds each subject's exact run arguments.
    const json plan = json::parse(test::slurp(out / "plan.json"));
    ASSERT_EQ(plan["subjects"].size(), 3u);
    EXPECT_EQ(plan["subjects"][1]["mirror"].get<std::string>(), "x");
    const auto& run = plan["subjects"][1]["run"];
    EXPECT_EQ(run[0].get<std::string>(), "run");
    EXPECT_NE(std::find(run.begin(), run.end(), "--mirror-target"), run.end());
}

TEST_F(BatchTest, StartedAgainItRunsOnlyWhatChanged)
{
    const fs::path m = manifest("right,bones/right.stl,right\nleft,bones/left.stl,left\n");
    const fs::path out = dir_ / "out";
    ASSERT_NE(hexmap(batch_args(m, out)).code, 9);
    const auto t_right = fs::last_write_time(out / "subjects/right/mesh.vtu");
    const auto t_left = fs::last_write_time(out / "subjects/left/mesh.vtu");
    // Nothing changed: nothing runs.
    auto r = hexmap(batch_args(m, out));
    EXPECT_NE(r.err.find("0 to run, 2 up to date"), std::string::npos) << r.err;
    EXPECT_EQ(fs::last_write_time(out / "subjects/right/mesh.vtu"), t_right);
    // One surface changed (its checksum differs): that subject alone runs again.
    TriangleSurface s = io::read_surface(dir_ / "bones/left.stl");
    for (Vec3& p : s.points)
        p *= 1.01;
    io::write_stl(dir_ / "bones/left.stl", s);
    r = hexmap(batch_args(m, out));
    EXPECT_NE(r.err.find("1 to run, 1 up to date"), std::string::npos) << r.err;
    EXPECT_EQ(fs::last_write_time(out / "subjects/right/mesh.vtu"), t_right);
    EXPECT_NE(fs::last_write_time(out / "subjects/left/mesh.vtu"), t_left);
    // Other run options: every subject runs again.
    r = hexmap(batch_args(m, out, " --goal-min-sj 0.2"));
    EXPECT_NE(r.err.find("2 to run, 0 up to date"), std::string::npos) << r.err;
    // A result that another run wrote since (the workflow, a run by hand) is not taken for batch's own.
    std::ofstream(out / "subjects/right/exit_code") << "3\n";
    r = hexmap(batch_args(m, out, " --goal-min-sj 0.2"));
    EXPECT_NE(r.err.find("1 to run, 1 up to date"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("right: started"), std::string::npos) << r.err;
    // Asked for: all again.
    r = hexmap(batch_args(m, out, " --goal-min-sj 0.2") + " --rerun");
    EXPECT_NE(r.err.find("2 to run, 0 up to date"), std::string::npos) << r.err;
}

TEST_F(BatchTest, RetriesFailedSubjectsOnlyWhenAskedAndTakesPerSubjectOptions)
{
    const fs::path m = dir_ / "cohort.csv", out = dir_ / "out";
    std::ofstream(m) << "subject,surface,side,options\nright,bones/right.stl,right,--goal-min-sj 0.99\n"
                        "absent,bones/absent.stl,right,\n";
    auto r = hexmap(batch_args(m, out));
    EXPECT_EQ(r.code, 9) << r.err;
    // The subject's own options reach its run: the verdict's goal it asked for is missed.
    EXPECT_EQ(exit_code(out / "subjects/right"), 7);
    EXPECT_EQ(report(out / "subjects/right")["options"]["goal_min_sj"].get<double>(), 0.99);
    r = hexmap(batch_args(m, out));
    EXPECT_NE(r.err.find("0 to run, 2 up to date"), std::string::npos) << r.err;
    r = hexmap(batch_args(m, out) + " --retry-failed");
    EXPECT_NE(r.err.find("1 to run, 1 up to date"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("absent: started"), std::string::npos) << r.err;
}

TEST_F(BatchTest, RefusesRunOptionsThatBatchSetsItself)
{
    const fs::path out = dir_ / "out";
    auto r = hexmap(batch_args(manifest("right,bones/right.stl,right\n"), out, " --output=elsewhere"));
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("--output=elsewhere is set by batch"), std::string::npos) << r.err;
    const fs::path m = dir_ / "own.csv";
    std::ofstream(m) << "subject,surface,options\nright,bones/right.stl,--mirror-target y\n";
    r = hexmap(batch_args(m, out));
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("own.csv:2: options: --mirror-target is set by batch"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out / "subjects"));
}

TEST_F(BatchTest, KilledHalfWayAndStartedAgainItRedoesOnlyTheUnfinishedSubjects)
{
    const fs::path m = manifest("first,bones/right.stl,right\nsecond,bones/left.stl,left\nthird,bones/right.stl,right\n");
    const fs::path out = dir_ / "out";
    // Start the batch (one subject at a time) and kill it, with SIGKILL, once the first subject is done.
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        const std::string cmd = "exec " + std::string(HEXMAP_CLI) + " " + batch_args(m, out) + " -j 1 >" +
                                (dir_ / "killed.out").string() + " 2>&1";
        ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    // A subject is done when batch has stamped it (its exit_code is written just before the
    // stamp, whose checksums include it).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(600);
    int status = 0;
    bool ended = false; // the batch ended by itself (a subject that crashed gets no stamp)
    while (!fs::exists(out / "subjects/first/batch-stamp.json") && std::chrono::steady_clock::now() < deadline &&
           !(ended = ::waitpid(pid, &status, WNOHANG) == pid))
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!ended) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
    }
    ASSERT_TRUE(fs::exists(out / "subjects/first/batch-stamp.json")) << test::slurp(dir_ / "killed.out");
    ASSERT_FALSE(fs::exists(out / "subjects/third/batch-stamp.json")) << "the batch ended before it was killed";
    // Which subjects it had finished (on a busy machine, the second may be one of them), and
    // which had no mesh yet.
    std::vector<std::string> unfinished, meshless;
    for (const char* s : {"first", "second", "third"}) {
        if (!fs::exists(out / "subjects" / s / "batch-stamp.json"))
            unfinished.emplace_back(s);
        if (!fs::exists(out / "subjects" / s / "mesh.vtu"))
            meshless.emplace_back(s);
    }
    // The run it was in the middle of dies with it (a run takes about a second here): no mesh
    // appears behind the killed batch, no process is left writing into a subject's folder.
    std::this_thread::sleep_for(std::chrono::seconds(4));
    for (const std::string& s : meshless)
        EXPECT_FALSE(fs::exists(out / "subjects" / s / "mesh.vtu")) << s << ": the run went on without its batch";
    for (const std::string& s : unfinished) {
        EXPECT_FALSE(fs::exists(out / "subjects" / s / "batch-stamp.json")) << s;
        // (The bracket keeps pgrep's own shell, whose command line holds the pattern, from matching.)
        const std::string pattern = (out / "subjects").string() + "/[" + s.substr(0, 1) + "]" + s.substr(1);
        EXPECT_NE(std::system(("pgrep -f '" + pattern + "' > /dev/null").c_str()), 0) << s;
    }
    const auto t_first = fs::last_write_time(out / "subjects/first/mesh.vtu");

    const auto r = hexmap(batch_args(m, out) + " -j 2");
    const std::size_t finished = 3 - unfinished.size();
    EXPECT_NE(r.err.find(std::to_string(unfinished.size()) + " to run, " + std::to_string(finished) + " up to date"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("first: up to date"), std::string::npos) << r.err;
    EXPECT_EQ(fs::last_write_time(out / "subjects/first/mesh.vtu"), t_first);
    for (const char* s : {"first", "second", "third"}) {
        const int code = exit_code(out / "subjects" / s);
        EXPECT_TRUE(code == 0 || code == 7) << s;
        EXPECT_TRUE(fs::exists(out / "subjects" / s / "mesh.vtu")) << s;
    }
    // The same template, the same numbering, the same mesh for the same bone.
    EXPECT_EQ(test::slurp(out / "subjects/first/mesh.inp"), test::slurp(out / "subjects/third/mesh.inp"));
}

TEST_F(BatchTest, BadManifestOrTemplateStopsBeforeAnythingRuns)
{
    const fs::path out = dir_ / "out";
    auto r = hexmap(batch_args(manifest("right,bones/right.stl,sideways\n"), out));
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("cohort.csv:2"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    r = hexmap("batch " + manifest("right,bones/right.stl,right\n").string() + " --template " + (dir_ / "no.vtk").string() +
               " --template-surface " + ex("iafemesh_1P-SC05030303R_hexmesh_boundary.stl") +
               " --template-side right -o " + out.string());
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("no.vtk"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
}


// Options `run` would refuse are found before any subject runs, named by where they come from.
TEST_F(BatchTest, RunOptionsRunWouldRefuseStopItBeforeAnythingRuns)
{
    const fs::path out = dir_ / "out";
    auto r = hexmap(batch_args(manifest("right,bones/right.stl,right\n"), out, " --no-figure"));
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("--run-options"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--no-figure"), std::string::npos) << r.err;
    const fs::path m = dir_ / "own.csv";
    std::ofstream(m) << "subject,surface,options\nright,bones/right.stl,\nleft,bones/left.stl,--elemnts 5000\n";
    r = hexmap(batch_args(m, out));
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("own.csv:3: options of subject left"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out / "subjects"));
}

// --plan-only (what the workflow calls each time it starts, dry runs too) does not replace
// another plan unless asked.
TEST_F(BatchTest, PlanOnlyKeepsAnotherPlanUnlessForced)
{
    const fs::path m = manifest("right,bones/right.stl,right\nleft,bones/left.stl,left\n"), out = dir_ / "out";
    ASSERT_EQ(hexmap(batch_args(m, out) + " --plan-only").code, 0);
    const std::string first = test::slurp(out / "plan.json");
    EXPECT_EQ(hexmap(batch_args(m, out) + " --plan-only").code, 0); // the same plan again
    auto r = hexmap(batch_args(m, out, " --goal-min-sj 0.2") + " --plan-only");
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_NE(r.err.find("plan.json: holds another plan"), std::string::npos) << r.err;
    EXPECT_EQ(test::slurp(out / "plan.json"), first);
    EXPECT_EQ(hexmap(batch_args(m, out, " --goal-min-sj 0.2") + " --plan-only --force").code, 0);
    EXPECT_NE(test::slurp(out / "plan.json"), first);
    EXPECT_FALSE(fs::exists(out / "subjects/right/mesh.vtu")); // nothing ran
}

} // namespace
} // namespace hexmap
