// The map database: ids, observations, point fusion and statistics, the covisibility graph, the
// spanning tree when keyframes are culled, and the write-lock check.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "../../src/slam/bundle_window.h"
#include "rgbds/core/error.h"
#include "rgbds/features/feature_matching.h"
#include "rgbds/slam/map.h"
#include "slam_test_support.h"

namespace rgbds::slam {
namespace {

using test_support::CameraAt;
using test_support::KeypointSpec;
using test_support::MakeFeatures;
using test_support::MakeKeyFrame;
using test_support::TestCalibration;

// A keyframe with `keypoints` keypoints on a grid, each with depth 2 m (or none), level 0 and a
// random descriptor. Only the map's bookkeeping looks at them.
std::shared_ptr<KeyFrame> GridKeyFrame(Map* map, int keypoints, std::uint32_t seed,
                                       const Pose& T_cam_world = Pose::Identity(),
                                       bool with_depth = true) {
  const auto calibration = TestCalibration();
  test_support::DescriptorSource descriptors(seed);
  std::vector<KeypointSpec> specs;
  for (int i = 0; i < keypoints; ++i) {
    KeypointSpec spec;
    spec.pixel = Eigen::Vector2f(20.0f + 15.0f * static_cast<float>(i % 40),
                                 20.0f + 15.0f * static_cast<float>(i / 40));
    spec.depth = with_depth ? 2.0f : -1.0f;
    spec.descriptor = descriptors.Next();
    specs.push_back(spec);
  }
  return MakeKeyFrame(map, calibration, MakeFeatures(*calibration, specs), T_cam_world);
}

KeyFrame* AddGridKeyFrame(Map* map, int keypoints, std::uint32_t seed,
                          const Pose& T_cam_world = Pose::Identity(), bool with_depth = true) {
  auto keyframe = GridKeyFrame(map, keypoints, seed, T_cam_world, with_depth);
  const Map::WriteLock lock = map->LockForWriting();
  return map->AddKeyFrame(std::move(keyframe), lock);
}

TEST(Map, IssuesConsecutiveKeyFrameAndPointIds) {
  Map map;
  EXPECT_EQ(map.NextKeyFrameId(), 0);
  EXPECT_EQ(map.NextKeyFrameId(), 1);
  KeyFrame* keyframe = AddGridKeyFrame(&map, 4, 1);
  EXPECT_EQ(keyframe->id, 2);
  EXPECT_EQ(map.FirstKeyFrame(), keyframe);
  const Map::WriteLock lock = map.LockForWriting();
  for (int i = 0; i < 4; ++i) {
    const auto point = map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), keyframe, i, lock);
    EXPECT_EQ(point->id, i);
    EXPECT_EQ(point->first_keyframe_id, keyframe->id);
    EXPECT_EQ(point->reference_keyframe, keyframe);
  }
  EXPECT_EQ(map.MapPointCount(), 4u);
  EXPECT_EQ(map.KeyFrameCount(), 1u);
}

TEST(Map, AddKeyFrameRegistersItsMapPointsAsObservations) {
  Map map;
  KeyFrame* first = AddGridKeyFrame(&map, 4, 1);
  std::vector<std::shared_ptr<MapPoint>> points;
  {
    const Map::WriteLock lock = map.LockForWriting();
    for (int i = 0; i < 4; ++i) {
      points.push_back(map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), first, i, lock));
    }
    map.SetBad(points[3].get(), lock);
  }
  EXPECT_EQ(points[0]->observation_count, 2);  // one observation with depth counts twice

  // The second keyframe has no depth: its observations count once. Keypoint 2 repeats point 0
  // (only the first keypoint keeps it) and keypoint 3 refers to a bad point (dropped).
  auto second = GridKeyFrame(&map, 4, 2, Pose::Identity(), /*with_depth=*/false);
  second->map_points = {points[0], points[1], points[0], points[3]};
  const std::uint64_t version = map.version();
  KeyFrame* added = nullptr;
  {
    const Map::WriteLock lock = map.LockForWriting();
    added = map.AddKeyFrame(second, lock);
  }
  EXPECT_GT(map.version(), version);
  EXPECT_EQ(added->map_points[0], points[0]);
  EXPECT_EQ(added->map_points[1], points[1]);
  EXPECT_EQ(added->map_points[2], nullptr);
  EXPECT_EQ(added->map_points[3], nullptr);
  ASSERT_EQ(points[0]->observations.count(added), 1u);
  EXPECT_EQ(points[0]->observations.at(added), 0);
  EXPECT_EQ(points[0]->observation_count, 3);
  EXPECT_EQ(points[1]->observations.at(added), 1);
  EXPECT_TRUE(points[3]->observations.empty());
  EXPECT_EQ(map.KeyFrameCount(), 2u);
  EXPECT_EQ(map.FirstKeyFrame(), first);
}

