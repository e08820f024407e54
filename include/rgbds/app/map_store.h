#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "rgbds/app/system.h"
#include "rgbds/core/camera.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/io/dataset.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/map_database.h"
#include "rgbds/slam/map_folder.h"

namespace rgbds::app {

// Where a saved map's keyframe images come from: the dataset the run read (source.json of the
// map folder). Keyframe images are not stored; they are reloaded from it by frame index.
struct MapSource {
  std::filesystem::path dataset;  // absolute
  std::string layout;             // LayoutName() of the dataset's layout
};

inline constexpr const char* kMapSourceFile = "source.json";

// Saves the system's map database into `folder` (a run's map/): sparse.bin, gaussians.bin (with
// GaussianMapping) and source.json, replacing an earlier map only once the new one is complete
// (slam::SaveMapFolder). Call after System::Finish() (or between frames: it takes the map's read
// lock and pauses Gaussian training while it encodes). Throws rgbds::Error naming the folder.
slam::MapManifest SaveSystemMap(const std::filesystem::path& folder, System* system,
                                const features::Vocabulary* vocabulary, const MapSource& source);

// A map folder read back, ready to continue (System's `map` and `gaussian` arguments).
struct LoadedSystemMap {
  std::unique_ptr<slam::Map> map;
  std::unique_ptr<GaussianMapper> gaussian;  // null when the folder holds none or none was asked
  slam::MapManifest manifest;
  slam::SparseMapInfo sparse;
  std::optional<MapSource> source;  // null for a folder without source.json
};

// The images of sequence frame `frame_index` of the map's source dataset.
using SourceFrameLoader =
    std::function<FrameData(const MapSource& source, std::size_t frame_index)>;

// Reads `folder` (checks the manifest, every file's size and checksum), loads the sparse map with
// bags of words from `vocabulary` (a different vocabulary than the saved one is a warning) and,
// when `gaussian_options` is given and the folder has gaussians.bin, restores the Gaussian map
// with each keyframe's images from `load_frame`. `camera` is the camera of the run that continues:
// a map of another camera is refused. Throws rgbds::Error naming the folder and the problem.
LoadedSystemMap LoadSystemMap(const std::filesystem::path& folder,
                              const features::Vocabulary* vocabulary, const PinholeCamera& camera,
                              const GaussianMapperOptions* gaussian_options,
                              const SourceFrameLoader& load_frame);

}  // namespace rgbds::app
