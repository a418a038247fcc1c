// hexmap command-line tool: a thin layer over the library (see cli.h for the exit codes).
#include <iostream>

#include "cli.h"
#include "hexmap/core/errors.h"
#include "hexmap/version.h"

int main(int argc, char** argv)
{
    using namespace hexmap::cli;
    CLI::App app{"hexmap: all-hexahedral bone meshes by registered building blocks (lengths in mm)"};
    app.set_version_flag("--version", std::string(hexmap::version));
    app.require_subcommand(1);
    Console con;
    app.add_flag("-q,--quiet", con.quiet, "print only warnings and errors");
    std::vector<Command> commands;
    add_map_command(app, con, commands);
    add_mesh_command(app, con, commands);
    add_improve_command(app, con, commands);
    add_quality_command(app, con, commands);
    add_blocks_command(app, con, commands);
    add_run_command(app, con, commands);
    add_correspondence_command(app, con, commands);
    add_batch_command(app, con, commands);
    add_population_command(app, con, commands);
    add_study_command(app, con, commands);
    add_material_command(app, con, commands);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) // --help
            return app.exit(e) == 0 ? ok : usage_error;
        std::cerr << "hexmap: error: " << e.what() << "\nRun with --help for more information.\n";
        return usage_error;
    }
    try {
        for (const Command& c : commands)
            if (c.app->parsed())
                return c.run();
    } catch (const CommandError& e) {
        std::cerr << "hexmap: error: " << e.what() << '\n';
        return e.code;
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
