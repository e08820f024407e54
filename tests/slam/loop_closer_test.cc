// Place recognition and loop closing end to end on the synthetic sequence at 320 x 240 (its camera
// goes once around the room in 150 frames, so the last frames revisit the first ones), and the
// keyframe database's bookkeeping.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "rgbds/features/vocabulary.h"
#include "rgbds/slam/keyframe_database.h"
#include "synthetic_run.h"

namespace rgbds::slam {
namespace {

using test_support::LoopSetup;
using test_support::RunResult;
using test_support::RunSequential;
using test_support::SyntheticSequence;

// In this small room the tracker's local map reaches the first keyframes again by itself at the
// end of the loop (it "closes" the loop through covisibility before the loop closer is asked).
// The odometry horizon hook keeps it on the newest keyframes, as in a scene too large for old
// parts to come back into view, so that closing the loop is the loop closer's job.
constexpr int kHorizon = 3;

class LoopClosingEndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { sequence_ = std::make_unique<SyntheticSequence>(); }
  static void TearDownTestSuite() { sequence_.reset(); }

  static TrackerOptions Options(int horizon, double drift_degrees = 0.0) {
    TrackerOptions options = test_support::TestTrackerOptions(sequence_->settings());
    options.odometry_horizon_keyframes = horizon;
    options.drift_degrees_per_keyframe = drift_degrees;
    return options;
  }
  static LoopSetup Setup(int horizon, bool loop_closing) {
    LoopSetup setup;
    setup.loop_closing = loop_closing;
    setup.local_mapping.horizon_keyframes = horizon;
    return setup;
  }

  static std::unique_ptr<SyntheticSequence> sequence_;
};

std::unique_ptr<SyntheticSequence> LoopClosingEndToEnd::sequence_;

// The frame index at which each keyframe id was made.
std::vector<std::size_t> KeyFrameFrames(const RunResult& result) {
  std::vector<std::size_t> frames;
  for (const FrameTrackingStats& stats : result.stats) {
    if (stats.keyframe) frames.push_back(stats.frame_index);
  }
  return frames;
}

// A deliberate heading drift (0.3 degrees per keyframe, about 10 degrees over the loop, with
// the horizon so that nothing local can undo it).
constexpr double kDriftDegrees = 0.3;

TEST_F(LoopClosingEndToEnd, ClosesTheLoopWhereTheCameraRevisitsTheStart) {
  const std::vector<FrameData> frames = sequence_->Frames(0, sequence_->size());
  const LoopSetup loop = Setup(kHorizon, true);
  const RunResult result =
      RunSequential(Options(kHorizon, kDriftDegrees), sequence_->camera(), frames, &loop);
  ASSERT_TRUE(result.loops.has_value());
  for (const FrameTrackingStats& stats : result.stats) {
    EXPECT_EQ(stats.state, TrackingState::kOk) << "frame " << stats.frame_index;
  }
  ASSERT_FALSE(result.loops->loops.empty())
      << result.loops->queries << " queries, " << result.loops->consistent_candidates
      << " consistent candidates, " << result.loops->rejected_geometry << " rejected";
  // Every closed loop joins the loop's end to its start: the query keyframe in the last quarter
  // of the frames, the loop keyframe in the first quarter (a loop between other places would be
  // a false positive: the room is seen from each place once).
  const std::vector<std::size_t> keyframe_frames = KeyFrameFrames(result);
  const std::size_t quarter = frames.size() / 4;
  for (const LoopClosure& closure : result.loops->loops) {
    ASSERT_LT(static_cast<std::size_t>(closure.query_keyframe), keyframe_frames.size());
    ASSERT_LT(static_cast<std::size_t>(closure.loop_keyframe), keyframe_frames.size());
    const std::size_t query_frame = keyframe_frames[closure.query_keyframe];
    const std::size_t loop_frame = keyframe_frames[closure.loop_keyframe];
    EXPECT_GE(query_frame, frames.size() - quarter)
        << "loop " << closure.query_keyframe << " -> " << closure.loop_keyframe;
    EXPECT_LT(loop_frame, quarter)
        << "loop " << closure.query_keyframe << " -> " << closure.loop_keyframe;
    EXPECT_GE(closure.matches, LoopClosingOptions{}.min_loop_matches);
    EXPECT_TRUE(closure.global_bundle_applied);
  }
  // The same run without loop closing keeps the drift: the loop must at least halve the ATE (the
  // issue's target). Measured 2026-12: 8.11 cm without, 0.77 cm with.
  const LoopSetup open = Setup(kHorizon, false);
  const RunResult drifted =
      RunSequential(Options(kHorizon, kDriftDegrees), sequence_->camera(), frames, &open);
  const double ate_closed =
      test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames));
  const double ate_drifted =
      test_support::AteRmse(drifted.trajectory, sequence_->ReferenceOf(frames));
  std::printf("ATE RMSE with loop closing %.2f cm, without %.2f cm\n", 100.0 * ate_closed,
              100.0 * ate_drifted);
  test_support::ExpectLoopClosingHalvesTheDrift(ate_closed, ate_drifted);
  EXPECT_LT(ate_closed, 0.025);
}

TEST_F(LoopClosingEndToEnd, ClosesNoLoopOnASequenceThatNeverRevisits) {
  // A bit over half of the loop: every place is seen from one side only.
  const std::vector<FrameData> frames = sequence_->Frames(0, 90);
  const LoopSetup loop = Setup(kHorizon, true);
  const RunResult result =
      RunSequential(Options(kHorizon, kDriftDegrees), sequence_->camera(), frames, &loop);
  ASSERT_TRUE(result.loops.has_value());
  EXPECT_GT(result.loops->queries, 0u) << "the detector was never asked";
  EXPECT_TRUE(result.loops->loops.empty()) << result.loops->loops.size() << " false loops, first "
                                           << result.loops->loops.front().query_keyframe << " -> "
                                           << result.loops->loops.front().loop_keyframe;
}

