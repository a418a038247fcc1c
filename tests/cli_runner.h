#pragma once
// Runs the command-line tool as a user would, capturing its exit code and output; a fresh
// folder per test.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

namespace hexmap::test {

struct CliOutcome {
    int code = -1;   ///< exit code, -1 when killed by a signal
    std::string err; ///< standard error
    std::string out; ///< standard output
};

/// A fresh, empty folder in the temporary directory for the running test, named after it and
/// this process (so that parallel runs do not share it).
inline std::filesystem::path fresh_test_dir(const std::string& prefix)
{
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const std::filesystem::path d = std::filesystem::temp_directory_path() /
                                    (prefix + "_" + info->name() + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d;
}

inline std::string slurp(const std::filesystem::path& p)
{
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// Runs `hexmap ARGS` (a shell command line's arguments), its output captured in files in `dir`.
inline CliOutcome run_hexmap(const std::string& args, const std::filesystem::path& dir)
{
    const std::filesystem::path err = dir / "stderr.txt", out = dir / "stdout.txt";
    const std::string cmd = std::string(HEXMAP_CLI) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    CliOutcome r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = slurp(err);
    r.out = slurp(out);
    return r;
}

} // namespace hexmap::test