TEST(Map, ErasingObservationsUntilTwoAreLeftMakesThePointBad) {
  Map map;
  KeyFrame* with_depth = AddGridKeyFrame(&map, 2, 1);
  KeyFrame* without_depth = AddGridKeyFrame(&map, 2, 2, Pose::Identity(), false);
  KeyFrame* third = AddGridKeyFrame(&map, 2, 3);
  const Map::WriteLock lock = map.LockForWriting();
  const auto point = map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), with_depth, 0, lock);
  map.AddObservation(point, without_depth, 1, lock);
  map.AddObservation(point, third, 0, lock);
  EXPECT_EQ(point->observation_count, 5);
  EXPECT_EQ(without_depth->map_points[1], point);
  map.AddObservation(point, third, 1, lock);  // already observed there: ignored
  EXPECT_EQ(point->observation_count, 5);
  EXPECT_EQ(third->map_points[1], nullptr);

  // Erasing the reference keyframe's observation moves the reference to another observer.
  map.EraseObservation(point.get(), with_depth, lock);
  EXPECT_FALSE(point->bad);
  EXPECT_EQ(point->observation_count, 3);
  EXPECT_EQ(with_depth->map_points[0], nullptr);
  EXPECT_NE(point->reference_keyframe, with_depth);
  EXPECT_EQ(map.MapPointCount(), 1u);
  map.EraseObservation(point.get(), with_depth, lock);  // not observed there any more: no-op
  EXPECT_EQ(point->observation_count, 3);

  // 3 - 1 = 2 left: bad, out of the map and out of the last keyframe.
  map.EraseObservation(point.get(), without_depth, lock);
  EXPECT_TRUE(point->bad);
  EXPECT_EQ(map.MapPointCount(), 0u);
  EXPECT_TRUE(point->observations.empty());
  EXPECT_EQ(third->map_points[0], nullptr);
  EXPECT_EQ(without_depth->map_points[1], nullptr);
}

TEST(Map, ReplaceMovesTheObservationsAndMarksTheOldPointReplaced) {
  Map map;
  KeyFrame* a = AddGridKeyFrame(&map, 3, 1);
  KeyFrame* b = AddGridKeyFrame(&map, 3, 2);
  KeyFrame* c = AddGridKeyFrame(&map, 3, 3);
  const Map::WriteLock lock = map.LockForWriting();
  const auto old_point = map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), a, 0, lock);
  map.AddObservation(old_point, b, 0, lock);
  const auto new_point = map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), b, 1, lock);
  map.AddObservation(new_point, c, 2, lock);
  old_point->visible = 10;
  old_point->found = 4;
  new_point->visible = 5;
  new_point->found = 3;

  map.Replace(old_point.get(), new_point, lock);
  EXPECT_TRUE(old_point->bad);
  EXPECT_EQ(old_point->replaced_by, new_point);
  EXPECT_TRUE(old_point->observations.empty());
  // a's observation moves to the new point; b already observes it (keypoint 1), so b's keypoint 0
  // loses its point.
  EXPECT_EQ(a->map_points[0], new_point);
  EXPECT_EQ(b->map_points[0], nullptr);
  EXPECT_EQ(b->map_points[1], new_point);
  ASSERT_EQ(new_point->observations.size(), 3u);
  EXPECT_EQ(new_point->observations.at(a), 0);
  EXPECT_EQ(new_point->observations.at(b), 1);
  EXPECT_EQ(new_point->observations.at(c), 2);
  EXPECT_EQ(new_point->observation_count, 6);
  EXPECT_EQ(new_point->visible.load(), 15);
  EXPECT_EQ(new_point->found.load(), 7);
  EXPECT_EQ(map.MapPointCount(), 1u);
  EXPECT_EQ(map.MapPoints().front(), new_point);
}

