// gaussians.bin: the Gaussian map saved and restored exactly (renders, counts, keyframes,
// training state, continued training), and files that must be refused.
#include "rgbds/gaussian/gaussian_map_io.h"
#include "../support/test_files.h"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

constexpr int kMapIoWidth = 80;
constexpr int kMapIoHeight = 60;
const PinholeCamera kMapIoCamera(kMapIoWidth, kMapIoHeight, 60.0, 60.0, 39.5, 29.5);
constexpr float kPlaneDepth = 2.0f;

// A camera at x = `offset` looking along +z at a textured plane z = 2 (its images are consistent
// between keyframes: each pixel shows the plane point it sees). Semantic colour: red for x < 0.
Pose CameraPose(double offset) {
  return MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(offset, 0.02 * offset, 0.0));
}

ImagePyramidInput PlaneAt(const Pose& T_world_cam) {
  ImagePyramidInput images;
  images.rgb = cv::Mat(kMapIoHeight, kMapIoWidth, CV_8UC3);
  images.depth = cv::Mat(kMapIoHeight, kMapIoWidth, CV_32FC1, cv::Scalar(kPlaneDepth));
  images.semantic_rgb = cv::Mat(kMapIoHeight, kMapIoWidth, CV_8UC3);
  for (int v = 0; v < kMapIoHeight; ++v) {
    for (int u = 0; u < kMapIoWidth; ++u) {
      const Eigen::Vector3d p_world =
          T_world_cam * kMapIoCamera.BackProject(Eigen::Vector2d(u, v), kPlaneDepth);
      const double x = p_world.x();
      const double y = p_world.y();
      const bool dark =
          (static_cast<int>(std::floor(x * 8.0)) + static_cast<int>(std::floor(y * 8.0))) % 2 == 0;
      images.rgb.at<cv::Vec3b>(v, u) =
          cv::Vec3b(static_cast<std::uint8_t>(128 + 100 * std::sin(3.0 * x)),
                    static_cast<std::uint8_t>(128 + 100 * std::cos(2.0 * y)),
                    static_cast<std::uint8_t>(dark ? 50 : 210));
      images.semantic_rgb.at<cv::Vec3b>(v, u) =
          x < 0.0 ? cv::Vec3b(255, 0, 0) : cv::Vec3b(0, 0, 255);
    }
  }
  return images;
}

GaussianMapperOptions MapIoOptions() {
  GaussianMapperOptions options;
  options.threads = 1;
  options.seeding.stride = 4;
  options.densify.interval = 10;
  options.densify.gradient_threshold = 1e-4f;         // low, so that densification happens
  options.exposure.mode = ExposureMode::kPerChannel;  // saved and continued with the map
  return options;
}

const std::vector<double> kKeyframeOffsets = {0.0, 0.15, -0.12};

// A mapper with three keyframes trained for `iterations` (densified twice at 25).
std::unique_ptr<GaussianMapper> TrainedMapper(int iterations = 25) {
  auto mapper = std::make_unique<GaussianMapper>(kMapIoCamera, MapIoOptions());
  for (std::size_t k = 0; k < kKeyframeOffsets.size(); ++k) {
    const Pose pose = CameraPose(kKeyframeOffsets[k]);
    mapper->AddKeyframe(static_cast<std::uint32_t>(10 + k), pose, PlaneAt(pose));
  }
  mapper->Train(iterations);
  return mapper;
}

// Images of a saved keyframe, as a caller reloading them from the dataset would supply.
ImagePyramidInput ImagesOf(const GaussianKeyframeState& keyframe) {
  return PlaneAt(keyframe.T_world_cam);
}

const test::ScratchRoot& kMapIoScratch = test::RegisterScratchRoot("rgbds_gaussian_map_io");

fs::path MapIoFolder(const std::string& name) { return kMapIoScratch.Folder(name); }

