#include "cli.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/io.h"
#include "hexmap/render/figures.h"

namespace hexmap::cli {

void Console::operator()(MessageKind kind, const std::string& text) const
{
    if (kind == MessageKind::warning) {
        std::cerr << "hexmap: warning: " << text << '\n';
        return;
    }
    if (quiet)
        return;
    if (kind == MessageKind::stage)
        std::cerr << "hexmap: [" << text << "]\n";
    else
        std::cerr << "hexmap:   " << text << '\n';
}

void refuse_overwrite(const fs::path& p, bool force)
{
    if (!force && fs::exists(p))
        throw IoError(p.string() + ": already exists (use --force to overwrite)");
}

void check_outputs(const std::vector<fs::path>& outputs, bool force)
{
    for (size_t i = 0; i < outputs.size(); ++i) {
        const fs::path& p = outputs[i];
        if (p.empty())
            continue;
        for (size_t j = 0; j < i; ++j)
            if (fs::weakly_canonical(outputs[j]) == fs::weakly_canonical(p))
                throw IoError(p.string() + ": given twice as an output");
        const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
        if (!fs::is_directory(dir))
            throw IoError(p.string() + ": cannot write: directory " + dir.string() + " does not exist");
        refuse_overwrite(p, force);
    }
}

void check_blocks_output(const fs::path& p)
{
    if (!io::is_hex_grid_format(p))
        throw IoError(p.string() + ": unknown hex grid file extension '" + p.extension().string() +
                      "' (expected .vtk or .vtu)");
}

std::string see_report(const fs::path& report)
{
    return report.empty() ? "(--report FILE lists them)" : "(see " + report.string() + ")";
}

RegistrationMode registration_mode(const std::string& name)
{
    return name == "rigid" ? RegistrationMode::rigid
           : name == "similarity" ? RegistrationMode::similarity
                                  : RegistrationMode::affine;
}

void check_registration(const RegistrationResult& reg, double target_diagonal, const Console& con)
{
    // A template and a bone of the same kind differ in size by tens of percent, not by 20 times.
    if (!(reg.scale > 0.05 && reg.scale < 20))
        throw CommandError(registration_failed,
                           "registration scaled the template by " + std::to_string(reg.scale) + ": the target is far " +
                               (reg.scale < 1 ? "smaller" : "larger") + " than the template (are both in mm?)");
    const double rms = std::max(reg.rms_forward, reg.rms_backward);
    if (rms > 0.05 * target_diagonal)
        con(MessageKind::warning, "poor registration: residual " + std::to_string(rms) + " mm is " +
                                      std::to_string(100 * rms / target_diagonal) +
                                      "% of the target's size; is the template for this kind of bone?");
}

namespace {

std::string quoted_for_shell(const std::string& s)
{
    std::string q = "'";
    for (char c : s)
        q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

} // namespace

bool render_pictures(const std::function<void()>& here, const std::vector<std::string>& args, const Console& con)
{
    if (render::display_available()) {
        here();
        return true;
    }
    if (std::system("command -v xvfb-run >/dev/null 2>&1") != 0) {
        con(MessageKind::warning, "no display and no xvfb-run: pictures skipped (install xvfb or use --no-figures)");
        return false;
    }
    std::string cmd = "xvfb-run -a " + quoted_for_shell(fs::read_symlink("/proc/self/exe").string()) + " -q";
    for (const std::string& a : args)
        cmd += " " + quoted_for_shell(a);
    for (int attempt = 0; attempt < 3; ++attempt)
        if (std::system(cmd.c_str()) == 0)
            return true;
    con(MessageKind::warning, "the pictures could not be rendered (xvfb-run failed)");
    return false;
}

TriangleSurface load_surface(const fs::path& p, const Console& con, json* report, bool refuse_metres)
{
    return workflow::load_surface(p, con.callback(), report, refuse_metres);
}

BlockStructure load_blocks(const fs::path& p, bool reorder, double element_size, const Console& con, json* report)
{
    return workflow::load_blocks(p, reorder, element_size, con.callback(), report);
}

std::vector<std::string> distinct_names(const std::vector<fs::path>& files)
{
    const size_t n = files.size();
    std::vector<std::vector<std::string>> parts(n); // path components, the file name first
    for (size_t i = 0; i < n; ++i) {
        std::error_code ec;
        fs::path full = fs::absolute(files[i], ec);
        if (ec)
            full = files[i];
        for (const fs::path& c : full.lexically_normal())
            if (!c.empty())
                parts[i].push_back(c.string());
        std::reverse(parts[i].begin(), parts[i].end());
    }
    auto same = [&](size_t i, size_t j) {
        std::error_code ec;
        return parts[i] == parts[j] || fs::equivalent(files[i], files[j], ec);
    };
    auto suffix = [&](size_t i, size_t k) {
        fs::path r;
        for (size_t c = std::min(k, parts[i].size()); c-- > 0;)
            r /= parts[i][c];
        return r.string();
    };
    std::vector<std::string> names(n);
    for (size_t i = 0; i < n; ++i) {
        // Suffixes of k parts differ from every other file's of k parts, so names of different
        // lengths never clash either.
        for (size_t k = 1; k <= parts[i].size() && names[i].empty(); ++k) {
            const std::string mine = suffix(i, k);
            bool unique = true;
            for (size_t j = 0; j < n && unique; ++j)
                unique = j == i || same(i, j) || suffix(j, k) != mine;
            if (unique)
                names[i] = mine;
        }
        if (names[i].empty())
            names[i] = files[i].string();
    }
    for (size_t i = 0; i < n; ++i) {
        size_t copies = 0, ordinal = 0;
        for (size_t j = 0; j < n; ++j)
            if (same(i, j)) {
                ++copies;
                if (j <= i)
                    ++ordinal;
            }
        if (copies > 1)
            names[i] += " (" + std::to_string(ordinal) + ")";
    }
    return names;
}

} // namespace hexmap::cli
