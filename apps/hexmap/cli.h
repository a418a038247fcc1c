#pragma once
// Shared pieces of the hexmap command-line tool: console output, exit codes, loading inputs
// with their checks, and writing reports.
#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/algorithms/quality/fidelity.h"
#include "hexmap/algorithms/improvement/improvement.h"
#include "hexmap/algorithms/registration/registration.h"
#include "hexmap/core/blocks.h"
#include "hexmap/core/progress.h"
#include "hexmap/core/surface.h"
#include "hexmap/workflow/report.h"

namespace hexmap::cli {

namespace fs = std::filesystem;
using json = nlohmann::json;

/// Exit codes, one per kind of failure (`run`: workflow::exit_code).
enum Exit : int {
    ok = 0,
    internal_error = 1,
    usage_error = 2,
    io_error = 3,            ///< a file missing, unreadable, malformed or not writable
    invalid_input = 4,       ///< readable but unusable data
    registration_failed = 5, ///< registration did not converge or gave an implausible fit
    goal_missed = 6,         ///< the result does not meet its validity goals (an inverted block or element)
    valid_goals_missed = 7,  ///< `run`: a valid mesh written, but some goal of the verdict missed
};

/// An error that ends a command with a given exit code and message.
struct CommandError : std::runtime_error {
    int code;
    CommandError(int c, const std::string& what) : std::runtime_error(what), code(c) {}
};

/// Prints progress on stderr (stages and info unless quiet; warnings always).
struct Console {
    bool quiet = false;
    void operator()(MessageKind kind, const std::string& text) const;
    [[nodiscard]] ProgressCallback callback() const
    {
        return [this](MessageKind k, const std::string& t) { (*this)(k, t); };
    }
};

/// A subcommand: its CLI11 node and what runs it.
struct Command {
    CLI::App* app = nullptr;
    std::function<int()> run;
};

void add_map_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_blocks_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_mesh_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_quality_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_improve_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_run_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_correspondence_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_batch_command(CLI::App& app, const Console& con, std::vector<Command>& out);
/// What the `run` command would say of these arguments (without "run"), without running it:
/// empty when they parse. Batch checks each subject's run with it before running any.
std::string run_arguments_error(const std::vector<std::string>& args);
void add_population_command(CLI::App& app, const Console& con, std::vector<Command>& out);
void add_study_command(CLI::App& app, const Console& con, std::vector<Command>& out);
/// The results picture of a study (`study-figure`, under xvfb-run when there is no display), for
/// workflow::SolveStudyOptions::picture.
std::function<bool(const fs::path& results_vtu, const fs::path& png)> study_picture(const Console& con);
void add_material_command(CLI::App& app, const Console& con, std::vector<Command>& out);

/// Accepts a finite number > 0 (an element size in mm, an element count).
inline CLI::Validator positive()
{
    return CLI::Validator(
        [](std::string& v) -> std::string {
            try {
                size_t used = 0;
                const double x = std::stod(v, &used);
                if (used == v.size() && std::isfinite(x) && x > 0)
                    return {};
            } catch (const std::exception&) {
            }
            return "must be a positive number, got '" + v + "'";
        },
        "POSITIVE");
}

/// Rounds of improvement by default: the first and ImproveOptions' restarts.
inline int default_improve_rounds() { return ImproveOptions{}.restarts + 1; }

/// The `--improve-rounds N` option (1 to 10): rounds of improvement while elements stay inverted.
inline void add_improve_rounds(CLI::App* c, int& rounds)
{
    c->add_option("--improve-rounds", rounds,
                  "rounds of improvement at most (besides the last one below); a round after the first starts "
                  "from the best mesh so far "
                  "and runs only while elements are still inverted (in `run`, also while the minimum scaled "
                  "Jacobian is below --goal-min-sj); a round that gains nothing ends them; if elements are "
                  "still inverted then, one last round with linear-programming moves, kept if better")
        ->check(CLI::Range(1, 10))
        ->capture_default_str();
}

/// Throws IoError when `p` exists and overwriting was not asked for.
void refuse_overwrite(const fs::path& p, bool force);
/// Checks output paths before any work: distinct, in existing directories, not overwriting
/// without `force` (empty paths are skipped). \throw IoError naming the path.
void check_outputs(const std::vector<fs::path>& outputs, bool force);
/// Checks, before any work, that a block structure can be written at `p` (.vtk or .vtu).
/// \throw IoError naming the path.
void check_blocks_output(const fs::path& p);
/// "(see R)" when a report file is written, else a hint to ask for one.
std::string see_report(const fs::path& report);
/// The registration mode named by --mode ("rigid", "similarity" or "affine").
RegistrationMode registration_mode(const std::string& name);
/// Refuses a registration whose scale says the units differ, warns about a poor fit.
void check_registration(const RegistrationResult& reg, double target_diagonal, const Console& con);
/// \brief Draws pictures, which need an X display: where there is one, by calling `here`; where
/// there is none, by running this program again as `xvfb-run -a hexmap -q ARGS...` (a command
/// that draws them from files), up to three times, since `xvfb-run -a` can lose the race for a
/// display number to another one starting at the same moment. Without either, or when xvfb-run
/// keeps failing, warns that the pictures are skipped.
/// \return whether the pictures were drawn. Exceptions of `here` pass on.
bool render_pictures(const std::function<void()>& here, const std::vector<std::string>& args, const Console& con);
/// Reads and checks a surface (workflow::load_surface); warnings go to the console; with
/// `refuse_metres`, a surface less than 2 mm across is refused (InvalidInput) rather than warned about.
TriangleSurface load_surface(const fs::path& p, const Console& con, json* report, bool refuse_metres = false);
/// Reads and checks blocks (workflow::load_blocks); seeds computed from `element_size` when absent.
BlockStructure load_blocks(const fs::path& p, bool reorder, double element_size, const Console& con, json* report);

using workflow::distance_json;
using workflow::fidelity_json;
using workflow::format_mm;
using workflow::quality_json;
using workflow::quality_table;
using workflow::write_json;
using workflow::read_json;

/// \brief Names that tell files apart, for table columns and JSON entries: each file's shortest
/// trailing path parts that no other file ends with ("A/mesh.vtu" and "B/mesh.vtu" for two
/// files called mesh.vtu); a file given more than once is numbered ("mesh.vtu (1)", "mesh.vtu (2)").
/// Paths are compared as absolute, normalised paths, so "./A/m.vtu" and "A/m.vtu" are one file.
std::vector<std::string> distinct_names(const std::vector<fs::path>& files);


} // namespace hexmap::cli
