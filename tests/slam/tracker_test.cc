// The tracker end to end in sequential mode (InlineLocalMapping + LocalMapper) on the synthetic
// sequence at 320 x 240: accuracy, the map it builds, the trajectory it reports, and what it does
// with input that cannot be tracked (black frames, no depth, jumps).
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "synthetic_run.h"

namespace rgbds::slam {
namespace {

using test_support::Blanked;
using test_support::RunResult;
using test_support::RunSequential;
using test_support::SyntheticSequence;

// ATE RMSE bound of the sequential run over the first 80 frames of the 150-frame loop at
// 320 x 240: measured 0.78 cm (2026-12, 20 keyframes, 1540 points); 2x headroom. (The full
// 640 x 480 300-frame sequence gives 0.46 cm.)
constexpr double kSequentialAteBound = 0.016;
// Runs that lose and recover tracking (relocalisation, a restarted map, a revisit at the loop's
// end) are bounded more loosely: measured 0.6 to 1.2 cm.
constexpr double kRecoveredAteBound = 0.025;

class TrackerEndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { sequence_ = std::make_unique<SyntheticSequence>(); }
  static void TearDownTestSuite() { sequence_.reset(); }

  static RunResult Run(const std::vector<FrameData>& frames) {
    return RunSequential(test_support::TestTrackerOptions(sequence_->settings()),
                         sequence_->camera(), frames);
  }

