// The sparse map database (sparse.bin and the map folder): a map tracked on the synthetic sequence
// saved and loaded back exactly, relocalisation and tracking in a loaded map, vocabularies that
// differ, and files that must be refused.
#include "rgbds/slam/map_database.h"
#include "../support/test_files.h"

#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/binary_file.h"
#include "rgbds/core/error.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/slam/optim/pose_optimization.h"
#include "rgbds/slam/orb_matcher.h"
#include "slam_test_support.h"
#include "synthetic_run.h"

namespace rgbds::slam {
namespace {

namespace fs = std::filesystem;
using test_support::SyntheticSequence;

// Frames of the synthetic loop the saved map is built from; the loaded map is then tracked
// on from kOverlapFrom (frames it has seen) to kContinueTo (new ones).
constexpr std::size_t kMappedFrames = 36;
constexpr std::size_t kOverlapFrom = 28;
constexpr std::size_t kContinueTo = 44;

const test::ScratchRoot& kDatabaseScratch = test::RegisterScratchRoot("rgbds_map_database");

fs::path DatabaseFolder(const std::string& name) { return kDatabaseScratch.Folder(name); }

using test::ErrorOf;
using test::ExpectContains;
using test::ReadBytes;
using test::WriteBytes;

// --- Comparing two maps ---

std::int64_t IdOf(const KeyFrame* keyframe) { return keyframe == nullptr ? -1 : keyframe->id; }

template <typename Keyframes>
std::vector<std::int64_t> Ids(const Keyframes& keyframes) {
  std::vector<std::int64_t> ids;
  for (const KeyFrame* keyframe : keyframes) ids.push_back(keyframe->id);
  return ids;
}

std::vector<std::pair<std::int64_t, int>> Weights(const KeyFrame& keyframe) {
  std::vector<std::pair<std::int64_t, int>> weights;
  for (const auto& [other, weight] : keyframe.connection_weights)
    weights.emplace_back(other->id, weight);
  return weights;
}

std::vector<std::int64_t> PointIds(const KeyFrame& keyframe) {
  std::vector<std::int64_t> ids;
  for (const auto& point : keyframe.map_points) ids.push_back(point == nullptr ? -1 : point->id);
  return ids;
}

bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  return a.empty() || cv::norm(a, b, cv::NORM_INF) == 0.0;
}

void ExpectSameCalibration(const FrameCalibration& a, const FrameCalibration& b) {
  EXPECT_EQ(a.camera.width(), b.camera.width());
  EXPECT_EQ(a.camera.height(), b.camera.height());
  EXPECT_EQ(a.camera.fx(), b.camera.fx());
  EXPECT_EQ(a.camera.fy(), b.camera.fy());
  EXPECT_EQ(a.camera.cx(), b.camera.cx());
  EXPECT_EQ(a.camera.cy(), b.camera.cy());
  EXPECT_EQ(a.camera.distortion().k1, b.camera.distortion().k1);
  EXPECT_EQ(a.intrinsics.bf, b.intrinsics.bf);
  EXPECT_EQ(a.intrinsics.fx, b.intrinsics.fx);
  EXPECT_EQ(a.bounds.min_x, b.bounds.min_x);
  EXPECT_EQ(a.bounds.max_y, b.bounds.max_y);
  EXPECT_EQ(a.th_depth, b.th_depth);
  EXPECT_EQ(a.levels, b.levels);
  EXPECT_EQ(a.scale_factor, b.scale_factor);
  EXPECT_EQ(a.log_scale_factor, b.log_scale_factor);
  EXPECT_EQ(a.scale_factors, b.scale_factors);
  EXPECT_EQ(a.level_sigma2, b.level_sigma2);
  EXPECT_EQ(a.inverse_level_sigma2, b.inverse_level_sigma2);
}

void ExpectSameFeatures(const FrameFeatures& a, const FrameFeatures& b, std::int64_t id) {
  ASSERT_EQ(a.size(), b.size()) << "keyframe " << id;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const cv::KeyPoint& ka = a.keypoints[i];
    const cv::KeyPoint& kb = b.keypoints[i];
    EXPECT_TRUE(ka.pt == kb.pt && ka.size == kb.size && ka.angle == kb.angle &&
                ka.response == kb.response && ka.octave == kb.octave && ka.class_id == kb.class_id)
        << "keyframe " << id << " keypoint " << i;
    EXPECT_EQ(a.undistorted[i], b.undistorted[i]);
  }
  EXPECT_EQ(a.depth, b.depth) << "keyframe " << id;
  EXPECT_EQ(a.u_right, b.u_right) << "keyframe " << id;
  EXPECT_TRUE(SameMat(a.descriptors, b.descriptors)) << "keyframe " << id;
  EXPECT_TRUE(SameMat(a.thumbnail, b.thumbnail)) << "keyframe " << id;
  // The rebuilt grid answers window searches as the original.
  ASSERT_EQ(a.grid.size(), b.grid.size());
  for (std::size_t i = 0; i < a.size(); i += 37) {
    const Eigen::Vector2f& p = a.undistorted[i];
    EXPECT_EQ(a.grid.InArea(p.x(), p.y(), 20.0f), b.grid.InArea(p.x(), p.y(), 20.0f));
    EXPECT_EQ(a.grid.InArea(p.x(), p.y(), 40.0f, 1, 3), b.grid.InArea(p.x(), p.y(), 40.0f, 1, 3));
  }
}

