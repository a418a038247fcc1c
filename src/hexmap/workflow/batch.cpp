#include "hexmap/workflow/batch.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/version.h"
#include "hexmap/workflow/report.h"

namespace hexmap::workflow {

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

const char* const axis_names[] = {"x", "y", "z"};

fs::path subject_dir(const fs::path& outdir, const std::string& subject) { return outdir / "subjects" / subject; }

std::string checksum_or_missing(const fs::path& p)
{
    try {
        return file_checksum(p);
    } catch (const IoError&) {
        return "unreadable";
    }
}

void write_text(const fs::path& p, const std::string& text)
{
    io::write_atomically(p, [&](const fs::path& tmp) {
        std::ofstream out(tmp);
        out << text;
        if (!out)
            throw IoError(p.string() + ": cannot write");
    });
}

std::string status_of(int code)
{
    return code == 0 ? "pass" : code == 7 ? "goals_missed" : code == 1 || code < 0 ? "crashed" : "failed";
}

/// The last line of the run's log that says why it failed ("hexmap: run failed at ...", "hexmap: error: ...").
std::string failure_line(const fs::path& log)
{
    std::ifstream in(log);
    std::string line, found;
    while (std::getline(in, line))
        if (line.rfind("hexmap: run failed", 0) == 0 || line.rfind("hexmap: error", 0) == 0 ||
            line.rfind("hexmap: internal error", 0) == 0)
            found = line.substr(std::strlen("hexmap: "));
    return found;
}

/// One line on a finished subject, from its files.
std::string summary_of(const fs::path& dir, int code)
{
    char text[256];
    if (code == 0 || code == 7) {
        try {
            const json r = read_json(dir / "report.json");
            std::snprintf(text, sizeof text, "%s elements, min SJ %.3f, fit by area %.3f mm mean / %.2f mm 99%%%s",
                          std::to_string(r.at("elements").get<long long>()).c_str(),
                          r.at("quality_improved").at("scaled_jacobian").at("min").get<double>(),
                          r.at("fidelity").at("surface_to_mesh_by_area").at("mean_mm").get<double>(),
                          r.at("fidelity").at("surface_to_mesh_by_area").at("p99_mm").get<double>(),
                          code == 7 ? (", " + std::to_string(r.at("verdict").at("missed").size()) + " goal(s) missed")
                                          .c_str()
                                    : "");
            return text;
        } catch (const std::exception& e) {
            return std::string("report.json unreadable: ") + e.what();
        }
    }
    std::string why = failure_line(dir / "run.log");
    if (why.empty())
        why = code < 0 ? "killed by signal " + std::to_string(-code) : "exit " + std::to_string(code);
    return why;
}

struct Running {
    std::size_t index = 0;
    Clock::time_point started;
};

} // namespace

json plan_batch(const BatchOptions& o)
{
    const Manifest m = read_manifest(o.manifest, o.manifest_options);
    for (const fs::path& p : {o.template_blocks, o.template_surface})
        if (!fs::is_regular_file(p))
            throw IoError(p.string() + ": no such file");
    const fs::path outdir = fs::absolute(o.outdir).lexically_normal();
    const fs::path templ = fs::absolute(o.template_blocks).lexically_normal();
    const fs::path tsurf = fs::absolute(o.template_surface).lexically_normal();
    json plan = {{"hexmap_version", hexmap::version},
                 {"hexmap", o.executable.string()},
                 {"manifest", m.file.string()},
                 {"template", templ.string()},
                 {"template_surface", tsurf.string()},
                 {"outdir", outdir.string()},
                 {"subjects", json::array()}};
    for (const ManifestEntry& e : m.subjects) {
        const fs::path dir = subject_dir(outdir, e.subject);
        std::vector<std::string> run = {"run",      "--template", templ.string(), "--template-surface", tsurf.string(),
                                        "--target", e.surface.string(), "-o", dir.string()};
        if (e.mirror_axis >= 0) {
            run.emplace_back("--mirror-target");
            run.emplace_back(axis_names[e.mirror_axis]);
        }
        run.insert(run.end(), o.run_options.begin(), o.run_options.end());
        run.insert(run.end(), e.options.begin(), e.options.end());
        // A subject runs again only when its results are out of date: replacing them is meant.
        run.emplace_back("--force");
        plan["subjects"].push_back({{"subject", e.subject},
                                    {"surface", e.surface.string()},
                                    {"side", e.side.empty() ? json(nullptr) : json(e.side)},
                                    {"mirror", e.mirror_axis < 0 ? json(nullptr) : json(axis_names[e.mirror_axis])},
                                    {"outdir", dir.string()},
                                    {"run", run}});
    }
    return plan;
}

int batch_exit_code(const BatchResult& r)
{
    return r.failed > 0 ? 9 : r.goals_missed > 0 ? 7 : 0;
}

