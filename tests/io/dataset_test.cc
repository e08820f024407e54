#include "rgbds/io/dataset.h"

#include <functional>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "dataset_writers.h"
#include "io_test_support.h"

namespace rgbds {
namespace {

using namespace rgbds::test;

TEST(Dataset, LayoutNamesRoundTrip) {
  for (const DatasetLayout layout :
       {DatasetLayout::kAuto, DatasetLayout::kReplicaNice, DatasetLayout::kReplicaSemanticNerf,
        DatasetLayout::kReplicaSgs, DatasetLayout::kScanNet, DatasetLayout::kTum,
        DatasetLayout::kSevenScenes}) {
    EXPECT_EQ(ParseLayout(LayoutName(layout)), layout);
  }
  EXPECT_EQ(LayoutName(DatasetLayout::kSevenScenes), "7scenes");
  EXPECT_EQ(LayoutName(DatasetLayout::kReplicaSemanticNerf), "replica-semantic-nerf");
  EXPECT_RGBDS_ERROR(ParseLayout("replica"),
                     "dataset layout 'replica' is unknown, expected one "
                     "of auto, replica-nice");
}

TEST(Dataset, DetectsEveryLayout) {
  TempDir dir;
  WriteSemanticNerf(dir / "semantic_nerf", 1);
  WriteReplicaNice(dir / "nice" / "room0", 1, 1, dir / "nice");
  WriteSgs(dir / "sgs", 1);
  WriteScanNet(dir / "scannet", 1);
  WriteTum(dir / "tum", 1);
  WriteSevenScenes(dir / "seven", 1);
  EXPECT_EQ(DetectLayout(dir / "semantic_nerf"), DatasetLayout::kReplicaSemanticNerf);
  EXPECT_EQ(DetectLayout(dir / "nice"), DatasetLayout::kReplicaNice);
  EXPECT_EQ(DetectLayout(dir / "nice" / "room0"), DatasetLayout::kReplicaNice);
  EXPECT_EQ(DetectLayout(dir / "sgs"), DatasetLayout::kReplicaSgs);
  EXPECT_EQ(DetectLayout(dir / "scannet"), DatasetLayout::kScanNet);
  EXPECT_EQ(DetectLayout(dir / "tum"), DatasetLayout::kTum);
  EXPECT_EQ(DetectLayout(dir / "seven"), DatasetLayout::kSevenScenes);
  std::filesystem::create_directories(dir / "empty");
  EXPECT_RGBDS_ERROR(DetectLayout(dir / "empty"),
                     "cannot detect the dataset layout of " + (dir / "empty").string());
}

TEST(Dataset, LayoutFromOptionsThenSettings) {
  TempDir dir;
  WriteSemanticNerf(dir.path(), 2);
  // A Semantic-NeRF folder read as TUM fails for want of TUM's lists: the override was used.
  DatasetOpenOptions options;
  options.layout = DatasetLayout::kTum;
  const Settings tum_camera = SettingsWithCamera(PinholeCamera(kWidth, kHeight, 1, 1, 1, 1), 5000);
  options.settings = &tum_camera;
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "rgb.txt does not exist");
  Settings settings;
  settings.dataset.layout = "7scenes";
  options = {};
  options.settings = &settings;
  EXPECT_RGBDS_ERROR(OpenDataset(dir.path(), options), "frame-000000.color.png");
  settings.dataset.layout = "auto";
  EXPECT_EQ(OpenDataset(dir.path(), options)->layout(), DatasetLayout::kReplicaSemanticNerf);
  options.layout = DatasetLayout::kReplicaSemanticNerf;
  settings.dataset.layout = "tum";
  EXPECT_EQ(OpenDataset(dir.path(), options)->layout(), DatasetLayout::kReplicaSemanticNerf);
}

TEST(Dataset, GroundTruthTrajectorySkipsFramesWithout) {
  TempDir dir;
  WriteScanNet(dir.path(), 3, false);
  const auto dataset = OpenDataset(dir.path());
  const Trajectory trajectory = GroundTruthTrajectory(*dataset);
  ASSERT_EQ(trajectory.size(), 2u);
  EXPECT_EQ(trajectory[1].timestamp, dataset->timestamp(2));
  ExpectPoseNear(trajectory[1].T_world_cam, TestPose(2), 1e-12);
  // Layouts with one pose per frame evaluate against the per-frame ground truth.
  const Trajectory reference = dataset->ReferenceTrajectory();
  ASSERT_EQ(reference.size(), 2u);
  EXPECT_EQ(reference[1].timestamp, trajectory[1].timestamp);
  ExpectPoseNear(reference[1].T_world_cam, TestPose(2), 1e-12);
}

// The corpus of broken inputs: each case breaks a 3-frame Semantic-NeRF (or TUM) folder in one
// way; opening it or loading frame 1 must throw rgbds::Error naming the file.
struct BrokenInput {
  const char* name;
  std::function<void(const std::filesystem::path&)> break_it;
  std::string expected;  // in the message; "{root}" is replaced by the folder
  bool tum = false;
};

std::string Expand(std::string text, const std::filesystem::path& root) {
  const std::string key = "{root}";
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key)) {
    text.replace(at, key.size(), root.string());
  }
  return text;
}

