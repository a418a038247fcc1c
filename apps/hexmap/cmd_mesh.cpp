// hexmap mesh, quality and improve: blocks to an FE mesh, its quality, and its improvement.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "cli.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/improvement/improvement.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/algorithms/meshing/meshing.h"
#include "hexmap/algorithms/meshing/quadratic.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/version.h"

namespace hexmap::cli {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct MeshArgs {
    fs::path blocks, surface, report;
    std::vector<fs::path> outputs;
    double element_size = 0;
    long long elements = 0;
    bool fix_seeds = false, no_improve = false, allow_inverted = false, reduced = false, force = false, no_fit = false,
         no_pillow = false;
    std::string projection = "closest";
    std::string element_type; ///< empty: c3d8, or c3d8r with --c3d8r
    double target_min_sj = 0.5;
    int improve_rounds = default_improve_rounds();
};

void write_outputs(const std::vector<fs::path>& outputs, const HexMesh& mesh, const io::FeExportOptions& fe)
{
    io::MeshWriteOptions wo;
    wo.fe = fe;
    for (const fs::path& p : outputs)
        io::write_hex_mesh(p, mesh, wo);
}

/// The element type of --element-type, --c3d8r being a synonym of `--element-type c3d8r`.
io::FeElementType element_type_of(const std::string& name, bool c3d8r)
{
    if (c3d8r && !name.empty() && io::parse_fe_element_type(name) != io::FeElementType::c3d8r)
        throw CommandError(usage_error, "--c3d8r and --element-type " + name + " disagree: give one of them");
    return c3d8r ? io::FeElementType::c3d8r : name.empty() ? io::FeElementType::c3d8 : io::parse_fe_element_type(name);
}

/// Mesh outputs must have a mesh format's extension; none of them nor the report may exist
/// unless `force`.
void check_mesh_outputs(const std::vector<fs::path>& outputs, const fs::path& report, bool force)
{
    for (const fs::path& p : outputs)
        if (!io::is_mesh_format(p))
            throw IoError(p.string() + ": unknown mesh format (use .vtu, .vtk, .inp, .feb or .msh)");
    std::vector<fs::path> all = outputs;
    all.push_back(report);
    check_outputs(all, force);
}

int run_mesh(const MeshArgs& a, const Console& con)
{
    const io::FeElementType element_type = element_type_of(a.element_type, a.reduced);
    check_mesh_outputs(a.outputs, a.report, a.force);
    json report;
    report["hexmap_version"] = hexmap::version;
    report["units"] = "mm";
    con(MessageKind::stage, "read");
    BlockStructure blocks = load_blocks(a.blocks, false, a.element_size, con, &report["blocks"]);
    const TriangleSurface surface = load_surface(a.surface, con, &report["surface"]);
    const auto t0 = std::chrono::steady_clock::now();
    const SurfaceIndex index(surface);

    con(MessageKind::stage, "seeding");
    const bool pillow = !a.no_pillow && pillow_need(blocks).needed();
    if (a.element_size > 0)
        blocks.seeds = seeds_from_element_size(blocks, a.element_size);
    else if (a.elements > 0)
        blocks.seeds = pillow ? seeds_for_pillowed_count(blocks, a.elements) : seeds_for_element_count(blocks, a.elements);
    else if (a.fix_seeds)
        blocks.seeds = make_seeds_consistent(blocks.blocks, blocks.seeds);
    if (pillow) {
        blocks = pillow_blocks(blocks);
        con(MessageKind::info, "pillowed: " + std::to_string(blocks.blocks.size()) + " blocks");
    }
    report["seeding"] = {{"elements_from_seeds", element_count(blocks.seeds)}, {"pillow", pillow}};

    if (!a.no_fit) {
        con(MessageKind::stage, "fit blocks");
        const FitResult fr = fit_blocks(blocks, index, {}, con.callback());
        report["fit"] = {{"min_block_sj_after_spline", fr.min_scaled_jacobian_after_spline},
                         {"min_block_sj", fr.repair.min_quality_after},
                         {"inverted_blocks", fr.repair.inverted_after}};
    }
    con(MessageKind::stage, "meshing");
    MeshingOptions mo;
    mo.projection = a.projection == "normal" ? Projection::normal
                    : a.projection == "none" ? Projection::none
                                             : Projection::closest_point;
    MeshingResult m = mesh_blocks(blocks, &index, mo, con.callback());
    const double t_mesh = seconds_since(t0);

    con(MessageKind::stage, "quality");
    const QualitySummary q0 = summarize_quality(m.mesh);
    report["quality"] = quality_json(q0);
    std::vector<std::string> names{"meshed"};
    std::vector<QualitySummary> qs{q0};
    double t_improve = 0;
    ImproveResult ir;
    if (!a.no_improve) {
        con(MessageKind::stage, "improve");
        const auto t1 = std::chrono::steady_clock::now();
        ImproveOptions io;
        io.target_min_sj = a.target_min_sj;
        io.restarts = a.improve_rounds - 1;
        ir = improve_mesh(m.mesh, index, m.surface_node, io, con.callback());
        t_improve = seconds_since(t1);
        qs.push_back(summarize_quality(m.mesh));
        names.push_back("improved");
        report["quality_improved"] = quality_json(qs.back());
        report["improvement"] = {{"target_min_sj", a.target_min_sj},
                                 {"goal_reached", ir.goal_reached},
                                 {"kept_input", ir.kept_input},
                                 {"sweeps", ir.optimization.sweeps},
                                 {"moves", ir.optimization.moves},
                                 {"boundary_slide", distance_json(ir.boundary_slide)},
                                 {"elements_below_goal_count", ir.below_goal_count},
                                 {"worst_elements_below_goal", ir.below_goal}};
    }
    const SurfaceFidelity fid = surface_fidelity(m.mesh, index);
    report["fidelity"] = fidelity_json(fid);
    report["timings_s"] = {{"seeding_meshing", t_mesh}, {"improve", t_improve}};
    report["nodes"] = m.mesh.points.size();
    report["elements"] = m.mesh.elements.size();

    io::FeExportOptions fe;
    fe.element_type = element_type;
    fe.surface_nodes = m.surface_node;
    report["element_type"] = io::abaqus_element_name(element_type);
    if (is_quadratic(element_type)) {
        con(MessageKind::stage, "mid-edge nodes");
        MidEdgeOptions qo;
        qo.surface = &index;
        qo.surface_nodes = m.surface_node;
        MidEdgeResult q = make_mid_edge_nodes(m.mesh, qo);
        report["mid_edge_nodes"] = {{"count", q.nodes.points.size()},
                                    {"boundary", q.boundary_edges},
                                    {"projected", q.projected},
                                    {"kept_straight", q.kept_straight},
                                    {"max_move_mm", q.max_move}};
        fe.mid_edge = std::move(q.nodes);
        if (q.kept_straight > 0)
            con(MessageKind::warning, std::to_string(q.kept_straight) +
                                          " boundary mid-edge node(s) kept straight: on the surface they would "
                                          "invert an element");
    }
    const QualitySummary& last = qs.back();
    if (!a.report.empty()) // written even when a goal is missed: it says where
        write_json(a.report, report);
    if (last.sj_nonpositive.count > 0 && !a.allow_inverted)
        throw CommandError(goal_missed, std::to_string(last.sj_nonpositive.count) +
                                            " element(s) are inverted (scaled Jacobian <= 0)" +
                                            (a.no_improve ? "" : " after improvement") +
                                            "; no mesh written (--allow-inverted writes it anyway) " +
                                            see_report(a.report));
    con(MessageKind::stage, "write");
    write_outputs(a.outputs, m.mesh, fe);
    if (!con.quiet) {
        std::vector<const SurfaceFidelity*> f(qs.size(), nullptr);
        f.back() = &fid;
        std::printf("%zu nodes, %zu elements; meshing %.3f s%s\n", m.mesh.points.size(), m.mesh.elements.size(), t_mesh,
                    a.no_improve ? "" : (", improvement " + std::to_string(t_improve) + " s").c_str());
        std::printf("%s", quality_table(names, qs, f).c_str());
        for (const fs::path& p : a.outputs)
            std::printf("wrote %s\n", p.string().c_str());
    }
    if (last.sj_nonpositive.count > 0)
        con(MessageKind::warning, std::to_string(last.sj_nonpositive.count) + " inverted element(s) written as asked");
    if (!a.no_improve && !ir.goal_reached)
        con(MessageKind::warning, "improvement did not reach min scaled Jacobian " + std::to_string(a.target_min_sj) +
                                      " (" + std::to_string(ir.below_goal_count) + " element(s) below) " +
                                      see_report(a.report));
    return ok;
}

struct QualityArgs {
    std::vector<fs::path> meshes;
    fs::path surface;
    bool json_out = false;
};

int run_quality(const QualityArgs& a, const Console& con)
{
    std::vector<QualitySummary> qs;
    std::vector<SurfaceFidelity> fs_;
    TriangleSurface surface;
    std::unique_ptr<SurfaceIndex> index;
    if (!a.surface.empty()) {
        surface = load_surface(a.surface, con, nullptr);
        index = std::make_unique<SurfaceIndex>(surface);
    }
    json out = json::array();
    const std::vector<std::string> names = distinct_names(a.meshes);
    for (size_t i = 0; i < a.meshes.size(); ++i) {
        const fs::path& p = a.meshes[i];
        const HexMesh m = io::read_hex_mesh(p);
        qs.push_back(summarize_quality(m));
        json j = {{"file", p.string()},
                  {"name", names[i]},
                  {"nodes", m.points.size()},
                  {"quality", quality_json(qs.back())}};
        if (index) {
            fs_.push_back(surface_fidelity(m, *index));
            j["fidelity"] = fidelity_json(fs_.back());
            // A mesh and a surface in different units (m against mm) differ in volume by a
            // factor of 10^9: say so rather than print distances that mean nothing.
            const double ratio = fs_.back().volume_ratio;
            if (!(ratio > 0.5 && ratio < 2.0)) {
                char r[32];
                std::snprintf(r, sizeof r, "%.3g", ratio);
                con(MessageKind::warning, p.string() + ": the mesh's volume is " + r + " times that of " +
                                              a.surface.string() + ": are they the same bone, in the same units (mm)?");
            }
        }
        out.push_back(j);
    }
    if (a.json_out) {
        std::printf("%s\n", (out.size() == 1 ? out[0] : out).dump(2).c_str());
    } else {
        std::vector<const SurfaceFidelity*> f;
        for (size_t i = 0; i < qs.size(); ++i)
            f.push_back(index ? &fs_[i] : nullptr);
        std::printf("%s", quality_table(names, qs, f).c_str());
    }
    return ok;
}

struct ImproveArgs {
    fs::path mesh, surface, report;
    std::vector<fs::path> outputs;
    double target_min_sj = 0.5;
    int improve_rounds = default_improve_rounds();
    bool force = false;
};

int run_improve(const ImproveArgs& a, const Console& con)
{
    check_mesh_outputs(a.outputs, a.report, a.force);
    con(MessageKind::stage, "read");
    HexMesh mesh = io::read_hex_mesh(a.mesh);
    const TriangleSurface surface = load_surface(a.surface, con, nullptr);
    const SurfaceIndex index(surface);
    const QualitySummary q0 = summarize_quality(mesh);
    con(MessageKind::stage, "improve");
    const auto t0 = std::chrono::steady_clock::now();
    ImproveOptions o;
    o.target_min_sj = a.target_min_sj;
    o.restarts = a.improve_rounds - 1;
    const ImproveResult r = improve_mesh(mesh, index, {}, o, con.callback());
    const double t = seconds_since(t0);
    const QualitySummary q1 = summarize_quality(mesh);
    const SurfaceFidelity fid = surface_fidelity(mesh, index);
    if (q1.sj_nonpositive.count > 0) {
        if (!a.report.empty())
            write_json(a.report, {{"before", quality_json(q0)}, {"after", quality_json(q1)}, {"goal_reached", false}});
        throw CommandError(goal_missed, std::to_string(q1.sj_nonpositive.count) +
                                            " element(s) are still inverted; no mesh written " + see_report(a.report));
    }
    con(MessageKind::stage, "write");
    write_outputs(a.outputs, mesh, {});
    if (!a.report.empty())
        write_json(a.report, {{"hexmap_version", hexmap::version},
                              {"before", quality_json(q0)},
                              {"after", quality_json(q1)},
                              {"fidelity", fidelity_json(fid)},
                              {"goal_reached", r.goal_reached},
                              {"kept_input", r.kept_input},
                              {"elements_below_goal_count", r.below_goal_count},
                              {"worst_elements_below_goal", r.below_goal},
                              {"rounds", r.rounds},
                              {"lp_round_kept", r.lp_round_kept},
                              {"seconds", t}});
    if (!con.quiet) {
        std::printf("improvement %.3f s, goal min SJ %.2f %s\n", t, a.target_min_sj, r.goal_reached ? "reached" : "NOT reached");
        std::printf("%s", quality_table({"before", "after"}, {q0, q1}, {nullptr, &fid}).c_str());
        for (const fs::path& p : a.outputs)
            std::printf("wrote %s\n", p.string().c_str());
    }

    if (!r.goal_reached)
        con(MessageKind::warning, std::to_string(r.below_goal_count) + " element(s) remain below the goal " +
                                      see_report(a.report));
    return ok;
}

} // namespace

