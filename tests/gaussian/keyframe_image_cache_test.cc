// GaussianMapper's keyframe image cache: the budget on resident pyramids, least-recently-used
// release, reloading from the keyframe image source, errors of the source, and training that does
// not depend on whether a keyframe's images were released and reloaded.
#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "textured_plane.h"

namespace rgbds {
namespace {

constexpr int kWidth = 64;
constexpr int kHeight = 48;
const PinholeCamera kCamera(kWidth, kHeight, 48.0, 48.0, 31.5, 23.5);

// The test plane (test::TexturedPlane) at `depth` metres, its checkerboard shifted by `id` (so that
// a keyframe trained on another's images would change the result).
ImagePyramidInput KeyframeImages(std::uint32_t id, float depth) {
  return test::TexturedPlane(kWidth, kHeight, depth, 0.0f, static_cast<int>(id));
}

// Six keyframes side by side, each looking at its own part of a plane.
constexpr int kKeyframes = 6;

Pose KeyframePose(std::uint32_t id) {
  return MakePose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.3 * id, 0.0, 0.0));
}

std::map<std::uint32_t, ImagePyramidInput> AllImages() {
  std::map<std::uint32_t, ImagePyramidInput> images;
  for (std::uint32_t id = 0; id < kKeyframes; ++id) {
    images[id] = KeyframeImages(id, 2.0f + 0.1f * static_cast<float>(id));
  }
  return images;
}

GaussianMapperOptions TestOptions() {
  GaussianMapperOptions options;
  options.threads = 1;
  options.seeding.stride = 4;
  options.densify.interval = 0;
  return options;
}

// The bytes of one keyframe's pyramids (every test keyframe has images of the same kinds).
std::size_t PyramidBytes() {
  GaussianMapper mapper(kCamera, TestOptions());
  mapper.AddKeyframe(0, Pose::Identity(), KeyframeImages(0, 2.0f));
  return mapper.stats().keyframe_image_bytes;
}

// A source that serves `images` and records the ids it was asked for.
struct RecordingSource {
  const std::map<std::uint32_t, ImagePyramidInput>* images;
  std::vector<std::uint32_t>* calls;

  ImagePyramidInput operator()(std::uint32_t id) const {
    calls->push_back(id);
    return images->at(id);
  }
};

TEST(KeyframeImageCache, ReleasesTheLeastRecentlyUsedAndReloadsOnlyThoseItTrainsOn) {
  const std::size_t pyramid = PyramidBytes();
  ASSERT_GT(pyramid, 0u);
  GaussianMapperOptions options = TestOptions();
  options.keyframe_image_cache_bytes = 2 * pyramid;
  GaussianMapper mapper(kCamera, options);
  const std::map<std::uint32_t, ImagePyramidInput> images = AllImages();
  std::vector<std::uint32_t> calls;
  mapper.SetKeyframeImageSource(RecordingSource{&images, &calls});

  for (std::uint32_t id = 0; id < kKeyframes; ++id) {
    mapper.AddKeyframe(id, KeyframePose(id), images.at(id));
    EXPECT_LE(mapper.stats().keyframe_image_bytes, options.keyframe_image_cache_bytes);
  }
  // Adding releases the oldest: 4 and 5 stay, nothing was reloaded.
  EXPECT_TRUE(calls.empty());
  EXPECT_EQ(mapper.stats().keyframes, static_cast<std::size_t>(kKeyframes));
  EXPECT_EQ(mapper.stats().keyframe_images_cached, 2u);
  EXPECT_EQ(mapper.stats().keyframe_image_bytes, 2 * pyramid);

  mapper.StepOn(5, 0);
  mapper.StepOn(4, 0);
  EXPECT_TRUE(calls.empty());
  mapper.StepOn(0, 0);  // reloaded; 5, used before 4, is released
  EXPECT_EQ(calls, std::vector<std::uint32_t>({0}));
  mapper.StepOn(0, 1);
  mapper.StepOn(4, 2);
  EXPECT_EQ(calls, std::vector<std::uint32_t>({0}));
  mapper.StepOn(5, 0);  // reloaded; 0 is released
  EXPECT_EQ(calls, std::vector<std::uint32_t>({0, 5}));
  EXPECT_EQ(mapper.stats().keyframe_image_reloads, 2u);
  EXPECT_EQ(mapper.stats().keyframe_images_cached, 2u);

  mapper.Train(200);
  const GaussianMapperStats stats = mapper.stats();
  EXPECT_LE(stats.keyframe_image_bytes, options.keyframe_image_cache_bytes);
  EXPECT_EQ(stats.keyframe_images_cached, 2u);
  EXPECT_GT(stats.keyframe_image_reloads, 2u);
  EXPECT_EQ(stats.keyframe_image_reloads, calls.size());
  // Every keyframe was trained on, none lost its state.
  for (std::uint32_t id = 0; id < kKeyframes; ++id) EXPECT_GT(mapper.KeyframeUses(id), 0) << id;
  // A reload is only ever of a keyframe that was not resident: the last one trained on is.
  const std::size_t before = calls.size();
  mapper.StepOn(calls.back(), 0);
  EXPECT_EQ(calls.size(), before);
}

