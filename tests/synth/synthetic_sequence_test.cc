#include "rgbds/synth/synthetic_sequence.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/core/units.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

// A folder unique to this process: ctest runs the tests of this file as parallel processes.
fs::path TestFolder(const std::string& name) {
  return fs::path(::testing::TempDir()) /
         ("rgbds_synth_" + std::to_string(::getpid()) + "_" + name);
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream content;
  content << file.rdbuf();
  return content.str();
}

// Relative path -> content of every file under `root`.
std::map<std::string, std::string> ReadTree(const fs::path& root) {
  std::map<std::string, std::string> tree;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file()) {
      tree[fs::relative(entry.path(), root).string()] = ReadBytes(entry.path());
    }
  }
  return tree;
}

std::vector<std::string> ReadLines(const fs::path& path) {
  std::ifstream file(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(file, line);) lines.push_back(line);
  return lines;
}

cv::Mat ReadImage(const fs::path& path) {
  cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(image.empty()) << path;
  return image;
}

struct SequenceFrame {
  cv::Mat rgb;    // CV_8UC3 as stored (RGB order read as if BGR: fine for comparisons)
  cv::Mat depth;  // CV_16UC1 millimetres
  cv::Mat class_ids;
};

SequenceFrame ReadFrame(const fs::path& root, int index) {
  const std::string n = std::to_string(index);
  return {ReadImage(root / "rgb" / ("rgb_" + n + ".png")),
          ReadImage(root / "depth" / ("depth_" + n + ".png")),
          ReadImage(root / "semantic_class" / ("semantic_class_" + n + ".png"))};
}

double Percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return std::nan("");
  const std::size_t k = static_cast<std::size_t>(fraction * (values.size() - 1));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

// A plain loop: GCC 12 warns falsely about Eigen's vectorised 4x4 reductions under AVX-512.
double MaxAbsDifference(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  double difference = 0.0;
  for (int k = 0; k < 16; ++k) difference = std::max(difference, std::abs(a(k) - b(k)));
  return difference;
}

double RotationAngleDegrees(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() * 180.0 / kPi;
}

// ---------------------------------------------------------------------------------------------
// Options, camera and path: no rendering.

TEST(SynthOptions, RejectsBadValuesWithTheOptionInTheMessage) {
  const auto expect_error = [](SyntheticOptions options, const std::string& fragment) {
    try {
      options.Check();
      ADD_FAILURE() << "no error for " << fragment;
    } catch (const Error& error) {
      EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
    }
  };
  SyntheticOptions options;
  options.width = 0;
  expect_error(options, "--width 0: expected a positive image width");
  options = {};
  options.height = -3;
  expect_error(options, "--height -3");
  options = {};
  options.frames = 0;
  expect_error(options, "--frames 0");
  options = {};
  options.fps = 0.0;
  expect_error(options, "--fps 0");
  options.fps = std::nan("");
  expect_error(options, "--fps nan");
  options = {};
  options.width = 100000;
  expect_error(options, "--width 100000");
  options = {};
  options.threads = -1;
  expect_error(options, "--threads -1");
  options = {};
  options.fx = -400.0;
  expect_error(options, "--fx -400 / --fy 0: expected a positive focal length");
  options = {};
  options.cx = 700.0;
  expect_error(options, "--cx 700: expected a principal point inside the 640-pixel-wide image");
  options = {};
  options.textures = "glossy";
  expect_error(options, "--textures 'glossy': expected blocky, smooth or soft");
  EXPECT_NO_THROW(SyntheticOptions().Check());
}

TEST(SynthOptions, GenerateChecksOptionsBeforeTouchingTheDisk) {
  const fs::path out = TestFolder("bad_options");
  fs::remove_all(out);
  SyntheticOptions options;
  options.frames = -1;
  EXPECT_THROW(GenerateSyntheticSequence(out, options), Error);
  EXPECT_FALSE(fs::exists(out));
}