void ExpectSameKeyFrame(const KeyFrame& a, const KeyFrame& b) {
  const std::int64_t id = a.id;
  EXPECT_EQ(b.id, a.id);
  EXPECT_EQ(b.frame_id, a.frame_id) << "keyframe " << id;
  EXPECT_EQ(b.frame_index, a.frame_index) << "keyframe " << id;
  EXPECT_EQ(b.timestamp, a.timestamp) << "keyframe " << id;
  EXPECT_EQ(b.bad, a.bad) << "keyframe " << id;
  EXPECT_TRUE(b.T_cam_world.matrix() == a.T_cam_world.matrix()) << "keyframe " << id;
  EXPECT_TRUE(b.T_cam_parent.matrix() == a.T_cam_parent.matrix()) << "keyframe " << id;
  EXPECT_EQ(IdOf(b.parent), IdOf(a.parent)) << "keyframe " << id;
  EXPECT_EQ(Ids(b.children), Ids(a.children)) << "keyframe " << id;
  EXPECT_EQ(Ids(b.loop_edges), Ids(a.loop_edges)) << "keyframe " << id;
  EXPECT_EQ(Weights(b), Weights(a)) << "keyframe " << id;
  EXPECT_EQ(Ids(b.covisible_by_weight), Ids(a.covisible_by_weight)) << "keyframe " << id;
  EXPECT_EQ(PointIds(b), PointIds(a)) << "keyframe " << id;
  EXPECT_TRUE(b.images.rgb.empty());
  ExpectSameCalibration(*a.calibration, *b.calibration);
  ExpectSameFeatures(*a.features, *b.features, id);
  // Good keyframes get their bags of words back (recomputed with the same vocabulary).
  if (!a.bad && a.bow != nullptr) {
    ASSERT_NE(b.bow, nullptr) << "keyframe " << id;
    EXPECT_EQ(b.bow->words, a.bow->words) << "keyframe " << id;
    EXPECT_EQ(b.bow->nodes, a.bow->nodes) << "keyframe " << id;
  }
}

void ExpectSamePoint(const MapPoint& a, const MapPoint& b) {
  const std::int64_t id = a.id;
  EXPECT_EQ(b.id, a.id);
  EXPECT_EQ(b.first_keyframe_id, a.first_keyframe_id) << "point " << id;
  EXPECT_EQ(b.p_world, a.p_world) << "point " << id;
  EXPECT_TRUE(SameMat(a.descriptor, b.descriptor)) << "point " << id;
  EXPECT_EQ(b.normal, a.normal) << "point " << id;
  EXPECT_EQ(b.min_distance, a.min_distance) << "point " << id;
  EXPECT_EQ(b.max_distance, a.max_distance) << "point " << id;
  EXPECT_EQ(IdOf(b.reference_keyframe), IdOf(a.reference_keyframe)) << "point " << id;
  EXPECT_EQ(b.observation_count, a.observation_count) << "point " << id;
  EXPECT_EQ(b.visible.load(), a.visible.load()) << "point " << id;
  EXPECT_EQ(b.found.load(), a.found.load()) << "point " << id;
  EXPECT_FALSE(b.bad);
  std::vector<std::pair<std::int64_t, int>> oa;
  std::vector<std::pair<std::int64_t, int>> ob;
  for (const auto& [keyframe, index] : a.observations) oa.emplace_back(keyframe->id, index);
  for (const auto& [keyframe, index] : b.observations) ob.emplace_back(keyframe->id, index);
  EXPECT_EQ(ob, oa) << "point " << id;
}