TEST(Map, PointStatisticsTakeTheMedianDescriptorNormalAndScaleRange) {
  Map map;
  const auto calibration = TestCalibration();
  test_support::DescriptorSource source(11);
  const cv::Mat centre = source.Next();
  // Five views whose descriptors are the centre (view 2) and four others 4 bits from it, each
  // in different bits: medians of distances (self included) are 4 for the centre, 8 for others.
  const cv::Mat descriptors[5] = {
      test_support::FlipBits(centre, 0, 4), test_support::FlipBits(centre, 4, 4), centre,
      test_support::FlipBits(centre, 8, 4), test_support::FlipBits(centre, 12, 4)};
  const Eigen::Vector3d p_world(0.0, 0.0, 2.0);
  const Eigen::Vector3d centres[5] = {
      {0.0, 0.0, 0.0}, {0.3, 0.0, 0.0}, {-0.3, 0.0, 0.0}, {0.0, 0.3, 0.0}, {0.0, -0.3, 0.5}};
  std::vector<KeyFrame*> keyframes;
  for (int k = 0; k < 5; ++k) {
    const Pose T_cam_world = CameraAt(centres[k]);
    KeypointSpec spec =
        test_support::ProjectedKeypoints(*calibration, T_cam_world, {p_world}, {descriptors[k]},
                                         true, /*level=*/k == 0 ? 2 : 0)
            .front();
    auto keyframe =
        MakeKeyFrame(&map, calibration, MakeFeatures(*calibration, {spec}), T_cam_world);
    const Map::WriteLock lock = map.LockForWriting();
    keyframes.push_back(map.AddKeyFrame(keyframe, lock));
  }
  const Map::WriteLock lock = map.LockForWriting();
  const auto point = map.CreateMapPoint(p_world, keyframes[0], 0, lock);
  for (int k = 1; k < 5; ++k) map.AddObservation(point, keyframes[k], 0, lock);
  map.UpdatePointStatistics(point.get(), lock);

  EXPECT_EQ(features::HammingDistance(point->descriptor, 0, centre, 0), 0);
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& c : centres) normal += (p_world - c).normalized();
  EXPECT_LT((point->normal - normal.normalized()).norm(), 1e-12);
  // The reference keyframe (the first, at 2 m, level 2) sets the range: max = 2 * 1.2^2,
  // min = max / 1.2^7.
  EXPECT_EQ(point->reference_keyframe, keyframes[0]);
  EXPECT_NEAR(point->max_distance, 2.0 * 1.44, 1e-6);
  EXPECT_NEAR(point->min_distance, 2.0 * 1.44 / std::pow(1.2, 7), 1e-6);
}

// `count` new points observed by every keyframe in `observers` (keypoints taken in order from
// `next_index`, one per keyframe).
void SharePoints(Map* map, const std::vector<KeyFrame*>& observers, int count,
                 std::vector<int>* next_index, const Map::WriteLock& lock) {
  for (int p = 0; p < count; ++p) {
    std::shared_ptr<MapPoint> point;
    for (KeyFrame* observer : observers) {
      const int index = (*next_index)[static_cast<std::size_t>(observer->id)]++;
      if (point == nullptr) {
        point = map->CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), observer, index, lock);
      } else {
        map->AddObservation(point, observer, index, lock);
      }
    }
  }
}

