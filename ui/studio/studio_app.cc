#include "ui/studio/studio_app.h"

#include <GL/gl.h>
#include <GL/glext.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <optional>
#include <string>

#include "engine/core/atomic_file.h"
#include "engine/core/error.h"
#include "engine/core/version.h"
#include "engine/session/session.h"
#include "engine/stones/stone_generator.h"
#include "ui/render/backend.h"
#include "ui/render/framebuffer.h"
#include "ui/render/headless_context.h"
#include "ui/render/image.h"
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

// Where a frame's time went, ms (for the benchmark).
struct FramePhases {
  double panels = 0.0, scene = 0.0, draw_data = 0.0;
};

// One frame of the studio into the bound framebuffer of `height` pixels.
void DrawFrame(StudioUi& ui, int width, int height, FramePhases* phases = nullptr) {
  const Clock::time_point start = Clock::now();
  glViewport(0, 0, width, height);
  glClearColor(0.16f, 0.17f, 0.19f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  // A script's mouse wins over the window's (after the backend's NewFrame).
  if (ui.automation.mouse_override) {
    ImGuiIO& io = ImGui::GetIO();
    io.MousePos = ImVec2(ui.automation.mouse_x, ui.automation.mouse_y);
    io.MouseDown[0] = ui.automation.mouse_down;
  }
  ImGui::NewFrame();
  ui.DrawPanels();
  ImGui::Render();
  const Clock::time_point panels = Clock::now();
  ui.RenderScene(height);
  const Clock::time_point scene = Clock::now();
  glViewport(0, 0, width, height);
  ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  if (phases != nullptr) {
    const auto ms = [](Clock::time_point a, Clock::time_point b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };
    phases->panels = ms(start, panels);
    phases->scene = ms(panels, scene);
    phases->draw_data = ms(scene, Clock::now());
  }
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

void OpenInitial(session::Session& state, StudioUi& ui, const StudioOptions& options) {
  if (!options.project.empty()) state.Open(options.project);
  if (!options.library.empty()) state.LoadLibrary(options.library);
  // A cell named on the command line must be readable: the studio does not
  // start with a sim robot other than the one asked for.
  if (!options.cell.empty() && !state.LoadCell(options.cell)) {
    throw InputError(state.log().back().text);
  }
  const project::ProjectCamera& c = state.project().camera;
  ui.camera.target = c.target;
  ui.camera.distance = c.distance;
  ui.camera.yaw = c.yaw;
  ui.camera.pitch = c.pitch;
}

void WriteFinalProject(const session::Session& state, const StudioOptions& options) {
  project::WriteProject(state.project(), fs::path(options.out_dir) / "final.cairn");
}

int RunHeadless(const StudioOptions& options) {
  render::HeadlessContext context;
  SetUpImGui();
  ImGui_ImplOpenGL3_Init("#version 330 core");
  int exit_code = 0;
  {
    session::Session state(StateFolder(options));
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
    session::Session state(StateFolder(options));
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
    session::Session state(StateFolder(options));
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
    FramePhases phases;
    double sync_ms = 0.0, finish_ms = 0.0;
    auto frame = [&](double seconds) {
      const Clock::time_point start = Clock::now();
      state.Sync(seconds);
      sync_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
      target.Bind();
      ImGui_ImplOpenGL3_NewFrame();
      DrawFrame(ui, options.width, options.height, &phases);
      const Clock::time_point drawn = Clock::now();
      glFinish();  // count the GPU's work too, not just command submission
      finish_ms = std::chrono::duration<double, std::milli>(Clock::now() - drawn).count();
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
    // Warm up what planning draws (the reused view, the progress bar, the
    // Cancel button), so first-use costs (shader variants, buffers) fall
    // outside the measurement.
    state.SetTowerCount(3);
    state.PlanTower();
    for (int i = 0; i < 10; ++i) frame(1.0 / 60.0);
    state.CancelJob();
    for (int i = 0; i < 5; ++i) frame(1.0 / 60.0);
    // Frame intervals while the planner searches in the background, and the
    // same number of frames with nothing running: the second is what this
    // machine gives anyway (a shared virtual machine stalls a thread now and
    // then, planner or not), so the two say what the planner costs the UI.
    struct Intervals {
      std::vector<double> ms;
      int frames_rendering = 0;  // frames whose 3-D view was rendered, not reused
      std::string longest;       // where the longest frame's time went
      double Percentile(double q) const {
        std::vector<double> sorted = ms;
        std::sort(sorted.begin(), sorted.end());
        return sorted.empty()
                   ? 0.0
                   : sorted[std::min(sorted.size() - 1, static_cast<size_t>(q * sorted.size()))];
      }
      long Over(double limit) const {
        return std::count_if(ms.begin(), ms.end(), [&](double v) { return v > limit; });
      }
    };
    auto measure = [&](const std::function<bool(int)>& more) {
      Intervals result;
      double longest = 0.0;
      Clock::time_point previous = Clock::now();
      for (int frames = 0; more(frames); ++frames) {
        const long long renders = ui.scene_renders();
        frame(1.0 / 60.0);
        const Clock::time_point now = Clock::now();
        const double interval = std::chrono::duration<double, std::milli>(now - previous).count();
        previous = now;
        result.ms.push_back(interval);
        const bool rendered = ui.scene_renders() > renders;
        result.frames_rendering += rendered ? 1 : 0;
        if (interval > longest) {
          longest = interval;
          char text[200];
          std::snprintf(text, sizeof(text),
                        "frame %d%s: sync %.1f, panels %.1f, 3-D view %.1f, ImGui draw %.1f, GL "
                        "finish %.1f ms",
                        frames, rendered ? " (3-D view rendered)" : "", sync_ms, phases.panels,
                        phases.scene, phases.draw_data, finish_ms);
          result.longest = text;
        }
      }
      return result;
    };
    auto report = [](const char* what, const Intervals& r) {
      std::cout << "studio frame interval " << what << ": " << r.ms.size() << " frames ("
                << r.frames_rendering << " rendering the 3-D view), median " << r.Percentile(0.5)
                << " ms, p99 " << r.Percentile(0.99) << " ms, p99.9 " << r.Percentile(0.999)
                << " ms, max " << r.Percentile(1.0) << " ms; " << r.Over(100.0)
                << " over 100 ms; longest " << r.longest << "\n";
    };
    state.SetTowerCount(3);
    state.PlanTower();
    const Clock::time_point begin = Clock::now();
    const Intervals planning = measure([&](int) {
      return state.job().running() && Clock::now() - begin < std::chrono::seconds(60);
    });
    const bool finished = !state.job().running();
    state.CancelJob();
    for (int i = 0; i < 5; ++i) frame(1.0 / 60.0);  // the result shown
    const int count = static_cast<int>(planning.ms.size());
    const Intervals idle = measure([&](int frames) { return frames < count; });
    report(finished ? "while planning" : "while planning (cancelled after 60 s)", planning);
    report("with nothing running", idle);
    // The verdict: 999 of 1000 frames within 100 ms while planning. Not the
    // maximum: the idle baseline shows that single stalls past 100 ms happen
    // here without the planner too.
    const bool ok = planning.Percentile(0.999) <= 100.0;
    std::cout << "while planning, 99.9 % of frames came within " << planning.Percentile(0.999)
              << " ms (limit 100 ms): " << (ok ? "ok" : "EXCEEDED") << "\n";
    if (!ok) exit_code = 1;
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui::DestroyContext();
  return exit_code;
}

}  // namespace cairn::studio