using test::ErrorOf;
using test::ExpectContains;
using test::ReadBytes;
using test::WriteBytes;

double MaxDifference(const FloatImage& a, const FloatImage& b) {
  EXPECT_EQ(a.data.size(), b.data.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.data.size() && i < b.data.size(); ++i) {
    worst = std::max(worst, static_cast<double>(std::abs(a.data[i] - b.data[i])));
  }
  return worst;
}

void ExpectSameRender(const RenderOutput& a, const RenderOutput& b) {
  EXPECT_LE(MaxDifference(a.rgb, b.rgb), 1e-6);
  EXPECT_LE(MaxDifference(a.depth, b.depth), 1e-6);
  EXPECT_LE(MaxDifference(a.alpha, b.alpha), 1e-6);
  EXPECT_LE(MaxDifference(a.semantic, b.semantic), 1e-6);
}

void ExpectSameModel(const GaussianModel& a, const GaussianModel& b) {
  EXPECT_EQ(a.sh_degree(), b.sh_degree());
  EXPECT_EQ(a.position_x, b.position_x);
  EXPECT_EQ(a.position_y, b.position_y);
  EXPECT_EQ(a.position_z, b.position_z);
  EXPECT_EQ(a.log_radius, b.log_radius);
  EXPECT_EQ(a.opacity_logit, b.opacity_logit);
  EXPECT_EQ(a.sh_dc, b.sh_dc);
  EXPECT_EQ(a.sh_rest, b.sh_rest);
  EXPECT_EQ(a.semantic, b.semantic);
  EXPECT_EQ(a.anchor_keyframe, b.anchor_keyframe);
}

void ExpectSameKeyframes(const std::vector<GaussianKeyframeState>& a,
                         const std::vector<GaussianKeyframeState>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].id, b[k].id);
    EXPECT_TRUE(a[k].T_world_cam.matrix() == b[k].T_world_cam.matrix()) << "keyframe " << a[k].id;
    EXPECT_EQ(a[k].uses, b[k].uses);
    EXPECT_EQ(a[k].last_used, b[k].last_used);
    EXPECT_EQ(a[k].added_at, b[k].added_at);
    EXPECT_EQ(a[k].exposure.gain, b[k].exposure.gain);
    EXPECT_EQ(a[k].exposure.bias, b[k].exposure.bias);
    EXPECT_EQ(a[k].exposure.first, b[k].exposure.first);
    EXPECT_EQ(a[k].exposure.second, b[k].exposure.second);
    EXPECT_EQ(a[k].exposure.steps, b[k].exposure.steps);
  }
}

void ExpectSameTrainingState(const GaussianTrainingState& a, const GaussianTrainingState& b) {
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.gradient_sum, b.gradient_sum);
  EXPECT_EQ(a.visible_count, b.visible_count);
  EXPECT_EQ(a.last_visible, b.last_visible);
  EXPECT_EQ(a.random_state, b.random_state);
  EXPECT_EQ(a.seeded, b.seeded);
  EXPECT_EQ(a.cloned, b.cloned);
  EXPECT_EQ(a.split, b.split);
  EXPECT_EQ(a.pruned, b.pruned);
  EXPECT_EQ(a.contribution_max, b.contribution_max);
  EXPECT_EQ(a.contribution_views, b.contribution_views);
  EXPECT_EQ(a.pruned_contribution, b.pruned_contribution);
}

