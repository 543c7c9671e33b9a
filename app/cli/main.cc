// cairn: the command-line face of the engine.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "app/cli/commands.h"
#include "engine/core/version.h"

int main(int argc, char** argv) {
  CLI::App app{"Cairn: plan and build dry-stacked stone structures", "cairn"};
  app.set_version_flag("--version", std::string("cairn ") + cairn::Version());
  app.require_subcommand(0, 1);
  app.footer("Run `cairn COMMAND --help` for a command's options.");
  cairn::cli::AddRegisteredCommands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  } catch (const cairn::cli::CommandExit& done) {
    if (!done.message.empty()) std::cerr << "cairn: " << done.message << "\n";
    return done.code;
  } catch (const std::exception& error) {
    std::cerr << "cairn: " << error.what() << "\n";
    return 1;
  }
  if (app.get_subcommands().empty()) std::cout << app.help();
  return 0;
}
