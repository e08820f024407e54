// GaussianMapper: seeding, anchored pose updates, the coarse-to-fine schedule, densify/prune and
// the budget, training, export, and the fusion of noisy semantic labels over views.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/eval/image_metrics.h"
#include "rgbds/eval/semantic_metrics.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/gaussian_ply.h"
#include "rgbds/gaussian/render_images.h"
#include "rgbds/io/dataset.h"
#include "rgbds/io/undistortion.h"
#include "rgbds/synth/synthetic_sequence.h"
#include "textured_plane.h"

namespace rgbds {
namespace {

constexpr int kWidth = 64;
constexpr int kHeight = 48;
const PinholeCamera kCamera(kWidth, kHeight, 48.0, 48.0, 31.5, 23.5);

// The test plane (test::TexturedPlane) at `depth` metres, its depth growing by `slope` per pixel.
ImagePyramidInput PlaneImages(float depth, float slope = 0.0f) {
  return test::TexturedPlane(kWidth, kHeight, depth, slope);
}

GaussianMapperOptions TestOptions() {
  GaussianMapperOptions options;
  options.threads = 1;
  options.seeding.stride = 4;
  options.densify.interval = 0;
  return options;
}

double Psnr(const RenderOutput& render, const cv::Mat& rgb) {
  return ComputePsnr(ToRgb8(render.rgb), rgb).psnr_db;
}

TEST(GaussianMapper, SeedsEveryGridPixelWithValidDepthOnTheFirstKeyframe) {
  GaussianMapper mapper(kCamera, TestOptions());
  ImagePyramidInput images = PlaneImages(2.0f);
  // A hole of 8 x 8 pixels without depth: its 2 x 2 grid pixels get no Gaussian.
  images.depth(cv::Rect(16, 16, 8, 8)).setTo(0.0f);
  const std::size_t seeded = mapper.AddKeyframe(7, Pose::Identity(), images);
  EXPECT_EQ(seeded, (kWidth / 4) * (kHeight / 4) - 4u);
  const GaussianModel& model = mapper.model();
  ASSERT_EQ(model.size(), seeded);
  // Row-major grid from pixel (2, 2): Gaussian 0 is pixel (2, 2), Gaussian 1 pixel (6, 2).
  const Eigen::Vector3d expected = kCamera.BackProject(Eigen::Vector2d(6, 2), 2.0);
  EXPECT_NEAR(model.position_x[1], expected.x(), 1e-6);
  EXPECT_NEAR(model.position_y[1], expected.y(), 1e-6);
  EXPECT_NEAR(model.position_z[1], 2.0, 1e-6);
  // One grid cell's footprint: radius_scale * stride * z / f = 0.5 * 4 * 2 / 48.
  EXPECT_NEAR(std::exp(model.log_radius[1]), 0.5 * 4 * 2.0 / 48.0, 1e-6);
  const cv::Vec3b colour = images.rgb.at<cv::Vec3b>(2, 6);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(0.5f + kShC0 * model.sh_dc[3 + c], colour[c] / 255.0f, 1e-5);
  }
  EXPECT_FLOAT_EQ(model.semantic[3 + 0], 1.0f);  // left half: red
  EXPECT_FLOAT_EQ(model.semantic[3 + 2], 0.0f);
  for (std::uint32_t anchor : model.anchor_keyframe) EXPECT_EQ(anchor, 7u);
}

TEST(GaussianMapper, SeedsOnlyWhereTheMapDoesNotExplainTheView) {
  GaussianMapper mapper(kCamera, TestOptions());
  const std::size_t first = mapper.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
  // The same view again: every grid pixel is covered at the right depth.
  EXPECT_LT(mapper.AddKeyframe(1, Pose::Identity(), PlaneImages(2.0f)), first / 20);
  // An object 0.5 m in front of the plane on the right half: only that half is new.
  ImagePyramidInput closer = PlaneImages(2.0f);
  closer.depth(cv::Rect(kWidth / 2, 0, kWidth / 2, kHeight)).setTo(1.5f);
  const std::size_t seeded = mapper.AddKeyframe(2, Pose::Identity(), closer);
  EXPECT_GE(seeded, first / 2 - first / 10);
  EXPECT_LE(seeded, first / 2 + first / 10);
}

// Plane images whose left half is one flat grey and whose right half is a 1-pixel checkerboard.
ImagePyramidInput HalfFlatHalfDetailed(float depth) {
  ImagePyramidInput images = PlaneImages(depth);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const unsigned char grey = u < kWidth / 2 ? 128 : ((u + v) % 2 == 0 ? 30 : 220);
      images.rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(grey, grey, grey);
    }
  }
  return images;
}

