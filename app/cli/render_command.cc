// `cairn render`: pictures of a plan or a labelled contact sheet of a stone
// library, headless (EGL) or in a window; `cairn bench render`: frame time.
#include <GL/gl.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "engine/core/error.h"
#include "engine/planning/plan.h"
#include "engine/stones/stone_library.h"
#include "ui/render/backend.h"
#include "ui/render/camera.h"
#include "ui/render/contact_sheet.h"
#include "ui/render/demo_scene.h"
#include "ui/render/plan_scene.h"
#include "ui/render/renderer.h"

namespace cairn::cli {
namespace {

namespace fs = std::filesystem;
using namespace cairn::render;

struct RenderArgs {
  std::string plan;
  std::string output;
  std::string view = "iso";
  std::string size = "1280x720";
  std::string overlay = "support,com,contacts";
  std::string library;
  bool sheet = false;
  int columns = 0;
  int samples = 4;
  std::string backend = "auto";
};

/// "1280x720" → {1280, 720}. @throws InputError unless both are in 16..8192.
std::pair<int, int> ParseSize(const std::string& text) {
  int width = 0, height = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &width, &x, &height, &extra) != 3 ||
      (x != 'x' && x != 'X') || width < 16 || height < 16 || width > 8192 || height > 8192) {
    throw InputError("--size '" + text + "' is not WIDTHxHEIGHT with each in 16..8192");
  }
  return {width, height};
}

void CheckOutput(const std::string& output) {
  if (output.empty()) throw InputError("no output file: give -o FILE.png");
  std::string extension = fs::path(output).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
  if (extension != ".png") throw InputError(output + ": the output must be a .png file");
  const fs::path parent = fs::path(output).parent_path();
  if (!parent.empty() && !fs::is_directory(parent)) {
    throw InputError(output + ": folder " + parent.string() + " does not exist");
  }
}

/// The library a plan names: as given, else relative to the plan's folder.
fs::path ResolvePlanLibrary(const planning::Plan& plan, const fs::path& plan_path) {
  const fs::path given = plan.library;
  if (given.empty()) {
    throw InputError(plan_path.string() + ": the plan names no library; give --library DIR");
  }
  if (given.is_absolute() || fs::exists(given / "manifest.json")) return given;
  const fs::path beside = plan_path.parent_path() / given;
  if (fs::exists(beside / "manifest.json")) return beside;
  return given;  // Load reports it missing, naming it
}

std::unique_ptr<RenderBackend> StartBackend(const std::string& kind) {
  BackendOptions options;
  options.kind = ParseBackendKind(kind);
  options.window_visible = false;
  return CreateBackend(options);
}

void RunRender(const RenderArgs& args) {
  CheckOutput(args.output);
  if (args.samples < 1 || args.samples > 16) {
    throw InputError("--samples " + std::to_string(args.samples) + " is not in 1..16");
  }
  RenderOptions options;
  options.msaa_samples = args.samples;

  if (args.sheet) {
    if (args.library.empty()) throw InputError("--sheet needs --library DIR");
    if (!args.plan.empty())
      throw InputError("--sheet draws a library, not a plan: drop " + args.plan);
    const stones::StoneLibrary library = stones::StoneLibrary::Load(args.library);
    std::vector<SheetEntry> entries;
    for (const stones::Stone& stone : library.stones())
      entries.push_back(SheetEntryFromStone(stone));
    if (entries.empty()) throw InputError(args.library + ": the library has no stones");
    ContactSheetOptions sheet;
    sheet.columns = std::max(args.columns, 0);
    sheet.title = "Stone library " + fs::path(args.library).lexically_normal().filename().string();
    if (sheet.title == "Stone library ") sheet.title = "Stone library";
    const ContactSheetLayout layout = LayOutContactSheet(static_cast<int>(entries.size()), sheet);
    auto backend = StartBackend(args.backend);
    Renderer renderer;
    backend->BeginFrame(layout.width, layout.height);
    DrawContactSheet(renderer, entries, sheet);
    WritePng(backend->ReadFrame(), args.output);
    std::cout << "wrote " << args.output << " (" << layout.width << "x" << layout.height << ", "
              << entries.size() << " stones, " << backend->driver().renderer << ")\n";
    return;
  }

  if (args.plan.empty())
    throw InputError("nothing to render: give PLAN.json, or --library DIR --sheet");
  const auto [width, height] = ParseSize(args.size);
  const ViewPreset view = ParseViewPreset(args.view);
  const PlanOverlays overlays = ParsePlanOverlays(args.overlay);
  const planning::Plan plan = planning::ReadPlan(args.plan);
  if (plan.placements.empty()) throw InputError(args.plan + ": the plan places no stones");
  const fs::path library_dir =
      args.library.empty() ? ResolvePlanLibrary(plan, args.plan) : fs::path(args.library);
  const stones::StoneLibrary library = stones::StoneLibrary::Load(library_dir);
  const Scene scene = MakePlanScene(plan, library, overlays);

  auto backend = StartBackend(args.backend);
  Renderer renderer;
  Camera camera;
  camera.SetPreset(view);
  camera.FitToPoints(scene.FramingPoints(), static_cast<double>(width) / height);
  WritePng(RenderImage(*backend, renderer, scene, camera, width, height, options), args.output);
  std::cout << "wrote " << args.output << " (" << width << "x" << height << ", "
            << plan.placements.size() << " stones, " << ViewPresetName(view) << " view, "
            << backend->driver().renderer << ")\n";
}

