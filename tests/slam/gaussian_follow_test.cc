// Map consistency for the Gaussians: every keyframe correction of the SLAM back-end reaches the
// GaussianMapper as a pose update, the Gaussians anchored to that keyframe move rigidly with it,
// and after a loop-style correction the map rendered from the corrected pose matches the
// keyframe's image again. The map is a real one (the synthetic sequence at 320 x 240, tracked),
// drifted by hand and corrected by the real global bundle adjustment.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <vector>

#include <Eigen/Geometry>

#include "rgbds/eval/image_metrics.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/render_images.h"
#include "rgbds/slam/global_bundle_adjustment.h"
#include "synthetic_run.h"

namespace rgbds::slam {
namespace {

using test_support::SyntheticSequence;

// Frames tracked to build the map (a bit over a quarter of the loop).
constexpr std::size_t kFramesToTrack = 40;
// The drift at the last keyframe, growing linearly with the frame index from none at the first
// (odometry error accumulates per frame): a heading and position error of the size visual
// odometry gathers before a loop is closed.
constexpr double kDriftDegrees = 3.0;
constexpr double kDriftMetres = 0.05;
// Training after each keyframe is added. More iterations on drifted (mutually inconsistent)
// keyframes smear the Gaussians that several of them see, which no later correction undoes.
constexpr int kIterationsPerKeyframe = 10;

constexpr double kRadiansPerDegree = M_PI / 180.0;

// The drift of a keyframe that has `share` (0 to 1) of the full drift, in its camera's frame:
// T_world_cam_drifted = T_world_cam * Drift(share).
Pose Drift(double share) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.2).normalized();
  const Eigen::Vector3d direction = Eigen::Vector3d(0.6, -0.4, 0.7).normalized();
  return MakePose(
      Eigen::Matrix3d(Eigen::AngleAxisd(share * kDriftDegrees * kRadiansPerDegree, axis)),
      share * kDriftMetres * direction);
}

double RotationDegrees(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() / kRadiansPerDegree;
}

double TranslationMetres(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm();
}

// Pose::isApprox is avoided: GCC 12 warns inside Eigen's AVX-512 reduction of a 4x4 matrix.
bool SamePose(const Pose& a, const Pose& b) {
  return RotationDegrees(a, b) < 1e-6 && TranslationMetres(a, b) < 1e-9;
}

ImagePyramidInput PyramidInputOf(const KeyFrame& keyframe) {
  return {keyframe.images.rgb, keyframe.images.depth, keyframe.images.semantic_rgb,
          keyframe.images.semantic_ids};
}

double RenderedPsnr(GaussianMapper* mapper, const Pose& T_world_cam, const cv::Mat& rgb) {
  RenderOutput render;
  mapper->Render(mapper->camera(), T_world_cam, &render);
  return ComputePsnr(ToRgb8(render.rgb), rgb).psnr_db;
}

Eigen::Vector3d Position(const GaussianModel& model, std::size_t i) {
  return Eigen::Vector3d(model.position_x[i], model.position_y[i], model.position_z[i]);
}

