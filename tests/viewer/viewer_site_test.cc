#include "rgbds/viewer/viewer_site.h"

#include <cmath>
#include <cstring>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_ply.h"
#include "rgbds/io/dataset.h"
#include "rgbds/io/trajectory_io.h"
#include "rgbds/synth/synthetic_sequence.h"
#include "viewer_test_support.h"

namespace rgbds::viewer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

float FloatAt(const std::string& bytes, std::size_t offset) {
  float value = 0.0f;
  std::memcpy(&value, bytes.data() + offset, sizeof(float));
  return value;
}

std::uint8_t ByteAt(const std::string& bytes, std::size_t offset) {
  return static_cast<std::uint8_t>(bytes[offset]);
}

TEST(EncodeSplat, WritesThe32ByteRecordOfEachGaussian) {
  GaussianModel model(0, 10);
  model.Append(2);
  model.position_x = {1.5f, -2.0f};
  model.position_y = {0.25f, 3.0f};
  model.position_z = {4.0f, 0.5f};
  model.log_radius = {std::log(0.02f), std::log(0.5f)};
  model.opacity_logit = {0.0f, 100.0f};  // sigmoid: 0.5 and 1
  // colour = 0.5 + C0 f_dc: 0.5 -> 128; f_dc = 0.5 / C0 -> 1 -> 255; below 0 -> 0.
  const float up = static_cast<float>(0.5 / 0.28209479177387814);
  model.sh_dc = {0.0f, up, -up * 2.0f, up * 0.5f, 0.0f, 0.0f};
  model.semantic = {1.0f, 0.0f, 0.5f, 0.2f, 0.4f, 0.6f};

  const std::string splat = EncodeSplat(model);
  ASSERT_EQ(splat.size(), 2 * kSplatRecordBytes);
  EXPECT_EQ(FloatAt(splat, 0), 1.5f);
  EXPECT_EQ(FloatAt(splat, 4), 0.25f);
  EXPECT_EQ(FloatAt(splat, 8), 4.0f);
  for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(FloatAt(splat, 12 + 4 * axis), 0.02f, 1e-8);
  EXPECT_EQ(ByteAt(splat, 24), 128);
  EXPECT_EQ(ByteAt(splat, 25), 255);
  EXPECT_EQ(ByteAt(splat, 26), 0);
  EXPECT_EQ(ByteAt(splat, 27), 128);  // opacity 0.5
  EXPECT_EQ(ByteAt(splat, 28), 255);  // identity rotation, w first
  EXPECT_EQ(ByteAt(splat, 29), 128);
  EXPECT_EQ(ByteAt(splat, 30), 128);
  EXPECT_EQ(ByteAt(splat, 31), 128);
  EXPECT_EQ(FloatAt(splat, 32), -2.0f);
  EXPECT_NEAR(FloatAt(splat, 32 + 12), 0.5f, 1e-7);
  EXPECT_EQ(ByteAt(splat, 32 + 24), 191);  // 0.75 * 255 = 191.25
  EXPECT_EQ(ByteAt(splat, 32 + 27), 255);

  const std::string semantic = EncodeSemanticRgba(model);
  ASSERT_EQ(semantic.size(), 8u);
  EXPECT_EQ(ByteAt(semantic, 0), 255);
  EXPECT_EQ(ByteAt(semantic, 1), 0);
  EXPECT_EQ(ByteAt(semantic, 2), 128);
  EXPECT_EQ(ByteAt(semantic, 3), 255);
  EXPECT_EQ(ByteAt(semantic, 4), 51);
  EXPECT_EQ(ByteAt(semantic, 5), 102);
  EXPECT_EQ(ByteAt(semantic, 6), 153);
}

class ViewerSiteTest : public ::testing::Test {
 protected:
  void SetUp() override { run_ = MakeSmallRun(dir_.path()); }

  TempDir dir_;
  SmallRun run_;
};

