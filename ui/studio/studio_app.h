#pragma once

#include <string>

namespace cairn::studio {

/// What cairn-studio was asked to do on its command line.
struct StudioOptions {
  int width = 1600;
  int height = 900;
  /// Close after this many frames (0 = run until the window closes); used by
  /// tests that start the real window under Xvfb.
  int max_frames = 0;
};

/// Opens the Cairn Studio window and runs its event loop until it is closed.
/// Returns the process exit code.
/// @throws cairn::EnvironmentError naming what failed when no window can be
///         opened (no DISPLAY, no OpenGL 3.3 core).
int RunStudio(const StudioOptions& options);

}  // namespace cairn::studio
