// Tests of the synthetic sequence's internals (private headers of src/synth).
#include "renderer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

#include <opencv2/core.hpp>

#include "camera_path.h"
#include "rgbds/synth/synthetic_sequence.h"
#include "scene.h"
#include "texture.h"

namespace rgbds::synth {
namespace {

TEST(SynthScene, HasAtLeastEightObjectsOfFiveClassesInsideTheRoom) {
  const Scene scene = BuildScene(1);
  EXPECT_GE(scene.objects.size(), 8u);
  std::vector<bool> seen(kNumClasses, false);
  for (const Primitive& object : scene.objects) {
    ASSERT_GT(object.class_id, kVoid);
    ASSERT_LT(object.class_id, kNumClasses);
    seen[object.class_id] = true;
    for (const Eigen::Vector3d& corner : object.WorldCorners()) {
      EXPECT_TRUE((corner.array() >= scene.room.min_corner.array() - 1e-9).all()) << corner;
      EXPECT_TRUE((corner.array() <= scene.room.max_corner.array() + 1e-9).all()) << corner;
    }
  }
  EXPECT_GE(std::count(seen.begin(), seen.end(), true), 5);
  const Eigen::Vector3d size = scene.room.max_corner - scene.room.min_corner;
  EXPECT_GE(std::max(size.x(), size.y()), 5.0);
  EXPECT_GE(std::min(size.x(), size.y()), 4.0);
  EXPECT_GE(size.z(), 2.5);
}

TEST(SynthScene, EverySeedKeepsObjectsClearOfTheCameraPath) {
  const std::vector<Pose> path = SyntheticTrajectory(SyntheticOptions());
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    const Scene scene = BuildScene(seed);
    for (const Pose& T_world_cam : path) {
      for (const Primitive& object : scene.objects) {
        ASSERT_GT(object.BoundingBoxDistance(T_world_cam.translation()), 0.4) << "seed " << seed;
      }
    }
  }
}

TEST(SynthScene, SeedMovesObjectsAndChangesTextures) {
  const Scene a = BuildScene(1);
  const Scene b = BuildScene(2);
  ASSERT_EQ(a.objects.size(), b.objects.size());
  int moved = 0;
  int recoloured = 0;
  for (std::size_t i = 0; i < a.objects.size(); ++i) {
    EXPECT_EQ(a.objects[i].class_id, b.objects[i].class_id);
    moved += (a.objects[i].center_world - b.objects[i].center_world).norm() > 1e-3 ? 1 : 0;
    recoloured += a.objects[i].material.seed != b.objects[i].material.seed ? 1 : 0;
  }
  EXPECT_GT(moved, static_cast<int>(a.objects.size()) / 2);
  EXPECT_EQ(recoloured, static_cast<int>(a.objects.size()));
}

// The screen-tile culling must be conservative: the culled render equals tracing every object.
TEST(SynthRenderer, TileCullingMissesNothing) {
  SyntheticOptions options;
  options.width = 160;
  options.height = 120;
  const PinholeCamera camera = SyntheticCamera(options);
  const Scene scene = BuildScene(3);
  SceneRenderer renderer(scene, camera);
  RenderedFrame frame;
  for (const double phase : {0.0, 0.13, 0.41, 0.77}) {
    const Pose T_world_cam = CameraPathPose(phase);
    renderer.Render(T_world_cam, 2, &frame);
    int mismatches = 0;
    for (int v = 0; v < camera.height(); ++v) {
      for (int u = 0; u < camera.width(); ++u) {
        const RayHit hit = renderer.TraceUnculled(T_world_cam, u, v);
        mismatches += static_cast<float>(hit.t) != frame.depth.at<float>(v, u) ? 1 : 0;
      }
    }
    EXPECT_EQ(mismatches, 0) << "phase " << phase;
  }
}

// Depth is the z coordinate in the camera frame of the surface hit by the pixel-centre ray.
// Largest absolute difference of horizontally adjacent grey values, over the image.
int LargestStep(const cv::Mat& rgb) {
  int largest = 0;
  for (int v = 0; v < rgb.rows; ++v) {
    for (int u = 1; u < rgb.cols; ++u) {
      const cv::Vec3b a = rgb.at<cv::Vec3b>(v, u - 1), b = rgb.at<cv::Vec3b>(v, u);
      largest = std::max(largest, std::abs((a[0] + a[1] + a[2]) - (b[0] + b[1] + b[2])) / 3);
    }
  }
  return largest;
}

TEST(SynthRenderer, SmoothTexturesHaveNoSharpEdgeOnAFlatWall) {
  // The bare room's +x wall seen straight on from 0.7 m: with the blocky style its patterns give
  // steps of a third of the grey range between neighbouring pixels, with the smooth one they
  // differ by a few levels (the soft one: less still, at lower contrast); depth and classes do
  // not change.
  SyntheticOptions options;
  options.width = 320;  // ~1.5 cm of wall per pixel: the finest noise octave (~3 cm) is resolved
  options.height = 240;
  const PinholeCamera camera = SyntheticCamera(options);
  Eigen::Matrix3d R_world_cam;
  R_world_cam.col(0) = -Eigen::Vector3d::UnitY();
  R_world_cam.col(1) = -Eigen::Vector3d::UnitZ();
  R_world_cam.col(2) = Eigen::Vector3d::UnitX();
  const Pose T_world_cam = MakePose(R_world_cam, Eigen::Vector3d(1.8, 0.0, 1.3));
  RenderedFrame blocky, smooth;
  Scene scene = BuildScene(1);
  scene.objects.clear();
  SceneRenderer(scene, camera).Render(T_world_cam, 1, &blocky);
  scene.smooth_textures = true;
  SceneRenderer(scene, camera).Render(T_world_cam, 1, &smooth);
  const cv::Rect wall(40, 40, 240, 100);
  // Measured: 89 and 8 grey levels; the bounds leave 2x either way.
  EXPECT_GT(LargestStep(blocky.rgb(wall)), 40);
  EXPECT_LT(LargestStep(smooth.rgb(wall)), 16);
  cv::Scalar mean, deviation;
  cv::meanStdDev(smooth.rgb(wall), mean, deviation);
  EXPECT_GT(deviation[1], 8.0) << "the smooth wall must still have texture to track";
  // The soft style: the same, of lower contrast.
  RenderedFrame soft;
  scene.soft_textures = true;
  SceneRenderer(scene, camera).Render(T_world_cam, 1, &soft);
  cv::Scalar soft_mean, soft_deviation;
  cv::meanStdDev(soft.rgb(wall), soft_mean, soft_deviation);
  EXPECT_LT(LargestStep(soft.rgb(wall)), 16);
  EXPECT_LT(soft_deviation[1], 0.8 * deviation[1]);
  EXPECT_GT(soft_deviation[1], 2.0);
  EXPECT_EQ(cv::norm(blocky.depth, soft.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(blocky.depth, smooth.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(blocky.class_ids, smooth.class_ids, cv::NORM_INF), 0.0);
}

TEST(SynthRenderer, DepthIsAlongTheOpticalAxisToTheAnalyticSurface) {
  SyntheticOptions options;
  options.width = 64;
  options.height = 48;
  const PinholeCamera camera = SyntheticCamera(options);
  Scene scene = BuildScene(1);
  scene.objects.clear();  // the bare room: depth is known in closed form
  SceneRenderer renderer(scene, camera);
  RenderedFrame frame;
  // Camera at the room centre at 1.3 m, looking along world +x (level).
  Eigen::Matrix3d R_world_cam;
  R_world_cam.col(0) = -Eigen::Vector3d::UnitY();
  R_world_cam.col(1) = -Eigen::Vector3d::UnitZ();
  R_world_cam.col(2) = Eigen::Vector3d::UnitX();
  const Pose T_world_cam = MakePose(R_world_cam, Eigen::Vector3d(0.0, 0.0, 1.3));
  renderer.Render(T_world_cam, 1, &frame);
  // The central pixels see the +x wall 2.5 m ahead: depth 2.5 wherever it is hit (a plane
  // parallel to the image), not the longer ray length.
  for (int v = 16; v < 32; ++v) {
    for (int u = 16; u < 48; ++u) {
      EXPECT_NEAR(frame.depth.at<float>(v, u), 2.5f, 1e-5f);
      EXPECT_EQ(frame.class_ids.at<std::uint8_t>(v, u), kWall);
    }
  }
  EXPECT_EQ(frame.class_ids.at<std::uint8_t>(47, 32), kFloor);
  EXPECT_EQ(frame.class_ids.at<std::uint8_t>(0, 32), kCeiling);
}

TEST(SynthTexture, NoiseIsSmoothAndInTheUnitInterval) {
  float min_value = 1.0f, max_value = 0.0f;
  for (int i = 0; i < 2000; ++i) {
    const float x = 0.0137f * i - 7.0f;
    const float y = 0.0071f * i + 3.0f;
    const float value = FractalNoise2(x, y, 4, 5U);
    min_value = std::min(min_value, value);
    max_value = std::max(max_value, value);
    // Continuous: a tiny step changes the value a little.
    EXPECT_NEAR(ValueNoise2(x, y, 5U), ValueNoise2(x + 1e-4f, y, 5U), 1e-3f);
    EXPECT_NEAR(ValueNoise3(x, y, 0.3f, 5U), ValueNoise3(x, y, 0.3f + 1e-4f, 5U), 1e-3f);
  }
  EXPECT_GE(min_value, 0.0f);
  EXPECT_LT(max_value, 1.0f);
  EXPECT_GT(max_value - min_value, 0.3f);
}

}  // namespace
}  // namespace rgbds::synth
