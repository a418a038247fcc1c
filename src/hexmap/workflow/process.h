#pragma once
/// \file process.h
/// \brief Running a program as a child process (POSIX fork/exec, no shell): its own working
/// directory and extra environment, standard output and error to a log file, an optional
/// timeout after which its whole process group is killed. SIGINT, SIGTERM or SIGHUP arriving
/// while it runs stop its process group (SIGTERM, then SIGKILL 2 s later) and are then passed on
/// to the caller's own handling (by default ending the caller): no program is left running.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace hexmap::workflow {

/// Options of run_process.
struct ProcessOptions {
    /// Directory the program runs in; empty: the caller's.
    std::filesystem::path working_directory;
    /// Variables set (or replaced) in the program's environment, which is otherwise the caller's,
    /// e.g. {"OMP_NUM_THREADS", "1"}.
    std::vector<std::pair<std::string, std::string>> environment;
    /// File that receives standard output and standard error (created or truncated); empty:
    /// both are discarded. Standard input is always /dev/null.
    std::filesystem::path log;
    /// Seconds after which the program's process group gets SIGTERM, and SIGKILL two seconds
    /// later if it is still there; <= 0: no limit.
    double timeout = 0;
};

/// How the program ended.
struct ProcessResult {
    int exit_code = -1;     ///< exit status when it exited by itself; -1 when a signal ended it
    int signal = 0;         ///< signal that ended it; 0 when it exited
    bool timed_out = false; ///< it was killed because it outlived ProcessOptions::timeout
    int interrupted = 0;    ///< the caller's signal (SIGINT, SIGTERM, SIGHUP) that stopped it; 0: none
    double seconds = 0;     ///< wall-clock time from start to end, s
};

/// The program called `name`: `name` itself when it contains a '/', else the first executable
/// file of that name in the directories of PATH. Empty when there is none.
std::filesystem::path find_program(const std::string& name);

/// Runs `argv[0]` (a path, or a name looked up with find_program) with arguments `argv[1..]`
/// and waits for it to end. The program runs in a process group of its own.
/// \throw InvalidInput if argv is empty.
/// \throw IoError if the program is not found or cannot be started, the working directory is
/// not a directory, or the log file cannot be opened.
ProcessResult run_process(const std::vector<std::string>& argv, const ProcessOptions& options = {});

} // namespace hexmap::workflow
