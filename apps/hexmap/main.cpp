// hexmap command-line tool: a thin layer over the library. Parses options, reads files,
// calls the library, prints progress on stderr and writes outputs.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "hexmap/algorithms/block_templates.h"
#include "hexmap/algorithms/block_topology.h"
#include "hexmap/algorithms/mapping.h"
#include "hexmap/algorithms/seeding.h"
#include "hexmap/algorithms/surface_check.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"
#include "hexmap/io/io.h"
#include "hexmap/version.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

/// Exit codes, one per kind of failure.
enum Exit : int {
    ok = 0,
    internal_error = 1,
    usage_error = 2,
    io_error = 3,        ///< a file missing, unreadable, malformed or not writable
    invalid_input = 4,   ///< readable but unusable data
    registration_failed = 5,
    goal_missed = 6,     ///< the result does not meet its validity goals
};

struct Console {
    bool quiet = false;
    void operator()(hexmap::MessageKind kind, const std::string& text) const
    {
        if (kind == hexmap::MessageKind::warning) {
            std::cerr << "hexmap: warning: " << text << '\n';
            return;
        }
        if (quiet)
            return;
        if (kind == hexmap::MessageKind::stage)
            std::cerr << "hexmap: [" << text << "]\n";
        else
            std::cerr << "hexmap:   " << text << '\n';
    }
};

void refuse_overwrite(const fs::path& p, bool force)
{
    if (!force && fs::exists(p))
        throw hexmap::IoError(p.string() + ": already exists (use --force to overwrite)");
}

void write_json(const fs::path& p, const json& j)
{
    hexmap::io::write_atomically(p, [&](const fs::path& tmp) {
        std::ofstream out(tmp);
        out << j.dump(2) << '\n';
        if (!out)
            throw hexmap::IoError(p.string() + ": cannot write");
    });
}

hexmap::TriangleSurface load_surface(const fs::path& p, const Console& con, json* report)
{
    hexmap::TriangleSurface s = hexmap::io::read_surface(p);
    const auto check = hexmap::prepare_surface(s, p.string());
    for (const auto& w : check.warnings)
        con(hexmap::MessageKind::warning, w);
    if (report)
        *report = {{"file", p.string()},
                   {"points", s.points.size()},
                   {"triangles", s.triangles.size()},
                   {"degenerate_removed", check.degenerate_removed},
                   {"boundary_edges", check.boundary_edges},
                   {"non_manifold_edges", check.non_manifold_edges},
                   {"components", check.components},
                   {"triangles_flipped", check.triangles_flipped},
                   {"volume_mm3", check.signed_volume},
                   {"diagonal_mm", check.diagonal}};
    return s;
}

hexmap::BlockStructure load_blocks(const fs::path& p, bool reorder, double element_size, const Console& con,
                                   json* report)
{
    hexmap::BlockStructure b = hexmap::io::read_blocks(p);
    hexmap::BlockCheckOptions o;
    o.reorder_inside_out = reorder;
    const auto check = hexmap::check_blocks(b, p.string(), o);
    for (const auto& w : check.warnings)
        con(hexmap::MessageKind::warning, w);
    bool seeds_computed = false;
    if (b.seeds.empty()) {
        const double size = element_size > 0 ? element_size : hexmap::bounding_box(b.points).diagonal() / 40.0;
        b.seeds = hexmap::seeds_from_element_size(b, size);
        seeds_computed = true;
        con(hexmap::MessageKind::info, p.string() + ": no Mesh_Seed; seeds computed for element size " +
                                           std::to_string(size) + " mm");
    }
    if (report)
        *report = {{"file", p.string()},
                   {"blocks", b.blocks.size()},
                   {"points", b.points.size()},
                   {"inverted_blocks", check.inverted_blocks},
                   {"reordered_blocks", check.reordered_blocks},
                   {"min_scaled_jacobian", check.min_scaled_jacobian},
                   {"seeds_computed", seeds_computed}};
    return b;
}

json transform_json(const hexmap::AffineTransform& t)
{
    json m = json::array();
    for (int i = 0; i < 3; ++i)
        m.push_back({t.linear(i, 0), t.linear(i, 1), t.linear(i, 2), t.translation[i]});
    m.push_back({0, 0, 0, 1});
    return m;
}

// ------------------------------------------------------------------ map

struct MapArgs {
    fs::path blocks, target, template_surface, output, report;
    std::string mode = "similarity";
    int steps = 5;
    bool no_enclose = false, reorder = false, force = false;
    double element_size = 0;
};

