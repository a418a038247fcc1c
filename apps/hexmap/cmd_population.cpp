// hexmap population: the table, charts and shape model of a cohort run's directory;
// hexmap shape-figure: the picture of one shape mode (population calls it under xvfb-run when
// there is no display).
#include <cstdio>

#include "cli.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/io.h"
#include "hexmap/io/mesh_io.h"
#include "hexmap/render/figures.h"
#include "hexmap/workflow/population.h"

namespace hexmap::cli {

namespace {

struct PopulationArgs {
    fs::path dir;
    std::string align = "rigid";
    int modes = 5;
    bool no_figures = false, force = false;
};

struct ShapeFigureArgs {
    fs::path mean, output;
    int mode = 1;
    double sd = 2;
};

/// Draws mode `a.mode` of the mean mesh `a.mean` (written by `population`, with its point data
/// `mode_k`: one standard deviation, mm).
void draw_shape_figure(const ShapeFigureArgs& a)
{
    const io::HexGrid g = io::read_hex_grid(a.mean);
    const std::string name = "mode_" + std::to_string(a.mode);
    const io::CellArray* mode = nullptr;
    for (const io::CellArray& p : g.point_data)
        if (p.name == name)
            mode = &p;
    if (!mode || mode->components != 3 || mode->values.size() != 3 * g.points.size())
        throw InvalidInput(a.mean.string() + ": no 3-component point array " + name +
                           " (a mean mesh of `hexmap population` has one per shape mode)");
    std::vector<Vec3> d(g.points.size());
    for (std::size_t i = 0; i < d.size(); ++i)
        d[i] = Vec3(mode->values[3 * i], mode->values[3 * i + 1], mode->values[3 * i + 2]);
    HexMesh mesh{g.points, g.cells, {}};
    render::render_shape_mode(a.output, mesh, d, "PC" + std::to_string(a.mode), a.sd);
}

int run_population(const PopulationArgs& a, const Console& con)
{
    PopulationOptions o;
    o.alignment = a.align == "none" ? ShapeAlignment::none
                  : a.align == "similarity" ? ShapeAlignment::similarity
                                            : ShapeAlignment::rigid;
    o.modes = a.modes;
    o.force = a.force;
    if (!a.no_figures)
        o.mode_figure = [&con](const fs::path& mean, const fs::path& png) {
            const ShapeFigureArgs f{mean, png, 1, 2.0};
            try {
                return render_pictures([&] { draw_shape_figure(f); },
                                       {"shape-figure", mean.string(), "-o", png.string(), "--force"}, con);
            } catch (const Error& e) {
                // The tables and the model are what matters; a picture that fails is only a warning.
                con(MessageKind::warning, std::string("the shape model picture could not be drawn: ") + e.what());
                return false;
            }
        };
    const PopulationResult r = write_population(a.dir, o, con.callback());
    if (!con.quiet) {
        std::string model;
        if (r.shape_model) {
            char b[160];
            const ShapeModel& sm = *r.shape_model;
            if (sm.modes.empty())
                std::snprintf(b, sizeof b, "shape model of %zu subjects (no mode: the shapes are equal)",
                              r.shape_subjects.size());
            else
                std::snprintf(b, sizeof b, "shape model of %zu subjects (%zu mode%s, PC1 %.0f%% of the variance)",
                              r.shape_subjects.size(), sm.modes.size(), sm.modes.size() == 1 ? "" : "s",
                              100 * sm.explained.front());
            model = b;
        } else {
            model = "no shape model (" + r.no_shape_model_reason + ")";
        }
        std::printf("population: %zu subjects: %zu pass, %zu goals missed, %zu failed, %zu missing; numbering "
                    "shared by %zu of %zu meshed; %s; results in %s\n",
                    r.subjects.size(), r.count(SubjectStatus::pass), r.count(SubjectStatus::goals_missed),
                    r.count(SubjectStatus::failed), r.count(SubjectStatus::missing), r.same_numbering, r.meshed,
                    model.c_str(), (a.dir / "population.md").string().c_str());
    }
    return ok;
}

} // namespace

void add_population_command(CLI::App& app, const Console& con, std::vector<Command>& out)
{
    auto a = std::make_shared<PopulationArgs>();
    CLI::App* c = app.add_subcommand(
        "population",
        "the outcome of every subject of a cohort run (DIR/plan.json, DIR/subjects/<id>/) as a table "
        "(population.csv, population.md), charts (figures/min_sj.svg, figures/fit.svg) and a shape model of the "
        "subjects meshed with one numbering (shape_model/); subjects that failed are listed, never in the way");
    c->add_option("DIR", a->dir, "output directory of the cohort run")->required();
    c->add_option("--align", a->align,
                  "what the shape model's Procrustes alignment removes: `rigid` rotation and translation, "
                  "`similarity` also scale, `none` nothing")
        ->check(CLI::IsMember({"none", "rigid", "similarity"}))
        ->capture_default_str();
    c->add_option("--modes", a->modes, "shape modes kept, at most (S subjects have S - 1)")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    c->add_flag("--no-figures", a->no_figures,
                "skip the rendered picture of the first mode (shape_model/pc1.png); the SVG charts are text and "
                "always written");
    c->add_flag("-f,--force", a->force, "replace the population outputs of an earlier call");
    out.push_back({c, [a, &con] { return run_population(*a, con); }});

    auto f = std::make_shared<ShapeFigureArgs>();
    auto force = std::make_shared<bool>(false);
    CLI::App* fc = app.add_subcommand(
        "shape-figure", "picture of a shape mode: mean - k sd, mean, mean + k sd side by side, coloured by the "
                        "displacement (needs a display or xvfb-run)");
    fc->add_option("MEAN", f->mean, "shape_model/mean.vtu of `hexmap population`")->required();
    fc->add_option("-o,--output", f->output, "the PNG to write")->required();
    fc->add_option("--mode", f->mode, "the mode shown (its point data mode_K)")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    fc->add_option("--sd", f->sd, "standard deviations shown on either side")->check(positive())->capture_default_str();
    fc->add_flag("-f,--force", *force, "overwrite the PNG");
    out.push_back({fc, [f, force, &con] {
                       check_outputs({f->output}, *force);
                       // `population` starts this command under xvfb-run when there is no display;
                       // run alone, it says how.
                       if (!render::display_available())
                           throw IoError("no display to render on; run this command under xvfb-run "
                                         "(xvfb-run -a hexmap shape-figure ...); nothing written");
                       draw_shape_figure(*f);
                       if (!con.quiet)
                           std::printf("wrote         %s\n", f->output.string().c_str());
                       return ok;
                   }});
}

} // namespace hexmap::cli
