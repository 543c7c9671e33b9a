#include "ui/studio/studio_app.h"

#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <imgui.h>

#include <cstdlib>
#include <string>

#include "engine/core/error.h"
#include "engine/core/version.h"

namespace cairn::studio {

namespace {
std::string last_glfw_error;  // GLFW reports errors through a C callback
}

int RunStudio(const StudioOptions& options) {
  glfwSetErrorCallback([](int code, const char* text) {
    last_glfw_error = std::string(text) + " (GLFW error " + std::to_string(code) + ")";
  });
  if (!glfwInit()) {
    const char* display = std::getenv("DISPLAY");
    throw EnvironmentError("cairn-studio: cannot open a window: " + last_glfw_error +
                           (display ? "" : "; DISPLAY is not set"));
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_SAMPLES, 4);
  GLFWwindow* window = glfwCreateWindow(options.width, options.height,
                                        (std::string("Cairn Studio ") + Version()).c_str(),
                                        nullptr, nullptr);
  if (window == nullptr) {
    glfwTerminate();
    throw EnvironmentError("cairn-studio: cannot create an OpenGL 3.3 core window: " +
                           last_glfw_error);
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(1);

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // layouts are part of the project, not a stray file
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");

  int frames = 0;
  while (!glfwWindowShouldClose(window)) {
    glfwPollEvents();
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();

    ImGui::SetNextWindowPos(ImVec2(20, 20), ImGuiCond_FirstUseEver);
    ImGui::Begin("Cairn Studio");
    ImGui::Text("Cairn %s", Version());
    ImGui::Separator();
    ImGui::TextWrapped(
        "The studio's panels (library, viewport, stack, inspector) are not built yet. "
        "Use the command line: cairn --help.");
    ImGui::End();

    ImGui::Render();
    int width = 0, height = 0;
    glfwGetFramebufferSize(window, &width, &height);
    glViewport(0, 0, width, height);
    glClearColor(0.16f, 0.17f, 0.19f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    glfwSwapBuffers(window);
    if (options.max_frames > 0 && ++frames >= options.max_frames) break;
  }

  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return 0;
}

}  // namespace cairn::studio