TEST(KeyframeImageCache, KeepsTheKeyframeInUseEvenOverTheBudget) {
  const std::size_t pyramid = PyramidBytes();
  GaussianMapperOptions options = TestOptions();
  options.keyframe_image_cache_bytes = 1;
  GaussianMapper mapper(kCamera, options);
  const std::map<std::uint32_t, ImagePyramidInput> images = AllImages();
  std::vector<std::uint32_t> calls;
  mapper.SetKeyframeImageSource(RecordingSource{&images, &calls});
  for (std::uint32_t id = 0; id < kKeyframes; ++id) {
    mapper.AddKeyframe(id, KeyframePose(id), images.at(id));
    EXPECT_EQ(mapper.stats().keyframe_images_cached, 1u);
    EXPECT_EQ(mapper.stats().keyframe_image_bytes, pyramid);
  }
  mapper.Train(50);
  EXPECT_EQ(mapper.stats().keyframe_images_cached, 1u);
  EXPECT_EQ(mapper.stats().keyframe_image_bytes, pyramid);
  EXPECT_GT(mapper.stats().keyframe_image_reloads, 0u);
}

// Every parameter of the model, and the keyframes' counters, exactly.
void ExpectIdentical(const GaussianMapper& a, const GaussianMapper& b) {
  const GaussianModel& x = a.model();
  const GaussianModel& y = b.model();
  ASSERT_EQ(x.size(), y.size());
  EXPECT_EQ(x.position_x, y.position_x);
  EXPECT_EQ(x.position_y, y.position_y);
  EXPECT_EQ(x.position_z, y.position_z);
  EXPECT_EQ(x.log_radius, y.log_radius);
  EXPECT_EQ(x.opacity_logit, y.opacity_logit);
  EXPECT_EQ(x.sh_dc, y.sh_dc);
  EXPECT_EQ(x.sh_rest, y.sh_rest);
  EXPECT_EQ(x.semantic, y.semantic);
  EXPECT_EQ(x.anchor_keyframe, y.anchor_keyframe);
  const std::vector<GaussianKeyframeState> kx = a.KeyframeStates();
  const std::vector<GaussianKeyframeState> ky = b.KeyframeStates();
  ASSERT_EQ(kx.size(), ky.size());
  for (std::size_t k = 0; k < kx.size(); ++k) {
    EXPECT_EQ(kx[k].uses, ky[k].uses);
    EXPECT_EQ(kx[k].last_used, ky[k].last_used);
  }
  EXPECT_EQ(a.stats().iterations, b.stats().iterations);
  EXPECT_EQ(a.stats().last_loss.total, b.stats().last_loss.total);
}

