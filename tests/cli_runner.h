#pragma once
// Runs the command-line tool as a user would, capturing its exit code and output.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>

namespace hexmap::test {

struct CliOutcome {
    int code = -1;   ///< exit code, -1 when killed by a signal
    std::string err; ///< standard error
    std::string out; ///< standard output
};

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