TEST(GaussianMapper, AdaptiveSeedingIsFineOnDetailAndCoarseOnFlatColour) {
  GaussianMapperOptions options = TestOptions();
  options.seeding.stride = 2;
  options.seeding.detail_stride = 1;
  options.seeding.flat_contrast = 0.02f;
  GaussianMapper mapper(kCamera, options);
  const std::size_t seeded = mapper.AddKeyframe(0, Pose::Identity(), HalfFlatHalfDetailed(2.0f));
  // Flat half: one seed per 4 x 4 pixels; detailed half: one per pixel.
  const std::size_t half = static_cast<std::size_t>(kWidth / 2) * kHeight;
  EXPECT_EQ(seeded, half / 16 + half);
  const GaussianModel& model = mapper.model();
  std::size_t flat = 0;
  for (std::size_t i = 0; i < model.size(); ++i) {
    const double radius = std::exp(model.log_radius[i]);
    const double cell = model.position_x[i] < 0.0f ? 4.0 : 1.0;  // the left half is at x < 0
    EXPECT_NEAR(radius, 0.5 * cell * 2.0 / 48.0, 1e-6) << "Gaussian " << i;
    flat += model.position_x[i] < 0.0f;
  }
  EXPECT_EQ(flat, half / 16);
  // Off, the same images give the plain stride-2 grid.
  GaussianMapper plain(kCamera, [] {
    GaussianMapperOptions o = TestOptions();
    o.seeding.stride = 2;
    return o;
  }());
  EXPECT_EQ(plain.AddKeyframe(0, Pose::Identity(), HalfFlatHalfDetailed(2.0f)),
            static_cast<std::size_t>(kWidth / 2) * (kHeight / 2));
}

TEST(GaussianMapper, ColourErrorSeedsWhereTheMapHasTheRightDepthButTheWrongColour) {
  for (const float colour_error : {0.0f, 0.2f}) {
    SCOPED_TRACE(testing::Message() << "colour_error " << colour_error);
    GaussianMapperOptions options = TestOptions();
    options.seeding.colour_error = colour_error;
    GaussianMapper mapper(kCamera, options);
    const std::size_t first = mapper.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
    // The same surface seen again, its right half repainted white: geometry is explained.
    ImagePyramidInput repainted = PlaneImages(2.0f);
    repainted.rgb(cv::Rect(kWidth / 2, 0, kWidth / 2, kHeight)).setTo(cv::Scalar(255, 255, 255));
    const std::size_t seeded = mapper.AddKeyframe(1, Pose::Identity(), repainted);
    if (colour_error == 0.0f) {
      EXPECT_LT(seeded, first / 20);
    } else {
      // The repainted half is off in colour by more than 0.2 almost everywhere (the plane's
      // texture is darker than 0.8 there); the other half is not.
      EXPECT_GE(seeded, first / 2 - first / 5);
      EXPECT_LE(seeded, first / 2 + first / 10);
    }
  }
}

TEST(GaussianMapper, RejectsAdaptiveSeedingOutOfRange) {
  GaussianMapperOptions options = TestOptions();
  options.seeding.detail_stride = 4;  // not finer than the stride
  EXPECT_THROW(options.Check(), Error);
  options = TestOptions();
  options.seeding.flat_contrast = 1.5f;
  EXPECT_THROW(options.Check(), Error);
  options = TestOptions();
  options.seeding.colour_error = -0.1f;
  EXPECT_THROW(options.Check(), Error);
}