TEST(Map, UpdateConnectionsKeepsEdgesOfFifteenOrMoreWithTheStrongestAsFallback) {
  Map map;
  std::vector<KeyFrame*> kf;
  for (int k = 0; k < 4; ++k) kf.push_back(AddGridKeyFrame(&map, 200, 10 + k));
  std::vector<int> next_index(4, 0);
  const Map::WriteLock lock = map.LockForWriting();
  SharePoints(&map, {kf[0], kf[1]}, 20, &next_index, lock);
  SharePoints(&map, {kf[1], kf[2]}, 15, &next_index, lock);
  SharePoints(&map, {kf[0], kf[2]}, 14, &next_index, lock);
  SharePoints(&map, {kf[0], kf[3]}, 5, &next_index, lock);
  SharePoints(&map, {kf[2], kf[3]}, 3, &next_index, lock);
  for (int k = 0; k < 4; ++k) map.UpdateConnections(kf[k], lock);

  EXPECT_EQ(kf[0]->connection_weights.at(kf[1]), 20);
  EXPECT_EQ(kf[1]->connection_weights.at(kf[0]), 20);
  EXPECT_EQ(kf[1]->connection_weights.at(kf[2]), 15);
  EXPECT_EQ(kf[2]->connection_weights.at(kf[1]), 15);
  EXPECT_EQ(kf[2]->connection_weights.count(kf[0]), 0u);  // 14 < 15
  EXPECT_EQ(kf[0]->connection_weights.count(kf[2]), 0u);
  // kf3 has only weak neighbours (5 and 3): it keeps the strongest, both ways.
  ASSERT_EQ(kf[3]->connection_weights.size(), 1u);
  EXPECT_EQ(kf[3]->connection_weights.at(kf[0]), 5);
  EXPECT_EQ(kf[0]->connection_weights.at(kf[3]), 5);
  EXPECT_EQ(kf[2]->connection_weights.count(kf[3]), 0u);
  EXPECT_EQ(kf[0]->covisible_by_weight, (std::vector<KeyFrame*>{kf[1], kf[3]}));

  // The spanning tree: the root has no parent, the others hang under their strongest neighbour
  // at their first connection.
  EXPECT_EQ(kf[0]->parent, nullptr);
  EXPECT_EQ(kf[1]->parent, kf[0]);
  EXPECT_EQ(kf[2]->parent, kf[1]);
  EXPECT_EQ(kf[3]->parent, kf[0]);
  EXPECT_EQ(kf[0]->children.size(), 2u);

  // A stronger neighbour later reorders the covisibles but does not move the parent.
  SharePoints(&map, {kf[0], kf[2]}, 30, &next_index, lock);
  map.UpdateConnections(kf[2], lock);
  EXPECT_EQ(kf[2]->connection_weights.at(kf[0]), 44);
  EXPECT_EQ(kf[2]->covisible_by_weight.front(), kf[0]);
  EXPECT_EQ(kf[2]->parent, kf[1]);
}

// kf0 (root) - kf1 - {kf2, kf3}: kf2 also sees kf0 (weight 20), kf3 sees kf2 (weight 25).
struct TreeMap {
  Map map;
  std::vector<KeyFrame*> kf;
};