TEST(KeyframeImageCache, TrainingIsTheSameWhetherImagesWereReleasedOrNot) {
  GaussianMapperOptions options = TestOptions();
  options.densify.interval = 40;  // splits draw from the sampler too
  options.seed = 7;
  GaussianMapper unbounded(kCamera, options);
  options.keyframe_image_cache_bytes = 1;  // every keyframe but the one in use is released
  GaussianMapper bounded(kCamera, options);
  const std::map<std::uint32_t, ImagePyramidInput> images = AllImages();
  std::vector<std::uint32_t> calls;
  bounded.SetKeyframeImageSource(RecordingSource{&images, &calls});

  for (std::uint32_t id = 0; id < kKeyframes; ++id) {
    EXPECT_EQ(unbounded.AddKeyframe(id, KeyframePose(id), images.at(id)),
              bounded.AddKeyframe(id, KeyframePose(id), images.at(id)));
    unbounded.Train(15);
    bounded.Train(15);
  }
  unbounded.Train(150);
  bounded.Train(150);
  EXPECT_GT(bounded.stats().keyframe_image_reloads, 20u);
  EXPECT_EQ(unbounded.stats().keyframe_image_reloads, 0u);
  ExpectIdentical(unbounded, bounded);
}

TEST(KeyframeImageCache, WithoutASourceNothingIsReleased) {
  const std::size_t pyramid = PyramidBytes();
  GaussianMapperOptions options = TestOptions();
  options.keyframe_image_cache_bytes = 2 * pyramid;
  GaussianMapper mapper(kCamera, options);
  const std::map<std::uint32_t, ImagePyramidInput> images = AllImages();
  for (std::uint32_t id = 0; id < kKeyframes; ++id) {
    mapper.AddKeyframe(id, KeyframePose(id), images.at(id));
  }
  mapper.Train(100);
  EXPECT_EQ(mapper.stats().keyframe_images_cached, static_cast<std::size_t>(kKeyframes));
  EXPECT_EQ(mapper.stats().keyframe_image_bytes, kKeyframes * pyramid);
  EXPECT_EQ(mapper.stats().keyframe_image_reloads, 0u);

  // A source set later releases what is over the budget at once: the most recently used stay.
  std::vector<std::uint32_t> calls;
  mapper.SetKeyframeImageSource(RecordingSource{&images, &calls});
  EXPECT_EQ(mapper.stats().keyframe_images_cached, 2u);
  EXPECT_EQ(mapper.stats().keyframe_image_bytes, 2 * pyramid);
  EXPECT_TRUE(calls.empty());
}

TEST(KeyframeImageCache, RestoredKeyframesAreReleasedToo) {
  GaussianMapperOptions options = TestOptions();
  options.keyframe_image_cache_bytes = 2 * PyramidBytes();
  GaussianMapper mapper(kCamera, options);
  const std::map<std::uint32_t, ImagePyramidInput> images = AllImages();
  std::vector<std::uint32_t> calls;
  mapper.SetKeyframeImageSource(RecordingSource{&images, &calls});
  for (std::uint32_t id = 0; id < kKeyframes; ++id) {
    GaussianKeyframeState state;
    state.id = id;
    state.T_world_cam = KeyframePose(id);
    state.uses = 10 + id;
    mapper.RestoreKeyframe(state, images.at(id));
  }
  EXPECT_EQ(mapper.stats().keyframe_images_cached, 2u);
  // The released keep their state (a saved map writes it).
  const std::vector<GaussianKeyframeState> states = mapper.KeyframeStates();
  ASSERT_EQ(states.size(), static_cast<std::size_t>(kKeyframes));
  for (std::uint32_t id = 0; id < kKeyframes; ++id) {
    EXPECT_EQ(states[id].id, id);
    EXPECT_EQ(states[id].uses, 10 + id);
    EXPECT_TRUE(states[id].T_world_cam.isApprox(KeyframePose(id)));
  }
  EXPECT_TRUE(calls.empty());
}