TEST_F(ViewerSiteTest, HoldsThePageAndTheRunsData) {
  const ViewerSite site = ViewerSite::Build(run_.run_dir);
  EXPECT_TRUE(site.warnings().empty()) << site.warnings().front();
  for (const char* path : {"index.html", "scene.json", "gaussians.splat", "semantic.rgba",
                           "points.bin", "keyframes/0.png", "keyframes/1.png"}) {
    EXPECT_TRUE(site.Find(path).has_value()) << path;
  }
  EXPECT_FALSE(site.Find("keyframes/2.png").has_value());
  EXPECT_FALSE(site.Find("gaussians.ply").has_value());  // only converted data is served
  EXPECT_EQ(site.Find("index.html")->content_type, "text/html; charset=utf-8");

  const json scene = json::parse(*site.Find("scene.json")->bytes);
  EXPECT_EQ(scene, site.scene());
  EXPECT_EQ(scene["format"], "rgbds-viewer");
  EXPECT_EQ(scene["gaussians"]["count"], run_.model.size());
  EXPECT_EQ(site.Find("gaussians.splat")->bytes->size(), run_.model.size() * kSplatRecordBytes);
  EXPECT_EQ(*site.Find("gaussians.splat")->bytes, EncodeSplat(run_.model));
  EXPECT_EQ(scene["points"]["count"], 3);
  EXPECT_EQ(site.Find("points.bin")->bytes->size(), 3 * 3 * sizeof(float));
  EXPECT_EQ(FloatAt(*site.Find("points.bin")->bytes, 4 * 4), 2.5f);  // point 1's y

  // The dataset's camera (no map manifest in this run), the keyframes at frames 0 and 3.
  EXPECT_EQ(scene["camera"]["width"], 64);
  EXPECT_EQ(scene["camera"]["fx"], 32.0);
  ASSERT_EQ(scene["keyframes"].size(), 2u);
  EXPECT_EQ(scene["keyframes"][1]["frame"], 3);
  EXPECT_EQ(scene["keyframes"][1]["image"], "keyframes/1.png");
  const std::vector<double> pose = scene["keyframes"][1]["pose"];
  const Pose& expected = run_.poses[3];
  EXPECT_NEAR(pose[0], expected.translation().x(), 1e-12);
  EXPECT_NEAR(pose[2], expected.translation().z(), 1e-12);

  // The keyframe image is the dataset's frame 3.
  const std::string& png = *site.Find("keyframes/1.png")->bytes;
  const cv::Mat decoded =
      cv::imdecode(std::vector<unsigned char>(png.begin(), png.end()), cv::IMREAD_COLOR);
  ASSERT_EQ(decoded.cols, 64);
  ASSERT_EQ(decoded.rows, 48);
  cv::Mat rgb;
  cv::cvtColor(decoded, rgb, cv::COLOR_BGR2RGB);
  const auto dataset = OpenDataset(run_.dataset_dir);
  EXPECT_EQ(cv::norm(rgb, dataset->Load(3).rgb, cv::NORM_INF), 0.0);  // lossless

  // The ground truth equals the estimate here (the run's trajectory is the ground truth).
  const json& ground_truth = scene["trajectory"]["ground_truth"];
  ASSERT_TRUE(ground_truth.is_array());
  ASSERT_EQ(ground_truth.size(), scene["trajectory"]["estimated"].size());
  for (std::size_t i = 0; i < ground_truth.size(); ++i) {
    for (int k = 1; k < 4; ++k) {
      EXPECT_NEAR(ground_truth[i][k].get<double>(),
                  scene["trajectory"]["estimated"][i][k].get<double>(), 1e-9);
    }
  }

  // The legend: the classes whose colours the Gaussians carry (floor and wall), named.
  ASSERT_EQ(scene["classes"].size(), 2u);
  EXPECT_EQ(scene["classes"][0]["name"], "floor");
  EXPECT_EQ(scene["classes"][1]["name"], "wall");
  EXPECT_EQ(scene["classes"][0]["gaussians"], 2);
  EXPECT_EQ(scene["classes"][1]["gaussians"], 2);
}