TEST(SynthCamera, TakesTheGivenIntrinsicsAndDefaultsTheRest) {
  SyntheticOptions options;
  options.fx = 420.0;  // fy follows fx, the principal point stays at the centre
  PinholeCamera camera = SyntheticCamera(options);
  EXPECT_DOUBLE_EQ(camera.fx(), 420.0);
  EXPECT_DOUBLE_EQ(camera.fy(), 420.0);
  EXPECT_DOUBLE_EQ(camera.cx(), 319.5);
  EXPECT_DOUBLE_EQ(camera.cy(), 239.5);
  options.fy = 410.0;
  options.cx = 300.0;
  options.cy = 250.0;
  camera = SyntheticCamera(options);
  EXPECT_DOUBLE_EQ(camera.fy(), 410.0);
  EXPECT_DOUBLE_EQ(camera.cx(), 300.0);
  EXPECT_DOUBLE_EQ(camera.cy(), 250.0);
}

TEST(SynthCamera, FollowsTheSemanticNerfConvention) {
  const PinholeCamera camera = SyntheticCamera(SyntheticOptions());
  EXPECT_EQ(camera.width(), 640);
  EXPECT_EQ(camera.height(), 480);
  EXPECT_DOUBLE_EQ(camera.fx(), 320.0);
  EXPECT_DOUBLE_EQ(camera.fy(), 320.0);
  EXPECT_DOUBLE_EQ(camera.cx(), 319.5);
  EXPECT_DOUBLE_EQ(camera.cy(), 239.5);
}

TEST(SynthTrajectory, IsASmoothHandheldLoopThatReturnsToItsStart) {
  const SyntheticOptions options;  // the default sequence
  const std::vector<Pose> poses = SyntheticTrajectory(options);
  ASSERT_EQ(static_cast<int>(poses.size()), options.frames);

  double max_step = 0.0;
  double max_turn = 0.0;
  double max_acceleration = 0.0;
  double min_roll = 1e9, max_roll = -1e9, min_pitch = 1e9, max_pitch = -1e9;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Pose& pose = poses[i];
    EXPECT_TRUE(IsValidRigidTransform(pose.matrix(), 1e-9));
    // Inside the 5 x 4 x 2.6 m room, well away from the walls, floor and ceiling.
    const Eigen::Vector3d p = pose.translation();
    EXPECT_LT(std::abs(p.x()), 2.5 - 0.6);
    EXPECT_LT(std::abs(p.y()), 2.0 - 0.6);
    EXPECT_GT(p.z(), 1.0);
    EXPECT_LT(p.z(), 2.0);
    if (i + 1 < poses.size()) {
      max_step = std::max(max_step, (poses[i + 1].translation() - p).norm());
      max_turn = std::max(max_turn, RotationAngleDegrees(pose, poses[i + 1]));
    }
    if (i > 0 && i + 1 < poses.size()) {
      const Eigen::Vector3d second_difference =
          poses[i + 1].translation() - 2.0 * p + poses[i - 1].translation();
      max_acceleration = std::max(max_acceleration, second_difference.norm());
    }
    // Roll: angle of the camera x axis above the horizontal; pitch: of the optical axis.
    const double roll = std::asin(pose.rotation().col(0).z()) * 180.0 / kPi;
    const double pitch = std::asin(pose.rotation().col(2).z()) * 180.0 / kPi;
    min_roll = std::min(min_roll, roll);
    max_roll = std::max(max_roll, roll);
    min_pitch = std::min(min_pitch, pitch);
    max_pitch = std::max(max_pitch, pitch);
  }
  // 30 fps handheld: a few centimetres and at most ~2 degrees per frame, smoothly.
  EXPECT_LT(max_step, 0.04);
  EXPECT_GT(max_step, 0.005);
  EXPECT_LT(max_turn, 2.0);
  EXPECT_LT(max_acceleration, 0.005);
  // Full 6-DoF motion: some roll and a varying pitch.
  EXPECT_GT(max_roll - min_roll, 6.0);
  EXPECT_GT(max_pitch - min_pitch, 8.0);

  // The loop closes: the last frame is one ordinary step away from the first.
  EXPECT_LT((poses.back().translation() - poses.front().translation()).norm(), 0.04);
  EXPECT_LT(RotationAngleDegrees(poses.back(), poses.front()), 2.0);
  // ... after going all the way round: half-way the camera looks the other way.
  const Eigen::Vector3d first_view = poses.front().rotation().col(2);
  const Eigen::Vector3d half_way_view = poses[poses.size() / 2].rotation().col(2);
  EXPECT_LT(first_view.dot(half_way_view), -0.5);
}

