#include "hexmap/workflow/population.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "hexmap/algorithms/quality/connectivity_hash.h"
#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/registration/mirror.h"
#include "hexmap/core/errors.h"
#include "hexmap/core/tolerances.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/io/npy.h"
#include "hexmap/render/svg_chart.h"
#include "hexmap/workflow/report.h"

namespace hexmap {

namespace fs = std::filesystem;
using json = nlohmann::json;

const char* status_name(SubjectStatus s)
{
    switch (s) {
    case SubjectStatus::pass: return "pass";
    case SubjectStatus::goals_missed: return "goals_missed";
    case SubjectStatus::failed: return "failed";
    case SubjectStatus::missing: return "missing";
    }
    return "missing";
}

std::size_t PopulationResult::count(SubjectStatus s) const
{
    return static_cast<std::size_t>(
        std::count_if(subjects.begin(), subjects.end(), [s](const SubjectSummary& x) { return x.status == s; }));
}

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

const char* const shape_model_files[] = {"nodes.npy", "subjects.csv", "nodes.csv", "mean.vtu", "variance.csv", "pc1.png"};

json read_json(const fs::path& p)
{
    std::ifstream in(p);
    if (!in)
        throw IoError(p.string() + ": cannot open");
    try {
        return json::parse(in);
    } catch (const std::exception& e) {
        throw IoError(p.string() + ": not JSON: " + e.what());
    }
}

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

/// A number of `j` at a '/'-separated path, or NaN.
double number_at(const json& j, const std::string& path)
{
    const json* node = &j;
    std::size_t start = 0;
    while (start <= path.size()) {
        const std::size_t end = std::min(path.find('/', start), path.size());
        const std::string key = path.substr(start, end - start);
        if (!node->is_object() || !node->contains(key))
            return nan;
        node = &(*node)[key];
        start = end + 1;
    }
    return node->is_number() ? node->get<double>() : nan;
}

int mirror_axis(const std::string& m)
{
    return m == "x" ? 0 : m == "y" ? 1 : m == "z" ? 2 : -1;
}

/// A subject's mesh brought to the template's side, with its own hash.
struct LoadedMesh {
    std::vector<Vec3> points;
    std::string hash;
};

std::string csv_field(const std::string& s)
{
    if (s.find_first_of(",\"\n\r") == std::string::npos)
        return s;
    std::string q = "\"";
    for (char c : s)
        q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}

std::string num(double v, const char* fmt = "%.6g")
{
    if (!std::isfinite(v))
        return "";
    char b[48];
    std::snprintf(b, sizeof b, fmt, v);
    return b;
}

void make_directory(const fs::path& p)
{
    std::error_code ec;
    fs::create_directories(p, ec);
    if (ec)
        throw IoError(p.string() + ": cannot create the directory: " + ec.message());
}

std::string count_text(long long v) { return v < 0 ? "" : std::to_string(v); }

void write_text(const fs::path& p, const std::string& text)
{
    io::write_atomically(p, [&](const fs::path& tmp) {
        std::ofstream out(tmp, std::ios::binary);
        out << text;
        out.close();
        if (!out)
            throw IoError(p.string() + ": cannot write");
    });
}

/// A path for a link in DIR/population.md: relative to DIR when inside it.
std::string link(const fs::path& dir, const fs::path& p)
{
    const fs::path rel = fs::weakly_canonical(p).lexically_relative(fs::weakly_canonical(dir));
    if (!rel.empty() && *rel.begin() != "..")
        return rel.generic_string();
    return fs::weakly_canonical(p).generic_string();
}

const char* status_colour(SubjectStatus s)
{
    switch (s) {
    case SubjectStatus::pass: return "#2a9d8f";
    case SubjectStatus::goals_missed: return "#e9c46a";
    case SubjectStatus::failed: return "#e76f51";
    case SubjectStatus::missing: return "#9e9e9e";
    }
    return "#9e9e9e";
}

SubjectSummary read_subject(const fs::path& dir, const json& entry, std::size_t index, const fs::path& plan_path,
                            std::optional<LoadedMesh>& mesh_out, std::map<std::string, HexMesh>& meshes_by_hash,
                            const ProgressCallback& progress)
{
    SubjectSummary s;
    const std::string where = plan_path.string() + ": subject " + std::to_string(index);
    if (!entry.is_object() || !entry.contains("subject") || !entry["subject"].is_string())
        throw InvalidInput(where + " has no \"subject\" id");
    s.subject = entry["subject"].get<std::string>();
    if (s.subject.empty() || s.subject == "." || s.subject == ".." || s.subject.find_first_of("/\\") != std::string::npos)
        throw InvalidInput(where + ": \"" + s.subject + "\" is not a usable subject id");
    if (entry.contains("mirror") && !entry["mirror"].is_null()) {
        if (!entry["mirror"].is_string() || mirror_axis(entry["mirror"].get<std::string>()) < 0)
            throw InvalidInput(where + " (" + s.subject + "): mirror must be \"x\", \"y\", \"z\" or null, got " +
                               entry["mirror"].dump());
        s.mirror = entry["mirror"].get<std::string>();
    }
    // The subject's folder inside DIR, so that a moved or copied DIR reads its own results; the
    // plan's path when that folder is absent.
    // This directory's own results only (the plan's paths may be those of a folder it was copied from).
    s.outdir = dir / "subjects" / s.subject;

    const fs::path code_file = s.outdir / "exit_code";
    if (!fs::exists(code_file)) {
        s.status = SubjectStatus::missing;
        s.reason = "no exit_code: not run, or killed";
        return s;
    }
    {
        std::istringstream in(slurp(code_file));
        int code = 0;
        std::string rest;
        if (!(in >> code) || (in >> rest)) {
            s.status = SubjectStatus::failed;
            s.reason = code_file.string() + " does not hold one integer";
            return s;
        }
        s.exit_code = code;
    }
    const int code = *s.exit_code;
    if (code != 0 && code != 7) {
        s.status = SubjectStatus::failed;
        const fs::path failed = s.outdir / "run-failed.json";
        if (fs::exists(failed)) {
            try {
                const json f = read_json(failed);
                // Only the record of this run (one that failed reading writes none, and an
                // earlier one may be left).
                if (f.contains("exit_code") && f["exit_code"] != code)
                    throw IoError(failed.string() + " is an earlier run's (exit code " + f["exit_code"].dump() + ")");
                if (f.contains("failed_stage") && f["failed_stage"].is_string())
                    s.failed_stage = f["failed_stage"].get<std::string>();
                if (f.contains("reason") && f["reason"].is_string())
                    s.reason = f["reason"].get<std::string>();
            } catch (const IoError& e) {
                s.reason = e.what();
            }
        }
        if (s.reason.empty())
            s.reason = workflow::run_failure_line(s.outdir / "run.log");
        // "run failed at read: ...": the stage is named there.
        const std::string at = "run failed at ";
        if (s.failed_stage.empty() && s.reason.rfind(at, 0) == 0)
            s.failed_stage = s.reason.substr(at.size(), s.reason.find(':') - at.size());
        if (s.reason.empty())
            s.reason = "exit code " + std::to_string(code);
        return s;
    }

    // A run that wrote a mesh: its report and the mesh itself.
    json rep;
    try {
        rep = read_json(s.outdir / "report.json");
    } catch (const IoError& e) {
        s.status = SubjectStatus::failed;
        s.reason = std::string("exit code ") + std::to_string(code) + " but " + e.what();
        return s;
    }
    if (rep.contains("mirror_target") && rep["mirror_target"].is_string() &&
        mirror_axis(rep["mirror_target"].get<std::string>()) >= 0) {
        const std::string m = rep["mirror_target"].get<std::string>();
        if (!s.mirror.empty() && m != s.mirror)
            report(progress, MessageKind::warning,
                   s.subject + ": the plan mirrors along " + s.mirror + ", the run's report along " + m +
                       "; the report is followed");
        s.mirror = m;
    }
    s.nodes = rep.contains("nodes") && rep["nodes"].is_number_integer() ? rep["nodes"].get<long long>() : -1;
    s.elements = rep.contains("elements") && rep["elements"].is_number_integer() ? rep["elements"].get<long long>() : -1;
    s.min_sj = number_at(rep, "quality_improved/scaled_jacobian/min");
    if (!std::isfinite(s.min_sj))
        s.min_sj = number_at(rep, "quality_improved/min_scaled_jacobian");
    s.max_edge_ratio = number_at(rep, "quality_improved/max_edge_ratio");
    s.fit_mean_mm = number_at(rep, "fidelity/surface_to_mesh_by_area/mean_mm");
    s.fit_p99_mm = number_at(rep, "fidelity/surface_to_mesh_by_area/p99_mm");
    s.boundary_slide_mm = number_at(rep, "improvement/boundary_slide/mean_mm");
    if (rep.contains("timings_s") && rep["timings_s"].is_object()) {
        double t = 0;
        for (const auto& [stage, v] : rep["timings_s"].items())
            if (v.is_number())
                t += v.get<double>();
        s.time_s = t;
    }
    if (fs::exists(s.outdir / "study" / "results.json")) {
        try {
            const json st = read_json(s.outdir / "study" / "results.json");
            s.study_status = st.value("converged", false) ? "converged" : "not_converged";
            s.study_max_displacement_mm = number_at(st, "max_displacement_mm");
            s.study_von_mises_p95_mpa = number_at(st, "von_mises_MPa/p95");
            s.study_balance = number_at(st, "balance");
        } catch (const Error& e) {
            report(progress, MessageKind::warning, s.subject + ": the study's results are unreadable: " + e.what());
        }
    }
    const json verdict = rep.contains("verdict") && rep["verdict"].is_object() ? rep["verdict"] : json::object();
    if (verdict.contains("missed") && verdict["missed"].is_array())
        for (const json& m : verdict["missed"])
            if (m.is_string())
                s.missed.push_back(m.get<std::string>());
    if (verdict.contains("status") && verdict["status"].is_string())
        s.status = verdict["status"] == "pass" ? SubjectStatus::pass : SubjectStatus::goals_missed;
    else if (verdict.contains("pass") && verdict["pass"].is_boolean())
        s.status = verdict["pass"].get<bool>() ? SubjectStatus::pass : SubjectStatus::goals_missed;
    else
        s.status = code == 0 ? SubjectStatus::pass : SubjectStatus::goals_missed;

    HexMesh mesh;
    try {
        mesh = io::read_hex_mesh(s.outdir / "mesh.vtu");
    } catch (const Error& e) {
        s.status = SubjectStatus::failed;
        s.reason = std::string("exit code ") + std::to_string(code) + " but " + e.what();
        return s;
    }
    // A mirrored subject's mesh lists each element's nodes in mirrored local order; mirrored
    // back, it is numbered as on the template's side, where every subject's numbering compares.
    if (!s.mirror.empty())
        mirror_hexes(mesh.points, mesh.elements, mirror_axis(s.mirror));
    LoadedMesh loaded{mesh.points, connectivity_hash(mesh)};
    s.nodes = static_cast<long long>(mesh.points.size());
    s.elements = static_cast<long long>(mesh.elements.size());
    s.connectivity_hash = loaded.hash;
    if (rep.contains("connectivity_hash") && rep["connectivity_hash"].is_string()) {
        s.connectivity_hash = rep["connectivity_hash"].get<std::string>();
        if (s.connectivity_hash != loaded.hash)
            report(progress, MessageKind::warning,
                   s.subject + ": report.json gives connectivity hash " + s.connectivity_hash + ", mesh.vtu " +
                       (s.mirror.empty() ? "" : "mirrored back ") + "hashes to " + loaded.hash);
    }
    s.has_thumbnail = fs::exists(s.outdir / "figures" / "b_mesh_scaled_jacobian.png");
    if (!meshes_by_hash.count(loaded.hash))
        meshes_by_hash.emplace(loaded.hash, std::move(mesh));
    mesh_out = std::move(loaded);
    return s;
}

std::string population_csv(const PopulationResult& r)
{
    std::string t = "subject,status,exit_code,failed_stage,reason,nodes,elements,connectivity_hash,same_numbering,"
                    "min_sj,max_edge_ratio,fit_mean_mm,fit_p99_mm,boundary_slide_mm,time_s,mirror,study,"
                    "max_displacement_mm,von_mises_p95_mpa,reaction_balance\n";
    for (const SubjectSummary& s : r.subjects) {
        t += csv_field(s.subject) + "," + status_name(s.status) + "," +
             (s.exit_code ? std::to_string(*s.exit_code) : "") + "," + csv_field(s.failed_stage) + "," +
             csv_field(s.reason) + "," + count_text(s.nodes) + "," + count_text(s.elements) + "," +
             csv_field(s.connectivity_hash) + "," + (s.meshed() ? (s.same_numbering ? "yes" : "no") : "") + "," +
             num(s.min_sj) + "," + num(s.max_edge_ratio) + "," + num(s.fit_mean_mm) + "," + num(s.fit_p99_mm) + "," +
             num(s.boundary_slide_mm) + "," + num(s.time_s, "%.3f") + "," + s.mirror + "," + s.study_status + "," +
             num(s.study_max_displacement_mm) + "," + num(s.study_von_mises_p95_mpa) + "," +
             num(s.study_balance, "%.2e") + "\n";
    }
    return t;
}

std::string md_cell(const std::string& s)
{
    std::string r;
    for (char c : s)
        r += c == '|' ? std::string("\\|") : c == '\n' ? std::string(" ") : std::string(1, c);
    return r;
}

std::string population_md(const fs::path& dir, const json& plan, const PopulationResult& r,
                          const PopulationOptions& o, double mean_min_sj, std::size_t mean_inverted)
{
    std::ostringstream m;
    m << "# hexmap population\n\n";
    m << "- directory: `" << fs::weakly_canonical(dir).string() << "`\n";
    for (const char* key : {"hexmap_version", "manifest", "template", "template_surface"})
        if (plan.contains(key) && plan[key].is_string())
            m << "- " << key << ": `" << plan[key].get<std::string>() << "`\n";
    m << "- subjects: " << r.subjects.size() << ": " << r.count(SubjectStatus::pass) << " pass, "
      << r.count(SubjectStatus::goals_missed) << " goals missed, " << r.count(SubjectStatus::failed) << " failed, "
      << r.count(SubjectStatus::missing) << " missing\n";
    std::size_t timed = 0;
    for (const SubjectSummary& s : r.subjects)
        timed += std::isfinite(s.time_s) ? 1 : 0;
    m << "- time: " << num(r.total_time_s, "%.1f") << " s in all over the " << timed
      << " subjects with timings (sum of their stages; per subject in the table)\n";
    if (r.meshed == 0)
        m << "- numbering: no subject was meshed\n";
    else if (r.same_numbering == r.meshed)
        m << "- numbering: every meshed subject has the same node and element numbering (`" << r.reference_hash
          << "`)\n";
    else
        m << "- numbering: " << r.same_numbering << " of " << r.meshed << " meshed subjects share the numbering `"
          << r.reference_hash << "`; the others differ (`same numbering` no)\n";
    m << "\nCharts: [minimum scaled Jacobian](figures/min_sj.svg) (goal " << num(o.goal_min_sj)
      << "), [surface fit](figures/fit.svg) (mean by area, goal " << num(o.goal_fit_mean_mm) << " mm).\n\n";

    m << "| subject | status | exit | nodes | elements | same numbering | min SJ | max edge ratio | fit mean (mm) | "
         "fit p99 (mm) | boundary slide (mm) | time (s) | mirror | mesh |\n";
    m << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const SubjectSummary& s : r.subjects) {
        m << "| " << md_cell(s.subject) << " | " << status_name(s.status) << " | "
          << (s.exit_code ? std::to_string(*s.exit_code) : "") << " | " << count_text(s.nodes) << " | "
          << count_text(s.elements) << " | " << (s.meshed() ? (s.same_numbering ? "yes" : "no") : "") << " | "
          << num(s.min_sj, "%.3f") << " | " << num(s.max_edge_ratio, "%.1f") << " | " << num(s.fit_mean_mm, "%.3f")
          << " | " << num(s.fit_p99_mm, "%.3f") << " | " << num(s.boundary_slide_mm, "%.3f") << " | "
          << num(s.time_s, "%.1f") << " | " << s.mirror << " | ";
        if (s.has_thumbnail) {
            // A thumbnail, linked to the full picture (HTML in Markdown, as viewers scale it).
            const std::string png = link(dir, s.outdir / "figures" / "b_mesh_scaled_jacobian.png");
            m << "<a href=\"" << png << "\"><img src=\"" << png << "\" width=\"160\"></a>";
        }
        m << " |\n";
    }
    if (std::any_of(r.subjects.begin(), r.subjects.end(), [](const SubjectSummary& s) { return !s.study_status.empty(); })) {
        m << "\n## FE study (`hexmap study`; [von Mises p95 chart](figures/study_von_mises.svg))\n\n";
        m << "| subject | study | max displacement (mm) | von Mises p95 (MPa) | reaction balance |\n";
        m << "|---|---|---|---|---|\n";
        for (const SubjectSummary& s : r.subjects)
            m << "| " << md_cell(s.subject) << " | " << (s.study_status.empty() ? "-" : s.study_status) << " | "
              << num(s.study_max_displacement_mm, "%.3f") << " | " << num(s.study_von_mises_p95_mpa, "%.2f") << " | "
              << num(s.study_balance, "%.1e") << " |\n";
    }
    bool any = false;
    for (const SubjectSummary& s : r.subjects)
        if (s.status == SubjectStatus::failed || s.status == SubjectStatus::missing ||
            (s.status == SubjectStatus::goals_missed && !s.missed.empty())) {
            if (!any)
                m << "\n## Failures and missed goals\n\n";
            any = true;
            m << "- " << s.subject << " (" << status_name(s.status) << "): ";
            if (s.status == SubjectStatus::goals_missed) {
                for (std::size_t k = 0; k < s.missed.size(); ++k)
                    m << (k ? "; " : "") << md_cell(s.missed[k]);
            } else {
                if (!s.failed_stage.empty())
                    m << "stage " << s.failed_stage << ": ";
                m << md_cell(s.reason);
                if (fs::exists(s.outdir / "run.log"))
                    m << " ([run.log](" << link(dir, s.outdir / "run.log") << "))";
            }
            m << "\n";
        }