  static std::unique_ptr<SyntheticSequence> sequence_;
};

std::unique_ptr<SyntheticSequence> TrackerEndToEnd::sequence_;

// One character per frame, for failure messages: N new map, R relocalised, K keyframe, . tracked,
// L lost, _ not initialised.
std::string StateString(const RunResult& result) {
  std::string states;
  for (const FrameTrackingStats& stats : result.stats) {
    if (stats.state == TrackingState::kOk) {
      states += stats.new_map ? 'N' : stats.relocalised ? 'R' : stats.keyframe ? 'K' : '.';
    } else {
      states += stats.state == TrackingState::kLost ? 'L' : '_';
    }
  }
  return states;
}

std::size_t KeyFramesMade(const RunResult& result) {
  std::size_t count = 0;
  for (const FrameTrackingStats& stats : result.stats) count += stats.keyframe ? 1 : 0;
  return count;
}

// The trajectory holds exactly the frames tracked in the final map, in order.
void ExpectTrajectoryOf(const RunResult& result, const std::vector<FrameData>& frames,
                        std::size_t first_in_final_map) {
  std::vector<double> expected;
  for (std::size_t i = first_in_final_map; i < frames.size(); ++i) {
    if (result.stats[i].state == TrackingState::kOk) expected.push_back(frames[i].timestamp);
  }
  ASSERT_EQ(result.trajectory.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(result.trajectory[i].timestamp, expected[i]) << "pose " << i;
    if (i > 0) {
      EXPECT_GT(result.trajectory[i].timestamp, result.trajectory[i - 1].timestamp);
    }
    EXPECT_TRUE(result.trajectory[i].T_world_cam.matrix().allFinite());
  }
}

// Every tracked frame's motion since the previous pose of the trajectory (across any lost
// frames) agrees with the ground truth's to `tolerance` metres: a frame accepted at a wrong pose
// shows here whatever the alignment does. (At most 1.3 cm in the plain sequential run.)
void ExpectNoWrongStep(const Trajectory& estimate, const Trajectory& reference,
                       double tolerance = 0.05, double recovery_after_time = -1.0,
                       double recovery_tolerance = 0.0) {
  std::map<double, Pose> ground_truth;
  for (const StampedPose& pose : reference) ground_truth[pose.timestamp] = pose.T_world_cam;
  int recovery_steps = 0;
  for (std::size_t i = 1; i < estimate.size(); ++i) {
    ASSERT_EQ(ground_truth.count(estimate[i].timestamp), 1u);
    const Pose step_estimated = estimate[i - 1].T_world_cam.inverse() * estimate[i].T_world_cam;
    const Pose step_true = ground_truth.at(estimate[i - 1].timestamp).inverse() *
                           ground_truth.at(estimate[i].timestamp);
    // The first two steps after `recovery_after_time` (into and out of the first pose found
    // again after a jump) get `recovery_tolerance`.
    double limit = tolerance;
    if (recovery_after_time >= 0.0 && estimate[i].timestamp > recovery_after_time &&
        recovery_steps < 2) {
      limit = recovery_tolerance;
      ++recovery_steps;
    }
    EXPECT_LT((step_estimated.translation() - step_true.translation()).norm(), limit)
        << "pose " << i << " (t = " << estimate[i].timestamp << " s): moved "
        << step_estimated.translation().norm() << " m since the previous pose, truly "
        << step_true.translation().norm() << " m";
  }
}

// ORB-SLAM's 500 keypoints to start a map is half of its 1000 features: a smaller feature budget
// (small images) lowers it in proportion, or such a sequence could never start a map.
TEST(TrackerOptions, TheInitialisationThresholdIsAtMostHalfTheFeatureBudget) {
  Settings settings;
  settings.orb.n_features = 1000;
  EXPECT_EQ(TrackerOptions::FromSettings(settings).min_initial_points, 500);
  settings.orb.n_features = 1600;
  EXPECT_EQ(TrackerOptions::FromSettings(settings).min_initial_points, 500);
  settings.orb.n_features = 200;
  EXPECT_EQ(TrackerOptions::FromSettings(settings).min_initial_points, 100);
}

TEST(TrackerOptions, TheTrackingKeysReachThePoseOptimisation) {
  Settings settings;
  EXPECT_TRUE(TrackerOptions::FromSettings(settings).pose_optimization.adaptive_depth_noise);
  EXPECT_TRUE(TrackerOptions::FromSettings(settings).depth_weights);
  settings.tracking.adaptive_depth_noise = false;
  settings.tracking.depth_weights = false;
  EXPECT_FALSE(TrackerOptions::FromSettings(settings).pose_optimization.adaptive_depth_noise);
  EXPECT_FALSE(TrackerOptions::FromSettings(settings).depth_weights);
}

TEST_F(TrackerEndToEnd, SequentialModeTracksEveryFrameWithinTheAteBound) {
  const std::vector<FrameData> frames = sequence_->Frames(0, test_support::kTrackedFrames);
  const RunResult result = Run(frames);
  ASSERT_EQ(result.stats.size(), frames.size());
  const std::string states = StateString(result);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const FrameTrackingStats& stats = result.stats[i];
    EXPECT_EQ(stats.state, TrackingState::kOk) << "frame " << i << ": " << states;
    EXPECT_EQ(stats.frame_index, frames[i].index);
    EXPECT_EQ(stats.timestamp, frames[i].timestamp);
    EXPECT_GT(stats.features_with_depth, 300);
    EXPECT_FALSE(stats.relocalised) << "frame " << i;
    EXPECT_EQ(stats.new_map, i == 0) << "frame " << i;
    // Every tracked frame after the first passed the inlier threshold (min_inliers = 30).
    if (i > 0) {
      EXPECT_GE(stats.matches, 30) << "frame " << i;
    }
  }
  EXPECT_TRUE(result.stats[0].keyframe);
  // keyframes.txt-like figures: several keyframes (all of them through local mapping), points.
  EXPECT_GT(KeyFramesMade(result), 1u) << states;
  EXPECT_GT(result.keyframes, 1u);
  EXPECT_LE(result.keyframes, KeyFramesMade(result));
  EXPECT_EQ(result.mapping.keyframes, KeyFramesMade(result));
  EXPECT_GT(result.map_points, 500u);
  EXPECT_GT(result.mapping.bundle_adjustments, 0u);
  ExpectTrajectoryOf(result, frames, 0);
  // Poses stay rigid to round-off: a frame's pose relative to its keyframe and each new
  // keyframe's pose are renormalised, or their non-orthonormality doubles from keyframe to
  // keyframe (a 100k-frame run stopped on it).
  EXPECT_LT(result.keyframe_pose_error, 1e-12);
  for (const StampedPose& pose : result.trajectory) {
    EXPECT_LT(RigidTransformError(pose.T_world_cam.matrix()), 1e-12) << "t = " << pose.timestamp;
  }
  const double ate = test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames));
  EXPECT_LT(ate, kSequentialAteBound);
  RecordProperty("ate_rmse_m", std::to_string(ate));
  ExpectNoWrongStep(result.trajectory, sequence_->ReferenceOf(frames), 0.025);
}

