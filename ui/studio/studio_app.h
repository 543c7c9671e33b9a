#pragma once

#include <string>

namespace cairn::studio {

/// What cairn-studio was asked to do on its command line.
struct StudioOptions {
  int width = 1600;
  int height = 900;
  /// Close after this many frames (0 = run until the window closes or the
  /// script ends).
  int max_frames = 0;
  /// No window: an EGL context and an offscreen framebuffer of width x height.
  bool headless = false;
  /// A studio script to replay (see script.h); with or without a window.
  std::string script;
  /// Where screenshots and the final project of a script go.
  std::string out_dir = ".";
  /// Library folder to load at start (empty: none).
  std::string library;
  /// Project file to open at start (empty: an untitled project).
  std::string project;
  /// Robot cell file: the operator console's sim robot is its arm (empty:
  /// the sim robot without an arm).
  std::string cell;
  /// Measure frame times (see RunStudioBenchmark) instead of running the UI.
  bool bench = false;
};

/// Opens the Cairn Studio window (or the headless context) and runs its event
/// loop until it is closed or the script ends. Returns the process exit code:
/// 0, or 1 when a script command failed (the message is printed).
/// @throws cairn::EnvironmentError naming what failed when no window or EGL
///         context can be opened.
int RunStudio(const StudioOptions& options);

/// Headless benchmark at options.width x options.height: the median frame
/// time with 20 stones in the design (from options.library, or 20 generated
/// stones when empty), then the longest interval between frames while the
/// planner runs a 3-stone tower in the background. Prints one line each and
/// returns 0, or 1 when a frame interval during planning exceeded 100 ms.
int RunStudioBenchmark(const StudioOptions& options);

}  // namespace cairn::studio
