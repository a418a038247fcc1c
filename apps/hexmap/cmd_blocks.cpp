// hexmap blocks: a first template for a bone that has none.
#include <cstdio>

#include "cli.h"
#include "hexmap/algorithms/templates/block_templates.h"
#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/morph/mapping.h"
#include "hexmap/algorithms/meshing/seeding.h"
#include "hexmap/algorithms/templates/voxel_blocks.h"
#include "hexmap/io/io.h"
#include "hexmap/workflow/template_choice.h"

namespace hexmap::cli {

namespace {

struct BlocksArgs {
    fs::path surface, output;
    std::string kind = "voxel";
    int slabs = 8;
    double element_size = 0;
    double block_size = 0;
    double polish_sj = VoxelOptions{}.polish_sj;
    int grid = -1;
    int trials = workflow::TemplateTrialOptions{}.trials;
    std::vector<std::string> trial_targets;
    double trial_max_seconds = workflow::TemplateTrialOptions{}.max_run_seconds;
    bool trial_options_given = false; ///< --trials, --trial-targets or --trial-max-seconds on the command line
    bool no_pillow = false;
    bool allow_inverted = false;
    bool allow_small = false;
    bool force = false;
};

int run_blocks(const BlocksArgs& a, const Console& con)
{
    check_blocks_output(a.output);
    check_outputs({a.output}, a.force);
    con(MessageKind::stage, "read");
    // A template of a bone in metres would be one of a bone a thousand times too small, and
    // everything mapped or meshed from it would be too.
    const TriangleSurface s = load_surface(a.surface, con, nullptr, !a.allow_small);
    // The trials' other bones are read before any work, so that a bad one stops it at once.
    std::vector<TriangleSurface> trial_targets;
    for (const std::string& t : a.trial_targets)
        trial_targets.push_back(load_surface(t, con, nullptr, !a.allow_small));
    if (a.trial_options_given && (a.kind != "voxel" || a.block_size > 0))
        con(MessageKind::warning, "--trials, --trial-targets, --trial-max-seconds: trials run only for a voxel template "
                                  "of the default block size (no --block-size); not used");
    if (a.grid >= 0 && a.kind != "voxel")
        con(MessageKind::warning, "--grid: only a voxel template has a grid; not used");
    con(MessageKind::stage, "blocks");
    BlockStructure blocks;
    double min_sj = 0;
    size_t inverted = 0;
    std::string detail;
    if (a.kind == "voxel") {
        VoxelOptions o;
        o.block_size = a.block_size;
        o.element_size = a.element_size;
        o.pillow = !a.no_pillow;
        o.polish_sj = a.polish_sj;
        o.grid = a.grid;
        workflow::TemplateTrialOptions to;
        to.trials = a.trials;
        to.max_run_seconds = a.trial_max_seconds;
        to.targets = std::move(trial_targets);
        workflow::TemplateChoice choice = workflow::choose_voxel_template(s, o, to, con.callback());
        VoxelBlocksResult& v = choice.chosen;
        min_sj = v.min_scaled_jacobian;
        inverted = static_cast<size_t>(v.inverted_blocks);
        detail = format_mm(v.block_size) + " cubes, " + std::to_string(v.core_blocks) + " of them (" + std::to_string(v.cells_inside) + " inside, " +
                 std::to_string(v.cells_added) + " added for a manifold boundary, " + std::to_string(v.cells_dropped) +
                 " in separate pieces left out) + " + std::to_string(v.pillow_blocks) + " pillow blocks; elements of " + format_mm(v.element_size);
        if (v.attempts > 1) {
            // The grids tried are counted over every cube size; the kept one may be unshifted.
            char shift[160];
            if (v.grid_shift.squaredNorm() > 0)
                std::snprintf(shift, sizeof shift, "; the kept grid shifted by (%.1f, %.1f, %.1f) cube, %d grids tried in all",
                              v.grid_shift.x(), v.grid_shift.y(), v.grid_shift.z(), v.attempts);
            else
                std::snprintf(shift, sizeof shift, "; the kept grid not shifted, %d grids tried in all", v.attempts);
            detail += shift;
        }
        if (v.sizes_tried > 1)
            detail += "; " + std::to_string(v.sizes_tried) + " cube sizes tried from the default (diagonal / 20) down, "
                      "as blocks stayed poor (scaled Jacobian < 0.1 or edge ratio > 20) or the surface lay farther than 0.4 cube edges from them";
        if (!choice.tried.empty()) {
            // What the runs onto deformed copies of the bone gave, the first template first.
            const size_t others = a.trial_targets.size();
            std::string copies, bones;
            if (a.trials > 0)
                copies = std::to_string(a.trials) + (a.trials == 1 ? " deformed copy" : " deformed copies") + " of the bone";
            if (others > 0)
                bones = std::to_string(others) + (others == 1 ? " other bone" : " other bones");
            detail += "\n              runs onto " + copies + (copies.empty() || bones.empty() ? "" : " and ") + bones + ":";
            for (size_t i = 0; i < choice.tried.size(); ++i) {
                const workflow::TemplateTrial& t = choice.tried[i];
                char text[200];
                if (t.usable)
                    std::snprintf(text, sizeof text,
                                  "\n                %.2f mm cubes: %d of %d run(s) passed%s, worst min scaled Jacobian %.3f, %.0f s%s",
                                  t.block_size, t.passed, t.runs, t.cut ? " (then no longer able to beat the best)" : "",
                                  t.worst, t.seconds, static_cast<int>(i) == choice.chosen_index ? " (kept)" : "");
                else
                    std::snprintf(text, sizeof text, "\n                %.2f mm cubes: %d blocks, inverted or too many; not run",
                                  t.block_size, t.blocks);
                detail += text;
            }
        }
        blocks = std::move(v.blocks);
    } else {
        BlockStructure raw;
        if (a.kind == "box") {
            raw = make_box_block(s, a.element_size);
        } else {
            OgridOptions o;
            o.slabs = a.slabs;
            o.element_size = a.element_size;
            raw = make_ogrid_blocks(s, o);
        }
        // Fit the raw structure to its own bone: it is then a template like a hand-made one.
        MapOptions mo;
        mo.register_first = false;
        MapResult r = map_blocks(raw, s, nullptr, mo, con.callback());
        min_sj = r.min_scaled_jacobian;
        inverted = r.inverted_blocks.size();
        blocks = std::move(r.blocks);
    }
    if (inverted > 0 && a.allow_inverted)
        con(MessageKind::warning, "writing a template with " + std::to_string(inverted) +
                                      " inverted block(s) (--allow-inverted); meshes from it start with inverted "
                                      "elements there");
    if (inverted > 0 && !a.allow_inverted)
        throw CommandError(goal_missed, "the template has " + std::to_string(inverted) +
                                            " inverted block(s) after fitting it to its bone; try another " +
                                            (a.kind == "voxel" ? "--block-size" : "--slabs") + "; nothing written");
    // How well the template covers its own bone. A voxel template's blocks follow the bone, so a
    // part left out (a piece thinner than the cubes, cut off from the rest) shows as surface far
    // from the blocks; box and O-grid blocks are coarse by design, and meshing projects onto
    // the bone.
    const SurfaceIndex index(s);
    const SurfaceFidelity fit = surface_fidelity(HexMesh{blocks.points, blocks.blocks, {}}, index);
    const double allowed = 0.05 * index.diagonal();
    if (a.kind == "voxel" && fit.surface_to_mesh.max > allowed)
        con(MessageKind::warning, "the template leaves part of " + a.surface.string() + " uncovered: the bone is up to " +
                                      format_mm(fit.surface_to_mesh.max) + " from the blocks (5% of the bone's size is " +
                                      format_mm(allowed) + "); a smaller --block-size follows thinner parts");
    if (a.kind == "ogrid")
        con(MessageKind::warning,
            "O-grid templates (slabs of five blocks) leave inverted elements on femurs: an O-grid of TLEM2 left 2-5 "
            "on each of six femurs, its own bone too; the voxel kind (the default) gave valid meshes on all of them");
    con(MessageKind::stage, "write");
    // The template remembers its surface, so that `run` can tell when it is given another one.
    blocks.surface_checksum = workflow::file_checksum(a.surface);
    io::write_blocks(a.output, blocks);
    if (!con.quiet) {
        std::printf("template      %zu blocks (%s), %lld elements from its seeds (before any pillow layer that meshing "
                    "adds), min scaled Jacobian %.3f, %zu inverted\n",
                    blocks.blocks.size(), a.kind.c_str(), element_count(blocks.seeds), min_sj, inverted);
        if (!detail.empty())
            std::printf("              %s\n", detail.c_str());
        std::printf("fit           surface to blocks mean %.3f mm, max %.2f mm; volume ratio blocks / bone %.3f\n",
                    fit.surface_to_mesh.mean, fit.surface_to_mesh.max, fit.volume_ratio);
        std::printf("wrote         %s\n", a.output.string().c_str());
    }
    return ok;
}

} // namespace

void add_blocks_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<BlocksArgs>();
    CLI::App* c = app.add_subcommand("blocks", "make a building-block template for a bone that has none");
    c->add_option("surface", a->surface, "bone surface (.stl .obj .ply .vtk .vtp), mm")->required();
    c->add_option("--kind", a->kind,
                 "voxel: cubes of --block-size inside the bone, with a pillow layer (any shape, follows holes wider than "
                 "a block); box: one block; ogrid: slabs along the long axis, each a centre block and four around "
                 "(leaves inverted elements on femurs)")
        ->check(CLI::IsMember({"box", "ogrid", "voxel"}))
        ->capture_default_str();
    c->add_option("--slabs", a->slabs, "ogrid: slabs along the principal axis")->check(CLI::Range(1, 1000))->capture_default_str();
    c->add_option("--block-size", a->block_size,
                  "voxel: cube edge in mm (default: diagonal/20, or down to 0.33 times that in steps of 0.8 while blocks stay poor (scaled Jacobian < 0.1 or edge ratio > 20) or the bone's surface lies farther than 0.4 cube edges from the blocks)")
        ->check(positive());
    c->add_flag("--no-pillow", a->no_pillow, "voxel: leave out the layer of blocks under the surface");
    c->add_option("--trials", a->trials,
                  "voxel, default block size: run the template (as `run` does with its defaults) onto this many "
                  "smoothly deformed copies of the bone (and the --trial-targets); if a run misses a goal or ends "
                  "below a scaled Jacobian of 0.5, try templates of other cube sizes (1.16, 1.08, 0.92, 1.25 and 0.85 "
                  "times as large) the same way and keep the one whose runs do best (takes minutes on a vertebra); 0: "
                  "no copies (no trials without --trial-targets)")
        ->check(CLI::Range(0, 20))
        ->capture_default_str();
    c->add_option("--trial-targets", a->trial_targets,
                  "voxel, default block size: other bones of the cohort (mm, the same side as the bone: mirror lefts "
                  "first) that the trials also run onto; real differences between bones are what a template has to survive")
        ->check(CLI::ExistingFile);
    c->add_option("--trial-max-seconds", a->trial_max_seconds,
                  "voxel: stop a trial run after this many seconds (it then counts as failed; the choice then "
                  "depends on the machine's speed); 0: no limit")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    c->add_option("--grid", a->grid,
                  "voxel: only this grid (0 unshifted, 1-3 shifted by half a cube along the first, second, third "
                  "principal axis, 4 along all three); -1: the first, and the others while blocks stay poor")
        ->check(CLI::Range(-1, 4))
        ->capture_default_str();
    c->add_option("--polish-sj", a->polish_sj,
                  "voxel: optimise the template's interior block vertices towards this scaled Jacobian (its exterior and seeds as fitted), so that its blocks have room for the deformation of mapping onto other bones; 0: off")
        ->check(CLI::Range(0.0, 0.99))
        ->capture_default_str();
    c->add_option("--element-size", a->element_size, "element size in mm for the seeds (default: ogrid about 16000 elements, box diagonal/30, voxel block size/2, smaller where the bone is more curved than that follows)")
        ->check(positive());
    c->add_option("-o,--output", a->output, "template (.vtk legacy 4.2 or .vtu)")->required();
    c->add_flag("--allow-inverted", a->allow_inverted, "write the template even if blocks are inverted (to inspect them)");
    c->add_flag("--allow-small", a->allow_small,
                "make a template even of a surface less than 2 mm across (refused by default: it is likely in metres)");
    c->add_flag("-f,--force", a->force, "overwrite an existing output file");
    out.push_back({c, [a, c, &con] {
                       a->trial_options_given =
                           c->count("--trials") + c->count("--trial-targets") + c->count("--trial-max-seconds") > 0;
                       return run_blocks(*a, con);
                   }});
}

} // namespace hexmap::cli
