#include "sgs_reader.h"

#include <spdlog/spdlog.h>

#include "file_sequence_dataset.h"
#include "numbered_files.h"
#include "rgbds/core/error.h"

namespace rgbds::io_internal {

bool LooksLikeSgs(const std::filesystem::path& root) {
  std::error_code error;
  return std::filesystem::is_directory(root / "frames", error) &&
         std::filesystem::is_directory(root / "depths", error);
}

std::unique_ptr<Dataset> OpenSgs(const std::filesystem::path& root,
                                 const DatasetOpenOptions& options) {
  FileSequence sequence;
  sequence.layout = DatasetLayout::kReplicaSgs;
  sequence.root = DatasetFolder(root);
  RGBDS_CHECK(SettingsGiveCamera(options),
              "SGS-SLAM layout needs a settings file with camera intrinsics (its releases disagree "
              "on resolution and depth scale: 640x480 / 1000 vs 1200x680 / 6553.5); dataset {}",
              sequence.root.string());
  RequireFolder(sequence.root / "frames", "rgb images frames/frame*.png");
  RequireFolder(sequence.root / "depths", "depth images depths/depth*.png");
  std::vector<NumberedStream> streams = {
      {"rgb image", sequence.root / "frames", "frame", {".png", ".jpg"}},
      {"depth image", sequence.root / "depths", "depth", {".png"}}};
  const NumberedStream semantic_stream = {
      "semantic image", sequence.root / "semantics_id", "semantic", {".png"}};
  sequence.has_semantics = HasNumberedFiles(semantic_stream);
  if (sequence.has_semantics) streams.push_back(semantic_stream);
  const NumberedFrames frames = MatchNumberedFiles(streams, Numbering::kContiguous);
  RGBDS_CHECK(!frames.numbers.empty(),
              "no frames in {}: expected frames/frame*.png and depths/depth*.png",
              sequence.root.string());

  sequence.camera = CameraFromSettings(options);
  sequence.files_are_rgb = FilesAreRgb(options);
  for (std::size_t i = 0; i < frames.numbers.size(); ++i) {
    sequence.frames.push_back(
        {frames.paths[0][i], frames.paths[1][i], sequence.has_semantics ? frames.paths[2][i] : ""});
  }
  // SGS-SLAM pairs the k-th sorted image with line k of traj.txt, whatever the first number is.
  sequence.timestamps = TimestampsFromPositions(frames.numbers.size(), FramesPerSecond(options));
  sequence.ground_truth = PosesPerFrame(sequence.root / "traj.txt", frames.numbers.size());
  UsePaletteOfFolder(sequence.root, &sequence);
  return MakeFileSequenceDataset(std::move(sequence));
}

}  // namespace rgbds::io_internal
