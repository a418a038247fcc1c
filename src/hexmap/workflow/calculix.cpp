// Running CalculiX. ccx exits with 0 after some input errors and writes *ERROR lines in the
// log instead, so success is judged from the log and the result file as well as the exit code.
#include "hexmap/workflow/calculix.h"

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string_view>

#include "hexmap/core/errors.h"
#include "hexmap/workflow/process.h"

namespace hexmap::workflow {

namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string_view trim(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
        s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
        s.remove_suffix(1);
    return s;
}

/// The first `*ERROR` message of a ccx log: its line and the indented lines after it that go
/// on with it (ccx breaks its messages over lines), joined by single spaces.
std::string first_error(const std::string& log)
{
    std::size_t at = log.find("*ERROR");
    if (at == std::string::npos)
        return {};
    std::size_t end = log.find('\n', at);
    std::string msg(trim(std::string_view(log).substr(at, end == std::string::npos ? std::string::npos : end - at)));
    for (int more = 0; more < 4 && end != std::string::npos; ++more) {
        const std::size_t b = end + 1;
        end = log.find('\n', b);
        const std::string_view raw = std::string_view(log).substr(b, end == std::string::npos ? std::string::npos : end - b);
        const std::string_view t = trim(raw);
        if (t.empty() || t.front() == '*' || raw.empty() || (raw.front() != ' ' && raw.front() != '\t'))
            break;
        msg += ' ';
        msg += t;
    }
    return msg;
}

/// Whether an frd file holds a nodal result block (a line beginning with "  100C"); read up to
/// the first one only, the file may be large.
bool has_result_block(const fs::path& frd)
{
    std::ifstream in(frd, std::ios::binary);
    for (std::string line; std::getline(in, line);)
        if (line.rfind("  100C", 0) == 0)
            return true;
    return false;
}

} // namespace

fs::path find_calculix(const CalculixOptions& o)
{
    if (!o.executable.empty())
        return find_program(o.executable.string());
    if (const char* env = std::getenv("HEXMAP_CCX"); env != nullptr && *env != '\0')
        return find_program(env);
    return find_program("ccx");
}

CalculixRun run_calculix(const fs::path& deck, const CalculixOptions& o)
{
    if (deck.extension() != ".inp")
        throw InvalidInput(deck.string() + ": a CalculiX deck must end in .inp (ccx -i adds it to the name)");
    if (o.threads < 1)
        throw InvalidInput("run_calculix: threads must be at least 1, not " + std::to_string(o.threads));
    std::error_code ec;
    if (!fs::is_regular_file(deck, ec))
        throw IoError(deck.string() + ": cannot run CalculiX: no such deck");

    CalculixRun r;
    r.executable = find_calculix(o);
    if (r.executable.empty()) {
        const char* env = std::getenv("HEXMAP_CCX");
        if (!o.executable.empty())
            throw IoError(o.executable.string() + ": the CalculiX program given is not there or not executable");
        if (env != nullptr && *env != '\0')
            throw IoError(std::string(env) + ": the CalculiX program named by HEXMAP_CCX is not there or not executable");
        throw IoError("CalculiX not found: no ccx on PATH (install CalculiX, or name the program in HEXMAP_CCX)");
    }

    const fs::path dir = deck.has_parent_path() ? deck.parent_path() : fs::path(".");
    const std::string stem = deck.stem().string();
    r.frd = dir / (stem + ".frd");
    r.dat = dir / (stem + ".dat");
    r.log = dir / (stem + ".log");
    for (const fs::path& p : {r.frd, r.dat, r.log})
        fs::remove(p, ec);

    ProcessOptions p;
    p.working_directory = dir;
    p.environment = {{"OMP_NUM_THREADS", std::to_string(o.threads)},
                     {"CCX_NPROC_EQUATION_SOLVER", std::to_string(o.threads)}};
    p.log = r.log;
    p.timeout = o.timeout;
    const ProcessResult pr = run_process({r.executable.string(), "-i", stem}, p);
    r.exit_code = pr.exit_code;
    r.timed_out = pr.timed_out;
    r.seconds = pr.seconds;
    r.ran = !pr.timed_out && pr.signal == 0;

    const std::string log = slurp(r.log);
    r.error = first_error(log);
    if (r.error.empty()) {
        if (pr.timed_out)
            r.error = "ccx was stopped after the timeout of " + std::to_string(o.timeout) + " s";
        else if (pr.signal != 0)
            r.error = "ccx was killed by signal " + std::to_string(pr.signal);
        else if (pr.exit_code != 0)
            r.error = "ccx exited with " + std::to_string(pr.exit_code);
        else if (log.find("Job finished") == std::string::npos)
            r.error = "the log of ccx does not end with 'Job finished'";
        else if (!fs::is_regular_file(r.frd, ec))
            r.error = r.frd.string() + ": ccx wrote no result file (no *NODE FILE or *EL FILE in the deck?)";
        else if (!has_result_block(r.frd))
            r.error = r.frd.string() + ": the result file holds no result block";
    }
    r.converged = r.error.empty();
    return r;
}

} // namespace hexmap::workflow