TEST(GaussianMapper, PoseUpdateMovesTheAnchoredGaussiansRigidly) {
  GaussianMapper mapper(kCamera, TestOptions());
  const Pose pose_a = Pose::Identity();
  const Pose pose_b = MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())),
                               Eigen::Vector3d(1.0, 0.0, 0.5));
  mapper.AddKeyframe(10, pose_a, PlaneImages(2.0f));
  mapper.AddKeyframe(11, pose_b, PlaneImages(1.0f));
  const GaussianModel before = mapper.model();
  RenderOutput render_before;
  mapper.Render(kCamera, pose_a, &render_before);

  // Loop closing moves keyframe 10 by a rotation about z and a translation.
  const Pose correction = MakePose(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 0.2, 1.0).normalized())),
      Eigen::Vector3d(0.1, -0.2, 0.05));
  mapper.UpdateKeyframePose(10, correction * pose_a);
  EXPECT_TRUE(mapper.KeyframePose(10).isApprox(correction * pose_a));
  const GaussianModel& after = mapper.model();
  ASSERT_EQ(after.size(), before.size());
  std::size_t moved = 0;
  for (std::size_t i = 0; i < after.size(); ++i) {
    const Eigen::Vector3d p(before.position_x[i], before.position_y[i], before.position_z[i]);
    const Eigen::Vector3d expected = before.anchor_keyframe[i] == 10 ? correction * p : p;
    EXPECT_NEAR(after.position_x[i], expected.x(), 1e-5);
    EXPECT_NEAR(after.position_y[i], expected.y(), 1e-5);
    EXPECT_NEAR(after.position_z[i], expected.z(), 1e-5);
    moved += before.anchor_keyframe[i] == 10;
    EXPECT_EQ(after.log_radius[i], before.log_radius[i]);
  }
  EXPECT_GT(moved, 0u);
  EXPECT_LT(moved, after.size());

  // Keyframe 10's Gaussians seen from its corrected pose look as they did from the old one; the
  // other keyframe's Gaussians do not move, so render a map of keyframe 10 alone. The plane is
  // slanted so that no two Gaussians tie in depth (float rounding of the moved positions would
  // reorder ties in the compositing).
  GaussianMapper single(kCamera, TestOptions());
  single.AddKeyframe(10, pose_a, PlaneImages(2.0f, 1e-4f));
  RenderOutput old_view, new_view;
  single.Render(kCamera, pose_a, &old_view);
  single.UpdateKeyframePose(10, correction * pose_a);
  single.Render(kCamera, correction * pose_a, &new_view);
  // Equal up to float rounding of the moved positions, which can flip a Gaussian across the
  // rasterizer's alpha >= 1/255 cut-off at a faint fringe pixel (a jump of up to ~2/255 there).
  ASSERT_EQ(old_view.rgb.data.size(), new_view.rgb.data.size());
  double sum = 0.0, worst = 0.0;
  for (std::size_t k = 0; k < old_view.rgb.data.size(); ++k) {
    const double difference = std::abs(old_view.rgb.data[k] - new_view.rgb.data[k]);
    sum += difference;
    worst = std::max(worst, difference);
  }
  EXPECT_LT(sum / static_cast<double>(old_view.rgb.data.size()), 1e-4);
  EXPECT_LT(worst, 0.02);
  EXPECT_NEAR(cv::mean(NormalisedDepthMetres(old_view))[0],
              cv::mean(NormalisedDepthMetres(new_view))[0], 1e-4);
}

TEST(GaussianMapper, CoarseToFineScheduleFollowsAKeyframesUses) {
  GaussianMapperOptions options = TestOptions();
  options.pyramid_levels = 3;
  options.schedule.coarse_uses_per_level = 2;
  GaussianMapper mapper(kCamera, options);
  mapper.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
  std::vector<int> levels;
  for (int k = 0; k < 7; ++k) {
    mapper.Step();
    levels.push_back(mapper.stats().last_level);
  }
  EXPECT_EQ(levels, (std::vector<int>{2, 2, 1, 1, 0, 0, 0}));

  options.schedule.coarse_uses_per_level = 0;  // pyramid off
  GaussianMapper flat(kCamera, options);
  flat.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
  for (int k = 0; k < 3; ++k) {
    flat.Step();
    EXPECT_EQ(flat.stats().last_level, 0);
  }
}

TEST(GaussianMapper, EveryKeyframeIsTrainedAndTheNewestMost) {
  GaussianMapperOptions options = TestOptions();
  options.schedule.recent_window = 2;
  options.schedule.recent_probability = 0.5;
  GaussianMapper mapper(kCamera, options);
  for (std::uint32_t id = 0; id < 8; ++id) {
    mapper.AddKeyframe(id, MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.05 * id, 0, 0)),
                       PlaneImages(2.0f));
  }
  mapper.Train(400);
  EXPECT_EQ(mapper.stats().iterations, 400);
  // Half the iterations go round-robin over all 8 (25 each), half to the newest two (100 each).
  long long total = 0;
  for (std::uint32_t id = 0; id < 8; ++id) {
    const long long uses = mapper.KeyframeUses(id);
    total += uses;
    EXPECT_GE(uses, 15) << "keyframe " << id;
    if (id < 6) {
      EXPECT_LT(uses, 50) << "keyframe " << id;
    }
  }
  EXPECT_GT(mapper.KeyframeUses(6), 80);
  EXPECT_GT(mapper.KeyframeUses(7), 80);
  EXPECT_EQ(total, 400);
}

