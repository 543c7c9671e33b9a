#pragma once
// Fixed scenes and golden-image comparison for the renderer's tests.

#include <memory>
#include <string>

#include "ui/render/backend.h"
#include "ui/render/camera.h"
#include "ui/render/contact_sheet.h"
#include "ui/render/image_compare.h"
#include "ui/render/renderer.h"
#include "ui/render/scene.h"

namespace cairn::render::testing {

/// Three rubble stones stacked and a box beside them, with every overlay
/// kind: support polygons, CoM markers and their projections, contact points
/// with normals, a ghost target pose, a selected stone and a label.
/// `lift_m` moves the middle stone (and its overlays) along +x, for the test
/// that a 1 cm change is caught.
Scene OverlayStackScene(double shift_x_m = 0.0);

/// Boxes and an ellipsoid without overlays (lighting, shadows, grid, axes).
Scene PrimitivesScene();

/// Four rubble stones as sheet entries.
std::vector<SheetEntry> SheetEntries();

/// A headless backend and a renderer shared by the tests of one binary.
struct GlFixture {
  std::unique_ptr<RenderBackend> backend;
  std::unique_ptr<Renderer> renderer;
  static GlFixture& Get();  ///< @throws cairn::EnvironmentError without EGL
};

/// Renders `scene` at width x height with the standard test options.
Image RenderScene(const Scene& scene, ViewPreset view, int width, int height,
                  const RenderOptions& options = {});

struct GoldenTolerance {
  int channel = 24;              ///< per-channel difference a pixel may have
  double pass_fraction = 0.995;  ///< fraction of pixels that must be within it
};

struct GoldenResult {
  bool matched = false;
  bool updated = false;     ///< the reference was (re)written
  std::string message;      ///< what happened, with paths
  std::string actual_path;  ///< written on a mismatch
  std::string diff_path;    ///< written on a mismatch
  ImageComparison comparison;
};

/// Compares `actual` with tests/golden/`name`.png. On a mismatch writes
/// `<build>/test-output/render/<output_name>.actual.png` and `.diff.png`.
/// With CAIRN_UPDATE_GOLDEN=1 in the environment and `allow_update`, writes
/// the reference instead and reports `updated`.
GoldenResult CompareWithGolden(const Image& actual, const std::string& name,
                               const std::string& output_name,
                               const GoldenTolerance& tolerance = {}, bool allow_update = true);

}  // namespace cairn::render::testing
