#include "rgbds/app/map_store.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_map_io.h"

namespace rgbds::app {
namespace {

bool SameCamera(const PinholeCamera& a, const PinholeCamera& b) {
  auto close = [](double x, double y) { return std::abs(x - y) <= 1e-6 * (1.0 + std::abs(x)); };
  return a.width() == b.width() && a.height() == b.height() && close(a.fx(), b.fx()) &&
         close(a.fy(), b.fy()) && close(a.cx(), b.cx()) && close(a.cy(), b.cy());
}

std::string CameraText(const PinholeCamera& camera) {
  return fmt::format("{}x{} fx {} fy {} cx {} cy {}", camera.width(), camera.height(), camera.fx(),
                     camera.fy(), camera.cx(), camera.cy());
}

MapSource ReadSource(const std::filesystem::path& path) {
  std::ifstream file(path);
  RGBDS_CHECK(file.good(), "cannot read {}", path.string());
  try {
    const nlohmann::json json = nlohmann::json::parse(file);
    MapSource source;
    source.dataset = json.at("dataset").get<std::string>();
    source.layout = json.at("layout").get<std::string>();
    return source;
  } catch (const nlohmann::json::exception& error) {
    throw Error(fmt::format("{}: {}, expected {{\"dataset\": PATH, \"layout\": NAME}}",
                            path.string(), error.what()));
  }
}

}  // namespace

slam::MapManifest SaveSystemMap(const std::filesystem::path& folder, System* system,
                                const features::Vocabulary* vocabulary, const MapSource& source) {
  std::vector<slam::MapFolderFile> files;
  files.push_back({kMapSourceFile, [&source](std::ostream& out, slam::MapManifest*) {
                     const nlohmann::json json = {{"dataset", source.dataset.string()},
                                                  {"layout", source.layout}};
                     out << json.dump(2) << "\n";
                   }});
  if (!system->has_gaussian_map()) {
    return slam::SaveMapDatabase(folder, system->map(), vocabulary, files);
  }
  slam::MapManifest manifest;
  system->WithGaussianMap([&](GaussianMapper& gaussian) {
    files.push_back({kGaussianMapFile, [&gaussian](std::ostream& out, slam::MapManifest* summary) {
                       const GaussianMapInfo info =
                           WriteGaussianMap(gaussian, out, kGaussianMapFile);
                       summary->counts["gaussians"] = static_cast<std::int64_t>(info.gaussians);
                       summary->counts["gaussian_keyframes"] =
                           static_cast<std::int64_t>(info.keyframes);
                     }});
    manifest = slam::SaveMapDatabase(folder, system->map(), vocabulary, files);
  });
  return manifest;
}

LoadedSystemMap LoadSystemMap(const std::filesystem::path& folder,
                              const features::Vocabulary* vocabulary, const PinholeCamera& camera,
                              const GaussianMapperOptions* gaussian_options,
                              const SourceFrameLoader& load_frame) {
  LoadedSystemMap loaded;
  loaded.map = std::make_unique<slam::Map>();
  loaded.sparse = slam::LoadMapDatabase(folder, vocabulary, loaded.map.get(), &loaded.manifest);
  RGBDS_CHECK(loaded.sparse.keyframes > 0,
              "map folder {} holds no keyframe, expected a map to "
              "continue",
              folder.string());
  if (loaded.sparse.camera) {
    RGBDS_CHECK(SameCamera(*loaded.sparse.camera, camera),
                "map folder {} was made with camera {}, this run's camera is {}: expected the "
                "same camera (settings) to continue a map",
                folder.string(), CameraText(*loaded.sparse.camera), CameraText(camera));
  }
  if (loaded.manifest.Find(kMapSourceFile) != nullptr) {
    loaded.source = ReadSource(folder / kMapSourceFile);
  }
  if (gaussian_options == nullptr || loaded.manifest.Find(kGaussianMapFile) == nullptr) {
    return loaded;
  }
  RGBDS_CHECK(loaded.source.has_value(),
              "map folder {} has a Gaussian map but no {}, expected the dataset its keyframe "
              "images come from",
              folder.string(), kMapSourceFile);
  const GaussianMapData data = ReadGaussianMap(folder / kGaussianMapFile);
  // Gaussian keyframe id -> sequence frame of the source dataset (culled keyframes included:
  // their Gaussians and images stay in the Gaussian map).
  std::map<std::int64_t, std::size_t> frame_of;
  {
    const slam::Map::ReadLock lock = loaded.map->LockForReading();
    for (const slam::KeyFrame* keyframe : loaded.map->KeyFrames()) {
      frame_of[keyframe->id] = keyframe->frame_index;
    }
    for (const slam::KeyFrame* keyframe : loaded.map->CulledKeyFrames()) {
      frame_of[keyframe->id] = keyframe->frame_index;
    }
  }
  const bool semantic = gaussian_options->loss.use_semantic;
  auto images = [&](const GaussianKeyframeState& keyframe) {
    const auto found = frame_of.find(keyframe.id);
    RGBDS_CHECK(found != frame_of.end(),
                "map folder {}: Gaussian keyframe {} is not a keyframe of sparse.bin, expected "
                "the two files of one save",
                folder.string(), keyframe.id);
    const FrameData frame = load_frame(*loaded.source, found->second);
    ImagePyramidInput input;
    input.rgb = frame.rgb;
    input.depth = frame.depth;
    if (semantic) {
      input.semantic_rgb = frame.semantic_rgb;
      input.semantic_ids = frame.semantic_ids;
    }
    return input;
  };
  loaded.gaussian = std::make_unique<GaussianMapper>(data.camera, *gaussian_options);
  RestoreGaussianMapper(data, images, loaded.gaussian.get());
  spdlog::info("loaded map {}: {} keyframes, {} map points, {} Gaussians", folder.string(),
               loaded.sparse.keyframes, loaded.sparse.map_points, data.model.size());
  return loaded;
}

}  // namespace rgbds::app
