#pragma once
/// \file linear_program.h
/// \brief Small dense linear programs whose origin is feasible: maximise c.x subject to
/// A x <= b, x >= 0, with b >= 0. The optimiser uses them to find the position of one vertex
/// that maximises the worst (linearised) scaled Jacobian around it, as in Freitag and
/// Plassmann's local untangling (2000).

#include <vector>

namespace hexmap {

/// Options of maximize_linear.
struct LinearProgramOptions {
    int max_pivots = 500;  ///< give up (not optimal, x the origin) after this many pivots, >= 0
    double epsilon = 1e-10; ///< coefficients within this of zero count as zero (>= 0); scale rows to about 1
};

/// Outcome of maximize_linear.
struct LinearProgramResult {
    bool optimal = false;   ///< an optimum was found
    bool unbounded = false; ///< c.x grows without bound on the feasible set
    std::vector<double> x;  ///< the solution (the origin unless optimal)
    double value = 0;       ///< c.x at x
    int pivots = 0;         ///< simplex pivots done
};

/// Maximises c.x subject to A x <= b and x >= 0, for b >= 0 (so that x = 0 is feasible), by the
/// simplex method from the slack basis with Bland's rule (no cycling). `a` has one row per
/// constraint, each of c.size() entries. Deterministic.
/// \throw InvalidInput if the sizes disagree, an entry of b is negative or an option is out of
/// range.
LinearProgramResult maximize_linear(const std::vector<double>& c, const std::vector<std::vector<double>>& a,
                                    const std::vector<double>& b, const LinearProgramOptions& options = {});

} // namespace hexmap
