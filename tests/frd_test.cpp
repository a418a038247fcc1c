// Readers of CalculiX results (read_frd.h, read_ccx_dat.h) on small files written here column by
// column as CalculiX writes them: long and short format, values that touch, continuation lines,
// several steps, and broken files that must fail with the file, the line and the problem.
#include "hexmap/io/read_frd.h"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hexmap/core/errors.h"
#include "hexmap/io/read_ccx_dat.h"

namespace {

using hexmap::InvalidInput;
using hexmap::IoError;
using hexmap::Vec3;
using hexmap::io::FrdResults;
using hexmap::io::FrdResultSet;

std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* fmt, ...)
{
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    return buf;
}

/// Writes frd records in the columns of the CalculiX GraphiX manual ("Result Format").
struct FrdText {
    bool long_format = true;
    std::string text = "    1C\n    1UUSER\n";

    [[nodiscard]] int w() const { return long_format ? 10 : 5; }
    void nodes(const std::vector<std::pair<long long, Vec3>>& n)
    {
        text += format("    2C%18s%12zu%37s%1d\n", "", n.size(), "", long_format ? 1 : 0);
        for (const auto& [id, p] : n)
            text += format(" -1%*lld%12.5E%12.5E%12.5E\n", w(), id, p.x(), p.y(), p.z());
        text += " -3\n";
    }
    void element_block(std::size_t count) { text += format("    3C%18s%12zu%37s%1d\n", "", count, "", long_format ? 1 : 0); }
    void element(long long id, int type, const std::vector<long long>& nodes)
    {
        text += format(" -1%*lld%5d%5d%5d\n", w(), id, type, 0, 1);
        const std::size_t per_line = long_format ? 10 : 15;
        for (std::size_t k = 0; k < nodes.size(); ++k) {
            if (k % per_line == 0)
                text += " -2";
            text += format("%*lld", w(), nodes[k]);
            if (k % per_line == per_line - 1 || k + 1 == nodes.size())
                text += "\n";
        }
    }
    void step(int counter, int increment, int step_no)
    {
        text += format("    1PSTEP%25d%12d%12d\n", counter, increment, step_no);
    }
    /// A result block header, its dataset line and component lines (`computed` ones flagged
    /// IEXIST = 1, with no data).
    void block(const std::string& name, double value, std::size_t nodes, int numstp,
               const std::vector<std::string>& comps, const std::vector<std::string>& computed = {})
    {
        text += format("  100CL%5d%12.5E%12zu%20s%2d%5d%10s%2d\n", 100 + numstp, value, nodes, "", 0, numstp, "",
                       long_format ? 1 : 0);
        text += format(" -4  %-8s%5zu%5d\n", name.c_str(), comps.size() + computed.size(), 1);
        for (std::size_t k = 0; k < comps.size(); ++k)
            text += format(" -5  %-8s%5d%5d%5zu%5d\n", comps[k].c_str(), 1, comps.size() == 1 ? 1 : 2, k + 1, 0);
        for (const std::string& c : computed)
            text += format(" -5  %-8s%5d%5d%5d%5d%5d%s\n", c.c_str(), 1, 2, 0, 0, 1, c.c_str());
    }
    /// A node's values, six to a line, the rest on -2 continuation lines.
    void values(long long id, const std::vector<double>& v)
    {
        text += format(" -1%*lld", w(), id);
        for (std::size_t k = 0; k < v.size(); ++k) {
            if (k > 0 && k % 6 == 0)
                text += format("\n -2%*s", w(), "");
            text += format("%12.5E", v[k]);
        }
        text += "\n";
    }
    void end_block() { text += " -3\n"; }
    void end() { text += " 9999\n"; }
};

const std::vector<std::pair<long long, Vec3>> two_nodes = {{1, Vec3(0, 0, 0)}, {2, Vec3(1.5, -2.25, 10)}};

// ---------------------------------------------------------------- frd: what reads

