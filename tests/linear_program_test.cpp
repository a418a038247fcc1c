#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "hexmap/algorithms/improvement/linear_program.h"
#include "hexmap/core/errors.h"

using namespace hexmap;

namespace {

struct LpCase {
    std::string name;
    std::vector<double> c;
    std::vector<std::vector<double>> a;
    std::vector<double> b;
    bool unbounded;
    double value;          // optimum (when bounded)
    std::vector<double> x; // the optimal point (when unique)
};

const std::vector<LpCase>& lp_cases()
{
    static const std::vector<LpCase> cases = {
        {"box", {1, 1}, {{1, 0}, {0, 1}}, {1, 2}, false, 3, {1, 2}},
        // The textbook example (Hillier and Lieberman's Wyndor): optimum at a vertex of three rows.
        {"wyndor", {3, 5}, {{1, 0}, {0, 2}, {3, 2}}, {4, 12, 18}, false, 36, {2, 6}},
        {"origin_optimal", {-1, -2}, {{1, 1}}, {5}, false, 0, {0, 0}},
        {"unbounded", {1, 0}, {{-1, 1}}, {1}, true, 0, {}},
        // Beale's example: the most-negative rule cycles on it; Bland's rule reaches the optimum.
        {"beale_cycling",
         {0.75, -20, 0.5, -6},
         {{0.25, -8, -1, 9}, {0.5, -12, -0.5, 3}, {0, 0, 1, 0}},
         {0, 0, 1},
         false,
         1.25,
         {1, 0, 1, 0}},
        {"no_constraints_zero_objective", {0, 0}, {}, {}, false, 0, {0, 0}},
        {"no_constraints_unbounded", {1, 0}, {}, {}, true, 0, {}},
    };
    return cases;
}

} // namespace

TEST(LinearProgram, table_cases)
{
    for (const LpCase& t : lp_cases()) {
        SCOPED_TRACE(t.name);
        const LinearProgramResult r = maximize_linear(t.c, t.a, t.b);
        EXPECT_EQ(r.unbounded, t.unbounded);
        EXPECT_EQ(r.optimal, !t.unbounded);
        if (t.unbounded)
            continue;
        EXPECT_NEAR(r.value, t.value, 1e-12);
        ASSERT_EQ(r.x.size(), t.x.size());
        for (size_t j = 0; j < t.x.size(); ++j)
            EXPECT_NEAR(r.x[j], t.x[j], 1e-12) << "x" << j;
        // The solution is feasible.
        for (size_t i = 0; i < t.a.size(); ++i) {
            double lhs = 0;
            for (size_t j = 0; j < t.c.size(); ++j)
                lhs += t.a[i][j] * r.x[j];
            EXPECT_LE(lhs, t.b[i] + 1e-12) << "row " << i;
        }
    }
}

TEST(LinearProgram, max_min_of_affine_functions)
{
    // The use in the optimiser: maximise tau with tau <= q_k + g_k . y for three lines of y in
    // [-1, 1] (y = y+ - y-): q = 0.2 + y, 0.4 - y, 1 (constant). Best: y = 0.1, tau = 0.3.
    const std::vector<double> c{-1e-3, -1e-3, 1};
    const std::vector<std::vector<double>> a{{-1, 1, 1}, {1, -1, 1}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
    const std::vector<double> b{0.2, 0.4, 1, 1, 1};
    const LinearProgramResult r = maximize_linear(c, a, b);
    ASSERT_TRUE(r.optimal);
    EXPECT_NEAR(r.x[2], 0.3, 1e-12);
    EXPECT_NEAR(r.x[0] - r.x[1], 0.1, 1e-12);
    EXPECT_NEAR(r.x[1], 0.0, 1e-12); // the cost on the moves leaves no back-and-forth
}

TEST(LinearProgram, pivot_limit_reports_not_optimal)
{
    LinearProgramOptions o;
    o.max_pivots = 1;
    const LinearProgramResult r = maximize_linear({3, 5}, {{1, 0}, {0, 2}, {3, 2}}, {4, 12, 18}, o);
    EXPECT_FALSE(r.optimal);
    EXPECT_FALSE(r.unbounded);
    EXPECT_EQ(r.pivots, 1);
    EXPECT_EQ(r.x, (std::vector<double>{0, 0})); // the origin unless optimal
    EXPECT_EQ(r.value, 0.0);
}

TEST(LinearProgram, bad_input)
{
    // An infeasible origin, and sizes that disagree.
    EXPECT_THROW(maximize_linear({1}, {{1}}, {-1}), InvalidInput);
    EXPECT_THROW(maximize_linear({1, 1}, {{1}}, {1}), InvalidInput);
    EXPECT_THROW(maximize_linear({1}, {{1}, {1}}, {1}), InvalidInput);
    LinearProgramOptions o;
    o.max_pivots = -1;
    EXPECT_THROW(maximize_linear({1}, {{1}}, {1}, o), InvalidInput);
}
