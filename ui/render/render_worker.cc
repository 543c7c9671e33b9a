#include "ui/render/render_worker.h"

#include <future>

#include "engine/core/error.h"
#include "ui/render/backend.h"
#include "ui/render/image.h"
#include "ui/render/renderer.h"

namespace cairn::render {

RenderWorker::RenderWorker() : thread_([this] { Loop(); }) {}

RenderWorker::~RenderWorker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

std::string RenderWorker::RenderPng(Scene scene, ViewPreset view, int width, int height) {
  if (width < 1 || height < 1 || width > 8192 || height > 8192) {
    throw InputError("picture size " + std::to_string(width) + "x" + std::to_string(height) +
                     " is not in 1..8192");
  }
  auto promise = std::make_shared<std::promise<std::string>>();
  std::future<std::string> result = promise->get_future();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    tasks_.push_back([this, promise, scene = std::move(scene), view, width, height]() mutable {
      try {
        // Made here, on this thread, where it stays current.
        if (!backend_) {
          BackendOptions options;
          options.kind = BackendKind::kHeadless;
          backend_ = CreateBackend(options);
          renderer_ = std::make_unique<Renderer>();
        }
        Camera camera;
        camera.SetPreset(view);
        camera.FitToPoints(scene.FramingPoints(), static_cast<double>(width) / height);
        promise->set_value(
            EncodePng(RenderImage(*backend_, *renderer_, scene, camera, width, height)));
      } catch (...) {
        promise->set_exception(std::current_exception());
      }
    });
  }
  wake_.notify_one();
  return result.get();
}

void RenderWorker::Loop() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
      if (tasks_.empty()) break;  // stopping, nothing left
      task = std::move(tasks_.front());
      tasks_.pop_front();
    }
    task();
  }
  // GL objects go while their context is still current, on this thread.
  renderer_.reset();
  backend_.reset();
}

}  // namespace cairn::render