void BuildTree(TreeMap* tree) {
  Map& map = tree->map;
  for (int k = 0; k < 4; ++k) {
    tree->kf.push_back(AddGridKeyFrame(
        &map, 200, 20 + k,
        MakePose(Eigen::AngleAxisd(0.1 * k, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                 Eigen::Vector3d(0.2 * k, 0.0, 0.05 * k))));
  }
  std::vector<KeyFrame*>& kf = tree->kf;
  std::vector<int> next_index(4, 0);
  const Map::WriteLock lock = map.LockForWriting();
  SharePoints(&map, {kf[0], kf[1]}, 40, &next_index, lock);
  SharePoints(&map, {kf[0], kf[2]}, 20, &next_index, lock);
  SharePoints(&map, {kf[1], kf[2]}, 30, &next_index, lock);
  SharePoints(&map, {kf[2], kf[3]}, 25, &next_index, lock);
  SharePoints(&map, {kf[1], kf[3]}, 30, &next_index, lock);
  for (KeyFrame* keyframe : kf) map.UpdateConnections(keyframe, lock);
}

TEST(Map, CullingAKeyFrameDropsItsObservationsAndReparentsItsChildren) {
  TreeMap tree;
  BuildTree(&tree);
  std::vector<KeyFrame*>& kf = tree.kf;
  Map& map = tree.map;
  ASSERT_EQ(kf[1]->parent, kf[0]);
  ASSERT_EQ(kf[2]->parent, kf[1]);
  ASSERT_EQ(kf[3]->parent, kf[1]);
  ASSERT_EQ(map.MapPointCount(), 145u);
  std::vector<std::shared_ptr<MapPoint>> kf1_points = kf[1]->ValidMapPoints();
  ASSERT_EQ(kf1_points.size(), 100u);

  const Map::WriteLock lock = map.LockForWriting();
  map.SetBad(kf[1], lock);
  EXPECT_TRUE(kf[1]->bad);
  EXPECT_EQ(map.KeyFrames(), (std::vector<KeyFrame*>{kf[0], kf[2], kf[3]}));
  // Its points had two observations each (with depth: 4), left with one (2): all bad.
  for (const auto& point : kf1_points) EXPECT_TRUE(point->bad);
  EXPECT_EQ(map.MapPointCount(), 45u);
  EXPECT_TRUE(kf[1]->ValidMapPoints().empty());
  for (KeyFrame* keyframe : {kf[0], kf[2], kf[3]}) {
    EXPECT_EQ(keyframe->connection_weights.count(kf[1]), 0u) << "keyframe " << keyframe->id;
    for (KeyFrame* covisible : keyframe->covisible_by_weight) EXPECT_NE(covisible, kf[1]);
  }
  EXPECT_TRUE(kf[1]->connection_weights.empty());
  // kf2 joins the tree under kf0 (its only edge into it), then kf3 under kf2.
  EXPECT_EQ(kf[2]->parent, kf[0]);
  EXPECT_EQ(kf[3]->parent, kf[2]);
  EXPECT_EQ(kf[0]->children.count(kf[1]), 0u);
  EXPECT_EQ(kf[0]->children.count(kf[2]), 1u);
  EXPECT_EQ(kf[2]->children.count(kf[3]), 1u);
  EXPECT_TRUE(kf[1]->children.empty());
}

TEST(Map, TheFirstKeyFrameIsNeverCulled) {
  TreeMap tree;
  BuildTree(&tree);
  const Map::WriteLock lock = tree.map.LockForWriting();
  tree.map.SetBad(tree.kf[0], lock);
  EXPECT_FALSE(tree.kf[0]->bad);
  EXPECT_EQ(tree.map.KeyFrameCount(), 4u);
  EXPECT_EQ(tree.map.MapPointCount(), 145u);
  EXPECT_EQ(tree.map.FirstKeyFrame(), tree.kf[0]);
}

TEST(Map, ACulledKeyFramesPoseFollowsLaterCorrectionsOfItsParents) {
  TreeMap tree;
  BuildTree(&tree);
  std::vector<KeyFrame*>& kf = tree.kf;
  Map& map = tree.map;
  const Map::WriteLock lock = map.LockForWriting();
  const Pose T_cam_world_2 = kf[2]->T_cam_world;
  const Pose T_cam_world_3 = kf[3]->T_cam_world;
  // kf3 (parent kf1) is culled, then kf1 (parent kf0): kf3's pose goes through two culled
  // keyframes.
  map.SetBad(kf[3], lock);
  ASSERT_EQ(kf[3]->parent, kf[1]);
  map.SetBad(kf[1], lock);
  ASSERT_EQ(kf[1]->parent, kf[0]);
  EXPECT_TRUE((map.KeyFramePose(kf[3]).matrix() - T_cam_world_3.matrix()).isZero(1e-12));

  // A correction moves the whole map by `world_correction` (new world from old world): every
  // keyframe's T_cam_world becomes T_cam_world * world_correction^-1.
  const Pose world_correction = MakePose(
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1.0, 2.0, 0.5).normalized()).toRotationMatrix(),
      Eigen::Vector3d(0.4, -0.1, 0.2));
  kf[0]->T_cam_world = kf[0]->T_cam_world * world_correction.inverse();
  kf[2]->T_cam_world = kf[2]->T_cam_world * world_correction.inverse();
  EXPECT_TRUE(
      (map.KeyFramePose(kf[3]).matrix() - (T_cam_world_3 * world_correction.inverse()).matrix())
          .isZero(1e-12));
  EXPECT_TRUE(
      (map.KeyFramePose(kf[2]).matrix() - (T_cam_world_2 * world_correction.inverse()).matrix())
          .isZero(1e-12));
  // A good keyframe's pose is its own.
  EXPECT_TRUE((map.KeyFramePose(kf[0]).matrix() - kf[0]->T_cam_world.matrix()).isZero(0.0));
}

