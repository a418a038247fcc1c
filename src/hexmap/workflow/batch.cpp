#include "hexmap/workflow/batch.h"

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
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

std::string checksum_or_missing(const fs::path& p);

fs::path subject_dir(const fs::path& outdir, const std::string& subject) { return outdir / "subjects" / subject; }

/// What a subject's earlier run left: cleared before it runs again, so that no result of other
/// inputs or options stays beside the new exit code.
const char* const earlier_results[] = {"blocks.vtk", "mesh.vtu", "mesh.inp", "report.json", "report.md",
                                       "run-failed.json", "failed-mesh.vtu", "failed-blocks.vtk", "exit_code",
                                       "batch-stamp.json"};

/// What the stamp says of a finished run's results, to tell them from results another run
/// wrote since (the workflow, a run by hand): the checksums of its exit code and report.
json result_sums(const fs::path& dir)
{
    json j = json::object();
    for (const char* f : {"exit_code", "report.json", "run-failed.json"})
        j[f] = fs::exists(dir / f) ? json(checksum_or_missing(dir / f)) : json(nullptr);
    return j;
}

/// `hexmap run` options that batch sets itself, per subject.
bool batch_sets(const std::string& option)
{
    const std::string name = option.substr(0, option.find('='));
    for (const char* o : {"-o", "--output", "--target", "--template", "--template-surface", "--mirror-target", "--force", "-f"})
        if (name == o)
            return true;
    return false;
}

std::string checksum_or_missing(const fs::path& p)
{
    try {
        return file_checksum(p);
    } catch (const IoError&) {
        return "unreadable";
    }
}

std::string first_line(const fs::path& p)
{
    std::ifstream in(p);
    std::string text;
    std::getline(in, text);
    return text;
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
    return code == 0 ? "pass" : code == 7 ? "goals_missed" : code == 1 || code >= 126 ? "crashed" : "failed";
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
    std::string why = run_failure_line(dir / "run.log");
    if (why.empty())
        why = code > 128 ? "killed by signal " + std::to_string(code - 128) : "exit " + std::to_string(code);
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
    for (const std::string& w : o.run_options)
        if (batch_sets(w))
            throw InvalidInput("run options: " + w + " is set by batch for each subject");
    for (const ManifestEntry& e : m.subjects)
        for (const std::string& w : e.options)
            if (batch_sets(w))
                throw InvalidInput(m.file.string() + ":" + std::to_string(e.line) + ": options: " + w +
                                   " is set by batch for each subject");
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
                                    {"manifest_line", e.line},
                                    {"surface", e.surface.string()},
                                    {"side", e.side.empty() ? json(nullptr) : json(e.side)},
                                    {"mirror", e.mirror_axis < 0 ? json(nullptr) : json(axis_names[e.mirror_axis])},
                                    {"outdir", dir.string()},
                                    {"run", run}});
        if (!e.ct.empty())
            plan["subjects"].back()["ct"] = e.ct.string();
    }
    return plan;
}

int batch_exit_code(const BatchResult& r)
{
    return r.failed > 0 ? 9 : r.goals_missed > 0 ? 7 : 0;
}

namespace {

volatile std::sig_atomic_t interrupted = 0;
extern "C" void on_interrupt(int sig) { interrupted = sig; }

/// SIGINT and SIGTERM caught while the batch waits for its runs (each in a process group of
/// its own, which a terminal's Ctrl-C does not reach), the former handlers back at the end.
struct InterruptGuard {
    struct sigaction old_int {}, old_term {};
    InterruptGuard()
    {
        interrupted = 0;
        struct sigaction sa {};
        sa.sa_handler = on_interrupt;
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = 0; // no SA_RESTART: waitpid returns EINTR
        ::sigaction(SIGINT, &sa, &old_int);
        ::sigaction(SIGTERM, &sa, &old_term);
    }
    ~InterruptGuard()
    {
        ::sigaction(SIGINT, &old_int, nullptr);
        ::sigaction(SIGTERM, &old_term, nullptr);
    }
    InterruptGuard(const InterruptGuard&) = delete;
    InterruptGuard& operator=(const InterruptGuard&) = delete;
};

/// One batch at a time in a directory: two would run the same subjects into the same folders.
struct DirectoryLock {
    int fd = -1;
    explicit DirectoryLock(const fs::path& dir)
    {
        const fs::path p = dir / ".hexmap-batch.lock";
        fd = ::open(p.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0)
            throw IoError(p.string() + ": cannot open: " + std::strerror(errno));
        if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
            ::close(fd);
            throw IoError(dir.string() + ": another batch is running in this directory (" + p.string() +
                          " is locked)");
        }
    }
    ~DirectoryLock() { ::close(fd); }
    DirectoryLock(const DirectoryLock&) = delete;
    DirectoryLock& operator=(const DirectoryLock&) = delete;
};

} // namespace