TEST(GaussianMapper, TrainingFitsTheKeyframe) {
  GaussianMapperOptions options = TestOptions();
  options.seeding.stride = 2;
  GaussianMapper mapper(kCamera, options);
  const ImagePyramidInput images = PlaneImages(2.0f);
  mapper.AddKeyframe(0, Pose::Identity(), images);
  RenderOutput render;
  mapper.Render(kCamera, Pose::Identity(), &render);
  const double psnr_before = Psnr(render, images.rgb);
  const double loss_first = mapper.StepOn(0, 0).total;
  mapper.Train(300);
  const double loss_last = mapper.StepOn(0, 0).total;
  mapper.Render(kCamera, Pose::Identity(), &render);
  const double psnr_after = Psnr(render, images.rgb);
  std::printf("fit: PSNR %.2f -> %.2f dB, loss %.4f -> %.4f\n", psnr_before, psnr_after, loss_first,
              loss_last);
  // Measured: 17.0 -> 23.0 dB, loss 0.52 -> 0.046. A quarter of the pixels hold a Gaussian and
  // densification is off, so the 8-pixel checkerboard's edges stay soft: this checks that the
  // optimisation works, the quality targets are measured by `map` on the synthetic sequence.
  EXPECT_LT(loss_last, 0.2 * loss_first);
  EXPECT_GT(psnr_after, psnr_before + 4.5);
  // Depth: the plane stays at 2 m.
  const cv::Mat depth = NormalisedDepthMetres(render);
  EXPECT_NEAR(cv::mean(depth)[0], 2.0, 0.01);
}

// A camera with lens distortion: the mapper trains in the undistorted pinhole twin on
// undistorted keyframes, seeds nothing where the undistorted image has no source, and its renders
// fit the undistorted images rather than the distorted ones.
TEST(GaussianMapper, ADistortedCameraTrainsOnUndistortedKeyframes) {
  Distortion distortion;
  distortion.k1 = 0.25;  // ~4 px at the corners of 64x48 with f = 48
  const PinholeCamera distorted(kWidth, kHeight, 48.0, 48.0, 31.5, 23.5, distortion);
  GaussianMapperOptions options = TestOptions();
  options.seeding.stride = 2;
  GaussianMapper mapper(distorted, options);
  EXPECT_TRUE(mapper.undistorts());
  EXPECT_TRUE(mapper.camera().distortion().IsZero());
  EXPECT_EQ(mapper.camera().fx(), distorted.fx());
  EXPECT_EQ(mapper.camera().cx(), distorted.cx());
  const ImagePyramidInput images = PlaneImages(2.0f);
  const std::size_t seeded = mapper.AddKeyframe(0, Pose::Identity(), images);

  GaussianMapper pinhole(kCamera, options);
  EXPECT_FALSE(pinhole.undistorts());
  const std::size_t pinhole_seeded = pinhole.AddKeyframe(0, Pose::Identity(), images);
  // The grid pixels outside the undistorted image (its corners) get no Gaussian.
  const Undistorter undistorter(distorted);
  std::size_t grid_outside = 0;
  for (int v = 1; v < kHeight; v += 2) {
    for (int u = 1; u < kWidth; u += 2)
      grid_outside += undistorter.mask().at<std::uint8_t>(v, u) == 0;
  }
  ASSERT_GT(grid_outside, 0u);
  EXPECT_EQ(seeded + grid_outside, pinhole_seeded);

  mapper.Train(200);
  RenderOutput render;
  mapper.Render(mapper.camera(), Pose::Identity(), &render);
  const cv::Mat rendered = ToRgb8(render.rgb);
  const cv::Mat undistorted_rgb = undistorter.Colour(images.rgb);
  const double psnr_undistorted =
      ComputePsnr(rendered, undistorted_rgb, undistorter.mask()).psnr_db;
  const double psnr_distorted = ComputePsnr(rendered, images.rgb, undistorter.mask()).psnr_db;
  std::printf(
      "distorted camera: PSNR against the undistorted keyframe %.2f dB, against the "
      "distorted one %.2f dB\n",
      psnr_undistorted, psnr_distorted);
  // Measured 23.3 against 18.5 dB.
  EXPECT_GT(psnr_undistorted, psnr_distorted + 2.0);
}

