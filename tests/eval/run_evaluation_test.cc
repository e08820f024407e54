// `eval` on a run folder made here: a small Semantic-NeRF-layout dataset with known images and a
// run whose renders differ from it by known amounts, so every figure of metrics.json has a value
// worked out by hand.
#include "rgbds/eval/run_evaluation.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "expect_error.h"
#include "rgbds/core/settings.h"
#include "rgbds/eval/image_metrics.h"
#include "rgbds/eval/run_folder.h"
#include "rgbds/io/image_io.h"
#include "rgbds/io/undistortion.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 32;
constexpr int kHeight = 24;
constexpr int kFrames = 10;
constexpr double kFps = 30.0;

class RunEvaluationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("rgbds_run_evaluation_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    dataset_dir_ = root_ / "dataset";
    run_dir_ = root_ / "run";
    for (const char* folder : {"rgb", "depth", "semantic_class"}) {
      fs::create_directories(dataset_dir_ / folder);
    }
    fs::create_directories(run_dir_ / "renders");
    std::ofstream(dataset_dir_ / "semantic_palette.txt") << "# id r g b name\n"
                                                            "1 200 0 0 left\n"
                                                            "2 0 0 200 right\n";
    std::mt19937 random(5);
    std::uniform_int_distribution<int> grey(20, 200);
    std::ofstream poses(dataset_dir_ / "traj_w_c.txt");
    poses.precision(17);
    Trajectory truth;
    for (int i = 0; i < kFrames; ++i) {
      const Pose T_world_cam =
          MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitY())),
                   Eigen::Vector3d(0.1 * i, 0.02 * i * i, 0.3 * std::sin(i)));
      truth.push_back({i / kFps, T_world_cam});
      const Eigen::Matrix4d matrix = T_world_cam.matrix();
      for (int k = 0; k < 16; ++k) poses << matrix(k / 4, k % 4) << (k == 15 ? "\n" : " ");

      cv::Mat rgb(kHeight, kWidth, CV_8UC3);
      for (int v = 0; v < kHeight; ++v) {
        for (int u = 0; u < kWidth; ++u) {
          rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(grey(random), grey(random), grey(random));
        }
      }
      WriteRgbImage(dataset_dir_ / "rgb" / ("rgb_" + std::to_string(i) + ".png"), rgb);
      // Depth 1.5 m; the top-left 4x4 block has no measurement.
      cv::Mat depth(kHeight, kWidth, CV_32FC1, cv::Scalar(1.5f));
      depth(cv::Rect(0, 0, 4, 4)) = 0.0f;
      WriteDepthImage(dataset_dir_ / "depth" / ("depth_" + std::to_string(i) + ".png"), depth,
                      1000.0);
      // Class 1 on the left 16 columns, class 2 on the right 16.
      cv::Mat labels(kHeight, kWidth, CV_8UC1, cv::Scalar(2));
      labels(cv::Rect(0, 0, 16, kHeight)) = 1;
      WriteLabelImage(
          dataset_dir_ / "semantic_class" / ("semantic_class_" + std::to_string(i) + ".png"),
          labels);

      // Renders: every channel 10 grey levels brighter; depth 1 cm further everywhere; class 1
      // painted 4 columns too far to the right (a slightly off-palette red).
      cv::Mat rendered_rgb = rgb + cv::Scalar(10, 10, 10);
      WriteRgbImage(run_dir_ / "renders" / ("rgb_" + std::to_string(i) + ".png"), rendered_rgb);
      cv::Mat rendered_depth(kHeight, kWidth, CV_32FC1, cv::Scalar(1.51f));
      ASSERT_TRUE(
          cv::imwrite((run_dir_ / "renders" / ("depth_" + std::to_string(i) + ".tiff")).string(),
                      rendered_depth));
      cv::Mat semantic(kHeight, kWidth, CV_8UC3, cv::Scalar(0, 0, 200));
      semantic(cv::Rect(0, 0, 20, kHeight)) = cv::Scalar(190, 5, 0);
      WriteRgbImage(run_dir_ / "renders" / ("semantic_" + std::to_string(i) + ".png"), semantic);
    }
    poses.close();
    // The estimate: the ground truth moved by an arbitrary rigid transform.
    const Pose motion =
        MakePose(Eigen::Quaterniond(0.4, -0.2, 0.8, 0.1), Eigen::Vector3d(3, -1, 2));
    Trajectory estimate = truth;
    for (StampedPose& pose : estimate) pose.T_world_cam = motion * pose.T_world_cam;
    WriteTumTrajectory(run_dir_ / "trajectory.txt", estimate);
    WriteTumTrajectory(run_dir_ / "keyframes.txt", {estimate[0], estimate[3], estimate[6]});
    std::ofstream(run_dir_ / "timing.json")
        << R"({"tracking_ms": [10, 30, 20], "mapping_iterations": 200, "mapping_seconds": 4,
              "frames": 10})";
  }
  void TearDown() override { fs::remove_all(root_); }

  fs::path root_, dataset_dir_, run_dir_;
};