    m << "\n## Shape model\n\n";
    if (!r.shape_model) {
        m << "No shape model: " << r.no_shape_model_reason << ".\n";
        return m.str();
    }
    const ShapeModel& sm = *r.shape_model;
    const char* align = o.alignment == ShapeAlignment::none ? "none (coordinates as meshed)"
                        : o.alignment == ShapeAlignment::rigid ? "rigid (rotation and translation removed)"
                                                               : "similarity (rotation, translation and scale removed)";
    m << "- subjects: " << r.shape_subjects.size() << " (";
    for (std::size_t k = 0; k < r.shape_subjects.size(); ++k)
        m << (k ? ", " : "") << r.shape_subjects[k];
    m << "), mirrored subjects mirrored back onto the template's side\n";
    m << "- alignment: " << align;
    if (o.alignment != ShapeAlignment::none)
        m << ", generalized Procrustes, " << sm.iterations << " iterations" << (sm.converged ? "" : " (not converged)")
          << ", the mean in the frame of " << r.shape_subjects.front();
    m << "\n- nodes: " << sm.mean.size() << "; total variance " << num(sm.total_variance, "%.4g") << " mm^2\n";
    m << "- mean mesh: minimum scaled Jacobian " << num(mean_min_sj, "%.3f") << ", " << mean_inverted
      << " inverted elements\n";
    m << "- files: `shape_model/nodes.npy` (S x N x 3 aligned coordinates, mm, rows as in "
         "`shape_model/subjects.csv`), `shape_model/nodes.csv` (the same, one row per node), "
         "`shape_model/mean.vtu` (the mean mesh; point data `mode_k`, one standard deviation of mode k in mm, for "
         "ParaView's Warp By Vector, and `mode_k_magnitude`), `shape_model/variance.csv`\n";
    if (r.mode_figure)
        m << "\n![mean and first mode](shape_model/pc1.png)\n\n"
             "Mean - 2 sd, mean, mean + 2 sd of the first mode, coloured by its displacement.\n";
    m << "\nVariance along each mode, summed over the 3N coordinates; its standard deviation as the RMS "
         "displacement of a node (the RMS of `mode_k_magnitude`).\n";
    m << "\n| mode | variance (mm^2) | sd per node, RMS (mm) | explained | cumulative |\n|---|---|---|---|---|\n";
    double cumulative = 0;
    for (std::size_t k = 0; k < sm.variances.size(); ++k) {
        cumulative += sm.explained[k];
        m << "| " << k + 1 << " | " << num(sm.variances[k], "%.4g") << " | "
          << num(std::sqrt(sm.variances[k] / static_cast<double>(sm.mean.size())), "%.4g") << " | "
          << num(100 * sm.explained[k], "%.1f") << "% | " << num(100 * cumulative, "%.1f") << "% |\n";
    }
    if (sm.variances.empty())
        m << "| - | 0 | 0 | | |\n";
    m << "\n| subject | RMS distance to the mean (mm) |\n|---|---|\n";
    for (std::size_t s = 0; s < r.shape_subjects.size(); ++s)
        m << "| " << r.shape_subjects[s] << " | " << num(sm.rms_to_mean[s], "%.4g") << " |\n";
    return m.str();
}

} // namespace

