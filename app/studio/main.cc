// cairn-studio: the desktop design tool.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "engine/core/version.h"
#include "ui/studio/studio_app.h"

int main(int argc, char** argv) {
  CLI::App app{"Cairn Studio: design dry-stacked stone structures", "cairn-studio"};
  app.set_version_flag("--version", std::string("cairn-studio ") + cairn::Version());
  cairn::studio::StudioOptions options;
  app.add_option("--frames", options.max_frames, "Close after this many frames (for tests)");
  CLI11_PARSE(app, argc, argv);
  try {
    return cairn::studio::RunStudio(options);
  } catch (const std::exception& error) {
    std::cerr << "cairn-studio: " << error.what() << "\n";
    return 1;
  }
}