void ExpectSameMap(const Map& a, const Map& b) {
  const Map::ReadLock lock_a = a.LockForReading();
  const Map::ReadLock lock_b = b.LockForReading();
  EXPECT_EQ(b.KeyFrameIdCounter(), a.KeyFrameIdCounter());
  EXPECT_EQ(b.MapPointIdCounter(), a.MapPointIdCounter());
  EXPECT_EQ(IdOf(b.FirstKeyFrame()), IdOf(a.FirstKeyFrame()));
  ASSERT_EQ(Ids(b.KeyFrames()), Ids(a.KeyFrames()));
  ASSERT_EQ(Ids(b.CulledKeyFrames()), Ids(a.CulledKeyFrames()));
  // The same keyframes are searchable (a map saved without bags of words gets them at a load
  // with a vocabulary).
  if (a.database().size() > 0) {
    EXPECT_EQ(b.database().size(), a.database().size());
  }
  for (std::size_t k = 0; k < a.KeyFrames().size(); ++k) {
    ExpectSameKeyFrame(*a.KeyFrames()[k], *b.KeyFrames()[k]);
  }
  for (std::size_t k = 0; k < a.CulledKeyFrames().size(); ++k) {
    const KeyFrame* culled_a = a.CulledKeyFrames()[k];
    const KeyFrame* culled_b = b.CulledKeyFrames()[k];
    ExpectSameKeyFrame(*culled_a, *culled_b);
    // The pose of what refers to a culled keyframe, through its parents.
    EXPECT_TRUE(b.KeyFramePose(culled_b).matrix() == a.KeyFramePose(culled_a).matrix());
  }
  const auto points_a = a.MapPoints();
  const auto points_b = b.MapPoints();
  ASSERT_EQ(points_b.size(), points_a.size());
  for (std::size_t p = 0; p < points_a.size(); ++p) ExpectSamePoint(*points_a[p], *points_b[p]);
  // Every link points into its own map.
  for (const auto& point : points_b) {
    for (const auto& [keyframe, index] : point->observations) {
      EXPECT_EQ(keyframe->map_points[static_cast<std::size_t>(index)], point);
    }
  }
}

// --- A tracked map ---

class MapDatabaseEndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sequence_ = std::make_unique<SyntheticSequence>();
    map_ = std::make_unique<Map>();
    LocalMapper mapper(LocalMapperOptions{}, map_.get());
    InlineLocalMapping sink(&mapper);
    Tracker tracker(Options(), sequence_->camera(), map_.get(), &sink, &Vocabulary());
    for (std::size_t i = 0; i < kMappedFrames; ++i) tracker.Track(sequence_->Frame(i));
    trajectory_ = tracker.EstimatedTrajectory();

    // What a run long enough to close a loop and cull a keyframe would leave: a loop edge
    // between the first and the last keyframe, and a culled keyframe (if local mapping culled
    // none itself), so that both are saved and loaded too.
    const Map::WriteLock lock = map_->LockForWriting();
    const std::vector<KeyFrame*> keyframes = map_->KeyFrames();
    KeyFrame* first = keyframes.front();
    KeyFrame* last = keyframes.back();
    first->loop_edges.insert(last);
    last->loop_edges.insert(first);
    if (map_->CulledKeyFrames().empty()) map_->SetBad(keyframes[keyframes.size() / 2], lock);
  }
  static void TearDownTestSuite() {
    map_.reset();
    sequence_.reset();
  }

  static TrackerOptions Options() {
    return test_support::TestTrackerOptions(sequence_->settings());
  }
  static const features::Vocabulary& Vocabulary() { return features::DefaultVocabulary(); }

  static std::unique_ptr<SyntheticSequence> sequence_;
  static std::unique_ptr<Map> map_;
  static Trajectory trajectory_;
};

std::unique_ptr<SyntheticSequence> MapDatabaseEndToEnd::sequence_;
std::unique_ptr<Map> MapDatabaseEndToEnd::map_;
Trajectory MapDatabaseEndToEnd::trajectory_;