TEST(FrdRead, NodesElementsAndADisplacementSetAsCalculixWritesThem)
{
    FrdText f;
    f.nodes({{1, Vec3(0, 0, 0)}, {2, Vec3(1, 0, 0)}, {3, Vec3(1, 1, 0)}, {4, Vec3(0, 1, 0)},
             {5, Vec3(0, 0, 1)}, {6, Vec3(1, 0, 1)}, {7, Vec3(1, 1, 1)}, {8, Vec3(0, 1, -1.5)}});
    f.element_block(1);
    f.element(1, 1, {1, 2, 3, 4, 5, 6, 7, 8});
    f.text += " -3\n";
    f.step(1, 1, 1);
    f.block("DISP", 1.0, 2, 1, {"D1", "D2", "D3"}, {"ALL"});
    f.values(7, {1.0e-3, -2.5e-4, 0.125});
    f.values(8, {-1.23456, -4.56789e-1, -9.87654e+2}); // the fields touch
    f.end_block();
    f.end();

    const FrdResults r = hexmap::io::parse_frd(f.text, "disp.frd");
    ASSERT_EQ(r.nodes.size(), 8u);
    EXPECT_DOUBLE_EQ(r.nodes.at(8).z(), -1.5);
    ASSERT_EQ(r.elements.size(), 1u);
    EXPECT_EQ(r.elements[0].type, 1);
    EXPECT_EQ(r.elements[0].nodes, (std::vector<long long>{1, 2, 3, 4, 5, 6, 7, 8}));
    ASSERT_EQ(r.sets.size(), 1u);
    const FrdResultSet& d = r.sets[0];
    EXPECT_EQ(d.name, "DISP");
    EXPECT_EQ(d.components, (std::vector<std::string>{"D1", "D2", "D3"})); // ALL has no data
    EXPECT_EQ(d.step, 1);
    EXPECT_DOUBLE_EQ(d.value, 1.0);
    ASSERT_EQ(d.values.rows(), 2);
    EXPECT_DOUBLE_EQ(d.values(d.row_of.at(8), 0), -1.23456);
    EXPECT_DOUBLE_EQ(d.values(d.row_of.at(8), 1), -0.456789);
    EXPECT_DOUBLE_EQ(d.values(d.row_of.at(8), 2), -987.654);
    EXPECT_DOUBLE_EQ(d.values(d.row_of.at(7), 2), 0.125);

    const auto m = hexmap::io::max_displacement(d);
    EXPECT_EQ(m.node, 8);
    EXPECT_NEAR(m.magnitude, std::sqrt(1.23456 * 1.23456 + 0.456789 * 0.456789 + 987.654 * 987.654), 1e-9);
}

TEST(FrdRead, ShortFormatWithFiveDigitIds)
{
    FrdText f;
    f.long_format = false;
    f.nodes({{99999, Vec3(3, 4, 5)}, {12, Vec3(-1, -2, -3)}});
    f.element_block(1);
    f.element(7, 11, {99999, 12}); // a two-node beam
    f.text += " -3\n";
    f.block("ENER", 0.5, 2, 1, {"ENER"});
    f.values(99999, {-2.0});
    f.values(12, {4.0e-30});
    f.end_block();
    f.end();
    const FrdResults r = hexmap::io::parse_frd(f.text, "short.frd");
    EXPECT_DOUBLE_EQ(r.nodes.at(12).y(), -2);
    ASSERT_EQ(r.elements.size(), 1u);
    EXPECT_EQ(r.elements[0].nodes, (std::vector<long long>{99999, 12}));
    ASSERT_EQ(r.sets.size(), 1u);
    EXPECT_EQ(r.sets[0].step, 1); // no PSTEP: the block's own number
    EXPECT_DOUBLE_EQ(r.sets[0].value, 0.5);
    EXPECT_DOUBLE_EQ(r.sets[0].values(r.sets[0].row_of.at(99999), 0), -2.0);
    EXPECT_DOUBLE_EQ(r.sets[0].values(r.sets[0].row_of.at(12), 0), 4.0e-30);
}