// Exposure compensation: two keyframes of one view, the second recorded with known per-channel
// gains. The ratio of the keyframes' fitted gains recovers them, and the renders with each
// keyframe's exposure fit both recordings better than one colour can without it.
TEST(GaussianMapper, ExposureRecoversAKnownPerChannelGain) {
  const cv::Vec3d known(1.10, 0.90, 1.05);
  const ImagePyramidInput first = PlaneImages(2.0f);
  ImagePyramidInput second = PlaneImages(2.0f);
  second.rgb.forEach<cv::Vec3b>([&](cv::Vec3b& pixel, const int*) {
    for (int c = 0; c < 3; ++c) pixel[c] = cv::saturate_cast<std::uint8_t>(pixel[c] * known[c]);
  });
  const auto fit = [&](ExposureMode mode, double* psnr_first, double* psnr_second) {
    GaussianMapperOptions options = TestOptions();
    options.seeding.stride = 2;
    options.exposure.mode = mode;
    auto mapper = std::make_unique<GaussianMapper>(kCamera, options);
    mapper->AddKeyframe(0, Pose::Identity(), first);
    mapper->AddKeyframe(1, Pose::Identity(), second);
    mapper->Train(600);
    RenderOutput render;
    mapper->Render(kCamera, Pose::Identity(), &render);
    RenderOutput exposed = render;
    mapper->ApplyExposure(0, &exposed);
    *psnr_first = Psnr(exposed, first.rgb);
    exposed = render;
    mapper->ApplyExposure(1, &exposed);
    *psnr_second = Psnr(exposed, second.rgb);
    return mapper;
  };
  double on_first = 0.0, on_second = 0.0, off_first = 0.0, off_second = 0.0;
  const auto mapper = fit(ExposureMode::kPerChannel, &on_first, &on_second);
  fit(ExposureMode::kOff, &off_first, &off_second);
  const Exposure& a = mapper->KeyframeExposure(0);
  const Exposure& b = mapper->KeyframeExposure(1);
  std::printf(
      "exposure: gain ratios %.3f %.3f %.3f (known 1.10 0.90 1.05), biases %.3f %.3f "
      "%.3f / %.3f %.3f %.3f; PSNR with %.2f / %.2f dB, without %.2f / %.2f dB\n",
      b.gain[0] / a.gain[0], b.gain[1] / a.gain[1], b.gain[2] / a.gain[2], a.bias[0], a.bias[1],
      a.bias[2], b.bias[0], b.bias[1], b.bias[2], on_first, on_second, off_first, off_second);
  // Measured: ratios 1.100 0.899 1.049; the worse keyframe's PSNR 24.27 dB with the exposures
  // against 23.49 without (the stride-2 model's soft checkerboard edges bound both).
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(b.gain[c] / a.gain[c], known[c], 0.01) << "channel " << c;
  }
  EXPECT_GT(std::min(on_first, on_second), std::min(off_first, off_second) + 0.4);
  // A render of frame 9 of a sequence whose keyframes were frames 0 and 10 takes the second's.
  RenderOutput render, nearest;
  mapper->Render(kCamera, Pose::Identity(), &render);
  nearest = render;
  mapper->ApplyNearestExposure({{0, 0}, {1, 10}}, 9, &nearest);
  RenderOutput second_exposure = render;
  mapper->ApplyExposure(1, &second_exposure);
  EXPECT_EQ(nearest.rgb.data, second_exposure.rgb.data);
  EXPECT_NE(nearest.rgb.data, render.rgb.data);
  // Off: every keyframe keeps the identity.
  GaussianMapperOptions options = TestOptions();
  GaussianMapper off(kCamera, options);
  off.AddKeyframe(0, Pose::Identity(), first);
  off.Train(5);
  EXPECT_TRUE(off.KeyframeExposure(0).IsIdentity());
  EXPECT_THROW(off.KeyframeExposure(9), Error);
}

TEST(GaussianMapper, NearestKeyframeIsTheClosestFrameAndTheEarlierOnATie) {
  const std::vector<std::pair<std::uint32_t, std::size_t>> keyframes = {{7, 10}, {3, 20}, {9, 40}};
  EXPECT_EQ(GaussianMapper::NearestKeyframe(keyframes, 0), 7u);
  EXPECT_EQ(GaussianMapper::NearestKeyframe(keyframes, 14), 7u);
  EXPECT_EQ(GaussianMapper::NearestKeyframe(keyframes, 15), 7u);  // tie: the earlier frame
  EXPECT_EQ(GaussianMapper::NearestKeyframe(keyframes, 16), 3u);
  EXPECT_EQ(GaussianMapper::NearestKeyframe(keyframes, 40), 9u);
  EXPECT_EQ(GaussianMapper::NearestKeyframe(keyframes, 1000), 9u);
  EXPECT_FALSE(GaussianMapper::NearestKeyframe({}, 5).has_value());
}