TEST_F(MapDatabaseEndToEnd, SavesAndLoadsEveryPartOfTheMap) {
  {
    const Map::ReadLock lock = map_->LockForReading();
    ASSERT_GE(map_->KeyFrameCount(), 5u);
    ASSERT_GE(map_->MapPointCount(), 500u);
    ASSERT_FALSE(map_->CulledKeyFrames().empty());
  }
  const fs::path path = DatabaseFolder("round_trip") / kSparseMapFile;
  const SparseMapInfo saved = SaveSparseMap(*map_, &Vocabulary(), path);
  Map loaded;
  const SparseMapInfo info = LoadSparseMap(path, &Vocabulary(), &loaded);
  {
    const Map::ReadLock lock = map_->LockForReading();
    EXPECT_EQ(saved.keyframes, map_->KeyFrameCount());
    EXPECT_EQ(saved.culled_keyframes, map_->CulledKeyFrames().size());
    EXPECT_EQ(saved.map_points, map_->MapPointCount());
  }
  EXPECT_EQ(info.format_version, 2u);
  EXPECT_EQ(info.keyframes, saved.keyframes);
  EXPECT_EQ(info.culled_keyframes, saved.culled_keyframes);
  EXPECT_EQ(info.map_points, saved.map_points);
  EXPECT_EQ(info.next_keyframe_id, saved.next_keyframe_id);
  EXPECT_EQ(info.next_point_id, saved.next_point_id);
  EXPECT_EQ(info.vocabulary_fingerprint, Vocabulary().Fingerprint());
  EXPECT_EQ(info.vocabulary_words, Vocabulary().WordCount());
  EXPECT_FALSE(info.vocabulary_mismatch);
  EXPECT_TRUE(info.warnings.empty());
  ASSERT_TRUE(info.camera.has_value());
  EXPECT_EQ(info.camera->width(), sequence_->camera().width());
  ExpectSameMap(*map_, loaded);

  // A loaded map saves to the same bytes.
  const fs::path again = path.parent_path() / "again.bin";
  SaveSparseMap(loaded, &Vocabulary(), again);
  EXPECT_EQ(ReadBytes(again), ReadBytes(path));
}

// The frame as the tracker sees it: features, bag of words, no matches yet.
Frame MakeFrame(const FrameData& data, const std::shared_ptr<const FrameCalibration>& calibration,
                features::OrbExtractor* extractor) {
  Frame frame;
  frame.id = 1000;
  frame.frame_index = data.index;
  frame.timestamp = data.timestamp;
  frame.calibration = calibration;
  frame.features = ExtractFrameFeatures(*calibration, extractor, data.rgb, data.depth);
  frame.map_points.assign(frame.size(), nullptr);
  frame.outlier.assign(frame.size(), false);
  return frame;
}

struct Relocalisation {
  std::vector<std::int64_t> candidates;
  std::vector<std::int64_t> matched_points;  // per keypoint of the frame, -1: none
  Pose T_cam_world = Pose::Identity();
  int inliers = 0;
};

// Relocalisation's steps against `map`: database candidates, bag-of-words matches with the best
// candidate, pose optimisation from its pose with the tracker's depth-aware weights.
Relocalisation Relocalise(const Map& map, const Frame& query, const features::BagOfWords& bow) {
  const Map::ReadLock lock = map.LockForReading();
  Relocalisation result;
  const std::vector<KeyFrame*> candidates = map.database().RelocalisationCandidates(bow.words);
  result.candidates = Ids(candidates);
  if (candidates.empty()) return result;
  Frame frame = query;
  SearchByBow(*candidates.front(), bow, 0.75f, &frame);
  std::vector<PoseObservation> observations;
  for (std::size_t i = 0; i < frame.size(); ++i) {
    result.matched_points.push_back(frame.map_points[i] == nullptr ? -1 : frame.map_points[i]->id);
    if (frame.map_points[i] == nullptr) continue;
    PoseObservation observation;
    observation.p_world = frame.map_points[i]->p_world;
    observation.pixel = frame.features->undistorted[i].cast<double>();
    if (frame.features->HasDepth(i)) {
      observation.u_right = frame.features->u_right[i];
      observation.disparity_information =
          frame.calibration->DisparityInformation(frame.features->depth[i]);
    }
    observation.information =
        frame.calibration
            ->inverse_level_sigma2[static_cast<std::size_t>(frame.features->keypoints[i].octave)];
    observations.push_back(observation);
  }
  result.T_cam_world = candidates.front()->T_cam_world;
  result.inliers =
      OptimizePose(frame.calibration->intrinsics, &observations, &result.T_cam_world).inliers;
  return result;
}

