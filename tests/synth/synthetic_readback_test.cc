// The synthetic sequence read back through the ordinary dataset reader (layout detection, the
// Semantic-NeRF reader, the palette and settings files the generator writes beside the frames).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/settings.h"
#include "rgbds/io/dataset.h"
#include "rgbds/synth/synthetic_sequence.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

class SynthReadBack : public ::testing::Test {
 protected:
  static SyntheticOptions Options() {
    SyntheticOptions options;
    options.frames = 8;
    options.width = 240;
    options.height = 180;
    options.seed = 11;
    return options;
  }
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() /
                         ("rgbds_synth_readback_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    GenerateSyntheticSequence(*root_, Options());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path* root_;
};

fs::path* SynthReadBack::root_ = nullptr;

// Median |depth difference| (m) of frame `from` re-projected into frame `to`, on pixels whose
// 2x2 neighbourhood in `to` is smooth; all geometry comes from the reader (camera, poses, depth).
double MedianReprojectionDepthError(const Dataset& dataset, const FrameData& from,
                                    const FrameData& to, std::size_t* samples) {
  const PinholeCamera& camera = dataset.camera();
  const Pose T_to_from = to.T_world_cam->inverse() * *from.T_world_cam;
  std::vector<double> errors;
  for (int v = 0; v < from.depth.rows; v += 2) {
    for (int u = 0; u < from.depth.cols; u += 2) {
      const float depth = from.depth.at<float>(v, u);
      if (depth <= 0.0f) continue;
      const Eigen::Vector3d p_to = T_to_from * camera.BackProject(Eigen::Vector2d(u, v), depth);
      if (p_to.z() < 0.1) continue;
      const Eigen::Vector2d pixel = camera.Project(p_to);
      const int u0 = static_cast<int>(std::floor(pixel.x()));
      const int v0 = static_cast<int>(std::floor(pixel.y()));
      if (u0 < 0 || v0 < 0 || u0 + 1 >= to.depth.cols || v0 + 1 >= to.depth.rows) continue;
      const float d00 = to.depth.at<float>(v0, u0);
      const float d01 = to.depth.at<float>(v0, u0 + 1);
      const float d10 = to.depth.at<float>(v0 + 1, u0);
      const float d11 = to.depth.at<float>(v0 + 1, u0 + 1);
      const float lowest = std::min({d00, d01, d10, d11});
      const float highest = std::max({d00, d01, d10, d11});
      if (lowest <= 0.0f || highest - lowest > 0.02f * lowest) continue;  // an edge
      // Inverse depth is affine over a plane in the image: interpolate 1/z.
      const double a = pixel.x() - u0;
      const double b = pixel.y() - v0;
      const double inverse_depth =
          (1 - a) * (1 - b) / d00 + a * (1 - b) / d01 + (1 - a) * b / d10 + a * b / d11;
      const double observed = 1.0 / inverse_depth;
      if (observed < p_to.z() - 0.05) continue;  // occluded in `to`
      errors.push_back(std::abs(observed - p_to.z()));
    }
  }
  *samples = errors.size();
  if (errors.empty()) return 1e9;
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  return errors[errors.size() / 2];
}

TEST_F(SynthReadBack, GenericReaderDetectsTheLayoutAndReadsWhatWasRendered) {
  const SyntheticOptions options = Options();
  const std::unique_ptr<Dataset> dataset = OpenDataset(*root_);
  EXPECT_EQ(dataset->layout(), DatasetLayout::kReplicaSemanticNerf);
  ASSERT_EQ(dataset->size(), static_cast<std::size_t>(options.frames));
  ASSERT_TRUE(dataset->has_semantics());

  const PinholeCamera expected_camera = SyntheticCamera(options);
  EXPECT_EQ(dataset->camera().width(), expected_camera.width());
  EXPECT_EQ(dataset->camera().height(), expected_camera.height());
  EXPECT_DOUBLE_EQ(dataset->camera().fx(), expected_camera.fx());
  EXPECT_DOUBLE_EQ(dataset->camera().cy(), expected_camera.cy());

  const std::vector<Pose> poses = SyntheticTrajectory(options);
  const SemanticPalette palette = SyntheticPalette();
  for (std::size_t i = 0; i < dataset->size(); ++i) {
    ASSERT_TRUE(dataset->ground_truth(i).has_value());
    EXPECT_LT((dataset->ground_truth(i)->matrix() - poses[i].matrix()).cwiseAbs().maxCoeff(),
              1e-12);
    EXPECT_NEAR(dataset->timestamp(i), i / options.fps, 1e-12);
  }
  for (int id = 1; id < palette.size(); ++id) {
    EXPECT_EQ(dataset->palette().at(id).name, palette.at(id).name);
    EXPECT_EQ(dataset->palette().Color(id), palette.Color(id));
  }

  const FrameData frame = dataset->Load(3);
  ASSERT_EQ(frame.depth.type(), CV_32FC1);
  ASSERT_EQ(frame.semantic_ids.type(), CV_16UC1);
  double min_depth = 0.0;
  double max_depth = 0.0;
  cv::minMaxLoc(frame.depth, &min_depth, &max_depth);
  EXPECT_GT(min_depth, 0.05);  // a closed room: no missing depth without --noise
  EXPECT_LT(max_depth, 7.0);   // the room's diagonal bounds every depth
  // Semantic colours are the palette colours of the ids.
  const std::uint16_t id = frame.semantic_ids.at<std::uint16_t>(90, 120);
  const cv::Vec3b colour = frame.semantic_rgb.at<cv::Vec3b>(90, 120);
  EXPECT_GT(id, 0);
  EXPECT_EQ(colour[0], palette.Color(id)[0]);
  EXPECT_EQ(colour[1], palette.Color(id)[1]);
  EXPECT_EQ(colour[2], palette.Color(id)[2]);
}

TEST_F(SynthReadBack, DepthAndPosesFromTheReaderAgreeAcrossFrames) {
  const Settings settings = LoadSettings(*root_ / "settings.yaml");
  DatasetOpenOptions open_options;
  open_options.settings = &settings;
  const std::unique_ptr<Dataset> dataset = OpenDataset(*root_, open_options);
  for (std::size_t i = 0; i + 1 < dataset->size(); ++i) {
    std::size_t samples = 0;
    const double median_error =
        MedianReprojectionDepthError(*dataset, dataset->Load(i), dataset->Load(i + 1), &samples);
    SCOPED_TRACE("frames " + std::to_string(i) + " -> " + std::to_string(i + 1));
    EXPECT_GT(samples, 1000u);
    EXPECT_LT(median_error, 0.001);  // within 1 mm (the files store millimetres)
  }
}

}  // namespace
}  // namespace rgbds
