#pragma once

// A System run on frames of the synthetic loop and what the tests check of it (system_test.cc,
// system_long_test.cc).

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "rgbds/app/system.h"
#include "rgbds/eval/image_metrics.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/gaussian/render_images.h"
#include "system_test_support.h"

namespace rgbds::app::test_support {

struct Outcome {
  SystemResult result;
  Trajectory trajectory;
  double ate = 0.0;   // ATE RMSE (m) against the ground truth
  double psnr = 0.0;  // mean PSNR (dB, 8-bit colour) of the map at the estimated poses of the
                      // frames asked for, against their images
  std::size_t gaussians = 0;
  std::size_t gaussian_keyframes = 0;
  // Largest difference between a keyframe's pose in the Gaussian map and in the map database
  // (translation in metres; rotation as the Frobenius norm of the difference).
  double max_translation_difference = 0.0;
  double max_rotation_difference = 0.0;
  std::size_t compared_keyframes = 0;
};

// Runs `frames` through a System; the PSNR is over the frames at the positions `psnr_at` of
// `frames` (all tracked: the trajectory has one pose per frame, in order).
inline Outcome RunSystem(const SystemOptions& options, const std::vector<FrameData>& frames,
                         const std::vector<std::size_t>& psnr_at) {
  System system(options, Sequence().camera(), &features::DefaultVocabulary());
  for (const FrameData& frame : frames) system.AddFrame(frame);
  Outcome outcome;
  outcome.result = system.Finish();
  outcome.trajectory = system.EstimatedTrajectory();
  outcome.ate = slam::test_support::AteRmse(outcome.trajectory, Sequence().ReferenceOf(frames));
  system.WithGaussianMap([&](GaussianMapper& map) {
    if (outcome.trajectory.size() == frames.size() && !psnr_at.empty()) {
      double sum = 0.0;
      for (const std::size_t k : psnr_at) {
        RenderOutput render;
        map.Render(Sequence().camera(), outcome.trajectory[k].T_world_cam, &render);
        sum += ComputePsnr(ToRgb8(render.rgb), frames[k].rgb).psnr_db;
      }
      outcome.psnr = sum / static_cast<double>(psnr_at.size());
    }
    outcome.gaussians = map.model().size();
    outcome.gaussian_keyframes = map.stats().keyframes;
    const slam::Map::ReadLock lock = system.map().LockForReading();
    std::vector<slam::KeyFrame*> keyframes = system.map().KeyFrames();
    for (slam::KeyFrame* culled : system.map().CulledKeyFrames()) keyframes.push_back(culled);
    for (const slam::KeyFrame* keyframe : keyframes) {
      const auto id = static_cast<std::uint32_t>(keyframe->id);
      if (!map.HasKeyframe(id)) continue;
      const Pose in_map = system.map().KeyFramePose(keyframe).inverse();
      const Pose in_gaussians = map.KeyframePose(id);
      outcome.max_translation_difference =
          std::max(outcome.max_translation_difference,
                   (in_map.translation() - in_gaussians.translation()).norm());
      outcome.max_rotation_difference = std::max(outcome.max_rotation_difference,
                                                 (in_map.linear() - in_gaussians.linear()).norm());
      ++outcome.compared_keyframes;
    }
  });
  return outcome;
}

inline void ExpectConsistent(const Outcome& outcome, std::size_t frames) {
  ASSERT_EQ(outcome.result.frames.size(), frames);
  for (const slam::FrameTrackingStats& stats : outcome.result.frames) {
    EXPECT_EQ(stats.state, slam::TrackingState::kOk) << "frame " << stats.frame_index;
  }
  EXPECT_EQ(outcome.trajectory.size(), frames);
  EXPECT_GE(outcome.gaussian_keyframes, 3u);
  EXPECT_EQ(outcome.compared_keyframes, outcome.gaussian_keyframes)
      << "every keyframe GaussianMapping has is in the map database";
  EXPECT_GT(outcome.gaussians, 1000u);
  EXPECT_EQ(outcome.result.gaussian.iterations,
            static_cast<long long>(outcome.gaussian_keyframes) * 4 + 10);
  // After local BA, loop closing and the final BA, the Gaussian map's keyframes are where the
  // map database has them: every correction was forwarded.
  EXPECT_LT(outcome.max_translation_difference, 1e-9);
  EXPECT_LT(outcome.max_rotation_difference, 1e-9);
  ASSERT_TRUE(outcome.result.final_bundle.has_value());
  EXPECT_FALSE(outcome.result.final_bundle->updates.empty());
}

}  // namespace rgbds::app::test_support