TEST_F(MapDatabaseEndToEnd, AFrameRelocalisesInTheLoadedMapAsInTheOriginal) {
  const fs::path path = DatabaseFolder("relocalise") / kSparseMapFile;
  SaveSparseMap(*map_, &Vocabulary(), path);
  Map loaded;
  LoadSparseMap(path, &Vocabulary(), &loaded);

  // Place recognition: every keyframe's loop candidates are the same keyframes.
  {
    const Map::ReadLock lock_a = map_->LockForReading();
    const Map::ReadLock lock_b = loaded.LockForReading();
    const std::vector<KeyFrame*> a = map_->KeyFrames();
    const std::vector<KeyFrame*> b = loaded.KeyFrames();
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(Ids(loaded.database().LoopCandidates(*b[k], 0.01)),
                Ids(map_->database().LoopCandidates(*a[k], 0.01)))
          << "keyframe " << a[k]->id;
    }
  }

  features::OrbExtractor extractor(Options().orb);
  const auto calibration = FrameCalibration::Make(sequence_->camera(), Options().baseline,
                                                  Options().th_depth_baselines, extractor);
  for (const std::size_t index : {std::size_t{7}, std::size_t{23}, kMappedFrames - 3}) {
    const Frame frame = MakeFrame(sequence_->Frame(index), calibration, &extractor);
    const features::BagOfWords bow = ComputeBagOfWords(Vocabulary(), *frame.features);
    const Relocalisation original = Relocalise(*map_, frame, bow);
    const Relocalisation reloaded = Relocalise(loaded, frame, bow);
    ASSERT_FALSE(original.candidates.empty()) << "frame " << index;
    EXPECT_EQ(reloaded.candidates, original.candidates) << "frame " << index;
    EXPECT_EQ(reloaded.matched_points, original.matched_points) << "frame " << index;
    EXPECT_GE(reloaded.inliers, 50) << "frame " << index;
    EXPECT_EQ(reloaded.inliers, original.inliers) << "frame " << index;
    EXPECT_TRUE(reloaded.T_cam_world.matrix() == original.T_cam_world.matrix())
        << "frame " << index;
    // And the pose is the one tracking found for that frame.
    for (const StampedPose& entry : trajectory_) {
      if (entry.timestamp != frame.timestamp) continue;
      EXPECT_LT(
          (reloaded.T_cam_world.inverse().translation() - entry.T_world_cam.translation()).norm(),
          0.02)
          << "frame " << index << " gt error reloc "
          << (reloaded.T_cam_world.inverse().translation() -
              sequence_->Frame(index).T_world_cam->translation())
                 .norm()
          << " tracked "
          << (entry.T_world_cam.translation() - sequence_->Frame(index).T_world_cam->translation())
                 .norm();
    }
  }
}

TEST_F(MapDatabaseEndToEnd, TrackingContinuesInALoadedMap) {
  const fs::path folder = DatabaseFolder("continue") / "map";
  const MapManifest manifest = SaveMapDatabase(folder, *map_, &Vocabulary());
  EXPECT_EQ(manifest.counts.at("keyframes"), static_cast<std::int64_t>(map_->KeyFrameCount()));
  Map loaded;
  LoadMapDatabase(folder, &Vocabulary(), &loaded);
  const std::int64_t next_id = loaded.KeyFrameIdCounter();

  LocalMapper mapper(LocalMapperOptions{}, &loaded);
  InlineLocalMapping sink(&mapper);
  Tracker tracker(Options(), sequence_->camera(), &loaded, &sink, &Vocabulary());
  std::vector<FrameTrackingStats> stats;
  for (std::size_t i = kOverlapFrom; i < kContinueTo; ++i) {
    stats.push_back(tracker.Track(sequence_->Frame(i)));
  }
  EXPECT_TRUE(stats.front().relocalised) << "the first frame did not relocalise";
  for (const FrameTrackingStats& frame : stats) {
    EXPECT_EQ(frame.state, TrackingState::kOk) << "frame " << frame.frame_index;
    EXPECT_FALSE(frame.new_map) << "frame " << frame.frame_index;
  }
  // The frames seen before get the poses the original run gave them (one world frame), and new
  // keyframes join the loaded ones with new ids.
  const Trajectory continued = tracker.EstimatedTrajectory();
  std::size_t compared = 0;
  for (const StampedPose& entry : continued) {
    for (const StampedPose& before : trajectory_) {
      if (before.timestamp != entry.timestamp) continue;
      EXPECT_LT((entry.T_world_cam.translation() - before.T_world_cam.translation()).norm(), 0.02)
          << "t = " << entry.timestamp;
      ++compared;
    }
  }
  EXPECT_GE(compared, kMappedFrames - kOverlapFrom - 1);
  const Map::ReadLock lock = loaded.LockForReading();
  EXPECT_GE(loaded.KeyFrames().back()->id, next_id) << "no keyframe was added";
  EXPECT_EQ(loaded.FirstKeyFrame()->id, 0);
}

