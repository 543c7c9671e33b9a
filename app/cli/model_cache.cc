#include "app/cli/model_cache.h"

#include <cstdio>

#include "app/cli/progress.h"
#include "engine/core/error.h"
#include "engine/core/text.h"
#include "engine/perception/library_models.h"

namespace cairn::cli {

void AddModelCacheOptions(CLI::App* command, ModelCacheArgs& args) {
  command->add_option("--model-cache", args.folder,
                      "Folder of prepared detector models (default: the library's cache; for a "
                      "bare folder of meshes, ~/.cache/cairn/libraries/…)");
  command->add_flag("--no-model-cache", args.off,
                    "Prepare every model now and keep nothing (for measuring preparation)");
}

std::filesystem::path ModelCacheFolder(const stones::StoneLibrary& library,
                                       const ModelCacheArgs& args) {
  if (args.off) return {};
  return args.folder.empty() ? perception::DefaultModelCache(library)
                             : std::filesystem::path(args.folder);
}

perception::PreparationReport PrepareModels(perception::Detector& detector,
                                            const std::filesystem::path& cache) {
  perception::PrepareOptions options;
  options.cache = cache;
  ProgressBar bar("preparing models");
  options.progress = [&bar](int done, int total, const std::string& id) {
    bar.Update(done, total, id);
  };
  const perception::PreparationReport report = detector.Prepare(options);
  bar.Finish();
  for (const std::string& warning : report.warnings)
    std::fprintf(stderr, "cairn: warning: %s\n", warning.c_str());
  return report;
}

perception::PreparationReport PrepareLibraryModels(perception::Detector& detector,
                                                   const stones::StoneLibrary& library,
                                                   const std::string& library_name,
                                                   const ModelCacheArgs& cache,
                                                   const std::vector<std::string>& leave_out) {
  if (perception::AddLibraryModels(detector, library, leave_out) == 0)
    throw InputError(library_name + ": no usable stones");
  return PrepareModels(detector, ModelCacheFolder(library, cache));
}

std::string DescribePreparation(const perception::PreparationReport& report) {
  std::string text = std::to_string(report.models) + " models: ";
  if (report.prepared > 0) {
    text += std::to_string(report.prepared) + " prepared";
    if (report.loaded > 0) text += ", " + std::to_string(report.loaded) + " from the cache";
  } else {
    text += std::to_string(report.loaded) + " from the cache";
  }
  return text + " in " + Fixed(report.seconds, 2) + " s";
}

}  // namespace cairn::cli