TEST(SynthTrajectory, DoesNotDependOnTheSeedAndSamplesOneLoop) {
  SyntheticOptions a;
  a.frames = 12;
  SyntheticOptions b = a;
  b.seed = 99;
  const auto poses_a = SyntheticTrajectory(a);
  const auto poses_b = SyntheticTrajectory(b);
  for (int i = 0; i < a.frames; ++i)
    EXPECT_EQ(MaxAbsDifference(poses_a[i].matrix(), poses_b[i].matrix()), 0.0);
  // Fewer frames sample the same loop more coarsely.
  const auto dense = SyntheticTrajectory(SyntheticOptions());
  EXPECT_LT(MaxAbsDifference(poses_a[3].matrix(), dense[75].matrix()), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// A small rendered sequence shared by the tests below.

class SynthSequence : public ::testing::Test {
 protected:
  static SyntheticOptions SmallOptions() {
    SyntheticOptions options;
    options.frames = 12;
    options.width = 320;
    options.height = 240;
    options.seed = 7;
    return options;
  }

  static void SetUpTestSuite() {
    root_ = new fs::path(TestFolder("sequence"));
    fs::remove_all(*root_);
    stats_ = GenerateSyntheticSequence(*root_, SmallOptions());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
    root_ = nullptr;
  }

  static const fs::path& root() { return *root_; }

  static fs::path* root_;
  static SyntheticStats stats_;
};

fs::path* SynthSequence::root_ = nullptr;
SyntheticStats SynthSequence::stats_;

TEST_F(SynthSequence, WritesTheSemanticNerfReplicaLayout) {
  const SyntheticOptions options = SmallOptions();
  EXPECT_EQ(stats_.frames, options.frames);
  EXPECT_GT(stats_.frames_per_second, 0.0);
  for (int i = 0; i < options.frames; ++i) {
    const SequenceFrame frame = ReadFrame(root(), i);
    ASSERT_EQ(frame.rgb.type(), CV_8UC3);
    ASSERT_EQ(frame.depth.type(), CV_16UC1);
    ASSERT_EQ(frame.class_ids.type(), CV_8UC1);
    EXPECT_EQ(frame.rgb.size(), cv::Size(320, 240));
    EXPECT_EQ(frame.depth.size(), cv::Size(320, 240));
    EXPECT_EQ(frame.class_ids.size(), cv::Size(320, 240));
  }
  EXPECT_FALSE(fs::exists(root() / "rgb" / "rgb_12.png"));

  // traj_w_c.txt: one row-major camera-to-world matrix per line, at full precision.
  const std::vector<Pose> poses = SyntheticTrajectory(options);
  const auto lines = ReadLines(root() / "traj_w_c.txt");
  ASSERT_EQ(lines.size(), poses.size());
  for (std::size_t i = 0; i < lines.size(); ++i) {
    std::istringstream stream(lines[i]);
    Eigen::Matrix4d matrix;
    for (int k = 0; k < 16; ++k) ASSERT_TRUE(stream >> matrix(k / 4, k % 4)) << lines[i];
    EXPECT_EQ(MaxAbsDifference(matrix, poses[i].matrix()), 0.0) << i;  // round trip
  }

  // groundtruth.txt: TUM lines with timestamps index / fps.
  int pose_lines = 0;
  for (const std::string& line : ReadLines(root() / "groundtruth.txt")) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream stream(line);
    double timestamp = 0.0, tx = 0.0, ty = 0.0, tz = 0.0;
    ASSERT_TRUE(stream >> timestamp >> tx >> ty >> tz) << line;
    EXPECT_NEAR(timestamp, pose_lines / options.fps, 1e-6);
    EXPECT_NEAR(tx, poses[pose_lines].translation().x(), 1e-6);
    EXPECT_NEAR(tz, poses[pose_lines].translation().z(), 1e-6);
    ++pose_lines;
  }
  EXPECT_EQ(pose_lines, options.frames);

  // settings.yaml: the ORB-SLAM3 keys for this camera; integers as integers.
  const std::string settings = ReadBytes(root() / "settings.yaml");
  EXPECT_EQ(settings.rfind("%YAML:1.0\n", 0), 0u);
  for (const char* expected :
       {"File.version: \"1.0\"\n", "Camera.type: \"PinHole\"\n", "Camera1.fx: 160.0\n",
        "Camera1.fy: 160.0\n", "Camera1.cx: 159.5\n", "Camera1.cy: 119.5\n", "Camera.width: 320\n",
        "Camera.height: 240\n", "Camera.fps: 30\n", "Camera.RGB: 1\n",
        "RGBD.DepthMapFactor: 1000.0\n", "ORBextractor.nLevels: 8\n",
        "ORBextractor.iniThFAST: 20\n", "Dataset.layout: \"replica-semantic-nerf\"\n"}) {
    EXPECT_NE(settings.find(expected), std::string::npos) << expected << " in\n" << settings;
  }

  // The palette names every class id.
  const SemanticPalette palette = SyntheticPalette();
  EXPECT_EQ(palette.at(1).name, "floor");
  EXPECT_EQ(palette.at(2).name, "wall");
  EXPECT_EQ(palette.at(4).name, "table");
  EXPECT_TRUE(fs::is_regular_file(root() / "semantic_palette.txt"));
  const std::string palette_text = ReadBytes(root() / "semantic_palette.txt");
  for (const char* name :
       {"floor", "wall", "ceiling", "table", "box", "ball", "vase", "chair", "painting", "rug"}) {
    EXPECT_NE(palette_text.find(name), std::string::npos) << name;
  }
}

TEST_F(SynthSequence, SettingsReadBackThroughOrbSlam3sReaderAndOurs) {
  // ORB-SLAM3 reads its settings with cv::FileStorage, which is strict about int vs real.
  cv::FileStorage storage((root() / "settings.yaml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(storage.isOpened());
  EXPECT_TRUE(storage["Camera1.fx"].isReal());
  EXPECT_DOUBLE_EQ(storage["Camera1.fx"].real(), 160.0);
  EXPECT_DOUBLE_EQ(storage["Camera1.cy"].real(), 119.5);
  for (const char* key :
       {"Camera.width", "Camera.height", "Camera.fps", "Camera.RGB", "ORBextractor.nFeatures",
        "ORBextractor.nLevels", "ORBextractor.iniThFAST", "ORBextractor.minThFAST"}) {
    EXPECT_TRUE(storage[key].isInt()) << key;
  }
  for (const char* key :
       {"RGBD.DepthMapFactor", "Stereo.ThDepth", "Stereo.b", "ORBextractor.scaleFactor"}) {
    EXPECT_TRUE(storage[key].isReal()) << key;
  }
  EXPECT_EQ(storage["Camera.width"].operator int(), 320);
  EXPECT_EQ(storage["Camera.type"].string(), "PinHole");

  const Settings settings = LoadSettings(root() / "settings.yaml");
  EXPECT_TRUE(settings.warnings.empty());
  EXPECT_TRUE(settings.has_camera);
  EXPECT_DOUBLE_EQ(settings.camera.camera.fx(), 160.0);
  EXPECT_DOUBLE_EQ(settings.camera.camera.cx(), 159.5);
  EXPECT_EQ(settings.camera.camera.width(), 320);
  EXPECT_DOUBLE_EQ(settings.rgbd.depth_map_factor, 1000.0);
  EXPECT_EQ(settings.dataset.layout, "replica-semantic-nerf");
}

TEST_F(SynthSequence, SeesManyClassesNoVoidAndDepthInsideTheRoom) {
  const SyntheticOptions options = SmallOptions();
  const PinholeCamera camera = SyntheticCamera(options);
  const std::vector<Pose> poses = SyntheticTrajectory(options);
  std::vector<int> class_pixels(256, 0);
  for (int i = 0; i < options.frames; ++i) {
    const SequenceFrame frame = ReadFrame(root(), i);
    for (int v = 0; v < frame.depth.rows; v += 2) {
      for (int u = 0; u < frame.depth.cols; u += 2) {
        ++class_pixels[frame.class_ids.at<std::uint8_t>(v, u)];
        const double depth = frame.depth.at<std::uint16_t>(v, u) / 1000.0;
        ASSERT_GT(depth, 0.2) << "frame " << i << " pixel " << u << "," << v;
        // Back-projected, every pixel lies inside the room box (5 x 4 x 2.6 m).
        const Eigen::Vector3d p_world = poses[i] * camera.BackProject(Eigen::Vector2d(u, v), depth);
        EXPECT_LE(std::abs(p_world.x()), 2.5 + 0.002);
        EXPECT_LE(std::abs(p_world.y()), 2.0 + 0.002);
        EXPECT_GE(p_world.z(), -0.002);
        EXPECT_LE(p_world.z(), 2.6 + 0.002);
      }
    }
  }
  EXPECT_EQ(class_pixels[0], 0) << "void pixels inside the closed room";
  int classes_seen = 0;
  for (int id = 1; id < 256; ++id) classes_seen += class_pixels[id] > 0 ? 1 : 0;
  EXPECT_GE(classes_seen, 8);
}

// Back-projects frame i with its ground-truth pose into frame j and compares with frame j.
struct Correspondences {
  std::vector<double> depth_errors_mm;
  int class_agreements = 0;
  int class_comparisons = 0;
  int occluded = 0;
  double colour_error_sum = 0.0;
};

// True when the 3x3 neighbourhood of (u, v) is one surface: one class, no depth jump.
bool IsInteriorPixel(const SequenceFrame& frame, int u, int v) {
  if (u < 1 || v < 1 || u + 1 >= frame.depth.cols || v + 1 >= frame.depth.rows) return false;
  const std::uint8_t id = frame.class_ids.at<std::uint8_t>(v, u);
  const double depth = frame.depth.at<std::uint16_t>(v, u);
  for (int dv = -1; dv <= 1; ++dv) {
    for (int du = -1; du <= 1; ++du) {
      if (frame.class_ids.at<std::uint8_t>(v + dv, u + du) != id) return false;
      if (std::abs(frame.depth.at<std::uint16_t>(v + dv, u + du) - depth) > 0.03 * depth) {
        return false;
      }
    }
  }
  return true;
}

Correspondences Correspond(const SequenceFrame& from, const Pose& T_world_from,
                           const SequenceFrame& to, const Pose& T_world_to,
                           const PinholeCamera& camera) {
  Correspondences result;
  const Pose T_to_from = T_world_to.inverse() * T_world_from;
  for (int v = 1; v + 1 < from.depth.rows; ++v) {
    for (int u = 1; u + 1 < from.depth.cols; ++u) {
      if (!IsInteriorPixel(from, u, v)) continue;
      const double depth = from.depth.at<std::uint16_t>(v, u) / 1000.0;
      const Eigen::Vector3d p_to = T_to_from * camera.BackProject(Eigen::Vector2d(u, v), depth);
      if (p_to.z() < 0.1) continue;
      const Eigen::Vector2d pixel = camera.Project(p_to);
      const int u0 = static_cast<int>(std::floor(pixel.x()));
      const int v0 = static_cast<int>(std::floor(pixel.y()));
      if (u0 < 1 || v0 < 1 || u0 + 2 >= to.depth.cols || v0 + 2 >= to.depth.rows) continue;
      // Inverse depth is affine in the image over a plane, so interpolate 1/z.
      const double a = pixel.x() - u0;
      const double b = pixel.y() - v0;
      bool interior = true;
      double inverse_depth = 0.0;
      for (int k = 0; k < 4; ++k) {
        const int uk = u0 + (k & 1);
        const int vk = v0 + (k >> 1);
        interior = interior && IsInteriorPixel(to, uk, vk);
        const double weight = ((k & 1) ? a : 1.0 - a) * ((k >> 1) ? b : 1.0 - b);
        inverse_depth += weight * 1000.0 / to.depth.at<std::uint16_t>(vk, uk);
      }
      if (!interior) continue;
      const double observed = 1.0 / inverse_depth;
      if (observed < p_to.z() - 0.05) {  // something nearer hides the point in frame j
        ++result.occluded;
        continue;
      }
      result.depth_errors_mm.push_back(std::abs(observed - p_to.z()) * 1000.0);
      const int nearest_u = static_cast<int>(std::lround(pixel.x()));
      const int nearest_v = static_cast<int>(std::lround(pixel.y()));
      ++result.class_comparisons;
      if (from.class_ids.at<std::uint8_t>(v, u) ==
          to.class_ids.at<std::uint8_t>(nearest_v, nearest_u)) {
        ++result.class_agreements;
      }
      const cv::Vec3b c_from = from.rgb.at<cv::Vec3b>(v, u);
      const cv::Vec3b c_to = to.rgb.at<cv::Vec3b>(nearest_v, nearest_u);
      for (int c = 0; c < 3; ++c) result.colour_error_sum += std::abs(c_from[c] - c_to[c]) / 3.0;
    }
  }
  return result;
}

TEST_F(SynthSequence, DepthAndClassesAreGeometricallyConsistentAcrossFrames) {
  const SyntheticOptions options = SmallOptions();
  const PinholeCamera camera = SyntheticCamera(options);
  const std::vector<Pose> poses = SyntheticTrajectory(options);
  // Neighbouring frames (30 degrees apart round the loop) and the loop closure (last -> first).
  for (int i = 0; i < options.frames; ++i) {
    const int j = (i + 1) % options.frames;
    const Correspondences result =
        Correspond(ReadFrame(root(), i), poses[i], ReadFrame(root(), j), poses[j], camera);
    SCOPED_TRACE("frames " + std::to_string(i) + " -> " + std::to_string(j));
    ASSERT_GT(result.depth_errors_mm.size(), 0.2 * camera.width() * camera.height());
    // Millimetre quantisation of both depth maps bounds what can be expected.
    EXPECT_LT(Percentile(result.depth_errors_mm, 0.5), 0.5);
    EXPECT_LT(Percentile(result.depth_errors_mm, 0.95), 1.0);
    EXPECT_LT(Percentile(result.depth_errors_mm, 0.99), 1.5);
    EXPECT_GT(result.class_agreements, 0.999 * result.class_comparisons);
    // The texture is attached to the surfaces and Lambertian: the same point looks the same.
    EXPECT_LT(result.colour_error_sum / result.class_comparisons, 12.0);
  }
}

TEST_F(SynthSequence, SameSeedGivesIdenticalFilesWhateverTheThreadCount) {
  const fs::path again = TestFolder("sequence_again");
  fs::remove_all(again);
  SyntheticOptions options = SmallOptions();
  options.threads = 1;
  GenerateSyntheticSequence(again, options);
  const auto expected = ReadTree(root());
  const auto actual = ReadTree(again);
  EXPECT_EQ(actual.size(), expected.size());
  for (const auto& [name, content] : expected) {
    const auto found = actual.find(name);
    ASSERT_NE(found, actual.end()) << name;
    EXPECT_TRUE(found->second == content) << name << " differs";
  }
  fs::remove_all(again);
}

TEST_F(SynthSequence, AnotherSeedGivesAnotherScene) {
  const fs::path other = TestFolder("sequence_other_seed");
  fs::remove_all(other);
  SyntheticOptions options = SmallOptions();
  options.frames = 2;
  options.seed = 8;
  GenerateSyntheticSequence(other, options);
  for (int i = 0; i < options.frames; ++i) {
    const SequenceFrame a = ReadFrame(root(), i * 6);  // same phases: 12 vs 2 frames
    const SequenceFrame b = ReadFrame(other, i);
    cv::Mat difference;
    cv::absdiff(a.rgb, b.rgb, difference);
    EXPECT_GT(cv::mean(difference)[0], 5.0) << "colours/textures should change with the seed";
    EXPECT_GT(cv::countNonZero(a.class_ids != b.class_ids), 100) << "objects should move";
    // The room stays: where both views see floor, wall or ceiling, the depth is the same.
    int room_pixels = 0;
    int same_depth = 0;
    for (int v = 0; v < a.depth.rows; ++v) {
      for (int u = 0; u < a.depth.cols; ++u) {
        const int class_a = a.class_ids.at<std::uint8_t>(v, u);
        const int class_b = b.class_ids.at<std::uint8_t>(v, u);
        if (class_a < 1 || class_a > 3 || class_a != class_b) continue;
        ++room_pixels;
        same_depth += a.depth.at<std::uint16_t>(v, u) == b.depth.at<std::uint16_t>(v, u) ? 1 : 0;
      }
    }
    EXPECT_GT(room_pixels, a.depth.rows * a.depth.cols / 4);
    EXPECT_EQ(same_depth, room_pixels);
  }
  fs::remove_all(other);
}

// ---------------------------------------------------------------------------------------------

TEST(SynthDetail, EveryViewHasManyWellSpreadFastCorners) {
  const fs::path out = TestFolder("detail");
  fs::remove_all(out);
  SyntheticOptions options;  // 640 x 480
  options.frames = 4;        // phases 0, 1/4, 1/2, 3/4 of the loop
  GenerateSyntheticSequence(out, options);
  for (int i = 0; i < options.frames; ++i) {
    cv::Mat grey = cv::imread((out / "rgb" / ("rgb_" + std::to_string(i) + ".png")).string(),
                              cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(grey.empty());
    std::vector<cv::KeyPoint> corners;
    cv::FAST(grey, corners, /*threshold=*/20, /*nonmaxSuppression=*/true);
    std::vector<int> cells(64, 0);
    for (const cv::KeyPoint& corner : corners) {
      const int cx = std::min(7, static_cast<int>(corner.pt.x * 8 / grey.cols));
      const int cy = std::min(7, static_cast<int>(corner.pt.y * 8 / grey.rows));
      ++cells[cy * 8 + cx];
    }
    const int well_covered = static_cast<int>(
        std::count_if(cells.begin(), cells.end(), [](int count) { return count >= 3; }));
    EXPECT_GE(corners.size(), 500u) << "frame " << i;
    EXPECT_GE(well_covered, 56) << "frame " << i;
  }
  fs::remove_all(out);
}

TEST(SynthNoise, AddsKinectLikeDepthNoiseHolesAndImageNoiseDeterministically) {
  const fs::path clean_dir = TestFolder("noise_clean");
  const fs::path noisy_dir = TestFolder("noise_noisy");
  const fs::path noisy_again_dir = TestFolder("noise_noisy_again");
  for (const auto& dir : {clean_dir, noisy_dir, noisy_again_dir}) fs::remove_all(dir);
  SyntheticOptions options;
  options.frames = 4;
  options.width = 320;
  options.height = 240;
  GenerateSyntheticSequence(clean_dir, options);
  options.noise = true;
  GenerateSyntheticSequence(noisy_dir, options);
  options.threads = 1;
  GenerateSyntheticSequence(noisy_again_dir, options);
  EXPECT_TRUE(ReadTree(noisy_dir) == ReadTree(noisy_again_dir));

  for (int i = 0; i < options.frames; ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const SequenceFrame clean = ReadFrame(clean_dir, i);
    const SequenceFrame noisy = ReadFrame(noisy_dir, i);
    EXPECT_TRUE(cv::countNonZero(clean.class_ids != noisy.class_ids) == 0);
    const int pixels = clean.depth.rows * clean.depth.cols;
    int holes = 0;
    std::vector<double> relative_errors;  // |noisy - clean| / sigma(z)
    for (int v = 0; v < clean.depth.rows; ++v) {
      for (int u = 0; u < clean.depth.cols; ++u) {
        const double z = clean.depth.at<std::uint16_t>(v, u) / 1000.0;
        const double z_noisy = noisy.depth.at<std::uint16_t>(v, u) / 1000.0;
        if (z_noisy == 0.0) {
          ++holes;
          continue;
        }
        EXPECT_LE(z, 4.0005) << "depth beyond 4 m must be dropped";
        const double sigma = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
        relative_errors.push_back(std::abs(z_noisy - z) / std::max(sigma, 0.001));
      }
    }
    EXPECT_GT(holes, 0.005 * pixels);
    EXPECT_LT(holes, 0.4 * pixels);
    // Gaussian: the median |error| / sigma is 0.674 (blurred a little by millimetre rounding).
    EXPECT_NEAR(Percentile(relative_errors, 0.5), 0.674, 0.2);
    EXPECT_LT(Percentile(relative_errors, 0.999), 5.0);

    cv::Mat clean_rgb, noisy_rgb, difference;
    clean.rgb.convertTo(clean_rgb, CV_32FC3);
    noisy.rgb.convertTo(noisy_rgb, CV_32FC3);
    difference = noisy_rgb - clean_rgb;
    cv::Scalar mean, deviation;
    cv::meanStdDev(difference.reshape(1), mean, deviation);
    EXPECT_NEAR(mean[0], 0.0, 0.2);
    EXPECT_NEAR(deviation[0], 2.0, 0.3);  // sigma 2/255
  }
  for (const auto& dir : {clean_dir, noisy_dir, noisy_again_dir}) fs::remove_all(dir);
}

// ---------------------------------------------------------------------------------------------
// The output folder.

TEST(SynthOutputFolder, RefusesAnUnrelatedNonEmptyFolder) {
  const fs::path out = TestFolder("unrelated");
  fs::remove_all(out);
  fs::create_directories(out);
  std::ofstream(out / "notes.txt") << "precious";
  SyntheticOptions options;
  options.frames = 1;
  options.width = 32;
  options.height = 24;
  try {
    GenerateSyntheticSequence(out, options);
    ADD_FAILURE() << "an unrelated folder was overwritten";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(out.string()), std::string::npos) << error.what();
  }
  EXPECT_EQ(ReadBytes(out / "notes.txt"), "precious");
  EXPECT_FALSE(fs::exists(out / "rgb"));

  // A path that is a file is no folder, and nothing can be created below a file.
  EXPECT_THROW(GenerateSyntheticSequence(out / "notes.txt", options), Error);
  try {
    GenerateSyntheticSequence(out / "notes.txt" / "sequence", options);
    ADD_FAILURE() << "created a folder below a file";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("cannot create output folder"), std::string::npos)
        << error.what();
  }
  fs::remove_all(out);
}

TEST(SynthOutputFolder, ReplacesAnEarlierOutputButNotFilesAddedToIt) {
  const fs::path out = TestFolder("rerun");
  fs::remove_all(out);
  SyntheticOptions options;
  options.frames = 3;
  options.width = 32;
  options.height = 24;
  std::vector<std::pair<int, int>> progress;
  GenerateSyntheticSequence(out, options,
                            [&](int done, int total) { progress.emplace_back(done, total); });
  EXPECT_EQ(progress, (std::vector<std::pair<int, int>>{{1, 3}, {2, 3}, {3, 3}}));
  const auto first = ReadTree(out);

  // Re-running is idempotent, and a shorter sequence leaves no stale frames behind.
  GenerateSyntheticSequence(out, options);
  EXPECT_TRUE(ReadTree(out) == first);
  options.frames = 2;
  GenerateSyntheticSequence(out, options);
  EXPECT_FALSE(fs::exists(out / "rgb" / "rgb_2.png"));
  EXPECT_FALSE(fs::exists(out / "depth" / "depth_2.png"));
  EXPECT_EQ(ReadLines(out / "traj_w_c.txt").size(), 2u);

  // Something the generator did not write makes the folder foreign again.
  std::ofstream(out / "rgb" / "holiday.jpg") << "photo";
  try {
    GenerateSyntheticSequence(out, options);
    ADD_FAILURE() << "a foreign file was deleted";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("holiday.jpg"), std::string::npos) << error.what();
  }
  EXPECT_TRUE(fs::exists(out / "rgb" / "holiday.jpg"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace rgbds
