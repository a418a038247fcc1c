// hexmap blocks: a first template for a bone that has none.
#include <cstdio>

#include "cli.h"
#include "hexmap/algorithms/block_templates.h"
#include "hexmap/algorithms/mapping.h"
#include "hexmap/algorithms/seeding.h"
#include "hexmap/io/io.h"

namespace hexmap::cli {

namespace {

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
    con(MessageKind::stage, "read");
    const TriangleSurface s = load_surface(a.surface, con, nullptr);
    con(MessageKind::stage, "blocks");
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
    const MapResult r = map_blocks(raw, s, nullptr, mo, con.callback());
    if (!r.inverted_blocks.empty())
        throw CommandError(goal_missed, "the template has " + std::to_string(r.inverted_blocks.size()) +
                                            " inverted block(s) after fitting it to its bone; try another --slabs; nothing written");
    con(MessageKind::stage, "write");
    io::write_blocks(a.output, r.blocks);
    if (!con.quiet)
        std::printf("template      %zu blocks (%s), %lld elements from its seeds, min scaled Jacobian %.3f, %zu inverted\n"
                    "wrote         %s\n",
                    r.blocks.blocks.size(), a.kind.c_str(), element_count(r.blocks.seeds), r.min_scaled_jacobian,
                    r.inverted_blocks.size(), a.output.string().c_str());
    return ok;
}

} // namespace

void add_blocks_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<BlocksArgs>();
    CLI::App* c = app.add_subcommand("blocks", "make a building-block template for a bone that has none");
    c->add_option("surface", a->surface, "bone surface (.stl .obj .ply .vtk .vtp), mm")->required();
    c->add_option("--kind", a->kind, "box: one block; ogrid: slabs along the long axis, each a centre block and four around")
        ->check(CLI::IsMember({"box", "ogrid"}))
        ->capture_default_str();
    c->add_option("--slabs", a->slabs, "ogrid: slabs along the principal axis")->check(CLI::Range(1, 1000))->capture_default_str();
    c->add_option("--element-size", a->element_size, "element size in mm for the seeds (default: diagonal/60, box diagonal/30)")
        ->check(positive());
    c->add_option("-o,--output", a->output, "template (.vtk legacy 4.2 or .vtu)")->required();
    c->add_flag("-f,--force", a->force, "overwrite an existing output file");
    out.push_back({c, [a, &con] { return run_blocks(*a, con); }});
}

} // namespace hexmap::cli