TEST(KeyframeImageCache, ASourceErrorNamesTheKeyframeAndLeavesTheMapperUsable) {
  GaussianMapperOptions options = TestOptions();
  options.keyframe_image_cache_bytes = 1;
  GaussianMapper mapper(kCamera, options);
  mapper.SetKeyframeImageSource([](std::uint32_t id) -> ImagePyramidInput {
    if (id == 41) throw Error("depth image frame000123.png is missing");
    if (id == 42) throw std::runtime_error("disk gone");
    return KeyframeImages(id, 2.0f);
  });
  mapper.AddKeyframe(41, KeyframePose(0), KeyframeImages(41, 2.0f));
  mapper.AddKeyframe(42, KeyframePose(1), KeyframeImages(42, 2.0f));
  mapper.AddKeyframe(43, KeyframePose(2), KeyframeImages(43, 2.0f));
  const long long iterations = mapper.stats().iterations;
  for (const std::uint32_t id : {41u, 42u}) {
    try {
      mapper.StepOn(id, 0);
      FAIL() << "expected rgbds::Error for keyframe " << id;
    } catch (const Error& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find("keyframe " + std::to_string(id)), std::string::npos) << message;
      EXPECT_NE(message.find(id == 41 ? "frame000123.png" : "disk gone"), std::string::npos)
          << message;
    }
  }
  EXPECT_EQ(mapper.stats().iterations, iterations);
  EXPECT_EQ(mapper.stats().keyframe_image_reloads, 0u);
  mapper.StepOn(43, 0);  // resident: trains as before
  EXPECT_EQ(mapper.stats().iterations, iterations + 1);
}

TEST(KeyframeImageCache, ImagesOfTheWrongSizeFromTheSourceNameTheKeyframe) {
  GaussianMapperOptions options = TestOptions();
  options.keyframe_image_cache_bytes = 1;
  GaussianMapper mapper(kCamera, options);
  mapper.SetKeyframeImageSource([](std::uint32_t) {
    ImagePyramidInput images;
    images.rgb = cv::Mat(kHeight / 2, kWidth / 2, CV_8UC3, cv::Scalar(0, 0, 0));
    return images;
  });
  mapper.AddKeyframe(7, KeyframePose(0), KeyframeImages(7, 2.0f));
  mapper.AddKeyframe(8, KeyframePose(1), KeyframeImages(8, 2.0f));
  try {
    mapper.StepOn(7, 0);
    FAIL() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("keyframe 7"), std::string::npos) << error.what();
  }
}

TEST(GaussianMapperOptions, LearningRatesComeFromTheSettings) {
  GaussianOptions settings;
  settings.position_lr = 3e-4;
  settings.position_lr_final = 2e-6;
  settings.position_lr_steps = 7000;
  settings.radius_lr = 0.01;
  settings.opacity_lr = 0.2;
  settings.colour_lr = 0.004;
  settings.sh_rest_lr = 3e-4;
  settings.semantic_lr = 0.006;
  const AdamOptions adam = GaussianMapperOptions::FromSettings(settings).adam;
  EXPECT_DOUBLE_EQ(adam.position.lr_init, 3e-4);
  EXPECT_DOUBLE_EQ(adam.position.lr_final, 2e-6);
  EXPECT_EQ(adam.position.max_steps, 7000);
  EXPECT_DOUBLE_EQ(adam.log_radius_lr, 0.01);
  EXPECT_DOUBLE_EQ(adam.opacity_lr, 0.2);
  EXPECT_DOUBLE_EQ(adam.sh_dc_lr, 0.004);
  EXPECT_DOUBLE_EQ(adam.sh_rest_lr, 3e-4);
  EXPECT_DOUBLE_EQ(adam.semantic_lr, 0.006);
}

TEST(KeyframeImageCache, BudgetComesFromTheSettings) {
  GaussianOptions settings;
  EXPECT_EQ(GaussianMapperOptions::FromSettings(settings).keyframe_image_cache_bytes,
            std::size_t{1024} << 20);
  settings.keyframe_image_cache_mb = 100;
  EXPECT_EQ(GaussianMapperOptions::FromSettings(settings).keyframe_image_cache_bytes,
            std::size_t{100} << 20);
  GaussianMapperOptions options;
  options.keyframe_image_cache_bytes = 0;
  try {
    options.Check();
    FAIL() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("keyframe_image_cache_bytes"), std::string::npos);
  }
}

}  // namespace
}  // namespace rgbds