TEST(GaussianMapIo, SavesAndReadsBackEveryParameterExactly) {
  const auto mapper = TrainedMapper();
  ASSERT_GT(mapper->model().size(), 100u);
  ASSERT_GT(mapper->stats().cloned + mapper->stats().split, 0u) << "densification was not tested";
  const fs::path path = MapIoFolder("exact") / kGaussianMapFile;
  const GaussianMapInfo written = SaveGaussianMap(*mapper, path);
  EXPECT_EQ(written.gaussians, mapper->model().size());
  EXPECT_EQ(written.keyframes, 3u);
  EXPECT_EQ(written.iterations, 25);

  const GaussianMapData data = ReadGaussianMap(path);
  EXPECT_EQ(data.info.format_version, 4u);
  // The keyframes' exposures were trained (and so are not the identity) and are saved.
  for (const GaussianKeyframeState& keyframe : data.keyframes) {
    EXPECT_FALSE(keyframe.exposure.IsIdentity()) << "keyframe " << keyframe.id;
    EXPECT_GT(keyframe.exposure.steps, 0);
  }
  EXPECT_EQ(data.info.gaussians, mapper->model().size());
  EXPECT_EQ(data.info.keyframes, 3u);
  EXPECT_EQ(data.info.sh_degree, 0);
  EXPECT_TRUE(data.info.has_training_state);
  EXPECT_EQ(data.camera.width(), kMapIoWidth);
  EXPECT_EQ(data.camera.fx(), kMapIoCamera.fx());
  EXPECT_EQ(data.camera.cy(), kMapIoCamera.cy());
  ExpectSameModel(data.model, mapper->model());
  ExpectSameKeyframes(data.keyframes, mapper->KeyframeStates());
  ASSERT_TRUE(data.training.has_value());
  const GaussianTrainingState original = mapper->TrainingState();
  ExpectSameTrainingState(*data.training, original);
  EXPECT_EQ(data.training->optimizer_step, original.optimizer_step);
  EXPECT_GT(data.training->optimizer_step, 0);
  for (std::size_t s = 0; s < original.first_moment.size(); ++s) {
    EXPECT_EQ(data.training->first_moment[s], original.first_moment[s]) << "slot " << s;
    EXPECT_EQ(data.training->second_moment[s], original.second_moment[s]) << "slot " << s;
  }
}

TEST(GaussianMapIo, HigherShDegreesRoundTrip) {
  GaussianMapperOptions options = MapIoOptions();
  options.sh_degree = 2;
  GaussianMapper mapper(kMapIoCamera, options);
  mapper.AddKeyframe(3, CameraPose(0.0), PlaneAt(CameraPose(0.0)));
  mapper.Train(5);
  ASSERT_EQ(mapper.model().sh_rest.size(), mapper.model().size() * 3 * 8);
  const fs::path path = MapIoFolder("sh") / kGaussianMapFile;
  SaveGaussianMap(mapper, path);
  const GaussianMapData data = ReadGaussianMap(path);
  EXPECT_EQ(data.info.sh_degree, 2);
  ExpectSameModel(data.model, mapper.model());
}

TEST(GaussianMapIo, RestoredMapperRendersIdenticallyAndKeepsItsCounts) {
  const auto original = TrainedMapper();
  const fs::path path = MapIoFolder("restore") / kGaussianMapFile;
  SaveGaussianMap(*original, path);

  GaussianMapper restored(kMapIoCamera, MapIoOptions());
  RestoreGaussianMapper(ReadGaussianMap(path), ImagesOf, &restored);
  const GaussianMapperStats a = original->stats();
  const GaussianMapperStats b = restored.stats();
  EXPECT_EQ(b.keyframes, a.keyframes);
  EXPECT_EQ(b.gaussians, a.gaussians);
  EXPECT_EQ(b.iterations, a.iterations);
  EXPECT_EQ(b.seeded, a.seeded);
  EXPECT_EQ(b.cloned, a.cloned);
  EXPECT_EQ(b.split, a.split);
  EXPECT_EQ(b.pruned, a.pruned);
  EXPECT_EQ(b.keyframe_image_bytes, a.keyframe_image_bytes);
  ExpectSameModel(restored.model(), original->model());
  ExpectSameKeyframes(restored.KeyframeStates(), original->KeyframeStates());
  ExpectSameTrainingState(restored.TrainingState(), original->TrainingState());

  // A view between the keyframes, at full resolution and at a pyramid level.
  const Pose view = CameraPose(0.05);
  for (const PinholeCamera& camera : {kMapIoCamera, kMapIoCamera.PyramidLevel(1)}) {
    RenderOutput expected;
    RenderOutput actual;
    original->Render(camera, view, &expected);
    restored.Render(camera, view, &actual);
    ExpectSameRender(expected, actual);
  }

  // The model alone (render --map): a plain rasterizer over it gives the same images.
  PinholeCamera saved_camera;
  const GaussianModel model = ReadGaussianMapModel(path, &saved_camera);
  EXPECT_EQ(saved_camera.width(), kMapIoWidth);
  EXPECT_EQ(model.size(), original->model().size());
  const auto rasterizer = MakeCpuRasterizer(MapIoOptions().rasterizer);
  RenderOutput expected;
  RenderOutput actual;
  original->Render(saved_camera, view, &expected);
  rasterizer->Forward(model, RenderView{saved_camera, view.inverse()}, &actual);
  ExpectSameRender(expected, actual);
}