TEST(FrdRead, MoreThanSixComponentsGoOnOnContinuationLines)
{
    FrdText f;
    f.nodes(two_nodes);
    const std::vector<std::string> names = {"V1", "V2", "V3", "V4", "V5", "V6", "V7", "V8", "V9", "V10", "V11", "V12", "V13"};
    f.block("SDV", 1.0, 2, 1, names);
    std::vector<double> a, b;
    for (int k = 0; k < 13; ++k) {
        a.push_back(-(k + 1) * 1.5);
        b.push_back((k + 1) * 1e-3);
    }
    f.values(1, a); // 6 + 6 + 1 values over three lines
    f.values(2, b);
    f.end_block();
    f.end();
    ASSERT_NE(f.text.find("\n -2"), std::string::npos);
    const FrdResults r = hexmap::io::parse_frd(f.text, "sdv.frd");
    const FrdResultSet& s = r.sets.at(0);
    ASSERT_EQ(s.values.cols(), 13);
    for (int k = 0; k < 13; ++k) {
        EXPECT_DOUBLE_EQ(s.values(0, k), a[static_cast<std::size_t>(k)]) << k;
        EXPECT_DOUBLE_EQ(s.values(1, k), b[static_cast<std::size_t>(k)]) << k;
    }
}

TEST(FrdRead, SeveralStepsAndIncrementsTheLastSetOfANameIsTheLatest)
{
    FrdText f;
    f.nodes(two_nodes);
    f.step(1, 1, 1);
    f.block("DISP", 0.5, 2, 1, {"D1", "D2", "D3"}, {"ALL"});
    f.values(1, {0, 0, 0});
    f.values(2, {0, 0, 0.5});
    f.end_block();
    f.step(2, 1, 1);
    f.block("STRESS", 0.5, 2, 1, {"SXX", "SYY", "SZZ", "SXY", "SYZ", "SZX"});
    f.values(1, {0, 0, 50, 0, 0, 0});
    f.values(2, {0, 0, 50, 0, 0, 0});
    f.end_block();
    f.step(3, 4, 2);
    f.block("DISP", 2.0, 2, 2, {"D1", "D2", "D3"}, {"ALL"});
    f.values(1, {0, 0, 0});
    f.values(2, {0, 0, 2.0});
    f.end_block();
    f.end();
    const FrdResults r = hexmap::io::parse_frd(f.text, "steps.frd");
    ASSERT_EQ(r.sets.size(), 3u);
    EXPECT_EQ(r.sets[0].step, 1);
    EXPECT_EQ(r.sets[0].increment, 1);
    EXPECT_EQ(r.sets[2].step, 2);
    EXPECT_EQ(r.sets[2].increment, 4);
    EXPECT_EQ(r.sets[2].output, 2);
    const FrdResultSet* last = hexmap::io::last_frd_set(r, "DISP");
    ASSERT_NE(last, nullptr);
    EXPECT_DOUBLE_EQ(last->value, 2.0);
    EXPECT_DOUBLE_EQ(hexmap::io::max_displacement(*last).magnitude, 2.0);
    EXPECT_EQ(hexmap::io::last_frd_set(r, "TOSTRAIN"), nullptr);
    ASSERT_NE(hexmap::io::last_frd_set(r, "STRESS"), nullptr);
    EXPECT_DOUBLE_EQ(hexmap::io::von_mises(*hexmap::io::last_frd_set(r, "STRESS"))(1), 50.0);
}

TEST(FrdRead, FortranThreeDigitExponentsWithoutEAndUnderflowToZero)
{
    FrdText f;
    f.nodes(two_nodes);
    f.block("ENER", 1.0, 3, 1, {"ENER"});
    f.text += format(" -1%10d%12s\n", 1, "1.23456-100");
    f.text += format(" -1%10d%12s\n", 2, "-2.5000+101");
    f.text += format(" -1%10d%12s\n", 3, "-1.0000E-999");
    f.end_block();
    f.end();
    const FrdResults r = hexmap::io::parse_frd(f.text, "exp.frd");
    EXPECT_NEAR(r.sets[0].values(0, 0) / 1.23456e-100, 1.0, 1e-12);
    EXPECT_NEAR(r.sets[0].values(1, 0) / -2.5e101, 1.0, 1e-12);
    EXPECT_EQ(r.sets[0].values(2, 0), 0.0);
}

// ---------------------------------------------------------------- frd: what fails

struct BadFrd {
    const char* name;
    std::string text;
    std::string where;   ///< "line N" expected in the message
    std::string problem; ///< a piece of the message
};