TEST_F(MapDatabaseEndToEnd, AnotherVocabularyStillLoadsWithAWarning) {
  const fs::path path = DatabaseFolder("vocabulary") / kSparseMapFile;
  SaveSparseMap(*map_, &Vocabulary(), path);

  std::vector<cv::Mat> descriptors;
  {
    const Map::ReadLock lock = map_->LockForReading();
    for (const KeyFrame* keyframe : map_->KeyFrames())
      descriptors.push_back(keyframe->features->descriptors);
  }
  features::VocabularyTrainingOptions training;
  training.branching = 4;
  training.depth = 3;
  const features::Vocabulary other = features::Vocabulary::Train(descriptors, training);
  ASSERT_NE(other.Fingerprint(), Vocabulary().Fingerprint());

  Map loaded;
  const SparseMapInfo info = LoadSparseMap(path, &other, &loaded);
  EXPECT_TRUE(info.vocabulary_mismatch);
  ASSERT_EQ(info.warnings.size(), 1u);
  ExpectContains(info.warnings[0], fmt::format("{:016x}", Vocabulary().Fingerprint()));
  ExpectContains(info.warnings[0], fmt::format("{:016x}", other.Fingerprint()));
  ExpectContains(info.warnings[0], "recomputed");
  const Map::ReadLock lock = loaded.LockForReading();
  EXPECT_EQ(loaded.database().size(), loaded.KeyFrameCount());
  for (const KeyFrame* keyframe : loaded.KeyFrames()) {
    ASSERT_NE(keyframe->bow, nullptr);
    EXPECT_EQ(keyframe->bow->words, ComputeBagOfWords(other, *keyframe->features).words);
  }

  Map without;
  const SparseMapInfo none = LoadSparseMap(path, nullptr, &without);
  EXPECT_TRUE(none.vocabulary_mismatch);
  ASSERT_EQ(none.warnings.size(), 1u);
  ExpectContains(none.warnings[0], "without one");
  const Map::ReadLock lock_without = without.LockForReading();
  EXPECT_EQ(without.database().size(), 0u);
  EXPECT_EQ(without.KeyFrameCount(), loaded.KeyFrameCount());
  for (const KeyFrame* keyframe : without.KeyFrames()) EXPECT_EQ(keyframe->bow, nullptr);
}

// --- Hand-built maps (no tracking) ---

// Two keyframes 10 cm apart seeing the same 30 points with depth, linked by covisibility.
void BuildSmallMap(Map* map) {
  const auto calibration = test_support::TestCalibration();
  test_support::DescriptorSource source(5);
  std::vector<Eigen::Vector3d> points_world;
  std::vector<cv::Mat> descriptors;
  for (int i = 0; i < 30; ++i) {
    points_world.emplace_back(-0.6 + 0.04 * i, -0.3 + 0.02 * (i % 7), 2.0 + 0.03 * (i % 5));
    descriptors.push_back(source.Next());
  }
  std::vector<KeyFrame*> keyframes;
  for (int k = 0; k < 3; ++k) {
    const Pose T_cam_world = test_support::CameraAt(Eigen::Vector3d(0.05 * k, 0.0, 0.0));
    const auto features = test_support::MakeFeatures(
        *calibration, test_support::ProjectedKeypoints(*calibration, T_cam_world, points_world,
                                                       descriptors, /*with_depth=*/true));
    auto keyframe = test_support::MakeKeyFrame(map, calibration, features, T_cam_world);
    const Map::WriteLock lock = map->LockForWriting();
    keyframes.push_back(map->AddKeyFrame(std::move(keyframe), lock));
  }
  const Map::WriteLock lock = map->LockForWriting();
  for (int i = 0; i < 30; ++i) {
    const auto point = map->CreateMapPoint(points_world[i], keyframes[0], i, lock);
    map->AddObservation(point, keyframes[1], i, lock);
    map->AddObservation(point, keyframes[2], i, lock);
    map->UpdatePointStatistics(point.get(), lock);
  }
  for (KeyFrame* keyframe : keyframes) map->UpdateConnections(keyframe, lock);
}