TEST_F(ViewerSiteTest, AlignsTheGroundTruthToAnEstimateInAnotherFrame) {
  // The estimate expressed in a world rotated and shifted from the ground truth's.
  const Pose offset = MakePose(
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix(),
      Eigen::Vector3d(1.0, -2.0, 0.5));
  Trajectory estimate = ReadTumTrajectory(run_.run_dir / "trajectory.txt");
  for (StampedPose& pose : estimate) pose.T_world_cam = offset * pose.T_world_cam;
  WriteTumTrajectory(run_.run_dir / "trajectory.txt", estimate);

  const json scene = ViewerSite::Build(run_.run_dir).scene();
  const json& ground_truth = scene["trajectory"]["ground_truth"];
  ASSERT_EQ(ground_truth.size(), estimate.size());
  for (std::size_t i = 0; i < estimate.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(ground_truth[i][k + 1].get<double>(), estimate[i].T_world_cam.translation()[k],
                  1e-6);
    }
  }
}

TEST_F(ViewerSiteTest, IsViewableWithoutItsDataset) {
  fs::remove_all(run_.dataset_dir);
  const ViewerSite site = ViewerSite::Build(run_.run_dir);
  ASSERT_EQ(site.warnings().size(), 2u);  // no dataset; so no camera either (no manifest)
  EXPECT_NE(site.warnings()[0].find(run_.dataset_dir.string()), std::string::npos)
      << site.warnings()[0];
  const json& scene = site.scene();
  EXPECT_TRUE(scene["trajectory"]["ground_truth"].is_null());
  EXPECT_TRUE(scene["camera"].is_null());
  EXPECT_TRUE(scene["keyframes"][0]["image"].is_null());
  EXPECT_FALSE(site.Find("keyframes/0.png").has_value());
  EXPECT_TRUE(site.Find("gaussians.splat").has_value());
}

TEST_F(ViewerSiteTest, TakesTheDatasetGivenInsteadOfTheRecordedOne) {
  const fs::path moved = dir_.path() / "moved_dataset";
  fs::rename(run_.dataset_dir, moved);
  ViewerSiteOptions options;
  options.dataset_dir = moved;
  const ViewerSite site = ViewerSite::Build(run_.run_dir, options);
  EXPECT_TRUE(site.warnings().empty());
  EXPECT_TRUE(site.Find("keyframes/1.png").has_value());
}

TEST_F(ViewerSiteTest, RefusesAFolderWithoutAGaussianMap) {
  EXPECT_ERROR_MENTIONS(ViewerSite::Build(dir_.path() / "missing"), "missing", "does not exist");
  fs::remove(run_.run_dir / "gaussians.ply");
  EXPECT_ERROR_MENTIONS(ViewerSite::Build(run_.run_dir), "gaussians.ply", "no Gaussian map");
}

TEST_F(ViewerSiteTest, NamesATruncatedSparseMap) {
  const fs::path points = run_.run_dir / "points.ply";
  const auto size = fs::file_size(points);
  fs::resize_file(points, size - 5);
  EXPECT_ERROR_MENTIONS(ViewerSite::Build(run_.run_dir), "points.ply", "2 of 3 vertices");
}

TEST_F(ViewerSiteTest, ExportsEveryFileAndReplacesOnlyAnEarlierExport) {
  const ViewerSite site = ViewerSite::Build(run_.run_dir);
  const fs::path out = dir_.path() / "export";
  site.Export(out);
  for (const std::string& path : site.Paths()) {
    std::ifstream file(out / path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(file)),
                            std::istreambuf_iterator<char>());
    EXPECT_EQ(bytes, *site.Find(path)->bytes) << path;
  }
  // An earlier export is replaced as a whole (a stale file goes with it).
  std::ofstream(out / "stale.txt") << "from an earlier export";
  site.Export(out);
  EXPECT_FALSE(fs::exists(out / "stale.txt"));
  EXPECT_TRUE(fs::exists(out / "index.html"));

  // Any other folder is refused and left as it was.
  const fs::path other = dir_.path() / "other";
  fs::create_directories(other);
  std::ofstream(other / "notes.txt") << "mine";
  EXPECT_ERROR_MENTIONS(site.Export(other), "other", "not an earlier viewer export");
  EXPECT_TRUE(fs::exists(other / "notes.txt"));
  EXPECT_FALSE(fs::exists(other / "index.html"));
  EXPECT_ERROR_MENTIONS(site.Export(other / "notes.txt"), "notes.txt", "existing file");
  for (const auto& entry : fs::directory_iterator(dir_.path())) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp-"), std::string::npos) << entry.path();
  }
}

}  // namespace
}  // namespace rgbds::viewer