void add_mesh_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<MeshArgs>();
    CLI::App* c = app.add_subcommand("mesh", "mesh a building-block structure into an all-hex FE mesh on a surface");
    c->add_option("--blocks", a->blocks, "building blocks (.vtk legacy or .vtu), e.g. the output of `hexmap map`")
        ->required();
    c->add_option("--surface", a->surface, "bone surface the mesh boundary goes onto, mm")->required();
    auto* es = c->add_option("--element-size", a->element_size, "element size in mm (seeds from it)")->check(positive());
    auto* ne = c->add_option("--elements", a->elements, "about this many elements in the mesh (pillow layer included)")->check(positive());
    es->excludes(ne);
    c->add_flag("--no-fit", a->no_fit,
                "mesh the blocks as they are (default: first fit their exterior vertices onto the surface, interior by spline)");
    c->add_flag("--no-pillow", a->no_pillow,
                "do not insert the layer of blocks under the surface (default: insert it when a block has two or more "
                "faces on the surface or the exterior has a crease sharper than 50 degrees, which would flatten elements)");
    c->add_flag("--fix-seeds", a->fix_seeds, "make inconsistent Mesh_Seed values agree along chords (largest wins)");
    c->add_option("--projection", a->projection, "how boundary nodes go onto the surface")
        ->check(CLI::IsMember({"closest", "normal", "none"}))
        ->capture_default_str();
    c->add_flag("--no-improve", a->no_improve,
                "skip untangling and optimisation after meshing (default: improve, boundary kept on the surface)");
    c->add_flag("--allow-inverted", a->allow_inverted, "write the mesh even if elements are inverted");
    add_improve_rounds(c, a->improve_rounds);
    c->add_option("--target-min-sj", a->target_min_sj, "improvement goal for the minimum scaled Jacobian")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    c->add_option("--element-type", a->element_type,
                  "element formulation of .inp/.feb/.msh outputs: c3d8 (default), c3d8r (reduced integration), "
                  "c3d8i (incompatible modes: right in bending), c3d20 or c3d20r (20 nodes, the mid-edge nodes "
                  "of the boundary put on the surface; .vtu/.vtk outputs stay linear)")
        ->check(CLI::IsMember({"c3d8", "c3d8r", "c3d8i", "c3d20", "c3d20r"}, CLI::ignore_case));
    c->add_flag("--c3d8r", a->reduced, "same as --element-type c3d8r");
    c->add_option("-o,--output", a->outputs, "mesh file(s): .vtu .vtk .inp .feb .msh (repeat -o for several)")->required();
    c->add_option("--report", a->report, "JSON report of every figure");
    c->add_flag("-f,--force", a->force, "overwrite existing output files");
    out.push_back({c, [a, &con] { return run_mesh(*a, con); }});
}