PopulationResult write_population(const fs::path& dir, const PopulationOptions& o, const ProgressCallback& progress)
{
    if (!fs::is_directory(dir))
        throw IoError(dir.string() + ": not a directory (expected a cohort run's output directory)");
    const fs::path plan_path = dir / "plan.json";
    const json plan = read_json(plan_path);
    if (!plan.is_object() || !plan.contains("subjects") || !plan["subjects"].is_array())
        throw InvalidInput(plan_path.string() + ": no \"subjects\" list");
    if (plan["subjects"].empty())
        throw InvalidInput(plan_path.string() + ": the subject list is empty");

    // Every output is checked before anything is written.
    std::vector<fs::path> outputs = {dir / "population.csv", dir / "population.md", dir / "figures" / "min_sj.svg",
                                     dir / "figures" / "fit.svg", dir / "figures" / "study_von_mises.svg"};
    for (const char* f : shape_model_files)
        outputs.push_back(dir / "shape_model" / f);
    if (!o.force)
        for (const fs::path& p : outputs)
            if (fs::exists(p))
                throw IoError(p.string() + ": already exists (use --force to overwrite)");

    PopulationResult r;
    report(progress, MessageKind::stage, "read subjects");
    std::vector<std::optional<LoadedMesh>> meshes;
    std::map<std::string, HexMesh> meshes_by_hash; // the first mesh of each numbering, template side
    std::set<std::string> ids;
    for (std::size_t i = 0; i < plan["subjects"].size(); ++i) {
        std::optional<LoadedMesh> mesh;
        SubjectSummary s = read_subject(dir, plan["subjects"][i], i, plan_path, mesh, meshes_by_hash, progress);
        if (!ids.insert(s.subject).second)
            throw InvalidInput(plan_path.string() + ": subject " + s.subject + " is listed twice");
        report(progress, MessageKind::info,
               s.subject + ": " + status_name(s.status) + (s.reason.empty() ? "" : " (" + s.reason + ")"));
        if (std::isfinite(s.time_s))
            r.total_time_s += s.time_s;
        r.subjects.push_back(std::move(s));
        meshes.push_back(std::move(mesh));
    }

    // The reference numbering: the one most meshed subjects share (the first in plan order on a tie).
    std::map<std::string, std::size_t> votes;
    for (const SubjectSummary& s : r.subjects)
        if (s.meshed())
            ++votes[s.connectivity_hash];
    std::size_t best = 0;
    for (const SubjectSummary& s : r.subjects)
        if (s.meshed() && votes[s.connectivity_hash] > best) {
            best = votes[s.connectivity_hash];
            r.reference_hash = s.connectivity_hash;
        }
    for (SubjectSummary& s : r.subjects)
        if (s.meshed()) {
            ++r.meshed;
            s.same_numbering = s.connectivity_hash == r.reference_hash;
            r.same_numbering += s.same_numbering ? 1 : 0;
        }

    // The shape model: the subjects of the reference numbering whose meshes (mirrored back) are
    // numbered alike.
    std::vector<std::vector<Vec3>> shapes;
    std::string mesh_hash;
    for (std::size_t i = 0; i < r.subjects.size(); ++i) {
        SubjectSummary& s = r.subjects[i];
        if (!s.meshed() || !s.same_numbering || !meshes[i])
            continue;
        if (mesh_hash.empty())
            mesh_hash = meshes[i]->hash;
        if (meshes[i]->hash != mesh_hash) {
            report(progress, MessageKind::warning,
                   s.subject + ": its mesh.vtu is numbered unlike " + r.shape_subjects.front() +
                       "'s although the reports' hashes agree; left out of the shape model");
            continue;
        }
        s.in_shape_model = true;
        r.shape_subjects.push_back(s.subject);
        shapes.push_back(std::move(meshes[i]->points));
    }
    meshes.clear();
    double mean_min_sj = nan;
    std::size_t mean_inverted = 0;
    std::vector<fs::path> written;
    const fs::path sm_dir = dir / "shape_model";
    if (shapes.size() < 2) {
        r.no_shape_model_reason = r.meshed == 0 ? "no subject was meshed"
                                  : "fewer than 2 meshed subjects (" + std::to_string(shapes.size()) +
                                        ") share one numbering";
    } else {
        report(progress, MessageKind::stage, "shape model");
        ShapeModelOptions so;
        so.alignment = o.alignment;
        so.modes = o.modes;
        try {
            r.shape_model = build_shape_model(shapes, so);
        } catch (const InvalidInput& e) {
            r.no_shape_model_reason = e.what();
            for (SubjectSummary& s : r.subjects)
                s.in_shape_model = false;
        }
    }
    if (r.shape_model) {
        const ShapeModel& sm = *r.shape_model;
        const std::size_t S = sm.aligned.size(), N = sm.mean.size();
        if (!sm.converged)
            report(progress, MessageKind::warning,
                   "shape model: the Procrustes alignment did not converge in " + std::to_string(sm.iterations) +
                       " iterations");
        make_directory(sm_dir);
        std::vector<double> values;
        values.reserve(S * N * 3);
        for (const auto& shape : sm.aligned)
            for (const Vec3& p : shape)
                values.insert(values.end(), {p.x(), p.y(), p.z()});
        io::write_npy(sm_dir / "nodes.npy", values, {S, N, 3});
        written.push_back(sm_dir / "nodes.npy");

        std::string subj = "index,subject,mirrored,rms_to_mean_mm\n";
        for (std::size_t k = 0, row = 0; k < r.subjects.size(); ++k)
            if (r.subjects[k].in_shape_model) {
                subj += std::to_string(row) + "," + csv_field(r.subjects[k].subject) + "," +
                        (r.subjects[k].mirror.empty() ? "no" : r.subjects[k].mirror) + "," +
                        num(sm.rms_to_mean[row], "%.6g") + "\n";
                ++row;
            }
        write_text(sm_dir / "subjects.csv", subj);
        written.push_back(sm_dir / "subjects.csv");

        io::write_atomically(sm_dir / "nodes.csv", [&](const fs::path& tmp) {
            std::ofstream out(tmp, std::ios::binary);
            out << "node";
            for (const std::string& name : r.shape_subjects)
                out << "," << csv_field(name + "_x") << "," << csv_field(name + "_y") << "," << csv_field(name + "_z");
            out << "\n";
            for (std::size_t i = 0; i < N; ++i) {
                out << i;
                for (std::size_t s = 0; s < S; ++s)
                    for (int c = 0; c < 3; ++c)
                        out << "," << num(sm.aligned[s][i][c], "%.10g");
                out << "\n";
            }
            out.close();
            if (!out)
                throw IoError((sm_dir / "nodes.csv").string() + ": cannot write");
        });
        written.push_back(sm_dir / "nodes.csv");

        std::string var = "mode,variance_mm2,explained,cumulative\n";
        double cumulative = 0;
        for (std::size_t k = 0; k < sm.variances.size(); ++k) {
            cumulative += sm.explained[k];
            var += std::to_string(k + 1) + "," + num(sm.variances[k], "%.10g") + "," + num(sm.explained[k], "%.10g") +
                   "," + num(cumulative, "%.10g") + "\n";
        }
        write_text(sm_dir / "variance.csv", var);
        written.push_back(sm_dir / "variance.csv");

        // The mean mesh, numbered as the subjects on the template's side.
        const HexMesh& numbering = meshes_by_hash.at(mesh_hash);
        HexMesh mean{sm.mean, numbering.elements, numbering.block_of};
        io::MeshWriteOptions wo;
        for (std::size_t k = 0; k < sm.modes.size(); ++k) {
            const double sd = std::sqrt(sm.variances[k]);
            io::CellArray vec{"mode_" + std::to_string(k + 1), 3, {}}, mag{"mode_" + std::to_string(k + 1) + "_magnitude", 1, {}};
            vec.values.resize(3 * N);
            mag.values.resize(N);
            for (std::size_t i = 0; i < N; ++i) {
                const Vec3 d = sd * sm.modes[k].segment<3>(static_cast<Eigen::Index>(3 * i));
                for (int c = 0; c < 3; ++c)
                    vec.values[3 * i + static_cast<std::size_t>(c)] = d[c];
                mag.values[i] = d.norm();
            }
            wo.point_data.push_back(std::move(vec));
            wo.point_data.push_back(std::move(mag));
        }
        io::write_hex_mesh(sm_dir / "mean.vtu", mean, wo);
        written.push_back(sm_dir / "mean.vtu");
        mean_min_sj = std::numeric_limits<double>::infinity();
        for (const Hex& h : mean.elements) {
            const double sj = hex_scaled_jacobian(hex::corners_of(mean.points, h));
            mean_min_sj = std::min(mean_min_sj, sj);
            mean_inverted += sj <= tolerance::inverted_scaled_jacobian ? 1 : 0;
        }
        if (mean_inverted > 0)
            report(progress, MessageKind::warning,
                   "shape model: the mean mesh has " + std::to_string(mean_inverted) + " inverted elements");
        if (o.mode_figure && !sm.modes.empty()) {
            report(progress, MessageKind::stage, "shape model figure");
            r.mode_figure = o.mode_figure(sm_dir / "mean.vtu", sm_dir / "pc1.png");
            if (r.mode_figure)
                written.push_back(sm_dir / "pc1.png");
        }
    }
    // With --force, shape-model files of an earlier call that this one did not write would
    // describe other subjects: removed.
    for (const char* f : shape_model_files) {
        const fs::path p = sm_dir / f;
        std::error_code ec;
        if (std::find(written.begin(), written.end(), p) == written.end() && fs::exists(p) && !fs::remove(p, ec))
            throw IoError(p.string() + ": cannot remove this earlier output: " + ec.message());
    }

    report(progress, MessageKind::stage, "write");
    make_directory(dir / "figures");
    std::vector<render::Bar> sj_bars, fit_bars;
    for (const SubjectSummary& s : r.subjects) {
        sj_bars.push_back({s.subject, s.min_sj, status_colour(s.status)});
        fit_bars.push_back({s.subject, s.fit_mean_mm, status_colour(s.status)});
    }
    std::vector<render::LegendEntry> legend;
    for (SubjectStatus st : {SubjectStatus::pass, SubjectStatus::goals_missed, SubjectStatus::failed,
                             SubjectStatus::missing})
        legend.push_back({status_colour(st), status_name(st)});
    render::BarChartOptions sj_chart;
    sj_chart.title = "Minimum scaled Jacobian after improvement";
    sj_chart.y_label = "minimum scaled Jacobian";
    sj_chart.lines = {{o.goal_min_sj, "goal " + num(o.goal_min_sj), "#d62728"}};
    sj_chart.legend = legend;
    render::write_bar_chart_svg(dir / "figures" / "min_sj.svg", sj_bars, sj_chart);
    render::BarChartOptions fit_chart;
    fit_chart.title = "Surface to mesh, mean by area";
    fit_chart.y_label = "mean distance (mm)";
    fit_chart.lines = {{o.goal_fit_mean_mm, "goal " + num(o.goal_fit_mean_mm) + " mm", "#d62728"}};
    fit_chart.legend = legend;
    render::write_bar_chart_svg(dir / "figures" / "fit.svg", fit_bars, fit_chart);
    written.push_back(dir / "figures" / "min_sj.svg");
    written.push_back(dir / "figures" / "fit.svg");
    if (std::any_of(r.subjects.begin(), r.subjects.end(), [](const SubjectSummary& s) { return !s.study_status.empty(); })) {
        std::vector<render::Bar> vm_bars;
        for (const SubjectSummary& s : r.subjects)
            vm_bars.push_back({s.subject, s.study_status == "converged" ? s.study_von_mises_p95_mpa : std::nan(""),
                               s.study_status == "converged" ? "#2a9d8f" : "#e76f51"});
        render::BarChartOptions vm_chart;
        vm_chart.title = "FE study: 95th percentile of the von Mises stress over the nodes";
        vm_chart.y_label = "von Mises p95 (MPa)";
        vm_chart.legend = {{"#2a9d8f", "converged"}, {"#e76f51", "not converged"}};
        render::write_bar_chart_svg(dir / "figures" / "study_von_mises.svg", vm_bars, vm_chart);
        written.push_back(dir / "figures" / "study_von_mises.svg");
    }

    write_text(dir / "population.csv", population_csv(r));
    written.push_back(dir / "population.csv");
    write_text(dir / "population.md", population_md(dir, plan, r, o, mean_min_sj, mean_inverted));
    written.push_back(dir / "population.md");
    r.written = std::move(written);
    return r;
}

} // namespace hexmap