std::vector<BadFrd> bad_frds()
{
    std::vector<BadFrd> cases;
    auto base = [] {
        FrdText f;
        f.nodes(two_nodes); // lines 3..6
        return f;
    };
    {
        FrdText f = base();
        f.block("DISP", 1.0, 2, 1, {"D1", "D2", "D3"}); // line 7
        f.values(1, {0, 0, 0});
        f.values(2, {0, 0, 1});
        // no -3: the next block begins
        f.block("STRESS", 1.0, 2, 1, {"SXX"}); // line 14
        f.values(1, {1});
        f.values(2, {1});
        f.end_block();
        f.end();
        cases.push_back({"missing_end_of_block", f.text, "line 14:", "block of line 7 ends without -3"});
    }
    {
        FrdText f = base();
        f.block("DISP", 1.0, 2, 1, {"D1", "D2", "D3"}); // line 7
        f.values(1, {0, 0, 0});                          // line 12, the last
        cases.push_back({"truncated_in_a_block", f.text, "line 12:", "ends without -3 (truncated?)"});
    }
    {
        FrdText f = base();
        cases.push_back({"no_9999", f.text, "line 6:", "without its 9999"});
    }
    cases.push_back({"garbage", "solid ascii\nfacet normal 0 0 1\n", "line 1:", "unknown record"});
    {
        FrdText f;
        f.text += format("    2C%18s%12d%37s%1d\n", "", 2, "", 2);
        f.text += std::string("\x01\x00\x00\x00\x00\x00\x80\x3f", 8) + "\n";
        cases.push_back({"binary_format_indicator", f.text, "line 3:", "binary frd"});
    }
    {
        FrdText f = base();
        f.text += std::string(" -1\x00\x00\x01", 6) + "\n";
        cases.push_back({"binary_bytes", f.text, "line 7:", "binary data"});
    }
    {
        FrdText f = base();
        f.block("DISP", 1.0, 2, 1, {"D1", "D2", "D3"});
        f.values(1, {0, 0, 0});
        f.text += format(" -1%10d%12.5E%12.5E\n", 2, 1.0, 2.0); // line 13: two of three values
        f.end_block();
        f.end();
        cases.push_back({"short_data_line", f.text, "line 13:", "columns 38-49"});
    }
    {
        FrdText f = base();
        f.block("DISP", 1.0, 3, 1, {"D1", "D2", "D3"}); // line 7 announces three nodes
        f.values(1, {0, 0, 0});
        f.values(2, {0, 0, 1});
        f.end_block();
        f.end();
        cases.push_back({"node_count_other_than_announced", f.text, "line 7:", "announces 3 nodes and has 2"});
    }
    {
        FrdText f = base();
        f.block("ENER", 1.0, 2, 1, {"ENER"});
        f.values(1, {1});
        f.text += format(" -1%10d%12s\n", 2, "0.1234ABCD"); // line 11
        f.end_block();
        f.end();
        cases.push_back({"not_a_number", f.text, "line 11:", "a number in columns 14-25"});
    }
    {
        FrdText f = base();
        f.element_block(1);
        f.element(1, 11, {1, 3}); // lines 8-9: node 3 is not defined
        f.text += " -3\n";
        f.end();
        cases.push_back({"element_node_not_defined", f.text, "line 9:", "refers to node 3"});
    }
    {
        FrdText f = base();
        f.element_block(1);
        f.element(1, 1, {1, 2}); // line 8: a hex with two nodes
        f.text += " -3\n";
        f.end();
        cases.push_back({"element_node_count", f.text, "line 8:", "has 2 nodes, 8 expected"});
    }
    {
        FrdText f = base();
        f.block("ENER", 1.0, 2, 1, {"ENER"});
        f.values(1, {1});
        f.values(1, {2}); // line 11
        f.end_block();
        f.end();
        cases.push_back({"node_twice_in_a_set", f.text, "line 11:", "node 1 appears twice"});
    }
    return cases;
}

class FrdBadFile : public ::testing::TestWithParam<BadFrd> {};