// Sparse updates step only the Gaussians in view. On one keyframe the set in view stays the same
// and a Gaussian never in view has zero moments, so the dense optimiser does nothing to it
// either: the two runs agree bit for bit. With two keyframes that see different parts, the
// sparse run leaves the Gaussians out of view where they are and the dense one moves them.
TEST(GaussianMapper, SparseUpdatesMatchDenseOnesWhereEverythingIsInView) {
  GaussianMapperOptions options = TestOptions();
  options.seeding.stride = 2;
  options.threads = 2;
  GaussianMapperOptions dense_options = options;
  dense_options.sparse_updates = false;
  GaussianMapper sparse(kCamera, options), dense(kCamera, dense_options);
  for (GaussianMapper* mapper : {&sparse, &dense}) {
    mapper->AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f, 1e-3f));
    for (int k = 0; k < 20; ++k) mapper->StepOn(0, k % 3);
  }
  EXPECT_EQ(sparse.model().position_x, dense.model().position_x);
  EXPECT_EQ(sparse.model().log_radius, dense.model().log_radius);
  EXPECT_EQ(sparse.model().opacity_logit, dense.model().opacity_logit);
  EXPECT_EQ(sparse.model().sh_dc, dense.model().sh_dc);
  EXPECT_EQ(sparse.model().semantic, dense.model().semantic);

  // Keyframe 1 looks 90 degrees to the side: keyframe 0's Gaussians are out of its view.
  const Pose side =
      MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY())),
               Eigen::Vector3d::Zero());
  for (GaussianMapper* mapper : {&sparse, &dense}) {
    mapper->AddKeyframe(1, side, PlaneImages(1.5f));
  }
  const GaussianModel before = sparse.model();
  for (GaussianMapper* mapper : {&sparse, &dense}) {
    for (int k = 0; k < 5; ++k) mapper->StepOn(1, 0);
  }
  std::size_t kept = 0, moved = 0, anchored = 0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    if (before.anchor_keyframe[i] != 0) continue;
    ++anchored;
    kept += sparse.model().position_x[i] == before.position_x[i];
    moved += dense.model().position_x[i] != before.position_x[i];
  }
  EXPECT_GT(anchored, 0u);
  EXPECT_EQ(kept, anchored);
  EXPECT_GT(moved, anchored / 2);
}

TEST(GaussianMapper, PrunesTransparentGaussians) {
  GaussianMapperOptions options = TestOptions();
  options.densify.interval = 1;
  options.densify.prune_opacity = 0.95f;  // above the initial 0.9: everything is pruned
  GaussianMapper mapper(kCamera, options);
  mapper.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
  EXPECT_GT(mapper.model().size(), 0u);
  mapper.Step();
  EXPECT_EQ(mapper.model().size(), 0u);
  EXPECT_EQ(mapper.stats().pruned, static_cast<std::size_t>(16 * 12));
}

// A plane of opaque Gaussians at 2 m with a copy of each at 4 m behind it (the same pixel and
// screen size as the seed), the copies hidden.
GaussianMapper& WithHiddenCopies(GaussianMapper& mapper) {
  mapper.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
  GaussianModel model = mapper.model();
  const std::size_t front = model.size();
  const float opaque = std::log(0.995f / 0.005f);
  model.Append(front);
  for (std::size_t i = 0; i < front; ++i) {
    const std::size_t j = front + i;
    model.position_x[j] = 2.0f * model.position_x[i];
    model.position_y[j] = 2.0f * model.position_y[i];
    model.position_z[j] = 2.0f * model.position_z[i];
    model.log_radius[j] = model.log_radius[i] + std::log(2.0f);
    model.opacity_logit[j] = opaque;
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * j + c] = model.sh_dc[3 * i + c];
      model.semantic[3 * j + c] = model.semantic[3 * i + c];
    }
    model.anchor_keyframe[j] = model.anchor_keyframe[i];
  }
  // The plane made opaque: larger and more opaque seeds, so that they overlap.
  for (std::size_t i = 0; i < front; ++i) {
    model.opacity_logit[i] = opaque;
    model.log_radius[i] += std::log(1.5f);
  }
  mapper.RestoreModel(model, nullptr);
  return mapper;
}