TEST(GaussianMapIo, ContinuedTrainingIsExactlyTheOriginalsContinuation) {
  const auto original = TrainedMapper();
  const fs::path path = MapIoFolder("continue") / kGaussianMapFile;
  SaveGaussianMap(*original, path);
  GaussianMapper restored(kMapIoCamera, MapIoOptions());
  RestoreGaussianMapper(ReadGaussianMap(path), ImagesOf, &restored);

  // The model, the optimiser's step and moments, the densification statistics and the sampler
  // are all restored: training past a densification (every 30 iterations here) gives the same
  // losses, counts and parameters, to the last bit.
  for (int step = 0; step < 40; ++step) {
    const TrainingLossTerms expected = original->Step();
    const TrainingLossTerms actual = restored.Step();
    ASSERT_EQ(actual.total, expected.total) << "step " << step;
    ASSERT_EQ(actual.rgb, expected.rgb) << "step " << step;
    ASSERT_EQ(actual.depth, expected.depth) << "step " << step;
    ASSERT_EQ(actual.semantic, expected.semantic) << "step " << step;
    ASSERT_EQ(restored.stats().last_level, original->stats().last_level) << "step " << step;
  }
  for (const GaussianKeyframeState& keyframe : original->KeyframeStates()) {
    EXPECT_EQ(restored.KeyframeUses(keyframe.id), keyframe.uses) << "keyframe " << keyframe.id;
  }
  EXPECT_EQ(restored.model().size(), original->model().size());
  EXPECT_EQ(restored.model().position_x, original->model().position_x);
  EXPECT_EQ(restored.model().opacity_logit, original->model().opacity_logit);
  EXPECT_EQ(restored.stats().cloned, original->stats().cloned);
  EXPECT_EQ(restored.stats().split, original->stats().split);
  EXPECT_EQ(restored.stats().pruned, original->stats().pruned);
}

TEST(GaussianMapIo, EmptyMapperRoundTrips) {
  GaussianMapper mapper(kMapIoCamera, MapIoOptions());
  const fs::path path = MapIoFolder("empty") / kGaussianMapFile;
  SaveGaussianMap(mapper, path);
  const GaussianMapData data = ReadGaussianMap(path);
  EXPECT_EQ(data.info.gaussians, 0u);
  EXPECT_EQ(data.info.keyframes, 0u);
  GaussianMapper restored(kMapIoCamera, MapIoOptions());
  RestoreGaussianMapper(data, ImagesOf, &restored);
  EXPECT_EQ(restored.stats().gaussians, 0u);
}

