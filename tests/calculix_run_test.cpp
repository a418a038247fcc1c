// Child processes (process.h) and CalculiX runs (calculix.h) read back with read_frd.h and
// read_ccx_dat.h: a bar in uniaxial tension against F L / (E A), F / A and F^2 L / (2 E A); a
// deck with an error; a program that outlives its timeout. The CalculiX tests skip, saying so,
// when no ccx is found.
#include "hexmap/workflow/calculix.h"

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fe_test_util.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/read_ccx_dat.h"
#include "hexmap/io/read_frd.h"
#include "hexmap/workflow/process.h"

namespace {

namespace fs = std::filesystem;
using hexmap::IoError;
using hexmap::Vec3;
namespace wf = hexmap::workflow;

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class TempDirTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() / ("hexmap_ccx_run_" + std::string(info->test_suite_name()) + "_" +
                                            std::string(info->name()) + "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

// ---------------------------------------------------------------- processes

using Process = TempDirTest;

TEST_F(Process, ExitCodeEnvironmentDirectoryAndLog)
{
    wf::ProcessOptions o;
    o.working_directory = dir_;
    o.environment = {{"HEXMAP_PROCESS_TEST", "forty two"}, {"OMP_NUM_THREADS", "1"}};
    o.log = dir_ / "out.log";
    const wf::ProcessResult r =
        wf::run_process({"sh", "-c", "echo \"$HEXMAP_PROCESS_TEST $OMP_NUM_THREADS\"; pwd; echo oops >&2; exit 3"}, o);
    EXPECT_EQ(r.exit_code, 3);
    EXPECT_EQ(r.signal, 0);
    EXPECT_FALSE(r.timed_out);
    EXPECT_EQ(slurp(o.log), "forty two 1\n" + fs::canonical(dir_).string() + "\noops\n");
}

TEST_F(Process, ArgumentsGoAsTheyAreWithoutAShell)
{
    wf::ProcessOptions o;
    o.log = dir_ / "out.log";
    const wf::ProcessResult r = wf::run_process({"printf", "%s|", "a b", "$HOME", "*", "'q'"}, o);
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_EQ(slurp(o.log), "a b|$HOME|*|'q'|");
}

TEST_F(Process, ASignalIsReportedAsSuch)
{
    const wf::ProcessResult r = wf::run_process({"sh", "-c", "kill -KILL $$"});
    EXPECT_EQ(r.signal, SIGKILL);
    EXPECT_EQ(r.exit_code, -1);
    EXPECT_FALSE(r.timed_out);
}

TEST_F(Process, OneThatOutlivesItsTimeoutIsKilledWithItsGroup)
{
    wf::ProcessOptions o;
    o.timeout = 1.0;
    o.log = dir_ / "out.log";
    // The shell starts a second sleep in the background: it must end with the group.
    const fs::path marker = dir_ / "child.pid";
    const wf::ProcessResult r = wf::run_process(
        {"sh", "-c", "sleep 30 & echo $! > '" + marker.string() + "'; sleep 30"}, o);
    EXPECT_TRUE(r.timed_out);
    EXPECT_EQ(r.signal, SIGTERM);
    EXPECT_GE(r.seconds, 0.9);
    EXPECT_LT(r.seconds, 5.0);
    const std::string pid_text = slurp(marker);
    ASSERT_FALSE(pid_text.empty());
    const pid_t child = static_cast<pid_t>(std::stol(pid_text));
    // Killed by SIGTERM, the orphan is gone or a zombie waiting for init: wait up to 2 s.
    auto gone = [&] {
        if (::kill(child, 0) != 0)
            return true;
        const std::string stat = slurp("/proc/" + std::to_string(child) + "/stat");
        const std::size_t paren = stat.rfind(')');
        return paren != std::string::npos && paren + 2 < stat.size() && stat[paren + 2] == 'Z';
    };
    for (int k = 0; k < 200 && !gone(); ++k)
        ::usleep(10000);
    EXPECT_TRUE(gone()) << "the background sleep " << child << " outlived its group";
}

volatile std::sig_atomic_t seen_by_caller = 0;
extern "C" void caller_handler(int sig) { seen_by_caller = sig; }

// A Ctrl-C (SIGINT) reaching the caller while it waits stops the program's group, which a
// terminal's signal does not reach, and then goes on to the caller's own handler.
TEST_F(Process, AnInterruptOfTheCallerStopsTheProgramAndReachesTheCaller)
{
    struct sigaction mine {}, before {};
    mine.sa_handler = caller_handler;
    sigemptyset(&mine.sa_mask);
    ::sigaction(SIGINT, &mine, &before);
    seen_by_caller = 0;
    const pid_t self = ::getpid();
    // The interrupt comes from another process a second after the program starts.
    const pid_t sender = ::fork();
    if (sender == 0) {
        ::usleep(1000000);
        ::kill(self, SIGINT);
        ::_exit(0);
    }
    wf::ProcessOptions o;
    o.log = dir_ / "out.log";
    const wf::ProcessResult r = wf::run_process({"sleep", "30"}, o);
    int status = 0;
    ::waitpid(sender, &status, 0);
    ::sigaction(SIGINT, &before, nullptr);
    EXPECT_FALSE(r.timed_out);
    EXPECT_EQ(r.interrupted, SIGINT);
    EXPECT_EQ(r.signal, SIGTERM); // what stopped the program's group
    EXPECT_LT(r.seconds, 5.0) << "the program ran on after the interrupt";
    EXPECT_EQ(seen_by_caller, SIGINT) << "the caller's handler did not get the interrupt";
}

TEST_F(Process, ARelativeProgramPathHoldsFromTheCallersDirectory)
{
    const fs::path tool = dir_ / "tool.sh";
    std::ofstream(tool) << "#!/bin/sh\necho ran in \"$(pwd)\"\n";
    fs::permissions(tool, fs::perms::owner_all);
    fs::create_directories(dir_ / "elsewhere");
    wf::ProcessOptions o;
    o.working_directory = dir_ / "elsewhere";
    o.log = dir_ / "out.log";
    const fs::path relative = fs::relative(tool, fs::current_path());
    ASSERT_NE(relative.string().find('/'), std::string::npos);
    const wf::ProcessResult r = wf::run_process({relative.string()}, o);
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_EQ(slurp(o.log), "ran in " + fs::canonical(dir_ / "elsewhere").string() + "\n");
}

TEST_F(Process, AMissingProgramOrDirectoryIsAnIoError)
{
    EXPECT_THROW(wf::run_process({"hexmap-no-such-program-xyz"}), IoError);
    EXPECT_THROW(wf::run_process({(dir_ / "nothing").string()}), IoError);
    wf::ProcessOptions o;
    o.working_directory = dir_ / "not-there";
    EXPECT_THROW(wf::run_process({"true"}, o), IoError);
    EXPECT_THROW(wf::run_process({}), hexmap::InvalidInput);
    EXPECT_TRUE(wf::find_program("hexmap-no-such-program-xyz").empty());
    EXPECT_FALSE(wf::find_program("sh").empty());
}

// ---------------------------------------------------------------- CalculiX

/// A bar of nx x ny x nz C3D8 hexes filling [0, side]^2 x [0, length], clamped at z = 0 (every
/// node there fixed in x, y, z; with nu = 0 that leaves the bar uniaxial), pulled along z by
/// `force` shared equally by the nodes of the end z = length.
struct Bar {
    int nx = 1, ny = 1, nz = 5;
    double side = 1;       ///< mm
    double length = 10;    ///< mm
    double youngs = 17000; ///< MPa
    double force = 100;    ///< N, total along +z
    bool with_material = true;

    [[nodiscard]] double area() const { return side * side; }

    /// Writes the deck; returns its path.
    fs::path write(const fs::path& dir, const std::string& stem) const
    {
        const hexmap::HexMesh m =
            hexmap::test::make_grid_mesh(nx, ny, nz, Vec3(0, 0, 0), Vec3(side, side, length));
        std::string d = "*HEADING\nbar in tension\n*NODE, NSET=NALL\n";
        char buf[256];
        std::vector<int> fixed, loaded;
        for (std::size_t i = 0; i < m.points.size(); ++i) {
            const Vec3& p = m.points[i];
            std::snprintf(buf, sizeof buf, "%zu, %.12g, %.12g, %.12g\n", i + 1, p.x(), p.y(), p.z());
            d += buf;
            if (p.z() == 0)
                fixed.push_back(static_cast<int>(i + 1));
            if (p.z() == length)
                loaded.push_back(static_cast<int>(i + 1));
        }
        // make_grid_mesh gives VTK order, which for a hexahedron is C3D8's.
        d += "*ELEMENT, TYPE=C3D8, ELSET=ALL\n";
        for (std::size_t e = 0; e < m.elements.size(); ++e) {
            d += std::to_string(e + 1);
            for (int v : m.elements[e])
                d += ", " + std::to_string(v + 1);
            d += "\n";
        }
        auto nset = [&](const char* name, const std::vector<int>& ids) {
            d += std::string("*NSET, NSET=") + name + "\n";
            for (int id : ids)
                d += std::to_string(id) + "\n";
        };
        nset("FIXED", fixed);
        nset("LOADED", loaded);
        if (with_material) {
            std::snprintf(buf, sizeof buf, "*MATERIAL, NAME=STEEL\n*ELASTIC\n%.12g, 0\n", youngs);
            d += buf;
        }
        d += "*SOLID SECTION, ELSET=ALL, MATERIAL=STEEL\n";
        d += "*STEP\n*STATIC\n*BOUNDARY\nFIXED, 1, 3\n*CLOAD\n";
        for (int id : loaded) {
            std::snprintf(buf, sizeof buf, "%d, 3, %.17g\n", id, force / static_cast<double>(loaded.size()));
            d += buf;
        }
        d += "*NODE FILE\nU, RF\n*EL FILE\nS, E, ENER\n";
        d += "*NODE PRINT, NSET=FIXED, TOTALS=ONLY\nRF\n";
        d += "*EL PRINT, ELSET=ALL, TOTALS=ONLY\nELSE\n"; // the strain energy of the set
        d += "*EL PRINT, ELSET=ALL\nENER\n";               // its density at the integration points
        d += "*END STEP\n";
        const fs::path deck = dir / (stem + ".inp");
        std::ofstream(deck) << d;
        return deck;
    }
};

class Calculix : public TempDirTest {
protected:
    void SetUp() override
    {
        TempDirTest::SetUp();
        if (wf::find_calculix().empty())
            GTEST_SKIP() << "CalculiX not found (no ccx on PATH and no HEXMAP_CCX): CalculiX runs not tested";
    }
};

TEST_F(Calculix, BarInTensionMatchesTheClosedForms)
{
    const Bar bar;
    const fs::path deck = bar.write(dir_, "bar");
    const wf::CalculixRun run = wf::run_calculix(deck, {});
    ASSERT_TRUE(run.converged) << run.error << "\n" << slurp(run.log);
    EXPECT_TRUE(run.ran);
    EXPECT_EQ(run.exit_code, 0);
    EXPECT_TRUE(run.error.empty());
    EXPECT_EQ(run.frd, dir_ / "bar.frd");
    EXPECT_GT(run.seconds, 0);

    const double F = bar.force, L = bar.length, E = bar.youngs, A = bar.area();
    const double stretch = F * L / (E * A);
    const double stress = F / A;
    const double energy = F * F * L / (2 * E * A);

    const hexmap::io::FrdResults frd = hexmap::io::read_frd(run.frd);
    EXPECT_EQ(frd.nodes.size(), 24u);
    EXPECT_EQ(frd.elements.size(), 5u);
    const auto* disp = hexmap::io::last_frd_set(frd, "DISP");
    ASSERT_NE(disp, nullptr);
    int loaded = 0;
    for (std::size_t r = 0; r < disp->node_ids.size(); ++r) {
        const Vec3& p = frd.nodes.at(disp->node_ids[r]);
        const auto row = static_cast<Eigen::Index>(r);
        // Uniaxial with nu = 0: u_z grows linearly along the bar, no lateral motion.
        EXPECT_NEAR(disp->values(row, 2), stretch * p.z() / L, 0.01 * stretch) << "node " << disp->node_ids[r];
        EXPECT_NEAR(disp->values(row, 0), 0, 1e-6 * stretch);
        if (p.z() == L)
            ++loaded;
    }
    EXPECT_EQ(loaded, 4);
    const auto umax = hexmap::io::max_displacement(*disp);
    EXPECT_NEAR(umax.magnitude, stretch, 0.01 * stretch);
    EXPECT_EQ(frd.nodes.at(umax.node).z(), L);

    const auto* s = hexmap::io::last_frd_set(frd, "STRESS");
    ASSERT_NE(s, nullptr);
    const Eigen::VectorXd vm = hexmap::io::von_mises(*s);
    EXPECT_NEAR(vm.minCoeff(), stress, 0.01 * stress);
    EXPECT_NEAR(vm.maxCoeff(), stress, 0.01 * stress);
    EXPECT_NEAR(s->values.col(2).mean(), stress, 0.01 * stress); // SZZ

    const auto* ener = hexmap::io::last_frd_set(frd, "ENER");
    ASSERT_NE(ener, nullptr); // strain energy density sigma^2 / (2 E) at the nodes
    EXPECT_NEAR(ener->values.col(0).mean(), stress * stress / (2 * E), 0.01 * stress * stress / (2 * E));

    const auto dat = hexmap::io::read_ccx_dat(run.dat);
    const auto* total = hexmap::io::last_dat_block(dat, "total internal energy", "ALL");
    ASSERT_NE(total, nullptr);
    EXPECT_NEAR(total->rows.at(0).values.at(0), energy, 0.01 * energy);
    const auto* density = hexmap::io::last_dat_block(dat, "internal energy density", "ALL");
    ASSERT_NE(density, nullptr);
    EXPECT_EQ(density->rows.size(), 5u * 8u); // 5 elements of 8 integration points
    for (const auto& row : density->rows)
        EXPECT_NEAR(row.values.at(0), stress * stress / (2 * E), 0.01 * stress * stress / (2 * E));
    const auto* rf = hexmap::io::last_dat_block(dat, "total force", "FIXED");
    ASSERT_NE(rf, nullptr);
    EXPECT_NEAR(rf->rows.at(0).values.at(2), -F, 0.01 * F);
    EXPECT_NEAR(rf->rows.at(0).values.at(0), 0, 1e-6 * F);
    EXPECT_DOUBLE_EQ(rf->time, 1.0);
}

TEST_F(Calculix, ADeckWithAnErrorDoesNotConvergeAndSaysWhy)
{
    Bar bar;
    bar.with_material = false; // the section names a material that is not there
    const fs::path deck = bar.write(dir_, "broken");
    // Results of an earlier, good run of the same deck must not be taken for this one's.
    std::ofstream(dir_ / "broken.frd") << "    1C\n  100CL\n 9999\n";
    const wf::CalculixRun run = wf::run_calculix(deck, {});
    EXPECT_TRUE(run.ran);
    EXPECT_FALSE(run.converged);
    EXPECT_NE(run.exit_code, 0);
    EXPECT_EQ(run.error.rfind("*ERROR", 0), 0u) << run.error;
    EXPECT_NE(run.error.find("nonexistent material"), std::string::npos) << run.error;
    EXPECT_FALSE(fs::exists(dir_ / "broken.frd"));
}

using CalculixWithoutSolver = TempDirTest;

TEST_F(CalculixWithoutSolver, TheExecutableComesFromTheOptionsThenHexmapCcx)
{
    const fs::path deck = Bar{}.write(dir_, "bar");
    wf::CalculixOptions o;
    o.executable = dir_ / "no-ccx-here";
    try {
        wf::run_calculix(deck, o);
        FAIL() << "no error for a missing ccx";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("no-ccx-here"), std::string::npos) << e.what();
    }
    const char* before = std::getenv("HEXMAP_CCX");
    const std::string saved = before != nullptr ? before : "";
    ::setenv("HEXMAP_CCX", (dir_ / "nor-here").c_str(), 1);
    EXPECT_TRUE(wf::find_calculix().empty());
    try {
        wf::run_calculix(deck, {});
        ADD_FAILURE() << "no error for a HEXMAP_CCX that is not there";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("HEXMAP_CCX"), std::string::npos) << e.what();
    }
    if (before != nullptr)
        ::setenv("HEXMAP_CCX", saved.c_str(), 1);
    else
        ::unsetenv("HEXMAP_CCX");
    EXPECT_THROW(wf::run_calculix(dir_ / "bar.txt", {}), hexmap::InvalidInput);
    EXPECT_THROW(wf::run_calculix(dir_ / "absent.inp", {}), IoError);
}

TEST_F(CalculixWithoutSolver, ATimeoutStopsTheSolver)
{
    // A solver that never gets to the deck: a script standing in for ccx, sleeping.
    const fs::path fake = dir_ / "slow-ccx";
    std::ofstream(fake) << "#!/bin/sh\nsleep 30\n";
    fs::permissions(fake, fs::perms::owner_all);
    const fs::path deck = Bar{}.write(dir_, "bar");
    wf::CalculixOptions o;
    o.executable = fake;
    o.timeout = 0.5;
    const wf::CalculixRun run = wf::run_calculix(deck, o);
    EXPECT_TRUE(run.timed_out);
    EXPECT_FALSE(run.ran);
    EXPECT_FALSE(run.converged);
    EXPECT_NE(run.error.find("timeout"), std::string::npos) << run.error;
    EXPECT_LT(run.seconds, 5.0);
}

} // namespace
