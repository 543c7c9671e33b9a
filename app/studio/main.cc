// cairn-studio: the desktop design tool (a window), its headless mode for
// scripted screenshots and tests, and its frame-time benchmark.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "engine/core/version.h"
#include "ui/studio/studio_app.h"

int main(int argc, char** argv) {
  CLI::App app{"Cairn Studio: design dry-stacked stone structures", "cairn-studio"};
  app.set_version_flag("--version", std::string("cairn-studio ") + cairn::Version());
  cairn::studio::StudioOptions options;
  app.add_option("--width", options.width, "Window (or headless frame) width, pixels");
  app.add_option("--height", options.height, "Window (or headless frame) height, pixels");
  app.add_option("--frames", options.max_frames, "Close after this many frames (for tests)");
  app.add_flag("--headless", options.headless,
               "No window: render offscreen through EGL (with --script)");
  app.add_option("--script", options.script,
                 "Replay a studio script (load_library, press \"Label\", wait_planner, "
                 "screenshot NAME, save PATH, ...)")
      ->check(CLI::ExistingFile);
  app.add_option("--out", options.out_dir, "Folder for a script's screenshots and final.cairn");
  app.add_option("--library", options.library, "Stone library folder to load at start");
  app.add_option("--project", options.project, "Project file (.cairn) to open at start");
  app.add_option("--cell", options.cell,
                 "Robot cell file (e.g. assets/cells/ur10_table.json): execute with its arm, "
                 "drawn with its path");
  app.add_flag("--bench", options.bench,
               "Headless benchmark: median frame time with 20 stones, max frame interval while "
               "planning");
  CLI11_PARSE(app, argc, argv);
  try {
    return cairn::studio::RunStudio(options);
  } catch (const std::exception& error) {
    std::cerr << "cairn-studio: " << error.what() << "\n";
    return 1;
  }
}