TEST(GaussianMapper, PrunesGaussiansThatStoppedContributing) {
  GaussianMapperOptions options = TestOptions();
  options.densify.interval = 5;
  options.densify.gradient_threshold = 1e9f;  // no clone or split: pruning alone
  // The hidden copies make 0.06 to 0.9 pixels of the view (most at the image border, where the
  // plane is thinner), the plane's seeds 8 to 57: a threshold of 2 pixels is between, with a
  // margin of 2x and 4x.
  options.densify.prune_contribution = 2.0f;
  options.pyramid_levels = 1;  // full resolution only
  GaussianMapper mapper(kCamera, options);
  WithHiddenCopies(mapper);
  const std::size_t seeds = 16 * 12;
  ASSERT_EQ(mapper.model().size(), 2 * seeds);
  mapper.Train(4);
  EXPECT_EQ(mapper.stats().pruned, 0u);  // before the first pass
  mapper.Train(1);
  const GaussianMapperStats stats = mapper.stats();
  // Every hidden copy, and none of the plane, which the view is made of.
  EXPECT_EQ(stats.pruned_contribution, seeds);
  EXPECT_EQ(stats.pruned, seeds);
  ASSERT_EQ(mapper.model().size(), seeds);
  for (float z : mapper.model().position_z) EXPECT_LT(z, 3.0f);

  // Off (the default), or with fewer views than required since the last pass, none go.
  options.densify.prune_contribution = 0.0f;
  GaussianMapper off(kCamera, options);
  WithHiddenCopies(off);
  off.Train(5);
  EXPECT_EQ(off.stats().pruned, 0u);
  options.densify.prune_contribution = 2.0f;
  options.densify.contribution_views = 6;
  GaussianMapper few_views(kCamera, options);
  WithHiddenCopies(few_views);
  few_views.Train(5);
  EXPECT_EQ(few_views.stats().pruned, 0u);
}

TEST(GaussianMapper, DensifiesUnderTheBudget) {
  GaussianMapperOptions options = TestOptions();
  options.densify.interval = 5;
  options.densify.gradient_threshold = 1e-9f;  // every visible Gaussian qualifies
  options.densify.split_radius = 0.02f;        // seeds are 0.0417 m: all are split
  const std::size_t seeds = 16 * 12;
  options.densify.max_gaussians = seeds + seeds / 2;
  GaussianMapper mapper(kCamera, options);
  mapper.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
  const float seed_log_radius = mapper.model().log_radius[0];
  mapper.Train(5);
  const GaussianMapperStats stats = mapper.stats();
  EXPECT_GT(stats.split, 0u);
  EXPECT_LE(mapper.model().size(), options.densify.max_gaussians);
  EXPECT_GT(mapper.model().size(), seeds);
  // Children are smaller than their parents by the shrink factor (up to the Adam steps taken).
  std::size_t children = 0;
  for (float log_radius : mapper.model().log_radius) {
    children += std::abs(log_radius - (seed_log_radius - std::log(1.6f))) < 0.05f;
  }
  EXPECT_EQ(children, 2 * stats.split);

  // Seeding beyond the budget removes the least opaque Gaussians first and keeps the cap.
  options.densify.interval = 0;
  options.densify.max_gaussians = 100;
  GaussianMapper capped(kCamera, options);
  EXPECT_EQ(capped.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f)), 100u);
  ImagePyramidInput closer = PlaneImages(1.0f);
  EXPECT_GT(capped.AddKeyframe(1, Pose::Identity(), closer), 0u);
  EXPECT_EQ(capped.model().size(), 100u);
}

TEST(GaussianMapper, RejectsBadCalls) {
  GaussianMapper mapper(kCamera, TestOptions());
  EXPECT_THROW(mapper.Step(), Error);
  mapper.AddKeyframe(3, Pose::Identity(), PlaneImages(2.0f));
  EXPECT_THROW(mapper.AddKeyframe(3, Pose::Identity(), PlaneImages(2.0f)), Error);
  EXPECT_THROW(mapper.UpdateKeyframePose(4, Pose::Identity()), Error);
  EXPECT_THROW(mapper.StepOn(3, 3), Error);  // levels 0..2
  Pose bad = Pose::Identity();
  bad.translation().x() = std::nan("");
  EXPECT_THROW(mapper.AddKeyframe(5, bad, PlaneImages(2.0f)), Error);
  ImagePyramidInput wrong_size = PlaneImages(2.0f);
  cv::resize(wrong_size.rgb, wrong_size.rgb, cv::Size(32, 24));
  EXPECT_THROW(mapper.AddKeyframe(6, Pose::Identity(), wrong_size), Error);
  EXPECT_FALSE(mapper.HasKeyframe(6));
  GaussianMapperOptions options = TestOptions();
  options.schedule.recent_probability = 1.5;
  EXPECT_THROW(GaussianMapper(kCamera, options), Error);
}