TEST_P(FrdBadFile, FailsNamingFileLineAndProblem)
{
    const BadFrd& c = GetParam();
    try {
        hexmap::io::parse_frd(c.text, "case.frd");
        FAIL() << "no error for " << c.name;
    } catch (const IoError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("case.frd"), std::string::npos) << msg;
        EXPECT_NE(msg.find(c.where), std::string::npos) << msg;
        EXPECT_NE(msg.find(c.problem), std::string::npos) << msg;
    }
}

INSTANTIATE_TEST_SUITE_P(Cases, FrdBadFile, ::testing::ValuesIn(bad_frds()),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(FrdRead, MissingFileNamesIt)
{
    try {
        hexmap::io::read_frd("/nonexistent/dir/job.frd");
        FAIL();
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/job.frd"), std::string::npos) << e.what();
    }
}

// ---------------------------------------------------------------- von Mises

struct StressCase {
    const char* name;
    std::vector<double> s; ///< sxx, syy, szz, sxy, syz, szx
    double von_mises;
};

class FrdVonMises : public ::testing::TestWithParam<StressCase> {};

TEST_P(FrdVonMises, MatchesTheClosedForm)
{
    const StressCase& c = GetParam();
    FrdResultSet s;
    s.name = "STRESS";
    s.components = {"SXX", "SYY", "SZZ", "SXY", "SYZ", "SZX"};
    s.node_ids = {1};
    s.values = Eigen::Map<const Eigen::MatrixXd>(c.s.data(), 1, 6);
    EXPECT_NEAR(hexmap::io::von_mises(s)(0), c.von_mises, 1e-9 * (1 + c.von_mises));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, FrdVonMises,
    ::testing::Values(StressCase{"uniaxial_z", {0, 0, 100, 0, 0, 0}, 100},
                      StressCase{"uniaxial_x_compression", {-42, 0, 0, 0, 0, 0}, 42},
                      StressCase{"hydrostatic", {-7, -7, -7, 0, 0, 0}, 0},
                      StressCase{"pure_shear_xy", {0, 0, 0, 10, 0, 0}, 10 * std::sqrt(3.0)},
                      StressCase{"pure_shear_yz", {0, 0, 0, 0, 10, 0}, 10 * std::sqrt(3.0)},
                      StressCase{"pure_shear_zx", {0, 0, 0, 0, 0, 10}, 10 * std::sqrt(3.0)},
                      // principal stresses 30, -10, 0 rotated: same invariants as diag(30, -10, 0)
                      StressCase{"biaxial", {30, -10, 0, 0, 0, 0}, std::sqrt(0.5 * (40 * 40 + 10 * 10 + 30 * 30))}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(FrdVonMisesOrder, RefusesASetWithoutCalculixStressComponents)
{
    FrdResultSet s;
    s.name = "TOSTRAIN";
    s.components = {"EXX", "EYY", "EZZ", "EXY", "EYZ", "EZX"};
    s.values = Eigen::MatrixXd::Zero(1, 6);
    EXPECT_THROW(hexmap::io::von_mises(s), InvalidInput);
}

// ---------------------------------------------------------------- .dat

// As ccx 2.20 writes them (blank line after each header, id in I10, values as 1X,E13.6).
const char* const dat_text = R"(
                        S T E P       1


                                INCREMENT     1


 total force (fx,fy,fz) for set FIXED and time  0.1000000E+01

       -1.447124E-15  2.018078E-15 -1.000000E+01

 displacements (vx,vy,vz) for set LOADED and time  0.1000000E+01

        21  3.984164E-15 -2.823500E-15  1.000000E-01
        22  3.979639E-15 -2.911288E-15  1.000000E-01

 internal energy density (elem, integ.pnt.,energy) for set ALL and time  0.1000000E+01

         1   1  5.000000E-02
         1   2  4.000000E-02
         2   1  3.000000E-02

 total internal energy for set ALL and time  0.2000000E+01

        8.475377E-01
)";

TEST(CcxDatRead, NodeAndElementTablesAndTotals)
{
    const auto blocks = hexmap::io::parse_ccx_dat(dat_text, "job.dat");
    ASSERT_EQ(blocks.size(), 4u);

    const auto* rf = hexmap::io::last_dat_block(blocks, "total force", "fixed");
    ASSERT_NE(rf, nullptr);
    EXPECT_TRUE(rf->totals);
    EXPECT_EQ(rf->columns, (std::vector<std::string>{"fx", "fy", "fz"}));
    ASSERT_EQ(rf->rows.size(), 1u);
    EXPECT_EQ(rf->rows[0].id, -1);
    EXPECT_DOUBLE_EQ(rf->rows[0].values.at(2), -10.0);
    EXPECT_DOUBLE_EQ(rf->time, 1.0);

    const auto* u = hexmap::io::last_dat_block(blocks, "displacements", "LOADED");
    ASSERT_NE(u, nullptr);
    EXPECT_FALSE(u->totals);
    ASSERT_EQ(u->rows.size(), 2u);
    EXPECT_EQ(u->rows[1].id, 22);
    EXPECT_DOUBLE_EQ(u->rows[1].values.at(1), -2.911288E-15);
    EXPECT_EQ(u->line, 12);

    const auto* ener = hexmap::io::last_dat_block(blocks, "internal energy density", "ALL");
    ASSERT_NE(ener, nullptr);
    EXPECT_EQ(ener->columns, (std::vector<std::string>{"energy"}));
    ASSERT_EQ(ener->rows.size(), 3u);
    EXPECT_EQ(ener->rows[1].id, 1);
    EXPECT_EQ(ener->rows[1].integration_point, 2);
    EXPECT_DOUBLE_EQ(ener->rows[1].values.at(0), 0.04);
    EXPECT_EQ(ener->rows[2].id, 2);

    const auto* total = hexmap::io::last_dat_block(blocks, "total internal energy", "ALL");
    ASSERT_NE(total, nullptr);
    EXPECT_TRUE(total->totals);
    EXPECT_DOUBLE_EQ(total->time, 2.0);
    EXPECT_DOUBLE_EQ(total->rows.at(0).values.at(0), 0.8475377);

    EXPECT_EQ(hexmap::io::last_dat_block(blocks, "stresses", "ALL"), nullptr);
}

TEST(CcxDatRead, TheLastOfRepeatedTablesIsTheLatestTime)
{
    const std::string text = std::string(dat_text) +
                             "\n total force (fx,fy,fz) for set FIXED and time  0.2000000E+01\n\n"
                             "       0.0  0.0 -1.250000E+01\n";
    const auto blocks = hexmap::io::parse_ccx_dat(text, "job.dat");
    const auto* rf = hexmap::io::last_dat_block(blocks, "total force", "FIXED");
    ASSERT_NE(rf, nullptr);
    EXPECT_DOUBLE_EQ(rf->time, 2.0);
    EXPECT_DOUBLE_EQ(rf->rows.at(0).values.at(2), -12.5);
}

struct BadDat {
    const char* name;
    std::string text;
    std::string problem;
};

class CcxDatBadFile : public ::testing::TestWithParam<BadDat> {};

TEST_P(CcxDatBadFile, FailsNamingFileLineAndProblem)
{
    const BadDat& c = GetParam();
    try {
        hexmap::io::parse_ccx_dat(c.text, "case.dat");
        FAIL() << "no error for " << c.name;
    } catch (const IoError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("case.dat: line 4:"), std::string::npos) << msg;
        EXPECT_NE(msg.find(c.problem), std::string::npos) << msg;
    }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CcxDatBadFile,
    ::testing::Values(
        BadDat{"rows_of_different_widths",
               " displacements (vx,vy,vz) for set N and time  0.1E+01\n\n   1  1.0 2.0 3.0\n   2  1.0 2.0\n",
               "a row of 2 values in the table of line 1 whose rows have 3"},
        BadDat{"time_not_a_number", "\n\n\n stresses (elem, integ.pnt.,sxx) for set A and time  soon\n",
               "time 'soon' is not a number"},
        BadDat{"id_not_an_integer",
               " displacements (vx,vy,vz) for set N and time  0.1E+01\n\n   1  1.0 2.0 3.0\n   2.5  1.0 2.0 3.0\n",
               "'2.5' is not an id"},
        BadDat{"binary", std::string("\n\n\n \x01\x02\x00", 7), "binary data"}),
    [](const auto& param_info) { return std::string(param_info.param.name); });

} // namespace