// Rotation (degrees) and translation (metres) between two ground-truth poses.
std::pair<double, double> MotionBetween(const Pose& a, const Pose& b) {
  const Pose motion = a.inverse() * b;
  return {Eigen::AngleAxisd(Eigen::Matrix3d(motion.linear())).angle() * 180.0 / M_PI,
          motion.translation().norm()};
}

// The dense-map coverage rule (TrackerOptions::coverage_*): keyframes follow the camera's motion
// even while tracking is strong, so no stretch of the sweep goes unseen by GaussianMapping.
TEST_F(TrackerEndToEnd, CoverageRuleBoundsTheMotionBetweenKeyframes) {
  const std::vector<FrameData> frames = sequence_->Frames(0, test_support::kTrackedFrames);
  TrackerOptions options = test_support::TestTrackerOptions(sequence_->settings());
  const RunResult plain = RunSequential(options, sequence_->camera(), frames);
  options.coverage_rotation_deg = 6.0;
  options.coverage_translation = 0.15;
  const RunResult covered = RunSequential(options, sequence_->camera(), frames);
  ASSERT_EQ(covered.stats.size(), frames.size());
  double step_rotation = 0.0;  // the largest motion of one frame
  double step_translation = 0.0;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const auto [rotation, translation] =
        MotionBetween(*frames[i - 1].T_world_cam, *frames[i].T_world_cam);
    step_rotation = std::max(step_rotation, rotation);
    step_translation = std::max(step_translation, translation);
  }
  std::size_t last_keyframe = 0;
  double worst_rotation = 0.0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(covered.stats[i].state, TrackingState::kOk) << "frame " << i;
    if (i == 0 || !covered.stats[i].keyframe) continue;
    const auto [rotation, translation] =
        MotionBetween(*frames[last_keyframe].T_world_cam, *frames[i].T_world_cam);
    // A keyframe is made on the first frame past either threshold (or earlier, by ORB-SLAM's
    // rule): at most one frame's motion beyond each (with the estimate's error of a few
    // millimetres and tenths of a degree).
    EXPECT_TRUE(rotation <= 6.0 + step_rotation + 0.5 &&
                translation <= 0.15 + step_translation + 0.01)
        << "keyframes at frames " << last_keyframe << " and " << i << ": " << rotation
        << " degrees, " << translation << " m apart";
    worst_rotation = std::max(worst_rotation, rotation);
    last_keyframe = i;
  }
  EXPECT_GT(KeyFramesMade(covered), KeyFramesMade(plain)) << "the rule adds keyframes";
  EXPECT_LT(test_support::AteRmse(covered.trajectory, sequence_->ReferenceOf(frames)),
            kSequentialAteBound);
  RecordProperty("worst_rotation_between_keyframes_deg", std::to_string(worst_rotation));
}

TEST_F(TrackerEndToEnd, SequentialModeIsDeterministic) {
  const std::vector<FrameData> frames = sequence_->Frames(0, 40);
  const RunResult first = Run(frames);
  const RunResult second = Run(frames);
  EXPECT_EQ(StateString(first), StateString(second));
  EXPECT_EQ(first.keyframes, second.keyframes);
  EXPECT_EQ(first.map_points, second.map_points);
  ASSERT_EQ(first.trajectory.size(), second.trajectory.size());
  for (std::size_t i = 0; i < first.trajectory.size(); ++i) {
    EXPECT_EQ(first.trajectory[i].T_world_cam.matrix(), second.trajectory[i].T_world_cam.matrix())
        << "pose " << i;
  }
}

TEST_F(TrackerEndToEnd, BlackFramesFromTheStartLeaveTheTrackerUninitialised) {
  // A covered lens (valid depth, black colour) for 10 frames, then the real images.
  std::vector<FrameData> frames;
  for (std::size_t i = 0; i < 10; ++i) frames.push_back(Blanked(sequence_->Frame(i), true, false));
  RunResult result = Run(frames);
  for (const FrameTrackingStats& stats : result.stats) {
    EXPECT_EQ(stats.state, TrackingState::kNotInitialised);
    EXPECT_EQ(stats.features, 0);
    EXPECT_FALSE(stats.keyframe);
  }
  EXPECT_TRUE(result.trajectory.empty());
  EXPECT_EQ(result.keyframes, 0u);
  EXPECT_EQ(result.map_points, 0u);
  EXPECT_EQ(result.mapping.keyframes, 0u);

  for (std::size_t i = 10; i < 30; ++i) frames.push_back(sequence_->Frame(i));
  result = Run(frames);
  const std::string states = StateString(result);
  EXPECT_TRUE(result.stats[10].new_map) << states;
  for (std::size_t i = 10; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i << ": " << states;
  }
  ExpectTrajectoryOf(result, frames, 10);
  EXPECT_EQ(result.trajectory.size(), 20u);
}

