#include "semantic_nerf_reader.h"

#include <spdlog/spdlog.h>

#include "file_sequence_dataset.h"
#include "numbered_files.h"
#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "rgbds/io/image_io.h"

namespace rgbds::io_internal {
namespace {

// Semantic-NeRF renders with a 90-degree horizontal field of view and square pixels.
PinholeCamera NinetyDegreeCamera(int width, int height) {
  return PinholeCamera(width, height, width / 2.0, width / 2.0, (width - 1) / 2.0,
                       (height - 1) / 2.0);
}

}  // namespace

bool LooksLikeSemanticNerf(const std::filesystem::path& root) {
  std::error_code error;
  return std::filesystem::is_directory(root / "rgb", error) &&
         std::filesystem::is_directory(root / "depth", error);
}

std::unique_ptr<Dataset> OpenSemanticNerf(const std::filesystem::path& root,
                                          const DatasetOpenOptions& options) {
  FileSequence sequence;
  sequence.layout = DatasetLayout::kReplicaSemanticNerf;
  sequence.root = DatasetFolder(root);
  RequireFolder(sequence.root / "rgb", "rgb images rgb/rgb_N.png");
  RequireFolder(sequence.root / "depth", "depth images depth/depth_N.png");
  std::vector<NumberedStream> streams = {
      {"rgb image", sequence.root / "rgb", "rgb_", {".png", ".jpg"}},
      {"depth image", sequence.root / "depth", "depth_", {".png"}}};
  const NumberedStream semantic_stream = {
      "semantic image", sequence.root / "semantic_class", "semantic_class_", {".png"}};
  sequence.has_semantics = HasNumberedFiles(semantic_stream);
  if (sequence.has_semantics) streams.push_back(semantic_stream);
  const NumberedFrames frames = MatchNumberedFiles(streams, Numbering::kContiguous);
  RGBDS_CHECK(!frames.numbers.empty(),
              "no frames in {}: expected rgb/rgb_0.png and depth/depth_0.png",
              sequence.root.string());
  if (frames.numbers.front() != 0) {
    spdlog::warn("{}: the first frame is rgb_{}; traj_w_c.txt line 1 is used for it",
                 sequence.root.string(), frames.numbers.front());
  }

  if (SettingsGiveCamera(options)) {
    sequence.camera = CameraFromSettings(options);
  } else {
    const cv::Mat first_depth = ReadImageUnchanged(frames.paths[1].front(), "depth image");
    sequence.camera = LayoutCamera(NinetyDegreeCamera(first_depth.cols, first_depth.rows),
                                   kMillimetresPerMetre, "the Semantic-NeRF 90-degree convention");
  }
  sequence.files_are_rgb = FilesAreRgb(options);
  for (std::size_t i = 0; i < frames.numbers.size(); ++i) {
    sequence.frames.push_back(
        {frames.paths[0][i], frames.paths[1][i], sequence.has_semantics ? frames.paths[2][i] : ""});
  }
  sequence.timestamps = TimestampsFromPositions(frames.numbers.size(), FramesPerSecond(options));
  sequence.ground_truth = PosesPerFrame(sequence.root / "traj_w_c.txt", frames.numbers.size());
  UsePaletteOfFolder(sequence.root, &sequence);
  return MakeFileSequenceDataset(std::move(sequence));
}

}  // namespace rgbds::io_internal