int run_map(const MapArgs& a, const Console& con)
{
    refuse_overwrite(a.output, a.force);
    if (!a.report.empty())
        refuse_overwrite(a.report, a.force);
    json report;
    report["hexmap_version"] = hexmap::version;
    report["units"] = "mm";
    con(hexmap::MessageKind::stage, "read");
    hexmap::BlockStructure blocks = load_blocks(a.blocks, a.reorder, a.element_size, con, &report["template"]);
    hexmap::TriangleSurface target = load_surface(a.target, con, &report["target"]);
    hexmap::TriangleSurface tsurf;
    if (!a.template_surface.empty())
        tsurf = load_surface(a.template_surface, con, &report["template_surface"]);

    hexmap::MapOptions o;
    o.registration.mode = a.mode == "rigid"    ? hexmap::RegistrationMode::rigid
                          : a.mode == "affine" ? hexmap::RegistrationMode::affine
                                               : hexmap::RegistrationMode::similarity;
    o.displacement.steps = a.steps;
    o.enclose = !a.no_enclose;
    const hexmap::MapResult r = hexmap::map_blocks(blocks, target, a.template_surface.empty() ? nullptr : &tsurf, o,
                                                   std::cref(con));

    const auto& reg = r.registration;
    report["registration"] = {{"mode", a.mode},
                              {"surface_to_surface", r.surface_to_surface},
                              {"transform", transform_json(reg.transform)},
                              {"rms_forward_mm", reg.rms_forward},
                              {"rms_backward_mm", reg.rms_backward},
                              {"iterations", reg.iterations},
                              {"converged", reg.converged},
                              {"hypothesis", reg.hypothesis},
                              {"hypotheses_tried", reg.hypotheses_tried},
                              {"scale", reg.scale},
                              {"singular_values", {reg.singular_values[0], reg.singular_values[1], reg.singular_values[2]}}};
    report["enclose"] = {{"enabled", o.enclose},
                         {"target_inside_before", r.enclose.inside_before},
                         {"target_inside_after", r.enclose.inside_after},
                         {"iterations", r.enclose.iterations},
                         {"max_push_mm", r.enclose.max_push}};
    report["displacement"] = {{"steps", a.steps},
                              {"exterior_vertices", r.exterior_vertices},
                              {"along_normal", r.displacement.along_normal},
                              {"closest_point", r.displacement.closest_point}};
    report["blocks"] = {{"min_scaled_jacobian_after_spline", r.min_scaled_jacobian_after_spline},
                        {"inverted_after_spline", r.inverted_after_spline},
                        {"repair_moves", r.repair.moves},
                        {"min_scaled_jacobian", r.min_scaled_jacobian},
                        {"inverted_blocks", r.inverted_blocks},
                        {"max_exterior_distance_mm", r.max_exterior_distance},
                        {"mean_exterior_distance_mm", r.mean_exterior_distance},
                        {"target_diagonal_mm", r.target_diagonal}};
    double total = 0;
    for (const auto& t : r.timings) {
        report["timings_s"][t.stage] = t.seconds;
        total += t.seconds;
    }
    report["timings_s"]["total"] = total;

    con(hexmap::MessageKind::stage, "write");
    hexmap::io::write_blocks(a.output, r.blocks);
    if (!a.report.empty())
        write_json(a.report, report);

    if (!con.quiet) {
        std::printf("registration  %s, %s, rms %.3f / %.3f mm (source->target / target->source), scale %.3f, %s\n",
                    a.mode.c_str(), r.surface_to_surface ? "surface to surface" : "block boundary to surface",
                    reg.rms_forward, reg.rms_backward, reg.scale, reg.converged ? "converged" : "NOT converged");
        std::printf("enclose       target inside blocks %.1f%% -> %.1f%%\n", 100 * r.enclose.inside_before,
                    100 * r.enclose.inside_after);
        std::printf("exterior      %d vertices, distance to target max %.2e mm, mean %.2e mm\n", r.exterior_vertices,
                    r.max_exterior_distance, r.mean_exterior_distance);
        std::printf("blocks        %zu, min scaled Jacobian %.3f after spline -> %.3f final, %zu inverted\n",
                    r.blocks.blocks.size(), r.min_scaled_jacobian_after_spline, r.min_scaled_jacobian,
                    r.inverted_blocks.size());
        std::printf("time          %.3f s\n", total);
        std::printf("wrote         %s%s%s\n", a.output.string().c_str(), a.report.empty() ? "" : ", ",
                    a.report.string().c_str());
    }
    if (!reg.converged)
        con(hexmap::MessageKind::warning, "registration did not converge within its iteration limit");
    if (!r.inverted_blocks.empty()) {
        std::cerr << "hexmap: error: " << r.inverted_blocks.size()
                  << " block(s) are inverted after mapping (see the report)\n";
        return goal_missed;
    }
    return ok;
}

// ------------------------------------------------------------------ blocks

struct BlocksArgs {
    fs::path surface, output;
    std::string kind = "ogrid";
    int slabs = 8;
    double element_size = 0;
    bool force = false;
};

