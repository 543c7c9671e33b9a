#include "ui/studio/studio_app.h"

#include <GL/gl.h>
#include <GL/glext.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <string>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/version.h"
#include "engine/stones/stone_generator.h"
#include "ui/render/backend.h"
#include "ui/render/framebuffer.h"
#include "ui/render/headless_context.h"
#include "ui/render/image.h"
#include "ui/studio/app_state.h"
#include "ui/studio/script.h"
#include "ui/studio/studio_ui.h"

namespace cairn::studio {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

void SetUpImGui() {
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // the layout is fixed; nothing stray is written
  ImGui::StyleColorsDark();
  ImGuiStyle& style = ImGui::GetStyle();
  style.WindowRounding = 2.0f;
  style.FrameRounding = 2.0f;
  style.WindowBorderSize = 1.0f;
}

// One frame of the studio into the bound framebuffer of `height` pixels.
void DrawFrame(StudioUi& ui, int width, int height) {
  glViewport(0, 0, width, height);
  glClearColor(0.16f, 0.17f, 0.19f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  ImGui::NewFrame();
  ui.DrawPanels();
  ImGui::Render();
  ui.RenderScene(height);
  glViewport(0, 0, width, height);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
}

// The window's back buffer, rows top to bottom.
std::optional<ScriptPlayer> LoadScript(const StudioOptions& options) {
  if (options.script.empty()) return std::nullopt;
  const std::string text = ReadFile(options.script);
  std::error_code error;
  fs::create_directories(options.out_dir, error);
  if (error)
    throw InputError(options.out_dir + ": cannot create the output folder (" + error.message() +
                     ")");
  return ScriptPlayer(ParseScript(text, options.script), options.out_dir, options.script);
}

// Scripts and tests keep their recent files and autosaves in the output folder.
fs::path StateFolder(const StudioOptions& options) {
  if (options.script.empty() && !options.bench) return project::UserStateFolder();
  return fs::path(options.out_dir) / ".cairn-state";
}

void OpenInitial(AppState& state, StudioUi& ui, const StudioOptions& options) {
  if (!options.project.empty()) state.Open(options.project);
  if (!options.library.empty()) state.LoadLibrary(options.library);
  const project::ProjectCamera& c = state.project().camera;
  ui.camera.target = c.target;
  ui.camera.distance = c.distance;
  ui.camera.yaw = c.yaw;
  ui.camera.pitch = c.pitch;
}

void WriteFinalProject(const AppState& state, const StudioOptions& options) {
  project::WriteProject(state.project(), fs::path(options.out_dir) / "final.cairn");
}

int RunHeadless(const StudioOptions& options) {
  render::HeadlessContext context;
  SetUpImGui();
  ImGui_ImplOpenGL3_Init("#version 330 core");
  int exit_code = 0;
  {
    AppState state(StateFolder(options));
    StudioUi ui(state);
    ui.deterministic = true;
    OpenInitial(state, ui, options);
    std::optional<ScriptPlayer> player = LoadScript(options);
    render::Framebuffer target(options.width, options.height, 1);
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(static_cast<float>(options.width), static_cast<float>(options.height));
    io.DeltaTime = static_cast<float>(ScriptPlayer::kFrameSeconds);
    int frames = 0;
    try {
      while (true) {
        state.Sync(ScriptPlayer::kFrameSeconds);
        if (player && !player->BeforeFrame(state, ui)) break;
        target.Bind();
        ImGui_ImplOpenGL3_NewFrame();
        DrawFrame(ui, options.width, options.height);
        if (player) {
          player->AfterFrame(ui, [&]() { return target.Read(); });
        }
        ++frames;
        if (options.max_frames > 0 && frames >= options.max_frames) break;
        if (!player && options.max_frames == 0) break;  // nothing to do: one frame
      }
    } catch (const InputError& error) {
      std::cerr << "cairn-studio: " << error.what() << "\n";
      exit_code = 1;
    }
    state.CancelJob();
    if (player) WriteFinalProject(state, options);
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui::DestroyContext();
  return exit_code;
}

GLFWwindow* OpenWindow(int width, int height, bool visible) {
  try {
    return render::OpenGlfwWindow(width, height, std::string("Cairn Studio ") + Version(), visible);
  } catch (const EnvironmentError& error) {
    throw EnvironmentError(std::string("cannot open a window: ") + error.what() +
                           " (try --headless)");
  }
}

int RunWindow(const StudioOptions& options) {
  GLFWwindow* window = OpenWindow(options.width, options.height, true);
  glfwSwapInterval(options.script.empty() ? 1 : 0);
  SetUpImGui();
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  int exit_code = 0;
  {
    AppState state(StateFolder(options));
    StudioUi ui(state);
    OpenInitial(state, ui, options);
    std::optional<ScriptPlayer> player = LoadScript(options);
    ui.deterministic = player.has_value();
    int frames = 0;
    Clock::time_point last = Clock::now(), last_autosave = last;
    try {
      while (!glfwWindowShouldClose(window)) {
        glfwPollEvents();
        const Clock::time_point now = Clock::now();
        const double seconds = std::chrono::duration<double>(now - last).count();
        last = now;
        ui.frame_ms = seconds * 1000.0;
        // A script runs on fixed frame times so that it replays the same way.
        state.Sync(player ? ScriptPlayer::kFrameSeconds : std::min(seconds, 0.1));
        if (player && !player->BeforeFrame(state, ui)) break;
        ImGui_ImplOpenGL3_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        int width = 0, height = 0;
        glfwGetFramebufferSize(window, &width, &height);
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        DrawFrame(ui, width, height);
        if (player) {
          player->AfterFrame(ui, [&]() { return render::ReadBackBuffer(width, height); });
        }
        glfwSwapBuffers(window);
        if (now - last_autosave > std::chrono::seconds(60)) {
          state.Autosave();
          last_autosave = now;
        }
        if (ui.quit_requested()) break;
        if (options.max_frames > 0 && ++frames >= options.max_frames) break;
      }
    } catch (const InputError& error) {
      std::cerr << "cairn-studio: " << error.what() << "\n";
      exit_code = 1;
    }
    state.CancelJob();
    if (player) WriteFinalProject(state, options);
    if (!player) state.Autosave();
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return exit_code;
}

}  // namespace

int RunStudio(const StudioOptions& options) {
  if (options.width < 320 || options.height < 240) {
    throw InputError("window size " + std::to_string(options.width) + "x" +
                     std::to_string(options.height) + " is below 320x240");
  }
  if (options.bench) return RunStudioBenchmark(options);
  return options.headless ? RunHeadless(options) : RunWindow(options);
}

int RunStudioBenchmark(const StudioOptions& options) {
  constexpr int kStones = 20;
  render::HeadlessContext context;
  SetUpImGui();
  ImGui_ImplOpenGL3_Init("#version 330 core");
  int exit_code = 0;
  {
    AppState state(StateFolder(options));
    StudioUi ui(state);
    fs::path library = options.library;
    if (library.empty()) {
      library = fs::path(options.out_dir) / "bench-library";
      if (!fs::exists(library / "manifest.json")) {
        stones::GenerateOptions generate;
        generate.count = kStones + 6;
        generate.seed = 1;
        stones::GenerateLibrary(generate).Save(library);
      }
    }
    if (!state.LoadLibrary(library)) throw InputError(state.log().back().text);
    // 20 stones in a 5 x 4 grid on the ground.
    int placed = 0;
    for (const stones::Stone& stone : state.stones()) {
      if (placed == kStones) break;
      if (stone.status == stones::StoneStatus::kRefused) continue;
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3d& v : stone.mesh.vertices) box.extend(v);
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = Eigen::Vector3d((placed % 5 - 2) * 0.28, (placed / 5 - 1.5) * 0.28,
                                           -box.min().z() + 0.001);
      state.Place(stone.id, pose);
      ++placed;
    }
    if (placed < kStones) {
      throw InputError(library.string() + ": the benchmark needs " + std::to_string(kStones) +
                       " usable stones, the library has " + std::to_string(placed));
    }
    state.Select(-1);
    ui.FrameSelection();
    render::Framebuffer target(options.width, options.height, 1);
    ImGuiIO& io = ImGui::GetIO();
    io.DisplaySize = ImVec2(static_cast<float>(options.width), static_cast<float>(options.height));
    io.DeltaTime = 1.0f / 60.0f;
    auto frame = [&](double seconds) {
      state.Sync(seconds);
      target.Bind();
      ImGui_ImplOpenGL3_NewFrame();
      DrawFrame(ui, options.width, options.height);
      glFinish();  // count the GPU's work too, not just command submission
    };
    // Presentation quality (shadows, 4x MSAA) and draft quality (neither), as
    // the Simulation panel's "draft rendering" switch picks.
    // Every frame renders the 3-D view here (the studio otherwise reuses an
    // unchanged view), so this is the renderer's cost.
    ui.always_render_scene = true;
    for (const bool draft : {false, true}) {
      ui.SetDraftRendering(draft);
      for (int i = 0; i < 10; ++i) frame(1.0 / 60.0);  // warm up: thumbnails, GPU buffers
      std::vector<double> times;
      for (int i = 0; i < 60; ++i) {
        const Clock::time_point start = Clock::now();
        frame(1.0 / 60.0);
        times.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
      }
      std::sort(times.begin(), times.end());
      std::cout << "studio frame time, " << kStones << " stones at " << options.width << "x"
                << options.height << (draft ? ", draft" : ", presentation") << " quality: median "
                << times[times.size() / 2] << " ms, p90 " << times[times.size() * 9 / 10] << " ms ("
                << times.size() << " frames, " << context.driver().renderer << ")\n";
    }
    ui.SetDraftRendering(true);
    ui.always_render_scene = false;
    const long long renders_before = ui.scene_renders();
    // Frames while the planner searches in the background.
    state.SetTowerCount(3);
    state.PlanTower();
    double longest = 0.0;
    int frames = 0;
    int longest_frame = -1;
    bool longest_rendered = false;
    double longest_without_render = 0.0;  // frames that only drew the panels
    Clock::time_point previous = Clock::now();
    const Clock::time_point begin = previous;
    while (state.job().running() && Clock::now() - begin < std::chrono::seconds(60)) {
      const long long renders = ui.scene_renders();
      frame(1.0 / 60.0);
      const Clock::time_point now = Clock::now();
      const double interval = std::chrono::duration<double, std::milli>(now - previous).count();
      if (interval > longest) {
        longest = interval;
        longest_frame = frames;
        longest_rendered = ui.scene_renders() > renders;
      }
      if (ui.scene_renders() == renders) {
        longest_without_render = std::max(longest_without_render, interval);
      }
      previous = now;
      ++frames;
    }
    const bool finished = !state.job().running();
    state.CancelJob();
    std::cout << "studio frame interval while planning: max " << longest << " ms over " << frames
              << " frames, " << ui.scene_renders() - renders_before
              << " with the 3-D view rendered; the longest was frame " << longest_frame
              << (longest_rendered ? ", which rendered it" : ", which did not render it")
              << "; without a 3-D render at most " << longest_without_render << " ms ("
              << (finished ? "planner finished" : "planner cancelled after 60 s")
              << "); limit 100 ms: " << (longest <= 100.0 ? "ok" : "EXCEEDED") << "\n";
    if (longest > 100.0) exit_code = 1;
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui::DestroyContext();
  return exit_code;
}

}  // namespace cairn::studio
