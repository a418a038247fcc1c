// hexmap map: a template building-block structure onto a target bone surface.
#include <cstdio>
#include <iostream>

#include "cli.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/io/io.h"
#include "hexmap/version.h"

namespace hexmap::cli {

namespace {

struct MapArgs {
    fs::path blocks, target, template_surface, output, report;
    std::string mode = "affine";
    int steps = 5;
    bool no_enclose = false, no_morph = false, reorder = false, force = false;
    double element_size = 0;
};

json transform_json(const AffineTransform& t)
{
    json m = json::array();
    for (int i = 0; i < 3; ++i)
        m.push_back({t.linear(i, 0), t.linear(i, 1), t.linear(i, 2), t.translation[i]});
    m.push_back({0, 0, 0, 1});
    return m;
}

int run_map(const MapArgs& a, const Console& con)
{
    check_blocks_output(a.output);
    check_outputs({a.output, a.report}, a.force);
    json report;
    report["hexmap_version"] = hexmap::version;
    report["units"] = "mm";
    con(MessageKind::stage, "read");
    BlockStructure blocks = load_blocks(a.blocks, a.reorder, a.element_size, con, &report["template"]);
    TriangleSurface target = load_surface(a.target, con, &report["target"]);
    TriangleSurface tsurf;
    if (!a.template_surface.empty())
        tsurf = load_surface(a.template_surface, con, &report["template_surface"]);

    MapOptions o;
    o.registration.mode = registration_mode(a.mode);
    o.displacement.steps = a.steps;
    o.enclose = !a.no_enclose;
    o.morph = !a.no_morph;
    const MapResult r =
        map_blocks(blocks, target, a.template_surface.empty() ? nullptr : &tsurf, o, con.callback());

    const auto& reg = r.registration;
    check_registration(reg, r.target_diagonal, con);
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
    report["morph"] = {{"enabled", r.morphed},
                       {"rms_before_mm", r.morph.rms_before},
                       {"rms_after_mm", r.morph.rms_after},
                       {"iterations", r.morph.iterations},
                       {"steps_halved", r.morph.steps_halved},
                       {"min_block_sj", r.morph.min_block_quality}};
    report["enclose"] = {{"enabled", r.enclosed},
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

    if (!a.report.empty()) // written even when a goal is missed: it says where
        write_json(a.report, report);
    if (!reg.converged)
        con(MessageKind::warning, "registration did not converge within its iteration limit");
    if (!r.inverted_blocks.empty())
        throw CommandError(goal_missed, std::to_string(r.inverted_blocks.size()) +
                                            " block(s) are inverted after mapping " + see_report(a.report));
    con(MessageKind::stage, "write");
    io::write_blocks(a.output, r.blocks);

    if (!con.quiet) {
        std::printf("registration  %s, %s, rms %.3f / %.3f mm (source->target / target->source), scale %.3f, %s\n",
                    a.mode.c_str(), r.surface_to_surface ? "surface to surface" : "block boundary to surface",
                    reg.rms_forward, reg.rms_backward, reg.scale, reg.converged ? "converged" : "NOT converged");
        if (r.morphed)
            std::printf("morph         two-way rms %.3f -> %.3f mm, worst block %.3f\n", r.morph.rms_before,
                        r.morph.rms_after, r.morph.min_block_quality);
        if (r.enclosed)
            std::printf("enclose       target inside blocks %.1f%% -> %.1f%%\n", 100 * r.enclose.inside_before,
                        100 * r.enclose.inside_after);
        else
            std::printf("enclose       skipped (%s)\n", o.enclose ? "the template's blocks lie on its surface" : "--no-enclose");
        std::printf("exterior      %d vertices, distance to target max %.2e mm, mean %.2e mm\n", r.exterior_vertices,
                    r.max_exterior_distance, r.mean_exterior_distance);
        std::printf("blocks        %zu, min scaled Jacobian %.3f after spline -> %.3f final, %zu inverted\n",
                    r.blocks.blocks.size(), r.min_scaled_jacobian_after_spline, r.min_scaled_jacobian,
                    r.inverted_blocks.size());
        std::printf("time          %.3f s\n", total);
        std::printf("wrote         %s%s%s\n", a.output.string().c_str(), a.report.empty() ? "" : ", ",
                    a.report.string().c_str());
    }
    return ok;
}

} // namespace

void add_map_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<MapArgs>();
    CLI::App* c = app.add_subcommand("map", "map a template building-block structure onto a target bone surface");
    c->add_option("--blocks", a->blocks, "template building blocks (.vtk legacy or .vtu, hexahedra)")
        ->required();
    c->add_option("--target", a->target, "target bone surface (.stl .obj .ply .vtk .vtp), mm")
        ->required();
    c->add_option("--template-surface", a->template_surface,
                  "the bone surface the template was built on (registration then goes surface to surface)");
    c->add_option("--mode", a->mode, "registration transform")
        ->check(CLI::IsMember({"rigid", "similarity", "affine"}))
        ->capture_default_str();
    c->add_option("--steps", a->steps, "displacement-mapping steps N")->check(CLI::Range(1, 1000))->capture_default_str();
    c->add_option("--element-size", a->element_size,
                  "element size in mm for seeds when the template has no Mesh_Seed (default: diagonal/40)")
        ->check(positive());
    c->add_flag("--no-enclose", a->no_enclose, "skip the enclose step");
    c->add_flag("--no-morph", a->no_morph,
                "with --template-surface: skip the smooth deformation of the template surface onto the target "
                "that follows registration");
    c->add_flag("--reorder-blocks", a->reorder, "turn wholly inside-out template blocks into VTK order");
    c->add_option("-o,--output", a->output, "mapped blocks (.vtk legacy 4.2 or .vtu), Mesh_Seed kept")->required();
    c->add_option("--report", a->report, "JSON report of every figure");
    c->add_flag("-f,--force", a->force, "overwrite existing output files");
    out.push_back({c, [a, &con] { return run_map(*a, con); }});
}

} // namespace hexmap::cli