// Culled keyframes release their matching data; a correction reports the pose of a culled one
// only when its pose is followed (GaussianMapping anchors Gaussians to it), so that bundle
// adjustments do not pass over every culled keyframe of a long run.
TEST(Map, ACulledKeyFrameKeepsItsPoseLinkAndOnlyAFollowedOneIsReported) {
  TreeMap tree;
  BuildTree(&tree);
  std::vector<KeyFrame*>& kf = tree.kf;
  Map& map = tree.map;
  const Map::WriteLock lock = map.LockForWriting();
  ASSERT_EQ(kf[3]->size(), 200u);
  map.FollowPose(kf[3], lock);
  map.SetBad(kf[3], lock);
  map.SetBad(kf[1], lock);
  EXPECT_EQ(kf[3]->size(), 0u);
  EXPECT_TRUE(kf[3]->map_points.empty());
  EXPECT_EQ(kf[3]->bow, nullptr);
  EXPECT_EQ(map.CulledKeyFrames(), (std::vector<KeyFrame*>{kf[1], kf[3]}));
  EXPECT_EQ(map.FollowedCulledKeyFrames(), (std::vector<KeyFrame*>{kf[3]}));
  map.FollowPose(kf[3], lock);  // once is enough
  EXPECT_EQ(map.FollowedCulledKeyFrames(), (std::vector<KeyFrame*>{kf[3]}));

  // Moving the root moves everything below it: kf2 (good) and the followed kf3 are reported,
  // kf1 (culled, not followed) is not, and kf3's reported pose is the one its chain gives.
  const Pose old_root = kf[0]->T_cam_world;
  const Pose world_correction =
      MakePose(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
               Eigen::Vector3d(0.3, 0.0, -0.1));
  const std::vector<KeyFramePoseUpdate> updates =
      ApplyCorrectedPoses({{kf[0], old_root * world_correction.inverse()}}, {}, &map, lock);
  std::vector<std::int64_t> reported;
  for (const KeyFramePoseUpdate& update : updates) {
    reported.push_back(update.keyframe_id);
    if (update.keyframe_id == kf[3]->id) {
      EXPECT_TRUE(
          (update.T_world_cam.matrix() - map.KeyFramePose(kf[3]).inverse().matrix()).isZero(1e-12));
    }
  }
  EXPECT_EQ(reported, (std::vector<std::int64_t>{kf[0]->id, kf[2]->id, kf[3]->id}));

  // A keyframe culled before it was followed (a loaded map's) is listed from then on.
  map.FollowPose(kf[1], lock);
  EXPECT_EQ(map.FollowedCulledKeyFrames(), (std::vector<KeyFrame*>{kf[3], kf[1]}));
}

TEST(Map, ChangesWithoutThisMapsWriteLockThrow) {
  Map map;
  Map other;
  auto keyframe = GridKeyFrame(&map, 2, 1);
  {
    const Map::WriteLock wrong = other.LockForWriting();
    EXPECT_THROW(map.AddKeyFrame(keyframe, wrong), Error);
  }
  KeyFrame* added = nullptr;
  {
    const Map::WriteLock lock = map.LockForWriting();
    added = map.AddKeyFrame(keyframe, lock);
  }
  const Map::WriteLock wrong = other.LockForWriting();
  EXPECT_THROW(map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), added, 0, wrong), Error);
  EXPECT_THROW(map.UpdateConnections(added, wrong), Error);
  EXPECT_THROW(map.SetBad(added, wrong), Error);
  EXPECT_THROW(map.Clear(wrong), Error);
  // A released lock of the right map is no proof either.
  Map::WriteLock released = map.LockForWriting();
  released.unlock();
  EXPECT_THROW(map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), added, 0, released), Error);
  EXPECT_EQ(map.MapPointCount(), 0u);
}

TEST(Map, ClearEmptiesTheMapButKeepsObjectsAlive) {
  Map map;
  KeyFrame* keyframe = AddGridKeyFrame(&map, 2, 1);
  std::shared_ptr<MapPoint> point;
  {
    const Map::WriteLock lock = map.LockForWriting();
    point = map.CreateMapPoint(Eigen::Vector3d(0.0, 0.0, 2.0), keyframe, 0, lock);
    map.Clear(lock);
  }
  EXPECT_EQ(map.KeyFrameCount(), 0u);
  EXPECT_EQ(map.MapPointCount(), 0u);
  EXPECT_EQ(map.FirstKeyFrame(), nullptr);
  EXPECT_EQ(keyframe->id, 0);  // still allocated
  EXPECT_TRUE(point->observations.empty());
  // A new map starts with a new first keyframe; ids keep counting.
  KeyFrame* next = AddGridKeyFrame(&map, 2, 2);
  EXPECT_EQ(next->id, 1);
  EXPECT_EQ(map.FirstKeyFrame(), next);
}

}  // namespace
}  // namespace rgbds::slam
