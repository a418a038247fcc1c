// Child processes by fork/exec. Everything the child needs (argument and environment arrays,
// file descriptors) is made before fork, so that the child calls only async-signal-safe
// functions between fork and exec (the parent may have other threads).
#include "hexmap/workflow/process.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <optional>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "hexmap/core/errors.h"

extern char** environ;

namespace hexmap::workflow {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

bool is_executable_file(const fs::path& p)
{
    struct stat st {};
    return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
}

/// A file descriptor closed at the end of its scope.
struct Fd {
    int fd = -1;
    Fd() = default;
    explicit Fd(int f) : fd(f) {}
    ~Fd()
    {
        if (fd >= 0)
            ::close(fd);
    }
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
};

/// The caller's environment with `extra` set.
std::vector<std::string> environment_with(const std::vector<std::pair<std::string, std::string>>& extra)
{
    std::vector<std::string> env;
    for (char** e = environ; e != nullptr && *e != nullptr; ++e) {
        const std::string_view v(*e);
        bool replaced = false;
        for (const auto& [k, value] : extra)
            if (v.size() > k.size() && v.substr(0, k.size()) == k && v[k.size()] == '=')
                replaced = true;
        if (!replaced)
            env.emplace_back(v);
    }
    for (const auto& [k, value] : extra)
        env.push_back(k + "=" + value);
    return env;
}

std::vector<char*> pointers(std::vector<std::string>& strings)
{
    std::vector<char*> p;
    p.reserve(strings.size() + 1);
    for (std::string& s : strings)
        p.push_back(s.data());
    p.push_back(nullptr);
    return p;
}

/// Waits for `pid` until `deadline` (none when `limited` is false); true when it ended, with
/// its status in `status`.
volatile std::sig_atomic_t caught_signal = 0;
extern "C" void on_stop_signal(int sig) { caught_signal = sig; }

/// SIGINT, SIGTERM and SIGHUP caught while a child runs: the child's group is in a process group
/// of its own, which a terminal's Ctrl-C or a scheduler's kill of this process does not reach.
struct StopSignals {
    struct sigaction old[3] {};
    static constexpr int which[3] = {SIGINT, SIGTERM, SIGHUP};
    StopSignals()
    {
        caught_signal = 0;
        struct sigaction sa {};
        sa.sa_handler = on_stop_signal;
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = 0; // no SA_RESTART: waitpid returns EINTR
        for (int i = 0; i < 3; ++i)
            ::sigaction(which[i], &sa, &old[i]);
    }
    ~StopSignals()
    {
        for (int i = 0; i < 3; ++i)
            ::sigaction(which[i], &old[i], nullptr);
    }
    StopSignals(const StopSignals&) = delete;
    StopSignals& operator=(const StopSignals&) = delete;
};

bool wait_until(pid_t pid, bool limited, Clock::time_point deadline, int& status)
{
    auto pause = std::chrono::milliseconds(1);
    while (true) {
        const pid_t r = ::waitpid(pid, &status, limited || caught_signal != 0 ? WNOHANG : 0);
        if (r == pid)
            return true;
        if (r < 0 && errno != EINTR)
            throw IoError(std::string("waiting for a child process: ") + std::strerror(errno));
        if (caught_signal != 0)
            return false;
        if (!limited)
            continue;
        if (Clock::now() >= deadline)
            return false;
        std::this_thread::sleep_for(pause);
        pause = std::min(pause * 2, std::chrono::milliseconds(20));
    }
}

} // namespace

fs::path find_program(const std::string& name)
{
    if (name.empty())
        return {};
    if (name.find('/') != std::string::npos)
        return is_executable_file(name) ? fs::path(name) : fs::path();
    const char* path = std::getenv("PATH");
    const std::string dirs = path != nullptr ? path : "/usr/local/bin:/usr/bin:/bin";
    std::size_t b = 0;
    while (b <= dirs.size()) {
        std::size_t e = dirs.find(':', b);
        if (e == std::string::npos)
            e = dirs.size();
        const fs::path dir = e > b ? fs::path(dirs.substr(b, e - b)) : fs::path(".");
        const fs::path candidate = dir / name;
        if (is_executable_file(candidate))
            return candidate;
        b = e + 1;
    }
    return {};
}