TEST(MapDatabase, FolderRoundTripRecordsTheMapInTheManifest) {
  Map map;
  BuildSmallMap(&map);
  const fs::path folder = DatabaseFolder("small_folder") / "map";
  const MapManifest manifest = SaveMapDatabase(folder, map, &features::DefaultVocabulary());
  EXPECT_EQ(manifest.counts.at("keyframes"), 3);
  EXPECT_EQ(manifest.counts.at("culled_keyframes"), 0);
  EXPECT_EQ(manifest.counts.at("map_points"), 30);
  EXPECT_EQ(manifest.counts.at("next_keyframe_id"), 3);
  EXPECT_EQ(manifest.counts.at("next_point_id"), 30);
  EXPECT_EQ(manifest.vocabulary_fingerprint, features::DefaultVocabulary().Fingerprint());
  ASSERT_TRUE(manifest.camera.has_value());
  EXPECT_EQ(manifest.camera->width(), test_support::kWidth);
  ASSERT_NE(manifest.Find(kSparseMapFile), nullptr);

  Map loaded;
  MapManifest read;
  const SparseMapInfo info =
      LoadMapDatabase(folder, &features::DefaultVocabulary(), &loaded, &read);
  EXPECT_EQ(info.keyframes, 3u);
  EXPECT_EQ(read.counts, manifest.counts);
  ExpectSameMap(map, loaded);

  // New ids continue after the loaded ones.
  EXPECT_EQ(loaded.NextKeyFrameId(), 3);
  const Map::WriteLock lock = loaded.LockForWriting();
  const auto point =
      loaded.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), loaded.FirstKeyFrame(), 0, lock);
  EXPECT_EQ(point->id, 30);
}

TEST(MapDatabase, CulledKeyFramesOfAnAbandonedMapAreNotSaved) {
  Map map;
  BuildSmallMap(&map);
  {
    const Map::WriteLock lock = map.LockForWriting();
    map.SetBad(map.KeyFrames()[1], lock);
    map.Clear(lock);
  }
  BuildSmallMap(&map);
  const fs::path path = DatabaseFolder("abandoned") / kSparseMapFile;
  const SparseMapInfo info = SaveSparseMap(map, nullptr, path);
  EXPECT_EQ(info.keyframes, 3u);
  EXPECT_EQ(info.culled_keyframes, 0u);
  EXPECT_EQ(info.next_keyframe_id, 6);
  Map loaded;
  const SparseMapInfo read = LoadSparseMap(path, nullptr, &loaded);
  EXPECT_EQ(read.culled_keyframes, 0u);
  EXPECT_FALSE(read.vocabulary_mismatch);
  const Map::ReadLock lock = loaded.LockForReading();
  EXPECT_EQ(Ids(loaded.KeyFrames()), (std::vector<std::int64_t>{3, 4, 5}));
  EXPECT_TRUE(loaded.CulledKeyFrames().empty());
}

TEST(MapDatabase, LoadsOnlyIntoAnEmptyMap) {
  Map map;
  BuildSmallMap(&map);
  const fs::path path = DatabaseFolder("not_empty") / kSparseMapFile;
  SaveSparseMap(map, nullptr, path);
  Map used;
  BuildSmallMap(&used);
  const std::string message = ErrorOf([&] { LoadSparseMap(path, nullptr, &used); });
  ExpectContains(message, path.string());
  ExpectContains(message, "expected an empty map");
  const Map::ReadLock lock = used.LockForReading();
  EXPECT_EQ(used.KeyFrameCount(), 3u);
  EXPECT_EQ(used.MapPointCount(), 30u);
}

TEST(MapDatabase, RefusesTruncatedCorruptForeignAndNewerFiles) {
  Map map;
  BuildSmallMap(&map);
  const fs::path folder = DatabaseFolder("refuse");
  const fs::path good = folder / kSparseMapFile;
  SaveSparseMap(map, nullptr, good);
  const std::vector<std::uint8_t> bytes = ReadBytes(good);

  const auto expect_refused = [&](const std::string& file, const std::vector<std::uint8_t>& data,
                                  const std::string& expectation) {
    const fs::path path = folder / file;
    WriteBytes(path, data);
    Map target;
    const std::string message = ErrorOf([&] { LoadSparseMap(path, nullptr, &target); });
    ExpectContains(message, path.string());
    ExpectContains(message, expectation);
    const Map::ReadLock lock = target.LockForReading();
    EXPECT_EQ(target.KeyFrameCount(), 0u) << file;
  };
  expect_refused("truncated.bin", {bytes.begin(), bytes.end() - 100}, "truncated or corrupt");
  expect_refused("header_only.bin", {bytes.begin(), bytes.begin() + 16}, "truncated");
  std::vector<std::uint8_t> corrupt = bytes;
  corrupt[bytes.size() / 2] ^= 1;
  expect_refused("corrupt.bin", corrupt, "checksum mismatch");
  std::vector<std::uint8_t> foreign = bytes;
  foreign[7] = 'X';
  expect_refused("foreign.bin", foreign, "not a sparse map file");
  std::vector<std::uint8_t> newer = bytes;
  newer[8] = 7;
  expect_refused("newer.bin", newer, "version 7 is newer than this build reads (up to 2)");
  expect_refused("empty.bin", {}, "not a sparse map file");

  Map target;
  ExpectContains(ErrorOf([&] { LoadSparseMap(folder / "missing.bin", nullptr, &target); }),
                 "cannot open sparse map file");
}