TEST_F(TrackerEndToEnd, FramesWithoutValidDepthLeaveTheTrackerUninitialised) {
  // Depth all zero (the readers' "missing"), then NaN, then negative: none of it is depth.
  std::vector<FrameData> frames;
  for (std::size_t i = 0; i < 15; ++i) {
    FrameData frame = Blanked(sequence_->Frame(i), false, true);
    if (i >= 5) frame.depth.setTo(i < 10 ? std::nanf("") : -1.0f);
    frames.push_back(frame);
  }
  const RunResult result = Run(frames);
  for (const FrameTrackingStats& stats : result.stats) {
    EXPECT_EQ(stats.state, TrackingState::kNotInitialised) << "frame " << stats.frame_index;
    EXPECT_GT(stats.features, 300);
    EXPECT_EQ(stats.features_with_depth, 0);
  }
  EXPECT_TRUE(result.trajectory.empty());
  EXPECT_EQ(result.keyframes, 0u);
  EXPECT_EQ(result.map_points, 0u);
}

TEST_F(TrackerEndToEnd, BlackFramesInAnEstablishedMapAreLostThenRelocalised) {
  // Frames 40 to 44 black without depth: the map then has more than 5 keyframes, so the tracker
  // keeps it and finds its pose again at the first real frame (6 frames, ~35 cm and ~20 degrees,
  // after the last tracked one), by the motion model over the dropout. (Relocalisation with no
  // prior can settle here on a pose shifted by the period of the striped fabric: it did under
  // clang, 12 cm off, with more inliers than the true pose got.)
  std::vector<FrameData> frames = sequence_->Frames(0, test_support::kTrackedFrames);
  for (std::size_t i = 40; i < 45; ++i) frames[i] = Blanked(frames[i], true, true);
  const RunResult result = Run(frames);
  const std::string states = StateString(result);
  for (std::size_t i = 0; i < 40; ++i) EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << i;
  for (std::size_t i = 40; i < 45; ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kLost) << "frame " << i << ": " << states;
    EXPECT_FALSE(result.stats[i].new_map);
  }
  EXPECT_TRUE(result.stats[45].relocalised) << states;
  EXPECT_TRUE(result.stats[45].bridged) << states;
  for (std::size_t i = 45; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i << ": " << states;
  }
  ExpectTrajectoryOf(result, frames, 0);
  EXPECT_EQ(result.trajectory.size(), frames.size() - 5);
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)),
            kRecoveredAteBound);
  ExpectNoWrongStep(result.trajectory, sequence_->ReferenceOf(frames));
}

TEST_F(TrackerEndToEnd, BlackFramesInAYoungMapRestartIt) {
  // Frames 4 to 7 black without depth while the map has at most 5 keyframes: the tracker drops
  // the map (the frames tracked in it leave the trajectory) and starts a new one at frame 8.
  std::vector<FrameData> frames = sequence_->Frames(0, 40);
  for (std::size_t i = 4; i < 8; ++i) frames[i] = Blanked(frames[i], true, true);
  const RunResult result = Run(frames);
  const std::string states = StateString(result);
  EXPECT_TRUE(result.stats[4].new_map) << states;
  for (std::size_t i = 4; i < 8; ++i) {
    EXPECT_NE(result.stats[i].state, TrackingState::kOk) << "frame " << i << ": " << states;
  }
  EXPECT_TRUE(result.stats[8].new_map) << states;
  for (std::size_t i = 8; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i << ": " << states;
  }
  ExpectTrajectoryOf(result, frames, 8);
  EXPECT_EQ(result.trajectory.size(), 32u);
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)),
            kRecoveredAteBound);
  ExpectNoWrongStep(result.trajectory, sequence_->ReferenceOf(frames));
}