TEST(GaussianMapper, ExportWritesTheRgbAndSemanticMaps) {
  GaussianMapper mapper(kCamera, TestOptions());
  mapper.AddKeyframe(0, Pose::Identity(), PlaneImages(2.0f));
  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() / "rgbds_mapper_export_test";
  std::filesystem::remove_all(folder);
  mapper.Export(folder);
  EXPECT_TRUE(std::filesystem::exists(folder / "gaussians.ply"));
  EXPECT_FALSE(std::filesystem::exists(folder / "gaussians_semantic.ply")) << "only on request";
  mapper.Export(folder, /*semantic_ply=*/true);
  const GaussianModel rgb = ReadGaussianPly(folder / "gaussians.ply");
  const GaussianModel semantic = ReadGaussianPly(folder / "gaussians_semantic.ply");
  ASSERT_EQ(rgb.size(), mapper.model().size());
  ASSERT_EQ(semantic.size(), mapper.model().size());
  EXPECT_EQ(rgb.sh_dc, mapper.model().sh_dc);
  // The semantic map's colour is the semantic colour (left half red).
  EXPECT_NEAR(0.5f + kShC0 * semantic.sh_dc[0], 1.0f, 1e-5);
  std::filesystem::remove_all(folder);
}

// Item 5 of the mapping issue: a segmenter's labels are noisy per frame; fused over many views,
// the rendered labels are cleaner than any one input. Each keyframe's labels get random blobs
// relabelled to random classes (different blobs in every frame); the map rendered at the same
// views must beat the corrupted input's mIoU against the clean ground truth.
TEST(GaussianMapper, FusedSemanticsBeatCorruptedPerFrameLabels) {
  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() / "rgbds_mapper_semantic_fusion_test";
  std::filesystem::remove_all(folder);
  SyntheticOptions synthetic;
  synthetic.frames = 48;
  synthetic.width = 80;
  synthetic.height = 60;
  synthetic.threads = 2;
  GenerateSyntheticSequence(folder, synthetic);
  const std::unique_ptr<Dataset> dataset = OpenDataset(folder);
  const SemanticPalette palette = SyntheticPalette();

  GaussianMapperOptions options;
  options.threads = 2;
  options.seeding.stride = 2;
  GaussianMapper mapper(dataset->camera(), options);
  std::mt19937 random(5);
  std::uniform_int_distribution<int> pick_class(1, 10);
  std::vector<FrameData> keyframes;
  ConfusionMatrix corrupted_confusion(palette.size());
  for (std::size_t index = 0; index < dataset->size(); index += 4) {
    FrameData frame = dataset->Load(index);
    cv::Mat noisy = frame.semantic_ids.clone();
    for (int blob = 0; blob < 8; ++blob) {
      const cv::Point centre(random() % synthetic.width, random() % synthetic.height);
      cv::circle(noisy, centre, 3 + static_cast<int>(random() % 4), cv::Scalar(pick_class(random)),
                 cv::FILLED);
    }
    corrupted_confusion.Accumulate(frame.semantic_ids, noisy);
    ImagePyramidInput images{frame.rgb, frame.depth, palette.Colorize(noisy), noisy};
    mapper.AddKeyframe(static_cast<std::uint32_t>(index), *frame.T_world_cam, images);
    mapper.Train(30);
    keyframes.push_back(std::move(frame));
  }
  mapper.Train(200);

  std::vector<int> candidates;
  for (int id = 0; id < palette.size(); ++id) candidates.push_back(id);
  ConfusionMatrix rendered_confusion(palette.size());
  RenderOutput render;
  for (const FrameData& frame : keyframes) {
    mapper.Render(dataset->camera(), *frame.T_world_cam, &render);
    const SemanticDecoding decoded =
        DecodeSemanticColours(ToRgb8(render.semantic), palette, candidates, 60.0);
    rendered_confusion.Accumulate(frame.semantic_ids, decoded.class_ids);
  }
  const double corrupted_miou = ComputeSemanticScores(corrupted_confusion).mean_iou;
  const double rendered_miou = ComputeSemanticScores(rendered_confusion).mean_iou;
  RecordProperty("corrupted_miou", std::to_string(corrupted_miou));
  RecordProperty("rendered_miou", std::to_string(rendered_miou));
  std::printf("semantic fusion: corrupted input mIoU %.4f, rendered map mIoU %.4f\n",
              corrupted_miou, rendered_miou);
  EXPECT_LT(corrupted_miou, 0.9);  // the corruption is real
  EXPECT_GT(rendered_miou, corrupted_miou + 0.03);
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace rgbds