TEST_F(RunEvaluationTest, MetricsJsonHoldsTheHandComputedFigures) {
  const std::unique_ptr<Dataset> dataset = OpenDataset(dataset_dir_);
  const RunFolder run = RunFolder::Read(run_dir_);
  const RunEvaluation evaluation = EvaluateRun(run, *dataset);
  const nlohmann::json& metrics = evaluation.metrics;

  const nlohmann::json& trajectory = metrics["trajectory"];
  EXPECT_EQ(trajectory["associated_poses"], kFrames);
  EXPECT_EQ(trajectory["alignment"], "se3");
  EXPECT_LT(trajectory["ate_cm"]["rmse"].get<double>(), 1e-7);  // 1e-9 m
  EXPECT_LT(trajectory["ate_cm"]["max"].get<double>(), 1e-7);
  EXPECT_LT(trajectory["rpe_frames"]["translation_cm"]["rmse"].get<double>(), 1e-7);
  EXPECT_LT(trajectory["rpe_frames"]["rotation_deg"]["rmse"].get<double>(), 1e-6);

  const nlohmann::json& timing = metrics["timing"];
  EXPECT_DOUBLE_EQ(timing["tracking_ms_median"].get<double>(), 20.0);
  EXPECT_DOUBLE_EQ(timing["tracking_fps"].get<double>(), 50.0);
  EXPECT_DOUBLE_EQ(timing["mapping_iterations_per_second"].get<double>(), 50.0);
  EXPECT_DOUBLE_EQ(timing["mapping_fps"].get<double>(), 2.5);

  // PSNR of a uniform error of 10/255: 10 log10(255^2 / 10^2).
  const double expected_psnr = 10.0 * std::log10(255.0 * 255.0 / 100.0);
  // Depth: 1 cm on each of the 32*24 - 16 valid pixels. Unmasked (the reference code's figure), the
  // 16 pixels without ground truth count with their full rendered depth of 151 cm.
  const double pixels = kWidth * kHeight;
  const double expected_unmasked_cm = ((pixels - 16.0) * 1.0 + 16.0 * 151.0) / pixels;
  // Semantics per frame: class 1 TP 16 columns, FP 4, FN 0 -> IoU 0.8; class 2 TP 12, FN 4 ->
  // IoU 0.75; mIoU 0.775; pixel accuracy 28 / 32 columns.
  struct Expected {
    const char* protocol;
    std::vector<std::size_t> frames;
  };
  for (const Expected& expected :
       {Expected{"every-5", {0, 5}}, Expected{"non-keyframes", {1, 2, 4, 5, 7, 8, 9}}}) {
    SCOPED_TRACE(expected.protocol);
    const nlohmann::json& images = metrics["images"][expected.protocol];
    EXPECT_EQ(images["protocol"], expected.protocol);
    EXPECT_EQ(images["frames"].get<std::vector<std::size_t>>(), expected.frames);
    EXPECT_EQ(images["rendered_frames"], expected.frames.size());
    EXPECT_TRUE(images["missing_renders"].empty());
    EXPECT_NEAR(images["psnr_db"].get<double>(), expected_psnr, 1e-9);
    EXPECT_NEAR(images["psnr_valid_depth_db"].get<double>(), expected_psnr, 1e-9);
    EXPECT_NEAR(images["depth_l1_cm"].get<double>(), 1.0, 1e-4);
    EXPECT_NEAR(images["depth_l1_unmasked_cm"].get<double>(), expected_unmasked_cm, 1e-4);
    EXPECT_TRUE(images["lpips"].is_null());
    EXPECT_TRUE(images.contains("lpips_note"));
    // SSIM in both conventions: the means over the protocol's frames of the library's
    // ComputeSsim (checked against brute force and closed forms in image_metrics_test.cc), with
    // "ssim" the valid-window one and "ssim_3dgs" the zero-padded one of 3DGS's scripts.
    double ssim_sum = 0.0, ssim_3dgs_sum = 0.0;
    for (const std::size_t index : expected.frames) {
      const cv::Mat rendered = run.LoadRgbRender(index);
      const cv::Mat reference = dataset->Load(index).rgb;
      SsimOptions options;
      ssim_sum += ComputeSsim(rendered, reference, options);
      options.border = SsimBorder::kZeroPadded;
      ssim_3dgs_sum += ComputeSsim(rendered, reference, options);
    }
    const double frames = static_cast<double>(expected.frames.size());
    EXPECT_NEAR(images["ssim"].get<double>(), ssim_sum / frames, 1e-12);
    EXPECT_NEAR(images["ssim_3dgs"].get<double>(), ssim_3dgs_sum / frames, 1e-12);
    EXPECT_GT(std::abs(ssim_sum - ssim_3dgs_sum) / frames, 1e-4)  // 7e-4 here
        << "the two conventions should differ on these images";
    EXPECT_GT(images["ssim"].get<double>(), 0.0);
    EXPECT_LT(images["ssim"].get<double>(), 1.0);
    const nlohmann::json& semantic = images["semantic"];
    EXPECT_NEAR(semantic["miou"].get<double>(), 0.775, 1e-12);
    EXPECT_NEAR(semantic["pixel_accuracy"].get<double>(), 28.0 / 32.0, 1e-12);
    EXPECT_EQ(semantic["classes_in_mean"], 2);
  }
  EXPECT_EQ(metrics["unknown_semantic_colour_pixels"], 0);
  EXPECT_TRUE(evaluation.warnings.empty());

  // The file written is the same JSON and replaces an earlier one atomically.
  WriteMetricsJson(run_dir_ / "metrics.json", metrics);
  std::ifstream file(run_dir_ / "metrics.json");
  EXPECT_EQ(nlohmann::json::parse(file), metrics);
  EXPECT_FALSE(fs::exists(run_dir_ / "metrics.json.tmp"));
}

