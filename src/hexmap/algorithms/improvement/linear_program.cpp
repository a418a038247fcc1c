#include "hexmap/algorithms/improvement/linear_program.h"

#include <algorithm>
#include <string>

#include "hexmap/core/errors.h"

namespace hexmap {

LinearProgramResult maximize_linear(const std::vector<double>& c, const std::vector<std::vector<double>>& a,
                                    const std::vector<double>& b, const LinearProgramOptions& options)
{
    if (options.max_pivots < 0 || !(options.epsilon >= 0))
        throw InvalidInput("linear program: max_pivots must be >= 0 and epsilon >= 0");
    const size_t n = c.size(), m = a.size();
    if (b.size() != m)
        throw InvalidInput("linear program: " + std::to_string(m) + " rows but " + std::to_string(b.size()) +
                           " right-hand sides");
    for (size_t i = 0; i < m; ++i) {
        if (a[i].size() != n)
            throw InvalidInput("linear program: row " + std::to_string(i) + " has " + std::to_string(a[i].size()) +
                               " entries for " + std::to_string(n) + " variables");
        if (!(b[i] >= 0))
            throw InvalidInput("linear program: right-hand side " + std::to_string(i) +
                               " is negative, so the origin is not feasible");
    }
    // Tableau: m constraint rows [A | I | b] and the objective row [-c | 0 | 0] last.
    const size_t cols = n + m + 1;
    std::vector<double> t((m + 1) * cols, 0.0);
    auto at = [&](size_t r, size_t k) -> double& { return t[r * cols + k]; };
    std::vector<size_t> basis(m);
    for (size_t i = 0; i < m; ++i) {
        for (size_t j = 0; j < n; ++j)
            at(i, j) = a[i][j];
        at(i, n + i) = 1;
        at(i, cols - 1) = b[i];
        basis[i] = n + i;
    }
    for (size_t j = 0; j < n; ++j)
        at(m, j) = -c[j];
    LinearProgramResult r;
    r.x.assign(n, 0.0);
    const double eps = options.epsilon;
    for (;;) {
        // Bland: the lowest-indexed column that improves the objective enters.
        size_t enter = cols;
        for (size_t j = 0; j + 1 < cols; ++j)
            if (at(m, j) < -eps) {
                enter = j;
                break;
            }
        if (enter == cols) {
            r.optimal = true;
            break;
        }
        if (r.pivots >= options.max_pivots)
            return r;
        // Ratio test; ties go to the lowest-indexed basic variable.
        size_t leave = m;
        double best = 0;
        for (size_t i = 0; i < m; ++i) {
            const double piv = at(i, enter);
            if (piv <= eps)
                continue;
            const double ratio = at(i, cols - 1) / piv;
            if (leave == m || ratio < best - eps || (ratio <= best + eps && basis[i] < basis[leave])) {
                leave = i;
                best = ratio;
            }
        }
        if (leave == m) {
            r.unbounded = true;
            return r;
        }
        const double piv = at(leave, enter);
        for (size_t k = 0; k < cols; ++k)
            at(leave, k) /= piv;
        for (size_t i = 0; i <= m; ++i) {
            if (i == leave)
                continue;
            const double f = at(i, enter);
            if (f == 0)
                continue;
            for (size_t k = 0; k < cols; ++k)
                at(i, k) -= f * at(leave, k);
        }
        basis[leave] = enter;
        ++r.pivots;
    }
    for (size_t i = 0; i < m; ++i)
        if (basis[i] < n)
            r.x[basis[i]] = std::max(0.0, at(i, cols - 1));
    r.value = 0;
    for (size_t j = 0; j < n; ++j)
        r.value += c[j] * r.x[j];
    return r;
}

} // namespace hexmap