void AddRenderCommand(CLI::App& root) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* render = root.add_subcommand(
      "render", "Render a plan, or a contact sheet of a stone library, to a PNG (headless)");
  render->add_option("plan", args->plan, "plan file (cairn.plan/1 JSON)");
  render->add_option("-o,--output", args->output, "PNG file to write")->required();
  render->add_option("--view", args->view, "iso, front, side or top")->capture_default_str();
  render->add_option("--size", args->size, "picture size WIDTHxHEIGHT")->capture_default_str();
  render
      ->add_option("--overlay", args->overlay,
                   "comma list: support, com, contacts, labels, all, none")
      ->capture_default_str();
  render->add_option("--library", args->library,
                     "stone library folder (default: the one the plan names)");
  render->add_flag("--sheet", args->sheet, "draw a labelled contact sheet of --library");
  render->add_option("--columns", args->columns, "contact sheet columns (0: automatic)");
  render->add_option("--samples", args->samples, "multisampling (1 = off)")->capture_default_str();
  render->add_option("--backend", args->backend, "auto, headless or window")->capture_default_str();
  render->callback([args] { RunRender(*args); });
}

// ---- bench ------------------------------------------------------------------

struct BenchArgs {
  int frames = 30;
  int stones = 20;
  std::string size = "1280x720";
  int samples = 4;
  std::string backend = "headless";
  bool no_shadows = false, no_ground = false;
};

void RunBench(const BenchArgs& args) {
  if (args.frames < 1 || args.stones < 1) throw InputError("--frames and --stones must be >= 1");
  const auto [width, height] = ParseSize(args.size);
  const Scene scene = MakeDemoStack(args.stones, 7);
  size_t faces = 0;
  for (const SceneMesh& m : scene.meshes) faces += m.mesh->faces.size();
  auto backend = StartBackend(args.backend);
  Renderer renderer;
  Camera camera;
  camera.SetPreset(ViewPreset::kIso);
  camera.FitToPoints(scene.FramingPoints(), static_cast<double>(width) / height);
  RenderOptions options;
  options.msaa_samples = args.samples;
  options.shadows = !args.no_shadows;
  options.ground = !args.no_ground;
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  // Two warm-up frames: mesh upload, shadow map and target allocation.
  for (int i = 0; i < 2; ++i)
    RenderImage(*backend, renderer, scene, camera, width, height, options);
  // Process CPU time counts llvmpipe's rasteriser threads too: on a shared
  // machine it says what a frame costs when the wall clock cannot.
  auto cpu_ms = [] {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
  };
  std::vector<double> frame_ms, readback_ms, frame_cpu_ms;
  for (int i = 0; i < args.frames; ++i) {
    const Viewport viewport = backend->BeginFrame(width, height);
    const double c0 = cpu_ms();
    const auto t0 = Clock::now();
    renderer.Render(scene, camera, viewport, options);
    glFinish();
    const auto t1 = Clock::now();
    frame_cpu_ms.push_back(cpu_ms() - c0);
    const Image image = backend->ReadFrame();
    const auto t2 = Clock::now();
    frame_ms.push_back(ms(t0, t1));
    readback_ms.push_back(ms(t1, t2));
    camera.Orbit(0.02, 0.0);  // a turning view, as in the studio
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  std::printf("render: %d stones (%zu triangles), %dx%d, %dx MSAA, %s: %s\n", args.stones, faces,
              width, height, args.samples, backend->name().c_str(),
              backend->driver().renderer.c_str());
  std::printf(
      "frame (render + glFinish): median %.2f ms, min %.2f ms, max %.2f ms over %d frames\n",
      median(frame_ms), *std::min_element(frame_ms.begin(), frame_ms.end()),
      *std::max_element(frame_ms.begin(), frame_ms.end()), args.frames);
  std::printf("frame CPU time (all threads): median %.2f ms\n", median(frame_cpu_ms));
  std::printf("read back to memory: median %.2f ms\n", median(readback_ms));
}

void AddRenderBench(CLI::App& root) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* bench = BenchGroup(root).add_subcommand(
      "render", "Median time to render a frame of procedural stones headless");
  bench->add_option("--frames", args->frames, "frames to time")->capture_default_str();
  bench->add_option("--stones", args->stones, "stones in the scene")->capture_default_str();
  bench->add_option("--size", args->size, "frame size WIDTHxHEIGHT")->capture_default_str();
  bench->add_option("--samples", args->samples, "multisampling")->capture_default_str();
  bench->add_option("--backend", args->backend, "auto, headless or window")->capture_default_str();
  bench->add_flag("--no-shadows", args->no_shadows, "leave shadows out (to see their cost)");
  bench->add_flag("--no-ground", args->no_ground, "leave the ground out (to see its cost)");
  bench->callback([args] { RunBench(*args); });
}

const CommandRegistration kRender(40, AddRenderCommand);
const CommandRegistration kRenderBench(95, AddRenderBench);

}  // namespace
}  // namespace cairn::cli