int run_blocks(const BlocksArgs& a, const Console& con)
{
    refuse_overwrite(a.output, a.force);
    con(hexmap::MessageKind::stage, "read");
    const hexmap::TriangleSurface s = load_surface(a.surface, con, nullptr);
    con(hexmap::MessageKind::stage, "blocks");
    hexmap::BlockStructure raw;
    if (a.kind == "box") {
        raw = hexmap::make_box_block(s, a.element_size);
    } else {
        hexmap::OgridOptions o;
        o.slabs = a.slabs;
        o.element_size = a.element_size;
        raw = hexmap::make_ogrid_blocks(s, o);
    }
    // Fit the raw structure to its own bone: it is then a template like a hand-made one.
    hexmap::MapOptions mo;
    mo.register_first = false;
    const hexmap::MapResult r = hexmap::map_blocks(raw, s, nullptr, mo, std::cref(con));
    con(hexmap::MessageKind::stage, "write");
    hexmap::io::write_blocks(a.output, r.blocks);
    if (!con.quiet)
        std::printf("template      %zu blocks (%s), %lld elements from its seeds, min scaled Jacobian %.3f, %zu inverted\n"
                    "wrote         %s\n",
                    r.blocks.blocks.size(), a.kind.c_str(), hexmap::element_count(r.blocks.seeds), r.min_scaled_jacobian,
                    r.inverted_blocks.size(), a.output.string().c_str());
    return r.inverted_blocks.empty() ? ok : goal_missed;
}

} // namespace

int main(int argc, char** argv)
{
    CLI::App app{"hexmap: all-hexahedral bone meshes by registered building blocks (units: mm)"};
    app.set_version_flag("--version", std::string(hexmap::version));
    app.require_subcommand(1);
    Console con;
    app.add_flag("-q,--quiet", con.quiet, "print only warnings and errors");

    MapArgs ma;
    CLI::App* map = app.add_subcommand("map", "map a template building-block structure onto a target bone surface");
    map->add_option("--blocks", ma.blocks, "template building blocks (.vtk legacy or .vtu, hexahedra)")
        ->required()->check(CLI::ExistingFile);
    map->add_option("--target", ma.target, "target bone surface (.stl .obj .ply .vtk .vtp), mm")
        ->required()->check(CLI::ExistingFile);
    map->add_option("--template-surface", ma.template_surface,
                    "the bone surface the template was built on (registration then goes surface to surface)")
        ->check(CLI::ExistingFile);
    map->add_option("--mode", ma.mode, "registration transform")
        ->check(CLI::IsMember({"rigid", "similarity", "affine"}))->capture_default_str();
    map->add_option("--steps", ma.steps, "displacement-mapping steps N")->check(CLI::Range(1, 1000))->capture_default_str();
    map->add_option("--element-size", ma.element_size,
                    "element size in mm used for seeds when the template has no Mesh_Seed (default: diagonal/40)");
    map->add_flag("--no-enclose", ma.no_enclose, "skip the enclose step");
    map->add_flag("--reorder-blocks", ma.reorder, "turn wholly inside-out template blocks into VTK order");
    map->add_option("-o,--output", ma.output, "mapped blocks (.vtk legacy 4.2 or .vtu), Mesh_Seed kept")->required();
    map->add_option("--report", ma.report, "JSON report of every figure");
    map->add_flag("-f,--force", ma.force, "overwrite existing output files");

    BlocksArgs ba;
    CLI::App* blk = app.add_subcommand("blocks", "make a building-block template for a bone that has none");
    blk->add_option("surface", ba.surface, "bone surface (.stl .obj .ply .vtk .vtp), mm")->required()->check(CLI::ExistingFile);
    blk->add_option("--kind", ba.kind, "box: one block; ogrid: slabs along the long axis, each a centre block and four around")
        ->check(CLI::IsMember({"box", "ogrid"}))->capture_default_str();
    blk->add_option("--slabs", ba.slabs, "ogrid: slabs along the principal axis")->check(CLI::Range(1, 1000))->capture_default_str();
    blk->add_option("--element-size", ba.element_size, "element size in mm for the seeds (default: diagonal/60, box diagonal/30)");
    blk->add_option("-o,--output", ba.output, "template (.vtk legacy 4.2 or .vtu)")->required();
    blk->add_flag("-f,--force", ba.force, "overwrite an existing output file");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? ok : usage_error;
    }
    try {
        if (*map)
            return run_map(ma, con);
        if (*blk)
            return run_blocks(ba, con);
    } catch (const hexmap::IoError& e) {
        std::cerr << "hexmap: error: " << e.what() << '\n';
        return io_error;
    } catch (const hexmap::InvalidInput& e) {
        std::cerr << "hexmap: error: " << e.what() << '\n';
        return invalid_input;
    } catch (const std::exception& e) {
        std::cerr << "hexmap: internal error: " << e.what() << '\n';
        return internal_error;
    }
    return usage_error;
}