TEST(GaussianMapIo, RefusesTruncatedCorruptForeignAndNewerFiles) {
  const auto mapper = TrainedMapper(5);
  const fs::path folder = MapIoFolder("refuse");
  const fs::path good = folder / kGaussianMapFile;
  SaveGaussianMap(*mapper, good);
  const std::vector<std::uint8_t> bytes = ReadBytes(good);
  ASSERT_GT(bytes.size(), 1000u);

  const fs::path truncated = folder / "truncated.bin";
  WriteBytes(truncated, std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + bytes.size() / 2));
  std::string message = ErrorOf([&] { ReadGaussianMap(truncated); });
  ExpectContains(message, truncated.string());
  ExpectContains(message, "truncated or corrupt");

  const fs::path tiny = folder / "tiny.bin";
  WriteBytes(tiny, std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + 20));
  message = ErrorOf([&] { ReadGaussianMapModel(tiny); });
  ExpectContains(message, tiny.string());
  ExpectContains(message, "truncated");

  const fs::path corrupt = folder / "corrupt.bin";
  std::vector<std::uint8_t> flipped = bytes;
  flipped[bytes.size() / 3] ^= 0x10;
  WriteBytes(corrupt, flipped);
  message = ErrorOf([&] { ReadGaussianMapModel(corrupt); });
  ExpectContains(message, corrupt.string());
  ExpectContains(message, "checksum mismatch");

  const fs::path foreign = folder / "foreign.bin";
  std::vector<std::uint8_t> renamed = bytes;
  renamed[5] = 'X';  // RGBDSGSM -> RGBDSXSM
  WriteBytes(foreign, renamed);
  message = ErrorOf([&] { ReadGaussianMap(foreign); });
  ExpectContains(message, foreign.string());
  ExpectContains(message, "not a Gaussian map file");
  ExpectContains(message, "RGBDSGSM");

  const fs::path newer = folder / "newer.bin";
  std::vector<std::uint8_t> bumped = bytes;
  bumped[8] = 5;  // the version field, little-endian
  WriteBytes(newer, bumped);
  message = ErrorOf([&] { ReadGaussianMap(newer); });
  ExpectContains(message, newer.string());
  ExpectContains(message, "version 5 is newer than this build reads (up to 4)");

  message = ErrorOf([&] { ReadGaussianMap(folder / "missing.bin"); });
  ExpectContains(message, "missing.bin");
  ExpectContains(message, "cannot open");
}

TEST(GaussianMapIo, RestoreRefusesAMapperThatDoesNotFit) {
  const auto mapper = TrainedMapper(5);
  const fs::path path = MapIoFolder("mismatch") / kGaussianMapFile;
  SaveGaussianMap(*mapper, path);
  const GaussianMapData data = ReadGaussianMap(path);

  GaussianMapper other_camera(kMapIoCamera.Resized(2 * kMapIoWidth, 2 * kMapIoHeight),
                              MapIoOptions());
  ExpectContains(ErrorOf([&] { RestoreGaussianMapper(data, ImagesOf, &other_camera); }),
                 "saved with camera 80x60");

  GaussianMapperOptions options = MapIoOptions();
  options.sh_degree = 1;
  GaussianMapper other_degree(kMapIoCamera, options);
  ExpectContains(ErrorOf([&] { RestoreGaussianMapper(data, ImagesOf, &other_degree); }),
                 "SH degree 0");

  GaussianMapper used(kMapIoCamera, MapIoOptions());
  used.AddKeyframe(1, CameraPose(0.0), PlaneAt(CameraPose(0.0)));
  ExpectContains(ErrorOf([&] { RestoreGaussianMapper(data, ImagesOf, &used); }),
                 "expected a new mapper");

  GaussianMapper wrong_images(kMapIoCamera, MapIoOptions());
  const auto small_images = [](const GaussianKeyframeState&) {
    ImagePyramidInput images;
    images.rgb = cv::Mat(10, 10, CV_8UC3, cv::Scalar(0, 0, 0));
    return images;
  };
  EXPECT_THROW(RestoreGaussianMapper(data, small_images, &wrong_images), Error);
}

}  // namespace
}  // namespace rgbds