ProcessResult run_process(const std::vector<std::string>& argv, const ProcessOptions& o)
{
    if (argv.empty())
        throw InvalidInput("run_process: no program given");
    const fs::path program = find_program(argv[0]);
    if (program.empty())
        throw IoError(argv[0] + ": program not found" +
                      (argv[0].find('/') == std::string::npos ? " on PATH" : " or not executable"));
    std::error_code ec;
    if (!o.working_directory.empty() && !fs::is_directory(o.working_directory, ec))
        throw IoError(o.working_directory.string() + ": cannot run " + argv[0] + " there: not a directory");

    std::vector<std::string> args = argv;
    args[0] = fs::absolute(program).string(); // the child changes directory before exec
    std::vector<std::string> env = environment_with(o.environment);
    std::vector<char*> arg_p = pointers(args);
    std::vector<char*> env_p = pointers(env);
    const std::string dir = o.working_directory.string();

    const Fd null_in(::open("/dev/null", O_RDONLY | O_CLOEXEC));
    const Fd out(o.log.empty() ? ::open("/dev/null", O_WRONLY | O_CLOEXEC)
                               : ::open(o.log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (out.fd < 0)
        throw IoError((o.log.empty() ? std::string("/dev/null") : o.log.string()) +
                      ": cannot open for writing: " + std::strerror(errno));
    if (null_in.fd < 0)
        throw IoError(std::string("/dev/null: cannot open: ") + std::strerror(errno));
    // The child writes errno here when chdir or exec fails; the pipe closes on a successful exec.
    int report[2] = {-1, -1};
    if (::pipe2(report, O_CLOEXEC) != 0)
        throw IoError(std::string("cannot start ") + argv[0] + ": " + std::strerror(errno));
    Fd report_read(report[0]);
    Fd report_write(report[1]);

    const Clock::time_point start = Clock::now();
    std::optional<StopSignals> stop_signals;
    stop_signals.emplace();
    const pid_t pid = ::fork();
    if (pid < 0)
        throw IoError(std::string("cannot start ") + argv[0] + ": " + std::strerror(errno));
    if (pid == 0) {
        ::setpgid(0, 0);
        sigset_t all;
        sigemptyset(&all);
        ::sigprocmask(SIG_SETMASK, &all, nullptr);
        int stage = 0;
        if (::dup2(null_in.fd, 0) >= 0 && ::dup2(out.fd, 1) >= 0 && ::dup2(out.fd, 2) >= 0) {
            stage = 1;
            if (dir.empty() || ::chdir(dir.c_str()) == 0) {
                stage = 2;
                ::execve(arg_p[0], arg_p.data(), env_p.data());
            }
        }
        const int what[2] = {stage, errno};
        [[maybe_unused]] const ssize_t w = ::write(report[1], what, sizeof what);
        ::_exit(127);
    }
    ::setpgid(pid, pid); // here too, so that the group exists before the parent may signal it
    ::close(report_write.fd);
    report_write.fd = -1;

    int what[2] = {0, 0};
    ssize_t got = 0;
    do {
        got = ::read(report_read.fd, what, sizeof what);
    } while (got < 0 && errno == EINTR);
    if (got == static_cast<ssize_t>(sizeof what)) {
        int status = 0;
        wait_until(pid, false, start, status);
        static const char* const stages[3] = {"redirecting its output", "changing to its directory", "exec"};
        throw IoError(std::string("cannot start ") + argv[0] + " (" + stages[what[0] < 0 || what[0] > 2 ? 0 : what[0]] +
                      "): " + std::strerror(what[1]));
    }

    ProcessResult r;
    const bool limited = o.timeout > 0;
    const auto deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                                      limited ? o.timeout : 0.0));
    int status = 0;
    if (!wait_until(pid, limited, deadline, status)) {
        r.timed_out = caught_signal == 0;
        const int stop = caught_signal;
        caught_signal = 0; // the waits below run to their end
        ::killpg(pid, SIGTERM);
        if (!wait_until(pid, true, Clock::now() + std::chrono::seconds(2), status)) {
            ::killpg(pid, SIGKILL);
            wait_until(pid, false, start, status);
        }
        if (stop != 0) {
            // The program's group is stopped; the signal goes on to the caller's own handling
            // (by default it ends the caller, as it would have without the child).
            stop_signals.reset();
            r.interrupted = stop;
            ::raise(stop);
        }
    }
    r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (WIFEXITED(status)) {
        r.exit_code = WEXITSTATUS(status);
    } else if (WIFSIGNALED(status)) {
        r.signal = WTERMSIG(status);
    }
    // Whatever the program started in its group and left behind ends with it.
    ::killpg(pid, SIGTERM);
    return r;
}

} // namespace hexmap::workflow