TEST(GaussianFollow, CorrectedKeyframesCarryTheirGaussiansBackIntoPlace) {
  const SyntheticSequence sequence;
  Map map;
  LocalMapper local_mapper(LocalMapperOptions{}, &map);
  InlineLocalMapping sink(&local_mapper);
  TrackerOptions tracker_options = test_support::TestTrackerOptions(sequence.settings());
  tracker_options.keep_keyframe_images = true;
  Tracker tracker(tracker_options, sequence.camera(), &map, &sink);
  for (std::size_t i = 0; i < kFramesToTrack; ++i) {
    ASSERT_EQ(tracker.Track(sequence.Frame(i)).state, TrackingState::kOk) << "frame " << i;
  }

  // Drift every keyframe but the first, leaving the points where tracking put them: the points
  // still agree with the images, the keyframe poses do not (a drifted map before correction).
  std::vector<KeyFrame*> keyframes;
  std::vector<Pose> tracked;  // T_world_cam before the drift
  std::vector<Pose> drifted;
  {
    const Map::WriteLock lock = map.LockForWriting();
    keyframes = map.KeyFrames();
    ASSERT_GE(keyframes.size(), 5u);
    const std::size_t first_frame = keyframes.front()->frame_index;
    const std::size_t last_frame = keyframes.back()->frame_index;
    ASSERT_GT(last_frame, first_frame);
    for (KeyFrame* keyframe : keyframes) {
      ASSERT_FALSE(keyframe->images.rgb.empty()) << "keyframe " << keyframe->id;
      const double share = static_cast<double>(keyframe->frame_index - first_frame) /
                           static_cast<double>(last_frame - first_frame);
      tracked.push_back(keyframe->T_world_cam());
      drifted.push_back(tracked.back() * Drift(share));
      keyframe->T_cam_world = drifted.back().inverse();
    }
  }

  // The Gaussian map built on the drifted poses, as GaussianMapping would have built it. One
  // thread: the figures do not depend on the thread count, and OpenMP's barriers stall badly
  // when the build machine's two cores are busy.
  GaussianMapperOptions mapping;
  mapping.threads = 1;
  mapping.seeding.stride = 2;
  mapping.densify.interval = 0;
  GaussianMapper mapper(sequence.camera(), mapping);
  for (std::size_t rank = 0; rank < keyframes.size(); ++rank) {
    mapper.AddKeyframe(static_cast<std::uint32_t>(keyframes[rank]->id), drifted[rank],
                       PyramidInputOf(*keyframes[rank]));
    mapper.Train(kIterationsPerKeyframe);
  }

  // The correction path of the full system: every pose update goes to the mapper.
  std::map<std::int64_t, int> update_calls;
  const LocalMapper::PoseUpdateCallback forward_to_mapper =
      [&mapper, &update_calls](const std::vector<KeyFramePoseUpdate>& updates) {
        for (const KeyFramePoseUpdate& update : updates) {
          ++update_calls[update.keyframe_id];
          mapper.UpdateKeyframePose(static_cast<std::uint32_t>(update.keyframe_id),
                                    update.T_world_cam);
        }
      };

  const GlobalBundleAdjustmentResult correction =
      GlobalBundleAdjustment(&map, BundleAdjustmentOptions{});
  ASSERT_FALSE(correction.solve.aborted);
  std::printf("global BA: %d keyframes, %d points, cost %.1f -> %.1f, %zu updates\n",
              correction.keyframes, correction.points, correction.solve.initial_cost,
              correction.solve.final_cost, correction.updates.size());
  // The drift is measurable: the points disagree with the drifted poses (measured 34197 -> 660).
  EXPECT_GT(correction.solve.initial_cost, 10.0 * correction.solve.final_cost);

  // The corrected poses are back where tracking had them (measured within 0.0003 degrees and
  // 0.02 mm, from up to 3 degrees and 50 mm), and close to the ground truth relative to the first
  // keyframe, the tracker's world (measured within 0.51 degrees and 22 mm, at frame 32).
  std::vector<Pose> corrected;
  {
    const Map::ReadLock lock = map.LockForReading();
    for (const KeyFrame* keyframe : keyframes) corrected.push_back(keyframe->T_world_cam());
  }
  const Trajectory& reference = sequence.reference();
  const Pose world_from_reference =
      corrected.front() * reference.at(keyframes.front()->frame_index).T_world_cam.inverse();
  double worst_degrees_from_tracked = 0.0, worst_metres_from_tracked = 0.0;
  double worst_degrees_from_truth = 0.0, worst_metres_from_truth = 0.0;
  for (std::size_t rank = 1; rank < keyframes.size(); ++rank) {
    const Pose truth =
        world_from_reference * reference.at(keyframes[rank]->frame_index).T_world_cam;
    worst_degrees_from_tracked =
        std::max(worst_degrees_from_tracked, RotationDegrees(corrected[rank], tracked[rank]));
    worst_metres_from_tracked =
        std::max(worst_metres_from_tracked, TranslationMetres(corrected[rank], tracked[rank]));
    worst_degrees_from_truth =
        std::max(worst_degrees_from_truth, RotationDegrees(corrected[rank], truth));
    worst_metres_from_truth =
        std::max(worst_metres_from_truth, TranslationMetres(corrected[rank], truth));
  }
  std::printf(
      "corrected poses: within %.4f deg %.2f mm of the tracked ones, %.3f deg %.2f mm of "
      "the truth\n",
      worst_degrees_from_tracked, 1e3 * worst_metres_from_tracked, worst_degrees_from_truth,
      1e3 * worst_metres_from_truth);
  EXPECT_LT(worst_degrees_from_tracked, 0.05);
  EXPECT_LT(worst_metres_from_tracked, 0.002);
  EXPECT_LT(worst_degrees_from_truth, 1.0);
  EXPECT_LT(worst_metres_from_truth, 0.04);

  // Before the updates reach the mapper: the map seen from each keyframe's drifted pose (where
  // its own Gaussians were placed: the reference) and from its corrected pose.
  std::vector<double> psnr_reference(keyframes.size()), psnr_before(keyframes.size());
  for (std::size_t rank = 1; rank < keyframes.size(); ++rank) {
    psnr_reference[rank] = RenderedPsnr(&mapper, drifted[rank], keyframes[rank]->images.rgb);
    psnr_before[rank] = RenderedPsnr(&mapper, corrected[rank], keyframes[rank]->images.rgb);
  }
  const GaussianModel model_before = mapper.model();
  std::map<std::uint32_t, Pose> mapper_pose_before;
  for (std::size_t rank = 0; rank < keyframes.size(); ++rank) {
    const auto id = static_cast<std::uint32_t>(keyframes[rank]->id);
    mapper_pose_before[id] = mapper.KeyframePose(id);
    ASSERT_TRUE(SamePose(mapper_pose_before[id], drifted[rank])) << "keyframe " << id;
  }

  forward_to_mapper(correction.updates);

  // One call per keyframe, every drifted one among them; the first (the fixed gauge) may be
  // reported too, with its pose unchanged.
  for (const auto& [id, calls] : update_calls) EXPECT_EQ(calls, 1) << "keyframe " << id;
  for (std::size_t rank = 0; rank < keyframes.size(); ++rank) {
    const auto id = static_cast<std::uint32_t>(keyframes[rank]->id);
    if (rank > 0) {
      EXPECT_EQ(update_calls.count(keyframes[rank]->id), 1u) << "keyframe " << id;
    }
    EXPECT_TRUE(SamePose(mapper.KeyframePose(id), corrected[rank])) << "keyframe " << id;
  }
  EXPECT_TRUE(SamePose(corrected.front(), drifted.front()));
  EXPECT_LE(update_calls.size(), keyframes.size());

  // Every Gaussian moved by exactly its anchor's correction C = T_new T_old^-1, and nothing else
  // about it changed.
  const GaussianModel& model_after = mapper.model();
  ASSERT_EQ(model_after.size(), model_before.size());
  double worst_position_error = 0.0;
  double largest_move = 0.0;
  for (std::size_t i = 0; i < model_after.size(); ++i) {
    const std::uint32_t anchor = model_before.anchor_keyframe[i];
    ASSERT_EQ(model_after.anchor_keyframe[i], anchor);
    const Pose correction_of_anchor =
        mapper.KeyframePose(anchor) * mapper_pose_before.at(anchor).inverse();
    const Eigen::Vector3d expected = correction_of_anchor * Position(model_before, i);
    worst_position_error =
        std::max(worst_position_error, (Position(model_after, i) - expected).norm());
    largest_move =
        std::max(largest_move, (Position(model_after, i) - Position(model_before, i)).norm());
  }
  EXPECT_LT(worst_position_error, 1e-5);
  EXPECT_GT(largest_move, 0.05);  // not vacuous: the last keyframe's Gaussians came back far
  EXPECT_EQ(model_after.log_radius, model_before.log_radius);
  EXPECT_EQ(model_after.opacity_logit, model_before.opacity_logit);
  EXPECT_EQ(model_after.sh_dc, model_before.sh_dc);

  // The map seen from the corrected poses matches the images again. Measured, per keyframe
  // (frame; drift), PSNR at the drifted pose / at the corrected pose before the updates / after:
  //    1 (1; 0.09 deg)   21.65 / 21.12 / 21.92 dB
  //    4 (5; 0.47 deg)   19.96 / 19.05 / 20.96 dB
  //    7 (11; 1.03 deg)  17.55 / 16.39 / 19.53 dB
  //    9 (17; 1.59 deg)  16.28 / 15.66 / 19.45 dB
  //   10 (20; 1.88 deg)  15.81 / 15.32 / 19.10 dB
  //   11 (24; 2.25 deg)  15.65 / 14.96 / 19.20 dB
  //   12 (32; 3.00 deg)  14.99 / 13.85 / 18.02 dB
  // The drifted pose is no better a view than the corrected one (after - drifted: +0.1 to +3.9 dB):
  // the other keyframes' Gaussians, drifted differently, do not line up there; after the
  // correction they all do. The same map built without drift renders 20.5 to 23.5 dB (the level
  // of 10 iterations per keyframe, not what the mapper reaches); the 0.5 to 2.5 dB still missing
  // after the correction were smeared in by training on mutually inconsistent poses.
  int strongly_drifted = 0;
  for (std::size_t rank = 1; rank < keyframes.size(); ++rank) {
    const double psnr_after = RenderedPsnr(&mapper, corrected[rank], keyframes[rank]->images.rgb);
    const double drift_degrees = RotationDegrees(drifted[rank], tracked[rank]);
    std::printf(
        "keyframe %lld (frame %zu, drift %.2f deg): PSNR at the drifted pose %.2f dB, at "
        "the corrected pose %.2f dB before the updates, %.2f dB after\n",
        static_cast<long long>(keyframes[rank]->id), keyframes[rank]->frame_index, drift_degrees,
        psnr_reference[rank], psnr_before[rank], psnr_after);
    // Measured +0.8 to +4.2 dB over before, +0.1 to +3.9 dB over the drifted view.
    EXPECT_GT(psnr_after, psnr_before[rank]) << "rank " << rank;
    EXPECT_GT(psnr_after, psnr_reference[rank] - 1.0) << "rank " << rank;
    if (drift_degrees >= 1.5) {
      ++strongly_drifted;
      // Measured +3.8 to +4.2 dB (+3.1 and +3.5 at 1.0 and 1.3 degrees).
      EXPECT_GT(psnr_after, psnr_before[rank] + 2.5) << "rank " << rank;
    }
  }
  EXPECT_GE(strongly_drifted, 3);
}

}  // namespace
}  // namespace rgbds::slam