TEST_F(RunEvaluationTest, MissingRendersAndKeyframesAreReportedNotHidden) {
  fs::remove(run_dir_ / "renders" / "rgb_5.png");
  fs::remove(run_dir_ / "keyframes.txt");
  const std::unique_ptr<Dataset> dataset = OpenDataset(dataset_dir_);
  RunEvaluationOptions options;
  options.protocols = {EvaluationProtocol::Parse("every-5"),
                       EvaluationProtocol::Parse("keyframes")};
  const RunEvaluation evaluation = EvaluateRun(RunFolder::Read(run_dir_), *dataset, options);
  const nlohmann::json& every5 = evaluation.metrics["images"]["every-5"];
  EXPECT_EQ(every5["rendered_frames"], 1);
  EXPECT_EQ(every5["missing_renders"].get<std::vector<std::size_t>>(), std::vector<std::size_t>{5});
  EXPECT_TRUE(evaluation.metrics["images"]["keyframes"].contains("note"));
  ASSERT_EQ(evaluation.warnings.size(), 1u);
  EXPECT_NE(evaluation.warnings[0].find("1 of 2 frames have no rgb render"), std::string::npos);
}

TEST_F(RunEvaluationTest, TrajectoryOnlyRunNeedsNoRenders) {
  fs::remove_all(run_dir_ / "renders");
  const std::unique_ptr<Dataset> dataset = OpenDataset(dataset_dir_);
  const RunEvaluation evaluation = EvaluateRun(RunFolder::Read(run_dir_), *dataset);
  EXPECT_TRUE(evaluation.metrics["images"].is_null());
  EXPECT_NE(evaluation.metrics["images_note"].get<std::string>().find("no renders/"),
            std::string::npos);
}