BatchResult run_batch(const BatchOptions& o, const ProgressCallback& progress)
{
    if (o.jobs < 1)
        throw InvalidInput("jobs must be at least 1");
    if (o.executable.empty() || !fs::is_regular_file(o.executable))
        throw IoError(o.executable.string() + ": the hexmap binary to run the subjects is not there");
    const auto started = Clock::now();
    const json plan = plan_batch(o);
    const fs::path outdir = plan["outdir"].get<std::string>();
    std::error_code ec;
    fs::create_directories(outdir / "subjects", ec);
    if (ec)
        throw IoError((outdir / "subjects").string() + ": cannot create: " + ec.message());
    write_json(outdir / "plan.json", plan);

    const std::string template_sum = file_checksum(o.template_blocks);
    const std::string surface_sum = file_checksum(o.template_surface);
    const json& subjects = plan["subjects"];
    const std::size_t n = subjects.size();
    BatchResult result;
    result.subjects.resize(n);
    std::vector<json> stamps(n);
    std::deque<std::size_t> queue;
    for (std::size_t i = 0; i < n; ++i) {
        const json& s = subjects[i];
        BatchSubject& b = result.subjects[i];
        b.subject = s["subject"];
        const fs::path dir = s["outdir"].get<std::string>();
        stamps[i] = {{"hexmap_version", hexmap::version},
                     {"run", s["run"]},
                     {"checksums",
                      {{"template", template_sum},
                       {"template_surface", surface_sum},
                       {"surface", checksum_or_missing(s["surface"].get<std::string>())}}}};
        bool up_to_date = false;
        if (!o.rerun && fs::exists(dir / "batch-stamp.json") && fs::exists(dir / "exit_code")) {
            try {
                json old = read_json(dir / "batch-stamp.json");
                const int code = old.value("exit_code", -1);
                old.erase("exit_code");
                const bool outputs = code == 0 || code == 7 ? fs::exists(dir / "mesh.vtu") && fs::exists(dir / "report.json")
                                                            : true;
                up_to_date = old == stamps[i] && outputs && code >= 0 && code != 1 &&
                             !(o.retry_failed && code != 0 && code != 7);
                if (up_to_date) {
                    b.skipped = true;
                    b.exit_code = code;
                    b.status = status_of(code);
                    b.summary = summary_of(dir, code);
                }
            } catch (const std::exception&) {
                up_to_date = false;
            }
        }
        if (!up_to_date)
            queue.push_back(i);
    }
    char line[512];
    const std::size_t to_run = queue.size();
    std::snprintf(line, sizeof line, "%zu subject(s): %zu to run, %zu up to date (skipped), %d at a time", n, to_run,
                  n - to_run, o.jobs);
    report(progress, MessageKind::info, line);
    for (std::size_t i = 0; i < n; ++i)
        if (result.subjects[i].skipped)
            report(progress, MessageKind::info,
                   "  " + result.subjects[i].subject + ": up to date (" + result.subjects[i].status + ")");

    std::map<pid_t, Running> running;
    std::size_t done = 0;
    auto start_one = [&](std::size_t i) {
        const json& s = subjects[i];
        const fs::path dir = s["outdir"].get<std::string>();
        fs::create_directories(dir);
        fs::remove(dir / "exit_code");
        fs::remove(dir / "batch-stamp.json");
        const std::string log = (dir / "run.log").string();
        std::vector<std::string> args = {o.executable.string()};
        for (const auto& a : s["run"])
            args.push_back(a.get<std::string>());
        std::vector<char*> argv;
        for (std::string& a : args)
            argv.push_back(a.data());
        argv.push_back(nullptr);
        const pid_t parent = ::getpid();
        const pid_t pid = ::fork();
        if (pid < 0)
            throw IoError(std::string("cannot start a run: ") + std::strerror(errno));
        if (pid == 0) {
            // The run dies with the batch: a batch killed half-way leaves no run writing behind it.
            ::prctl(PR_SET_PDEATHSIG, SIGTERM);
            if (::getppid() != parent)
                ::_exit(1);
            const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            if (fd >= 0) {
                ::dup2(fd, 1);
                ::dup2(fd, 2);
                ::close(fd);
            }
            const int null = ::open("/dev/null", O_RDONLY);
            if (null >= 0) {
                ::dup2(null, 0);
                ::close(null);
            }
            ::execv(argv[0], argv.data());
            std::fprintf(stderr, "hexmap: error: cannot run %s: %s\n", argv[0], std::strerror(errno));
            ::_exit(1);
        }
        running[pid] = {i, Clock::now()};
        report(progress, MessageKind::info, "  " + s["subject"].get<std::string>() + ": started");
    };
    while (!queue.empty() || !running.empty()) {
        while (!queue.empty() && static_cast<int>(running.size()) < o.jobs) {
            start_one(queue.front());
            queue.pop_front();
        }
        int wstatus = 0;
        const pid_t pid = ::waitpid(-1, &wstatus, 0);
        if (pid < 0) {
            if (errno == EINTR)
                continue;
            throw IoError(std::string("waiting for the runs: ") + std::strerror(errno));
        }
        const auto it = running.find(pid);
        if (it == running.end())
            continue;
        const std::size_t i = it->second.index;
        const double secs = std::chrono::duration<double>(Clock::now() - it->second.started).count();
        running.erase(it);
        const int code = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -WTERMSIG(wstatus);
        const fs::path dir = subjects[i]["outdir"].get<std::string>();
        BatchSubject& b = result.subjects[i];
        b.exit_code = code;
        b.seconds = secs;
        b.status = status_of(code);
        b.summary = summary_of(dir, code);
        write_text(dir / "exit_code", std::to_string(code) + "\n");
        if (code >= 0 && code != 1) {
            json stamp = stamps[i];
            stamp["exit_code"] = code;
            write_json(dir / "batch-stamp.json", stamp);
        }
        ++done;
        std::snprintf(line, sizeof line, "[%zu/%zu] %s: %s in %.1f s: %s", done, to_run, b.subject.c_str(),
                      b.status.c_str(), secs, b.summary.c_str());
        report(progress, MessageKind::info, line);
    }
    for (const BatchSubject& b : result.subjects) {
        if (b.skipped)
            ++result.skipped;
        if (b.exit_code == 0)
            ++result.passed;
        else if (b.exit_code == 7)
            ++result.goals_missed;
        else
            ++result.failed;
    }
    result.seconds = std::chrono::duration<double>(Clock::now() - started).count();
    return result;
}

} // namespace hexmap::workflow