class BrokenInputTest : public ::testing::TestWithParam<BrokenInput> {};

TEST_P(BrokenInputTest, ThrowsErrorNamingTheFile) {
  const BrokenInput& input = GetParam();
  TempDir dir;
  const std::filesystem::path root = dir / "seq";
  if (input.tum) {
    WriteTum(root, 3);
  } else {
    WriteSemanticNerf(root, 3);
  }
  input.break_it(root);
  const Settings tum_settings =
      SettingsWithCamera(PinholeCamera(kWidth, kHeight, 25, 25, 15, 11), 5000);
  DatasetOpenOptions options;
  if (input.tum) options.settings = &tum_settings;
  const std::string expected = Expand(input.expected, root);
  try {
    const auto dataset = OpenDataset(root, options);
    dataset->Load(1);
    ADD_FAILURE() << input.name << ": no error; expected one containing " << expected;
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos)
        << input.name << "\nmessage: " << error.what() << "\nexpected to contain: " << expected;
  }
}

void WriteImage(const std::filesystem::path& path, const cv::Mat& image) {
  ASSERT_TRUE(cv::imwrite(path.string(), image)) << path;
}

const BrokenInput kBrokenInputs[] = {
    {"missing_folder", [](const auto& root) { std::filesystem::remove_all(root); },
     "dataset folder {root} does not exist"},
    {"empty_folder",
     [](const auto& root) {
       std::filesystem::remove_all(root);
       std::filesystem::create_directories(root);
     },
     "cannot detect the dataset layout of {root}"},
    {"no_frames",
     [](const auto& root) {
       for (const char* folder : {"rgb", "depth", "semantic_class"}) {
         for (const auto& entry : std::filesystem::directory_iterator(root / folder)) {
           std::filesystem::remove(entry.path());
         }
       }
     },
     "no frames in {root}"},
    {"missing_rgb_in_the_middle",
     [](const auto& root) { std::filesystem::remove(root / "rgb/rgb_1.png"); },
     "missing rgb image of frame 1: {root}/rgb/rgb_1.png does not exist"},
    {"missing_depth_at_the_end",
     [](const auto& root) { std::filesystem::remove(root / "depth/depth_2.png"); },
     "missing depth image of frame 2: {root}/depth/depth_2.png"},
    {"truncated_rgb_png", [](const auto& root) { TruncateFile(root / "rgb/rgb_1.png"); },
     "cannot decode rgb image {root}/rgb/rgb_1.png (truncated or not an image)"},
    {"truncated_depth_png", [](const auto& root) { TruncateFile(root / "depth/depth_1.png"); },
     "cannot decode depth image {root}/depth/depth_1.png"},
    {"truncated_semantic_png",
     [](const auto& root) { TruncateFile(root / "semantic_class/semantic_class_1.png"); },
     "semantic_class_1.png"},
    {"eight_bit_depth",
     [](const auto& root) {
       WriteImage(root / "depth/depth_1.png", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(5)));
     },
     "depth image {root}/depth/depth_1.png is 8-bit single-channel, expected 16-bit "
     "single-channel"},
    {"three_channel_depth",
     [](const auto& root) {
       WriteImage(root / "depth/depth_1.png", cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(5)));
     },
     "depth image {root}/depth/depth_1.png is 8-bit 3-channel, expected 16-bit single-channel"},
    {"depth_smaller_than_rgb",
     [](const auto& root) { WriteDepthPattern(root / "depth/depth_1.png", 16, 12, 1); },
     "depth image {root}/depth/depth_1.png is 16x12, expected 32x24 (the camera from"},
    {"rgb_larger_than_depth",
     [](const auto& root) { WriteRgbPattern(root / "rgb/rgb_1.png", 64, 48, 1); },
     "rgb image {root}/rgb/rgb_1.png is 64x48, expected 32x24 like depth image "
     "{root}/depth/depth_1.png"},
    {"semantic_size_mismatch",
     [](const auto& root) {
       WriteLabelPattern(root / "semantic_class/semantic_class_1.png", 16, 12, 1);
     },
     "semantic image {root}/semantic_class/semantic_class_1.png is 16x12, expected 32x24"},
    {"semantic_id_beyond_the_palette_file",
     [](const auto& root) {
       WriteText(root / "semantic_palette.txt", "0 0 0 0 void\n1 9 9 9 wall\n");
     },
     "semantic image {root}/semantic_class/semantic_class_1.png holds class id 7 (at x 24, y 0), "
     "expected a class id 0..1 of the palette {root}/semantic_palette.txt"},
    {"semantic_id_beyond_the_default_palette",
     [](const auto& root) {
       WriteImage(root / "semantic_class/semantic_class_1.png",
                  cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(300)));
     },
     "semantic image {root}/semantic_class/semantic_class_1.png holds class id 300 (at x 0, y 0), "
     "expected a class id 0..255 of the default palette"},
    {"non_finite_pose",
     [](const auto& root) {
       WriteText(root / "traj_w_c.txt", MatrixLine(TestPose(0)) +
                                            "1 0 0 nan 0 1 0 0 0 0 1 0 0 0 0 1\n" +
                                            MatrixLine(TestPose(2)));
     },
     "{root}/traj_w_c.txt:2: pose has non-finite entries"},
    {"non_orthonormal_pose",
     [](const auto& root) {
       WriteText(root / "traj_w_c.txt", MatrixLine(TestPose(0)) + MatrixLine(TestPose(1)) +
                                            "1 0.2 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n");
     },
     "{root}/traj_w_c.txt:3: pose is not a rigid transform"},
    {"malformed_trajectory_line",
     [](const auto& root) {
       WriteText(
           root / "traj_w_c.txt",
           MatrixLine(TestPose(0)) + "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0\n" + MatrixLine(TestPose(2)));
     },
     "{root}/traj_w_c.txt:2: found 15 numbers, expected 16"},
    {"malformed_palette",
     [](const auto& root) { WriteText(root / "semantic_palette.txt", "1 2 3\n"); },
     "{root}/semantic_palette.txt:1: found 3 fields"},
    {"tum_unsorted_rgb",
     [](const auto& root) {
       WriteText(root / "rgb.txt", fmt::format("{1:.6f} rgb/{1:.6f}.png\n{0:.6f} rgb/{0:.6f}.png\n",
                                               TumRgbTime(0), TumRgbTime(1)));
     },
     "{root}/rgb.txt:2: timestamp 100.000000 is before", true},
    {"tum_duplicated_depth",
     [](const auto& root) {
       WriteText(root / "depth.txt", fmt::format("{0:.6f} depth/{0:.6f}.png\n{0:.6f} "
                                                 "depth/{0:.6f}.png\n",
                                                 TumDepthTime(0)));
     },
     "{root}/depth.txt:2: timestamp 100.005000 is equal to", true},
    {"tum_truncated_depth",
     [](const auto& root) {
       TruncateFile(root / fmt::format("depth/{:.6f}.png", TumDepthTime(1)));
     },
     "cannot decode depth image {root}/depth/100.038333.png", true},
    {"tum_non_finite_ground_truth",
     [](const auto& root) { WriteText(root / "groundtruth.txt", "100.0 0 0 inf 0 0 0 1\n"); },
     "{root}/groundtruth.txt:1: 'inf' is not finite", true},
};

INSTANTIATE_TEST_SUITE_P(Corpus, BrokenInputTest, ::testing::ValuesIn(kBrokenInputs),
                         [](const ::testing::TestParamInfo<BrokenInput>& param_info) {
                           return std::string(param_info.param.name);
                         });

}  // namespace
}  // namespace rgbds