TEST_F(LoopClosingEndToEnd, RelocalisesThroughTheKeyFrameDatabase) {
  // Frames 0 to 59, ten black frames (tracking is lost), then frames 10 to 29 again: the bag of
  // words of the first frame after the blackout finds its place in the database.
  std::vector<FrameData> frames = sequence_->Frames(0, 60);
  const double period = frames[1].timestamp - frames[0].timestamp;
  for (int k = 0; k < 10; ++k) {
    FrameData black = test_support::Blanked(sequence_->Frame(59), true, false);
    black.timestamp = frames.back().timestamp + period;
    frames.push_back(black);
  }
  for (std::size_t i = 10; i < 30; ++i) {
    FrameData frame = sequence_->Frame(i);
    frame.timestamp = frames.back().timestamp + period;
    frames.push_back(frame);
  }
  LoopSetup setup;
  setup.loop_closing = false;
  const RunResult result = RunSequential(Options(0), sequence_->camera(), frames, &setup);
  for (std::size_t i = 60; i < 70; ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kLost) << "black frame " << i;
  }
  EXPECT_EQ(result.stats[70].state, TrackingState::kOk);
  EXPECT_TRUE(result.stats[70].relocalised);
  for (std::size_t i = 70; i < frames.size(); ++i) {
    EXPECT_EQ(result.stats[i].state, TrackingState::kOk) << "frame " << i;
    EXPECT_FALSE(result.stats[i].new_map) << "frame " << i;
  }
  EXPECT_LT(test_support::AteRmse(result.trajectory, sequence_->ReferenceOf(frames)), 0.025);
}

// The database as the map keeps it: every keyframe with a bag of words is in it, a culled one
// leaves it, a query finds the keyframe made from the same view first.
TEST_F(LoopClosingEndToEnd, TheMapsDatabaseFollowsItsKeyFrames) {
  Map map;
  LocalMapper mapper(LocalMapperOptions{}, &map);
  InlineLocalMapping sink(&mapper);
  Tracker tracker(Options(0), sequence_->camera(), &map, &sink, &features::DefaultVocabulary());
  for (std::size_t i = 0; i < 60; ++i) tracker.Track(sequence_->Frame(i));

  Map::WriteLock lock = map.LockForWriting();
  const std::vector<KeyFrame*> keyframes = map.KeyFrames();
  ASSERT_GE(keyframes.size(), 4u);
  EXPECT_EQ(map.database().size(), keyframes.size());
  for (KeyFrame* keyframe : keyframes) {
    ASSERT_NE(keyframe->bow, nullptr);
    const std::vector<KeyFrame*> candidates =
        map.database().RelocalisationCandidates(keyframe->bow->words);
    ASSERT_FALSE(candidates.empty()) << "keyframe " << keyframe->id;
    // Its own group is found (the keyframe itself or a covisible neighbour standing for it).
    const bool own_group =
        std::find(candidates.begin(), candidates.end(), keyframe) != candidates.end() ||
        keyframe->connection_weights.count(candidates.front()) != 0;
    EXPECT_TRUE(own_group) << "keyframe " << keyframe->id << " first candidate "
                           << candidates.front()->id;
    // A loop query never returns the keyframe or its neighbours.
    for (KeyFrame* candidate : map.database().LoopCandidates(*keyframe, 0.0)) {
      EXPECT_NE(candidate, keyframe);
      EXPECT_EQ(keyframe->connection_weights.count(candidate), 0u) << candidate->id;
    }
  }
  KeyFrame* culled = keyframes[keyframes.size() / 2];
  const std::shared_ptr<const features::BagOfWords> culled_bow = culled->bow;
  map.SetBad(culled, lock);
  ASSERT_TRUE(culled->bad);
  // Culled, it keeps no matching data (only its place in the spanning tree).
  EXPECT_EQ(culled->bow, nullptr);
  EXPECT_EQ(culled->size(), 0u);
  EXPECT_TRUE(culled->map_points.empty());
  EXPECT_NE(culled->parent, nullptr);
  EXPECT_EQ(map.database().size(), keyframes.size() - 1);
  for (KeyFrame* candidate : map.database().RelocalisationCandidates(culled_bow->words)) {
    EXPECT_NE(candidate, culled);
  }
  map.Clear(lock);
  EXPECT_EQ(map.database().size(), 0u);
  EXPECT_TRUE(map.database().RelocalisationCandidates(keyframes.front()->bow->words).empty());
}

TEST(LoopClosingOptions, RejectsOutOfRangeValues) {
  LoopClosingOptions options;
  EXPECT_NO_THROW(options.Check());
  options.min_map_keyframes = 1;
  EXPECT_THROW(options.Check(), Error);
  options = LoopClosingOptions{};
  options.bow_ratio = 0.0f;
  EXPECT_THROW(options.Check(), Error);
  options = LoopClosingOptions{};
  options.min_loop_matches = 2;
  EXPECT_THROW(options.Check(), Error);
  Map map;
  EXPECT_THROW(LoopCloser(options, &map, nullptr), Error);
  EXPECT_THROW(LoopCloser(LoopClosingOptions{}, nullptr, nullptr), Error);
}

}  // namespace
}  // namespace rgbds::slam
