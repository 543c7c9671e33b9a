#pragma once

// Pictures for callers on any thread: one thread owns a headless OpenGL
// context (an EGL context is current on one thread only) and renders the
// scenes handed to it, one at a time. The web server's request threads ask
// it for thumbnails and views.

#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "ui/render/camera.h"
#include "ui/render/scene.h"

namespace cairn::render {

class RenderBackend;
class Renderer;

class RenderWorker {
 public:
  /// Starts the thread; the GL context is made at the first picture.
  RenderWorker();
  /// Finishes the picture in progress and joins the thread.
  ~RenderWorker();  // out of line: RenderBackend and Renderer are complete there
  RenderWorker(const RenderWorker&) = delete;
  RenderWorker& operator=(const RenderWorker&) = delete;

  /// `scene` seen from `view`, framed to fit, as PNG bytes. Blocks the
  /// caller until drawn. Thread safe.
  /// @throws EnvironmentError naming each backend tried when none starts;
  ///   InputError for a size outside 1..8192.
  std::string RenderPng(Scene scene, ViewPreset view, int width, int height);

 private:
  void Loop();
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::unique_ptr<RenderBackend> backend_;  // the worker thread's only
  std::unique_ptr<Renderer> renderer_;
  std::thread thread_;  // last: started once the rest exists
};

}  // namespace cairn::render