// A version-1 file (written before the depth-aware weights) made from a version-2 one: each
// calibration's trailing depth-weights flag and noise model removed, the version set to 1 and
// the trailer (payload size, checksum) rewritten.
std::vector<std::uint8_t> AsVersion1(std::vector<std::uint8_t> bytes,
                                     const FrameCalibration& calibration) {
  std::vector<std::uint8_t> tail{static_cast<std::uint8_t>(calibration.depth_weights ? 1 : 0)};
  const DepthNoiseModel& noise = calibration.depth_noise;
  for (const double value : {noise.constant, noise.quadratic, noise.offset}) {
    const auto* raw = reinterpret_cast<const std::uint8_t*>(&value);
    tail.insert(tail.end(), raw, raw + sizeof(value));
  }
  const auto found = std::search(bytes.begin(), bytes.end(), tail.begin(), tail.end());
  EXPECT_NE(found, bytes.end()) << "no calibration tail in the version-2 file";
  if (found == bytes.end()) return bytes;
  EXPECT_EQ(std::search(found + 1, bytes.end(), tail.begin(), tail.end()), bytes.end())
      << "the calibration tail is not unique";
  bytes.erase(found, found + static_cast<std::ptrdiff_t>(tail.size()));
  bytes[8] = 1;  // format version, uint32 little-endian after the 8-byte magic
  constexpr std::size_t kHeader = 16, kTrailer = 16;
  bytes.resize(bytes.size() - kTrailer);
  const std::uint64_t payload = bytes.size() - kHeader;
  const auto* size_bytes = reinterpret_cast<const std::uint8_t*>(&payload);
  bytes.insert(bytes.end(), size_bytes, size_bytes + sizeof(payload));
  const std::uint64_t hash = Fnv1a64::Of(bytes.data(), bytes.size());
  const auto* hash_bytes = reinterpret_cast<const std::uint8_t*>(&hash);
  bytes.insert(bytes.end(), hash_bytes, hash_bytes + sizeof(hash));
  return bytes;
}

TEST(MapDatabase, ReadsAVersion1FileWithOrbSlamWeighting) {
  Map map;
  BuildSmallMap(&map);
  std::shared_ptr<const FrameCalibration> calibration;
  {
    const Map::ReadLock lock = map.LockForReading();
    calibration = map.FirstKeyFrame()->calibration;
  }
  ASSERT_TRUE(calibration->depth_weights);
  const fs::path folder = DatabaseFolder("version1");
  const fs::path current = folder / "current.bin";
  const SparseMapInfo written = SaveSparseMap(map, nullptr, current);
  EXPECT_EQ(written.format_version, 2u);
  const fs::path old = folder / "version1.bin";
  WriteBytes(old, AsVersion1(ReadBytes(current), *calibration));

  Map loaded;
  const SparseMapInfo info = LoadSparseMap(old, nullptr, &loaded);
  EXPECT_EQ(info.format_version, 1u);
  EXPECT_EQ(info.keyframes, 3u);
  EXPECT_EQ(info.map_points, 30u);
  const Map::ReadLock lock = loaded.LockForReading();
  const FrameCalibration& read = *loaded.FirstKeyFrame()->calibration;
  EXPECT_FALSE(read.depth_weights);
  EXPECT_EQ(read.DisparityInformation(2.0f), 0.0);
  EXPECT_EQ(read.intrinsics.bf, calibration->intrinsics.bf);
  EXPECT_EQ(read.level_sigma2, calibration->level_sigma2);
  for (const KeyFrame* keyframe : loaded.KeyFrames()) {
    EXPECT_EQ(keyframe->calibration.get(), &read) << "keyframe " << keyframe->id;
  }
}

TEST(MapDatabase, VocabularyFingerprintIsTheBinaryFormatsBodyHash) {
  const features::Vocabulary& vocabulary = features::DefaultVocabulary();
  const std::vector<std::uint8_t> binary = vocabulary.ToBinary();
  // After the 8-byte magic and the version, before the checksum.
  EXPECT_EQ(vocabulary.Fingerprint(), Fnv1a64::Of(binary.data() + 12, binary.size() - 12 - 8));
  EXPECT_EQ(features::Vocabulary().Fingerprint(), 0u);
}

}  // namespace
}  // namespace rgbds::slam