// A camera with lens distortion: the renders are pinhole images of its undistorted twin, so the
// ground truth is undistorted before the comparison and the pixels without a source are left
// out; metrics.json says so.
TEST_F(RunEvaluationTest, ADistortedCameraIsEvaluatedInItsUndistortedTwin) {
  const Settings settings = ParseSettings(R"(%YAML:1.0
File.version: "1.0"
Camera.type: "PinHole"
Camera1.fx: 16.0
Camera1.fy: 16.0
Camera1.cx: 15.5
Camera1.cy: 11.5
Camera1.k1: 0.3
Camera1.k2: 0.0
Camera1.p1: 0.0
Camera1.p2: 0.0
Camera.width: 32
Camera.height: 24
Camera.fps: 30
RGBD.DepthMapFactor: 1000.0
)",
                                          "distorted.yaml");
  DatasetOpenOptions open;
  open.settings = &settings;
  const std::unique_ptr<Dataset> dataset = OpenDataset(dataset_dir_, open);
  const Undistorter undistorter(dataset->camera());
  ASSERT_GT(kWidth * kHeight - undistorter.valid_pixels(), 0u);
  // Renders: the undistorted ground truth, 10 grey levels brighter inside the mask, garbage
  // outside it.
  for (int i = 0; i < kFrames; ++i) {
    const cv::Mat truth = undistorter.Colour(dataset->Load(i).rgb);
    cv::Mat rendered = truth + cv::Scalar(10, 10, 10);
    rendered.setTo(cv::Scalar(255, 0, 255), undistorter.mask() == 0);
    WriteRgbImage(run_dir_ / "renders" / ("rgb_" + std::to_string(i) + ".png"), rendered);
  }
  const RunEvaluation evaluation = EvaluateRun(RunFolder::Read(run_dir_), *dataset);
  const nlohmann::json& undistortion = evaluation.metrics["undistortion"];
  EXPECT_TRUE(undistortion["applied"].get<bool>());
  EXPECT_EQ(undistortion["masked_pixels"].get<std::size_t>(),
            kWidth * kHeight - undistorter.valid_pixels());
  EXPECT_DOUBLE_EQ(undistortion["k1"].get<double>(), 0.3);
  const double expected_psnr = 10.0 * std::log10(255.0 * 255.0 / 100.0);
  const nlohmann::json& every5 = evaluation.metrics["images"]["every-5"];
  EXPECT_NEAR(every5["psnr_db"].get<double>(), expected_psnr, 1e-9);
  // The undistorted depth is missing outside the mask (and where the input had none).
  EXPECT_NEAR(every5["depth_l1_cm"].get<double>(), 1.0, 1e-4);

  // An undistorted camera records that nothing was undistorted.
  const std::unique_ptr<Dataset> plain = OpenDataset(dataset_dir_);
  EXPECT_FALSE(EvaluateRun(RunFolder::Read(run_dir_), *plain)
                   .metrics["undistortion"]["applied"]
                   .get<bool>());
}

TEST_F(RunEvaluationTest, TheRunsExposureModeIsRecordedWithHowRendersUseIt) {
  const std::unique_ptr<Dataset> dataset = OpenDataset(dataset_dir_);
  // timing.json of the fixture has no exposure field: an older run, taken as off.
  EXPECT_EQ(EvaluateRun(RunFolder::Read(run_dir_), *dataset).metrics["exposure"]["mode"], "off");
  std::ofstream(run_dir_ / "timing.json")
      << R"({"mapping_iterations": 200, "exposure": "channel"})";
  const nlohmann::json exposure =
      EvaluateRun(RunFolder::Read(run_dir_), *dataset).metrics["exposure"];
  EXPECT_EQ(exposure["mode"], "channel");
  EXPECT_NE(exposure["note"].get<std::string>().find("keyframe nearest in time"),
            std::string::npos);
  std::ofstream(run_dir_ / "timing.json") << R"({"exposure": "auto"})";
  EXPECT_ERROR_MENTIONS(RunFolder::Read(run_dir_), "timing.json", "'exposure' is \"auto\"");
}

TEST_F(RunEvaluationTest, BadInputIsAnErrorNamingIt) {
  const std::unique_ptr<Dataset> dataset = OpenDataset(dataset_dir_);
  // A render of the wrong size.
  WriteRgbImage(run_dir_ / "renders" / "rgb_0.png", cv::Mat(10, 12, CV_8UC3, cv::Scalar(1)));
  EXPECT_ERROR_MENTIONS(EvaluateRun(RunFolder::Read(run_dir_), *dataset), "12x10", "32x24");
  // A missing LPIPS model is reported before any work is done.
  RunEvaluationOptions options;
  options.lpips_model = root_ / "no_lpips.onnx";
  EXPECT_ERROR_MENTIONS(EvaluateRun(RunFolder::Read(run_dir_), *dataset, options), "no_lpips.onnx");
  // A trajectory with a duplicated timestamp.
  Trajectory duplicated = ReadTumTrajectory(run_dir_ / "trajectory.txt");
  duplicated[2].timestamp = duplicated[1].timestamp;
  WriteTumTrajectory(run_dir_ / "trajectory.txt", duplicated);
  EXPECT_ERROR_MENTIONS(EvaluateRun(RunFolder::Read(run_dir_), *dataset), "trajectory.txt",
                        "pose 2");
}

}  // namespace
}  // namespace rgbds
