#include "hexmap/workflow/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>

#include "hexmap/algorithms/meshing/block_topology.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/quality/surface_check.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/io.h"

namespace hexmap::workflow {

namespace {

// FNV-1a, 64 bit: enough to tell whether a file changed.
struct Fnv1a {
    unsigned long long h = 1469598103934665603ull;
    void add(const unsigned char* p, std::size_t n)
    {
        for (std::size_t i = 0; i < n; ++i)
            h = (h ^ p[i]) * 1099511628211ull;
    }
    [[nodiscard]] std::string str() const
    {
        char out[32];
        std::snprintf(out, sizeof out, "fnv1a64:%016llx", h);
        return out;
    }
};

} // namespace

TriangleSurface load_surface(const fs::path& p, const ProgressCallback& progress, json* rep, bool refuse_metres)
{
    TriangleSurface s = io::read_surface(p);
    const auto check = prepare_surface(s, p.string());
    for (const auto& w : check.warnings)
        report(progress, MessageKind::warning, w);
    // Bones are millimetres to decimetres across; far outside that, the units are likely wrong.
    if (refuse_metres && check.diagonal < 2.0)
        throw InvalidInput(p.string() + ": the surface is " + format_mm(check.diagonal) +
                           " across: it looks like metres, and hexmap reads lengths in mm; scale it by 1000 "
                           "(or give --allow-small if the bone really is this small)");
    if (check.diagonal < 2.0 || check.diagonal > 3000.0)
        report(progress, MessageKind::warning,
               p.string() + ": the surface is " + format_mm(check.diagonal) +
                   " across; hexmap reads lengths in mm (is this surface in " +
                   (check.diagonal < 2.0 ? "metres" : "micrometres") + "?)");
    if (rep)
        *rep = {{"file", p.string()},
                {"points", s.points.size()},
                {"triangles", s.triangles.size()},
                {"degenerate_removed", check.degenerate_removed},
                {"boundary_edges", check.boundary_edges},
                {"non_manifold_edges", check.non_manifold_edges},
                {"components", check.components},
                {"genus", check.genus},
                {"triangles_flipped", check.triangles_flipped},
                {"volume_mm3", check.signed_volume},
                {"diagonal_mm", check.diagonal}};
    return s;
}

BlockStructure load_blocks(const fs::path& p, bool reorder, double element_size, const ProgressCallback& progress,
                           json* rep)
{
    BlockStructure b = io::read_blocks(p);
    BlockCheckOptions o;
    o.reorder_inside_out = reorder;
    const auto check = check_blocks(b, p.string(), o);
    for (const auto& w : check.warnings)
        report(progress, MessageKind::warning, w);
    bool seeds_computed = false;
    if (b.seeds.empty()) {
        const double size = element_size > 0 ? element_size : bounding_box(b.points).diagonal() / 40.0;
        b.seeds = seeds_from_element_size(b, size);
        seeds_computed = true;
        report(progress, MessageKind::info,
               p.string() + ": no Mesh_Seed; seeds computed for element size " + std::to_string(size) + " mm");
    }
    if (rep)
        *rep = {{"file", p.string()},
                {"blocks", b.blocks.size()},
                {"points", b.points.size()},
                {"inverted_blocks", check.inverted_blocks},
                {"reordered_blocks", check.reordered_blocks},
                {"min_scaled_jacobian", check.min_scaled_jacobian},
                {"seeds_computed", seeds_computed}};
    return b;
}

std::string file_checksum(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    if (!in)
        throw IoError(p.string() + ": cannot read");
    Fnv1a h;
    char buf[65536];
    while (in) {
        in.read(buf, sizeof buf);
        h.add(reinterpret_cast<const unsigned char*>(buf), static_cast<std::size_t>(in.gcount()));
    }
    return h.str();
}

void write_json(const fs::path& p, const json& j)
{
    io::write_atomically(p, [&](const fs::path& tmp) {
        std::ofstream out(tmp);
        out << j.dump(2) << '\n';
        if (!out)
            throw IoError(p.string() + ": cannot write");
    });
}

json read_json(const fs::path& p)
{
    std::ifstream in(p);
    if (!in)
        throw IoError(p.string() + ": cannot read");
    try {
        json j;
        in >> j;
        return j;
    } catch (const std::exception& e) {
        throw IoError(p.string() + ": not JSON: " + e.what());
    }
}

std::string run_failure_line(const fs::path& log)
{
    std::ifstream in(log);
    std::string line, found;
    while (std::getline(in, line))
        for (const char* start : {"hexmap: run failed", "hexmap: error", "hexmap: internal error"})
            if (line.rfind(start, 0) == 0)
                found = line.substr(std::string("hexmap: ").size());
    return found;
}

std::string format_mm(double v)
{
    char b[32];
    std::snprintf(b, sizeof b, std::abs(v) >= 1.0 || v == 0.0 ? "%.1f mm" : "%.3g mm", v);
    return b;
}

json quality_json(const QualitySummary& q)
{
    auto count = [](const ElementCount& c) { return json{{"count", c.count}, {"fraction", c.fraction}}; };
    json worst = json::array();
    for (const WorstElement& w : q.worst)
        worst.push_back({{"element", w.element},
                         {"inp_element", w.element + 1},
                         {"block", w.block},
                         {"scaled_jacobian", w.scaled_jacobian},
                         {"centroid_mm", {w.centroid.x(), w.centroid.y(), w.centroid.z()}}});
    return {{"elements", q.elements},
            {"scaled_jacobian",
             {{"min", q.min_scaled_jacobian},
              {"mean", q.mean_scaled_jacobian},
              {"max", q.max_scaled_jacobian},
              {"p1", q.p1_scaled_jacobian},
              {"p5", q.p5_scaled_jacobian},
              {"p50", q.p50_scaled_jacobian},
              {"histogram", q.sj_histogram}}},
            {"sj_le_0", count(q.sj_nonpositive)},
            {"sj_lt_0.2", count(q.sj_below_0_2)},
            {"sj_lt_0.5", count(q.sj_below_0_5)},
            {"angle_out_of_bounds", count(q.angle_out_of_bounds)},
            {"distorted", count(q.distorted)},
            {"collapsed", count(q.collapsed)},
            {"volume_mm3", {{"total", q.total_volume}, {"min", q.min_volume}, {"max", q.max_volume}}},
            {"min_jacobian_mm3", q.min_jacobian},
            {"max_edge_ratio", q.max_edge_ratio},
            {"max_skew", q.max_skew},
            {"min_edge_mm", q.min_edge_mm},
            {"min_edge_element", q.min_edge_element},
            {"median_edge_mm", q.median_edge_mm},
            {"near_collapsed_edge_fraction", q.near_collapsed_edge_fraction},
            {"near_collapsed_elements", count(q.near_collapsed_elements)},
            {"worst", worst}};
}

json distance_json(const DistanceStats& s)
{
    return {{"mean_mm", s.mean}, {"p95_mm", s.p95}, {"max_mm", s.max}, {"samples", s.samples}};
}

json fidelity_json(const SurfaceFidelity& f)
{
    const auto d = distance_json;
    json w = json::array();
    for (const SurfaceMiss& m : f.worst_misses)
        w.push_back({{"distance_mm", m.distance}, {"point_mm", {m.point.x(), m.point.y(), m.point.z()}}});
    json o = json::array();
    for (const SurfaceMiss& m : f.outside_places)
        o.push_back({{"depth_mm", m.distance}, {"point_mm", {m.point.x(), m.point.y(), m.point.z()}}});
    return {{"mesh_to_surface", d(f.mesh_to_surface)},
            {"surface_to_mesh", d(f.surface_to_mesh)},
            {"surface_to_mesh_by_area",
             {{"mean_mm", f.surface_to_mesh_by_area.mean}, {"p99_mm", f.surface_to_mesh_by_area.p99}}},
            {"mesh_volume_mm3", f.mesh_volume},
            {"surface_volume_mm3", f.surface_volume},
            {"volume_ratio", f.volume_ratio},
            {"worst_misses", w},
            {"elements_outside", f.elements_outside},
            {"outside_places", o}};
}

std::string topology_hint(int template_genus, int target_genus, const SurfaceFidelity* fidelity,
                          std::size_t elements)
{
    if (template_genus < 0 || target_genus < 0 || template_genus == target_genus) {
        // The same number of handles may still be other handles (one foramen closed, a tunnel
        // elsewhere), or a bar across a notch: then many elements lie in air.
        if (!fidelity || fidelity->outside_places.empty() ||
            static_cast<double>(fidelity->elements_outside) < 0.001 * static_cast<double>(elements))
            return {};
        const Vec3& p = fidelity->outside_places.front().point;
        char text[400];
        std::snprintf(text, sizeof text,
                      "%d element(s) lie outside the bone, the deepest %.2f mm at (%.1f, %.1f, %.1f) mm: the "
                      "template has bone where this one has a gap, a notch or a tunnel, and its blocks bridge it",
                      fidelity->elements_outside, fidelity->outside_places.front().distance, p.x(), p.y(), p.z());
        return text;
    }
    std::string h = "the target's surface has genus " + std::to_string(target_genus) + " and the template's " +
                    std::to_string(template_genus) +
                    " (handles: tunnels through the bone such as a vertebral or transverse foramen, or a gap a "
                    "segmentation opened or closed); where one has a tunnel the other lacks, the blocks bridge air "
                    "or leave bone out and the elements there are squeezed";
    if (fidelity && fidelity->elements_outside > 0 && !fidelity->outside_places.empty()) {
        const Vec3& p = fidelity->outside_places.front().point;
        char text[200];
        std::snprintf(text, sizeof text, "; %d element(s) lie outside the bone, the deepest at (%.1f, %.1f, %.1f) mm",
                      fidelity->elements_outside, p.x(), p.y(), p.z());
        h += text;
    }
    return h + "; a template made from a bone of genus " + std::to_string(target_genus) + " fits it";
}

std::string quality_table(const std::vector<std::string>& names, const std::vector<QualitySummary>& q,
                          const std::vector<const SurfaceFidelity*>& f)
{
    std::ostringstream o;
    int width = 22; // columns widen to the longest name
    for (const std::string& n : names)
        width = std::max(width, static_cast<int>(n.size()));
    char buf[256];
    auto row = [&](const char* label, const std::function<std::string(size_t)>& cell) {
        std::snprintf(buf, sizeof buf, "%-34s", label);
        o << buf;
        for (size_t i = 0; i < q.size(); ++i) {
            const std::string c = cell(i);
            o << ' ' << std::string(static_cast<size_t>(std::max(0, width - static_cast<int>(c.size()))), ' ') << c;
        }
        o << '\n';
    };
    auto num = [](double v, const char* fmt = "%.4f") {
        char b[64];
        std::snprintf(b, sizeof b, fmt, v);
        return std::string(b);
    };
    auto cnt = [](const ElementCount& c) {
        char b[64];
        std::snprintf(b, sizeof b, "%zu (%.2f%%)", c.count, 100.0 * c.fraction);
        return std::string(b);
    };
    row("", [&](size_t i) { return names[i]; });
    row("elements", [&](size_t i) { return std::to_string(q[i].elements); });
    row("scaled Jacobian min", [&](size_t i) { return num(q[i].min_scaled_jacobian); });
    row("scaled Jacobian mean", [&](size_t i) { return num(q[i].mean_scaled_jacobian); });
    row("scaled Jacobian 1st percentile", [&](size_t i) { return num(q[i].p1_scaled_jacobian); });
    row("scaled Jacobian max", [&](size_t i) { return num(q[i].max_scaled_jacobian); });
    row("SJ <= 0 (inverted)", [&](size_t i) { return cnt(q[i].sj_nonpositive); });
    row("SJ < 0.2", [&](size_t i) { return cnt(q[i].sj_below_0_2); });
    row("SJ < 0.5", [&](size_t i) { return cnt(q[i].sj_below_0_5); });
    row("angle out of 45-135 deg", [&](size_t i) { return cnt(q[i].angle_out_of_bounds); });
    row("distorted (IA-FEMesh rule)", [&](size_t i) { return cnt(q[i].distorted); });
    row("volume (mm^3)", [&](size_t i) { return num(q[i].total_volume, "%.2f"); });
    row("min Jacobian (mm^3)", [&](size_t i) { return num(q[i].min_jacobian, "%.4g"); });
    row("max edge ratio", [&](size_t i) { return num(q[i].max_edge_ratio, "%.3g"); });
    row("shortest edge (mm)", [&](size_t i) { return num(q[i].min_edge_mm, "%.4g"); });
    row("  in element", [&](size_t i) { return std::to_string(q[i].min_edge_element); });
    row("median edge (mm)", [&](size_t i) { return num(q[i].median_edge_mm, "%.4g"); });
    {
        // Labelled with the fraction used, which is the same for every column.
        char label[64];
        std::snprintf(label, sizeof label, "near-collapsed (edge < %g%% median)",
                      q.empty() ? 0.0 : 100.0 * q[0].near_collapsed_edge_fraction);
        row(label, [&](size_t i) { return cnt(q[i].near_collapsed_elements); });
    }
    bool any_f = false;
    for (const auto* x : f)
        any_f = any_f || x;
    if (any_f) {
        auto fd = [&](size_t i, const std::function<double(const SurfaceFidelity&)>& g, const char* fmt) {
            return f[i] ? num(g(*f[i]), fmt) : std::string("-");
        };
        row("boundary nodes to surface max (mm)", [&](size_t i) { return fd(i, [](auto& s) { return s.mesh_to_surface.max; }, "%.2e"); });
        row("surface to mesh mean (mm)", [&](size_t i) { return fd(i, [](auto& s) { return s.surface_to_mesh.mean; }, "%.4f"); });
        row("surface to mesh 95% (mm)", [&](size_t i) { return fd(i, [](auto& s) { return s.surface_to_mesh.p95; }, "%.4f"); });
        row("surface to mesh max (mm)", [&](size_t i) { return fd(i, [](auto& s) { return s.surface_to_mesh.max; }, "%.4f"); });
        row("surface to mesh by area mean (mm)", [&](size_t i) { return fd(i, [](auto& s) { return s.surface_to_mesh_by_area.mean; }, "%.4f"); });
        row("surface to mesh by area 99% (mm)", [&](size_t i) { return fd(i, [](auto& s) { return s.surface_to_mesh_by_area.p99; }, "%.4f"); });
        row("volume ratio mesh / surface", [&](size_t i) { return fd(i, [](auto& s) { return s.volume_ratio; }, "%.4f"); });
        row("elements outside the bone", [&](size_t i) { return fd(i, [](auto& s) { return double(s.elements_outside); }, "%.0f"); });
    }
    return o.str();
}

} // namespace hexmap::workflow
