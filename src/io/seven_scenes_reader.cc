#include "seven_scenes_reader.h"

#include "file_sequence_dataset.h"
#include "numbered_files.h"
#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "rgbds/io/trajectory_io.h"

namespace rgbds::io_internal {
namespace {

// Kinect v1 saturated / invalid readings.
constexpr std::uint16_t kInvalidDepth = 65535;

NumberedStream ColourStream(const std::filesystem::path& root) {
  return {"rgb image", root, "frame-", {".color.png", ".color.jpg"}};
}

// The intrinsics the 7-Scenes release publishes for its 640x480 Kinect images.
PinholeCamera SevenScenesCamera() { return PinholeCamera(640, 480, 585.0, 585.0, 320.0, 240.0); }

}  // namespace

bool LooksLikeSevenScenes(const std::filesystem::path& root) {
  return HasNumberedFiles(ColourStream(root));
}

std::unique_ptr<Dataset> OpenSevenScenes(const std::filesystem::path& root,
                                         const DatasetOpenOptions& options) {
  FileSequence sequence;
  sequence.layout = DatasetLayout::kSevenScenes;
  sequence.root = DatasetFolder(root);
  sequence.invalid_depth = kInvalidDepth;
  const NumberedFrames frames =
      MatchNumberedFiles({ColourStream(sequence.root),
                          {"depth image", sequence.root, "frame-", {".depth.png"}},
                          {"pose file", sequence.root, "frame-", {".pose.txt"}}},
                         Numbering::kContiguous);
  RGBDS_CHECK(!frames.numbers.empty(),
              "no frames in {}: expected frame-000000.color.png, frame-000000.depth.png and "
              "frame-000000.pose.txt",
              sequence.root.string());
  sequence.camera = SettingsGiveCamera(options)
                        ? CameraFromSettings(options)
                        : LayoutCamera(SevenScenesCamera(), kMillimetresPerMetre,
                                       "the published 7-Scenes intrinsics");
  sequence.files_are_rgb = FilesAreRgb(options);
  for (std::size_t i = 0; i < frames.numbers.size(); ++i) {
    sequence.frames.push_back({frames.paths[0][i], frames.paths[1][i], {}});
    Pose T_world_cam;
    RGBDS_CHECK(ReadMatrixPose(frames.paths[2][i], &T_world_cam),
                "{}: pose has non-finite entries, expected a finite 4x4 camera-to-world matrix",
                frames.paths[2][i].string());
    sequence.ground_truth.emplace_back(T_world_cam);
  }
  sequence.timestamps = TimestampsFromNumbers(frames.numbers, FramesPerSecond(options));
  return MakeFileSequenceDataset(std::move(sequence));
}

}  // namespace rgbds::io_internal