void add_quality_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<QualityArgs>();
    CLI::App* c = app.add_subcommand("quality", "quality of hex meshes (Verdict's definitions), side by side");
    c->add_option("mesh", a->meshes, "hex mesh file(s): .vtk (legacy), .vtu, .inp (Abaqus), .msh (Gmsh 2), .feb (FEBio)")->required();
    c->add_option("--surface", a->surface, "bone surface for fidelity figures, mm");
    c->add_flag("--json", a->json_out, "print JSON instead of a table");
    out.push_back({c, [a, &con] { return run_quality(*a, con); }});
}

void add_improve_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<ImproveArgs>();
    CLI::App* c = app.add_subcommand("improve", "untangle and optimise a hex mesh, boundary nodes kept on the surface");
    c->add_option("mesh", a->mesh, "hex mesh: .vtk (legacy), .vtu, .inp (Abaqus), .msh (Gmsh 2), .feb (FEBio)")->required();
    c->add_option("--surface", a->surface, "bone surface, mm")->required();
    add_improve_rounds(c, a->improve_rounds);
    c->add_option("--target-min-sj", a->target_min_sj, "goal for the minimum scaled Jacobian")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    c->add_option("-o,--output", a->outputs, "improved mesh file(s): .vtu .vtk .inp .feb .msh (repeat -o for several)")
        ->required();
    c->add_option("--report", a->report, "JSON report");
    c->add_flag("-f,--force", a->force, "overwrite existing output files");
    out.push_back({c, [a, &con] { return run_improve(*a, con); }});
}

} // namespace hexmap::cli
