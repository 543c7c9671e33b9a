#include "engine/perception/library_models.h"

#include <algorithm>

#include "engine/perception/model_cloud.h"

namespace cairn::perception {

int AddLibraryModels(Detector& detector, const stones::StoneLibrary& library,
                     const std::vector<std::string>& leave_out) {
  int added = 0;
  for (const stones::Stone& stone : library.stones()) {
    if (stone.status == stones::StoneStatus::kRefused || stone.mesh.empty()) continue;
    if (std::find(leave_out.begin(), leave_out.end(), stone.id) != leave_out.end()) continue;
    if (!stone.model_cloud_file.empty()) {
      detector.AddModel(stone.id, StoneModelCloud(stone, library.root(), 0.001));
    } else {
      detector.AddModel(stone.id, stone.mesh);
    }
    ++added;
  }
  return added;
}

std::filesystem::path DefaultModelCache(const stones::StoneLibrary& library) {
  const std::filesystem::path folder = stones::LibraryCacheFolder(library);
  return folder.empty() ? folder : folder / "models";
}

}  // namespace cairn::perception
