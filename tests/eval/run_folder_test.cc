#include "rgbds/eval/run_folder.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "rgbds/core/error.h"
#include "rgbds/io/exr_io.h"
#include "rgbds/io/image_io.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

class RunFolderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("rgbds_run_folder_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "renders");
    Trajectory trajectory;
    for (int i = 0; i < 4; ++i) {
      trajectory.push_back({0.1 * i, MakePose(Eigen::Matrix3d::Identity(), {0.1 * i, 0, 0})});
    }
    WriteTumTrajectory(root_ / "trajectory.txt", trajectory);
    WriteTumTrajectory(root_ / "keyframes.txt", {trajectory[0], trajectory[2]});
  }
  void TearDown() override { fs::remove_all(root_); }

  void Write(const std::string& name, const std::string& text) {
    std::ofstream(root_ / name) << text;
  }

  std::string ErrorOf() {
    try {
      RunFolder::Read(root_);
    } catch (const Error& error) {
      return error.what();
    }
    return "";
  }

  fs::path root_;
};

TEST_F(RunFolderTest, ReadsTrajectoriesTimingAndRenders) {
  Write("timing.json",
        R"({"tracking_ms": [10, 20, 30.5], "mapping_iterations": 500, "mapping_seconds": 25,
            "frames": 4, "wall_seconds": 31.5, "peak_memory_mb": 812})");
  WriteRgbImage(root_ / "renders" / "rgb_2.png", cv::Mat(3, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::Mat depth(3, 4, CV_32FC1, cv::Scalar(1.2345f));
  ASSERT_TRUE(cv::imwrite((root_ / "renders" / "depth_2.tiff").string(), depth));
  WriteDepthImage(root_ / "renders" / "depth_3.png", depth, 1000.0);

  const RunFolder run = RunFolder::Read(root_);
  ASSERT_EQ(run.trajectory().size(), 4u);
  ASSERT_TRUE(run.keyframes().has_value());
  EXPECT_EQ(run.keyframes()->size(), 2u);
  ASSERT_TRUE(run.timing().has_value());
  EXPECT_EQ(run.timing()->tracking_ms, (std::vector<double>{10, 20, 30.5}));
  EXPECT_EQ(run.timing()->mapping_iterations, 500.0);
  EXPECT_EQ(run.timing()->peak_memory_mb, 812.0);
  EXPECT_FALSE(run.timing()->keyframes_mapped.has_value());
  EXPECT_TRUE(run.has_renders());

  EXPECT_EQ(run.LoadRgbRender(2).at<cv::Vec3b>(2, 3), cv::Vec3b(1, 2, 3));
  EXPECT_TRUE(run.LoadRgbRender(1).empty());
  EXPECT_FLOAT_EQ(run.LoadDepthRender(2, 1000.0).at<float>(1, 1), 1.2345f);  // float TIFF: exact
  EXPECT_FLOAT_EQ(run.LoadDepthRender(3, 1000.0).at<float>(1, 1), 1.235f);   // PNG: millimetres
  WriteDepthImage(root_ / "renders" / "depth_1.png", depth, 5000.0);
  // TUM's factor: round(1.2345 * 5000) = 6173 -> 1.2346 m.
  EXPECT_FLOAT_EQ(run.LoadDepthRender(1, 5000.0).at<float>(1, 1), 6173.0f / 5000.0f);
  cv::Mat exr_depth(3, 4, CV_32FC1, cv::Scalar(2.5f));
  WriteFloatExr(root_ / "renders" / "depth_3.exr", exr_depth);
  EXPECT_FLOAT_EQ(run.LoadDepthRender(3, 1000.0).at<float>(1, 1), 2.5f);  // EXR wins over PNG
  EXPECT_TRUE(run.LoadSemanticRender(2).empty());
}

TEST_F(RunFolderTest, BadFilesAreErrorsNamingThem) {
  Write("timing.json", R"({"mapping_seconds": "fast"})");
  EXPECT_NE(ErrorOf().find("timing.json: 'mapping_seconds'"), std::string::npos) << ErrorOf();
  Write("timing.json", R"({"tracking_ms": 12})");
  EXPECT_NE(ErrorOf().find("expected an array"), std::string::npos) << ErrorOf();
  Write("timing.json", R"({"tracking_ms": [1, -2]})");
  EXPECT_NE(ErrorOf().find("non-negative"), std::string::npos) << ErrorOf();
  Write("timing.json", "{not json");
  EXPECT_NE(ErrorOf().find("not valid JSON"), std::string::npos) << ErrorOf();
  fs::remove(root_ / "timing.json");

  ASSERT_TRUE(cv::imwrite((root_ / "renders" / "depth_0.tiff").string(),
                          cv::Mat(2, 2, CV_8UC1, cv::Scalar(3))));
  const RunFolder run = RunFolder::Read(root_);
  try {
    run.LoadDepthRender(0, 1000.0);
    FAIL() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("depth_0.tiff"), std::string::npos);
  }

  fs::remove(root_ / "trajectory.txt");
  EXPECT_NE(ErrorOf().find("trajectory.txt"), std::string::npos);
  EXPECT_THROW(RunFolder::Read(root_ / "missing"), Error);
}

}  // namespace
}  // namespace rgbds
