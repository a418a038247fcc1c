#pragma once
/// \file calculix.h
/// \brief Running the CalculiX solver (`ccx`) on an input deck and judging whether it ran
/// through.

#include <filesystem>
#include <string>

namespace hexmap::workflow {

/// Options of run_calculix.
struct CalculixOptions {
    /// The ccx program; empty: the HEXMAP_CCX environment variable, else `ccx` on PATH.
    std::filesystem::path executable;
    /// Threads of the solver (OMP_NUM_THREADS and CCX_NPROC_EQUATION_SOLVER); >= 1.
    int threads = 1;
    /// Seconds after which ccx is killed; <= 0: no limit.
    double timeout = 0;
};

/// What a CalculiX run gave.
struct CalculixRun {
    std::filesystem::path executable; ///< the ccx that ran
    /// ccx ended by itself (it was neither killed by a signal nor stopped at the timeout).
    bool ran = false;
    int exit_code = -1;     ///< of ccx; -1 when a signal ended it
    bool timed_out = false; ///< killed at CalculixOptions::timeout
    /// ccx exited with 0, its log has no `*ERROR` and ends with `Job finished`, and the `.frd`
    /// holds a result block.
    bool converged = false;
    std::filesystem::path frd, dat, log; ///< `<stem>.frd`, `.dat`, `.log` beside the deck
    /// Why it did not converge: the first `*ERROR` message of the log (with its continuation
    /// lines), or what else was wrong; empty when converged.
    std::string error;
    double seconds = 0; ///< wall-clock time of the run, s
};

/// The ccx that run_calculix would use with `options` (see CalculixOptions::executable);
/// empty when there is none.
std::filesystem::path find_calculix(const CalculixOptions& options = {});

/// Runs `ccx -i <stem>` in the directory of `deck` (`<stem>.inp`), standard output and error
/// to `<stem>.log`. The `.frd`, `.dat` and `.log` of an earlier run of the deck are removed
/// first, so that stale results are never taken for new ones.
/// \throw InvalidInput if `deck` does not end in `.inp` or threads < 1.
/// \throw IoError if the deck is not there, no ccx is found (the message says how to give
/// one), or ccx cannot be started.
CalculixRun run_calculix(const std::filesystem::path& deck, const CalculixOptions& options = {});

} // namespace hexmap::workflow