TEST_F(TrackerEndToEnd, AJumpOfTwentyFramesIsTrackedThrough) {
  // 20 frames of this loop skipped (40 of the full-rate sequence: 94 cm). The motion model's
  // prediction then fails, and no pose that RANSAC did not confirm is accepted: the jump frame
  // is lost (it was once accepted 27 cm off and made a keyframe), the next ones relocalise. The
  // first pose found again is less exact at this size (bf is 12.8 px, so depth constrains
  // little): 13.4 cm of step error measured, corrected on the next frame; later steps within
  // 5 cm.
  std::vector<FrameData> frames = sequence_->Frames(0, 30);
  const std::vector<FrameData> after = sequence_->Frames(50, test_support::kTrackedFrames);
  frames.insert(frames.end(), after.begin(), after.end());
  const RunResult result = Run(frames);
  const std::string states = StateString(result);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (i >= 30 && i < 32) continue;
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i << ": " << states;
  }
  ExpectTrajectoryOf(result, frames, 0);
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)),
            kRecoveredAteBound);
  ExpectNoWrongStep(result.trajectory, sequence_->ReferenceOf(frames), 0.05, frames[29].timestamp,
                    0.2);
}

TEST_F(TrackerEndToEnd, AJumpIntoAnUnmappedPlaceIsLostUntilTheCameraReturns) {
  // 40 frames of this loop skipped (a quarter of the room): nothing mapped is in view, and with
  // more than 5 keyframes the map is kept, so the tracker stays lost (trying to relocalise on
  // every frame) until the loop comes back to the start, where it relocalises.
  std::vector<FrameData> frames = sequence_->Frames(0, 30);
  const std::vector<FrameData> after = sequence_->Frames(70, sequence_->size());
  frames.insert(frames.end(), after.begin(), after.end());
  const RunResult result = Run(frames);
  const std::string states = StateString(result);
  EXPECT_EQ(result.stats[30].state, TrackingState::kLost) << states;
  std::size_t relocalised_at = 0;
  for (std::size_t i = 30; i < frames.size(); ++i) {
    EXPECT_FALSE(result.stats[i].new_map) << "frame " << i << ": " << states;
    if (result.stats[i].relocalised && relocalised_at == 0) relocalised_at = i;
  }
  ASSERT_GT(relocalised_at, 0u) << states;
  // Relocalised near the loop's end (frames 140 to 149 look at the start's walls).
  EXPECT_GE(frames[relocalised_at].index, 130u) << states;
  for (std::size_t i = relocalised_at; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i << ": " << states;
  }
  ExpectTrajectoryOf(result, frames, 0);
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)),
            kRecoveredAteBound);
  // The relocalised pose after 115 frames away is less exact: 8 cm of step error measured (6.7 cm
  // from the truth relative to the first frame, 1.2 cm two frames later).
  ExpectNoWrongStep(result.trajectory, sequence_->ReferenceOf(frames), 0.1);
}

TEST_F(TrackerEndToEnd, JumpingBackToAMappedPlaceRelocalises) {
  // Frames 0 to 59, then 10 to 29 again (timestamps continue: a camera carried back): lost on
  // the jump at most briefly, relocalised in the existing map, then tracked.
  std::vector<FrameData> frames = sequence_->Frames(0, 60);
  const double period = frames[1].timestamp - frames[0].timestamp;
  for (std::size_t i = 10; i < 30; ++i) {
    FrameData frame = sequence_->Frame(i);
    frame.timestamp = frames.back().timestamp + period;
    frames.push_back(frame);
  }
  const RunResult result = Run(frames);
  const std::string states = StateString(result);
  std::size_t recovered_at = 0;
  for (std::size_t i = 60; i < frames.size(); ++i) {
    EXPECT_FALSE(result.stats[i].new_map) << "frame " << i << ": " << states;
    if (result.stats[i].state == TrackingState::kOk && recovered_at == 0) recovered_at = i;
  }
  ASSERT_GT(recovered_at, 0u) << states;
  EXPECT_LE(recovered_at, 62u) << states;
  EXPECT_TRUE(result.stats[recovered_at].relocalised) << states;
  // A camera carried elsewhere is found by relocalisation, not by the motion model.
  EXPECT_FALSE(result.stats[recovered_at].bridged) << states;
  for (std::size_t i = recovered_at; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i << ": " << states;
  }
  ExpectTrajectoryOf(result, frames, 0);
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)),
            kRecoveredAteBound);
  ExpectNoWrongStep(result.trajectory, sequence_->ReferenceOf(frames));
}

}  // namespace
}  // namespace rgbds::slam