BatchResult run_batch(const BatchOptions& o, const ProgressCallback& progress)
{
    if (o.jobs < 1)
        throw InvalidInput("jobs must be at least 1");
    if (o.executable.empty() || !fs::is_regular_file(o.executable))
        throw IoError(o.executable.string() + ": the hexmap binary to run the subjects is not there");
    const auto started = Clock::now();
    const json plan = plan_batch(o);
    const fs::path outdir = plan["outdir"].get<std::string>();
    if (fs::exists(outdir) && !fs::is_directory(outdir))
        throw IoError(outdir.string() + ": not a directory (the batch's output directory)");
    std::error_code ec;
    fs::create_directories(outdir / "subjects", ec);
    if (ec)
        throw IoError((outdir / "subjects").string() + ": cannot create: " + ec.message());
    const DirectoryLock lock(outdir);
    write_json(outdir / "plan.json", plan);

    // A subject is up to date when it ran with these arguments, inputs and binary, and its
    // results are still the ones that run left.
    const json inputs = {{"template", file_checksum(o.template_blocks)},
                         {"template_surface", file_checksum(o.template_surface)},
                         {"hexmap", file_checksum(o.executable)}};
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
        json sums = inputs;
        sums["surface"] = checksum_or_missing(s["surface"].get<std::string>());
        if (sums["surface"] == "unreadable")
            report(progress, MessageKind::warning,
                   b.subject + ": " + s["surface"].get<std::string>() +
                       " cannot be read; that subject will fail (exit 3), the others go on");
        stamps[i] = {{"hexmap_version", hexmap::version}, {"run", s["run"]}, {"checksums", sums}};
        bool up_to_date = false;
        if (!o.rerun && fs::exists(dir / "batch-stamp.json") && fs::exists(dir / "exit_code")) {
            try {
                json old = read_json(dir / "batch-stamp.json");
                const int code = old.value("exit_code", -1);
                const json results = old.value("results", json());
                old.erase("exit_code");
                old.erase("results");
                up_to_date = old == stamps[i] && results == result_sums(dir) &&
                             std::stoi(first_line(dir / "exit_code")) == code && code >= 0 && code != 1 &&
                             code < 126 && !(o.retry_failed && code != 0 && code != 7) &&
                             ((code != 0 && code != 7) || fs::exists(dir / "mesh.vtu"));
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
        for (const char* f : earlier_results)
            fs::remove(dir / f);
        fs::remove_all(dir / "figures");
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
            // A process group of its own, so that the run and what it starts (the pictures
            // under xvfb-run) end together; and the run dies with the batch, so that a batch
            // killed half-way leaves no run writing behind it.
            ::setpgid(0, 0);
            ::prctl(PR_SET_PDEATHSIG, SIGTERM);
            if (::getppid() != parent)
                ::_exit(1);
            const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
            if (fd < 0) {
                std::fprintf(stderr, "hexmap: error: %s: cannot write the run's log: %s\n", log.c_str(),
                             std::strerror(errno));
                ::_exit(1);
            }
            ::dup2(fd, 1);
            ::dup2(fd, 2);
            ::close(fd);
            const int null = ::open("/dev/null", O_RDONLY);
            if (null >= 0) {
                ::dup2(null, 0);
                ::close(null);
            }
            ::execv(argv[0], argv.data());
            std::fprintf(stderr, "hexmap: error: cannot run %s: %s\n", argv[0], std::strerror(errno));
            ::_exit(1);
        }
        ::setpgid(pid, pid); // also here, so that it holds before the batch may signal the group
        running[pid] = {i, Clock::now()};
        report(progress, MessageKind::info, "  " + s["subject"].get<std::string>() + ": started");
    };
    // On an interruption or an error, the runs under way are stopped and waited for.
    auto stop_all = [&] {
        for (const auto& r : running)
            ::killpg(r.first, SIGTERM);
        for (const auto& r : running) {
            int st = 0;
            while (::waitpid(r.first, &st, 0) < 0 && errno == EINTR) {
            }
        }
        running.clear();
    };
    const InterruptGuard guard;
    try {
        while (!queue.empty() || !running.empty()) {
            if (interrupted)
                throw IoError("interrupted (signal " + std::to_string(static_cast<int>(interrupted)) +
                              "): the runs under way were stopped; start the batch again to finish it");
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
            // As a shell gives it: 128 + N for a run ended by signal N.
            const int code = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + WTERMSIG(wstatus);
            ::killpg(pid, SIGTERM); // what the run started and left behind, if anything
            const fs::path dir = subjects[i]["outdir"].get<std::string>();
            BatchSubject& b = result.subjects[i];
            b.exit_code = code;
            b.seconds = secs;
            b.status = status_of(code);
            b.summary = summary_of(dir, code);
            write_text(dir / "exit_code", std::to_string(code) + "\n");
            if (code != 1 && code < 126) {
                json stamp = stamps[i];
                stamp["exit_code"] = code;
                stamp["results"] = result_sums(dir);
                write_json(dir / "batch-stamp.json", stamp);
            }
            ++done;
            std::snprintf(line, sizeof line, "[%zu/%zu] %s: %s in %.1f s: %s", done, to_run, b.subject.c_str(),
                          b.status.c_str(), secs, b.summary.c_str());
            report(progress, MessageKind::info, line);
        }
    } catch (...) {
        stop_all();
        throw;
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
