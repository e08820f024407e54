// LocalMapper::ProcessKeyFrame on hand-built maps: the recent-point culling rules and the
// redundant-keyframe rule (90 % of a keyframe's close points seen by 3 other keyframes at the
// same or a finer scale). The keyframes are 1.5 cm apart (the farthest pair less than the 8 cm
// baseline, so no triangulation runs) and the points have random descriptors (no fusion matches),
// so only the culling steps change the map.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "rgbds/core/error.h"
#include "rgbds/slam/local_mapper.h"
#include "rgbds/slam/map.h"
#include "slam_test_support.h"

namespace rgbds::slam {
namespace {

using test_support::CameraAt;
using test_support::MakeFeatures;
using test_support::MakeKeyFrame;
using test_support::TestCalibration;

LocalMapperOptions NoBundleAdjustment() {
  LocalMapperOptions options;
  options.bundle_adjustment = false;
  return options;
}

// A grid of `count` points on the plane z = 2 m starting at grid cell `first` (cells 8 cm apart,
// 25 per row), so that separate groups never overlap.
std::vector<Eigen::Vector3d> PlanePoints(int first, int count) {
  std::vector<Eigen::Vector3d> points;
  for (int i = first; i < first + count; ++i) {
    points.emplace_back(-1.0 + 0.08 * (i % 25), -0.7 + 0.08 * (i / 25), 2.0);
  }
  return points;
}

// Points of the scene, each with its descriptor; a keyframe observes some of the groups.
struct PointGroup {
  std::vector<Eigen::Vector3d> p_world;
  std::vector<cv::Mat> descriptors;
  std::vector<std::shared_ptr<MapPoint>> points;  // created by the first observer
};

class CullingMap {
 public:
  CullingMap() : calibration_(TestCalibration()), descriptors_(5) {}

  PointGroup* NewGroup(int count) {
    auto group = std::make_unique<PointGroup>();
    group->p_world = PlanePoints(next_cell_, count);
    next_cell_ += count;
    for (int i = 0; i < count; ++i) group->descriptors.push_back(descriptors_.Next());
    groups_.push_back(std::move(group));
    return groups_.back().get();
  }

  // A keyframe at x = 1.5 cm * its number observing `groups` (exact projections with depth,
  // level 0); it creates the points of groups nobody observed yet, and is connected like the
  // tracker's keyframes (UpdateConnections once added).
  KeyFrame* AddKeyFrame(const std::vector<PointGroup*>& groups) {
    const Pose T_cam_world = CameraAt({0.015 * static_cast<double>(keyframes_.size()), 0.0, 0.0});
    std::vector<test_support::KeypointSpec> specs;
    for (PointGroup* group : groups) {
      const auto group_specs = test_support::ProjectedKeypoints(
          *calibration_, T_cam_world, group->p_world, group->descriptors, true);
      specs.insert(specs.end(), group_specs.begin(), group_specs.end());
    }
    auto created =
        MakeKeyFrame(&map, calibration_, MakeFeatures(*calibration_, specs), T_cam_world);
    const Map::WriteLock lock = map.LockForWriting();
    std::size_t index = 0;
    for (PointGroup* group : groups) {
      if (!group->points.empty()) {
        for (const auto& point : group->points) created->map_points[index++] = point;
      } else {
        index += group->p_world.size();
      }
    }
    KeyFrame* keyframe = map.AddKeyFrame(created, lock);
    index = 0;
    for (PointGroup* group : groups) {
      if (group->points.empty()) {
        for (const Eigen::Vector3d& p : group->p_world) {
          group->points.push_back(map.CreateMapPoint(p, keyframe, static_cast<int>(index++), lock));
        }
      } else {
        index += group->p_world.size();
      }
    }
    for (const auto& point : keyframe->ValidMapPoints())
      map.UpdatePointStatistics(point.get(), lock);
    map.UpdateConnections(keyframe, lock);
    keyframes_.push_back(keyframe);
    return keyframe;
  }

  Map map;

 private:
  std::shared_ptr<const FrameCalibration> calibration_;
  test_support::DescriptorSource descriptors_;
  std::vector<std::unique_ptr<PointGroup>> groups_;
  std::vector<KeyFrame*> keyframes_;
  int next_cell_ = 0;
};

// kf0 sees shared (15 points, seen by every keyframe); kf1 sees shared and own (40 points, also
// seen by kf1_observers others among kf2, kf3 and the newest kf4); kf2 and kf3 each see 60 points
// of their own that only kf4 sees too (so they are not redundant).
struct CullingScene {
  CullingMap builder;
  std::vector<KeyFrame*> kf;
};

void BuildCullingScene(int kf1_observers, CullingScene* scene) {
  CullingMap& builder = scene->builder;
  PointGroup* shared = builder.NewGroup(15);
  PointGroup* own1 = builder.NewGroup(40);
  PointGroup* own2 = builder.NewGroup(60);
  PointGroup* own3 = builder.NewGroup(60);
  std::vector<KeyFrame*>& kf = scene->kf;
  kf.push_back(builder.AddKeyFrame({shared}));
  kf.push_back(builder.AddKeyFrame({shared, own1}));
  if (kf1_observers >= 3) {
    kf.push_back(builder.AddKeyFrame({shared, own1, own2}));
    kf.push_back(builder.AddKeyFrame({shared, own1, own3}));
    kf.push_back(builder.AddKeyFrame({shared, own1, own2, own3}));
  } else {
    kf.push_back(builder.AddKeyFrame({shared, own1, own2}));
    kf.push_back(builder.AddKeyFrame({shared, own3}));
    kf.push_back(builder.AddKeyFrame({shared, own1, own2, own3}));
  }
}

TEST(LocalMapperKeyFrameCulling, AKeyFrameWhosePointsThreeOthersSeeIsCulled) {
  CullingScene scene;
  BuildCullingScene(3, &scene);
  std::vector<KeyFrame*>& kf = scene.kf;
  Map& map = scene.builder.map;
  {
    const Map::ReadLock lock = map.LockForReading();
    ASSERT_EQ(map.KeyFrameCount(), 5u);
    // Every older keyframe is a culling candidate of the newest (a covisibility edge).
    ASSERT_EQ(kf[4]->covisible_by_weight.size(), 4u);
  }
  LocalMapper mapper(NoBundleAdjustment(), &map);
  mapper.ProcessKeyFrame(kf[4]);

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_TRUE(kf[1]->bad);
  EXPECT_EQ(mapper.stats().culled_keyframes, 1u);
  EXPECT_EQ(map.KeyFrames(), (std::vector<KeyFrame*>{kf[0], kf[2], kf[3], kf[4]}));
  // kf2 and kf3: 55 of their 115 close points are seen thrice elsewhere, under 90 %.
  EXPECT_FALSE(kf[2]->bad);
  EXPECT_FALSE(kf[3]->bad);
  // kf0's points are all seen by four others, but the first keyframe is never culled.
  EXPECT_FALSE(kf[0]->bad);
  EXPECT_EQ(mapper.stats().triangulated_points, 0u);
  EXPECT_EQ(mapper.stats().culled_points, 0u);
  // kf1's own points keep their three other observations.
  EXPECT_EQ(map.MapPointCount(), 175u);
}

TEST(LocalMapperKeyFrameCulling, AKeyFrameWhosePointsOnlyTwoOthersSeeIsKept) {
  CullingScene scene;
  BuildCullingScene(2, &scene);
  std::vector<KeyFrame*>& kf = scene.kf;
  Map& map = scene.builder.map;
  LocalMapper mapper(NoBundleAdjustment(), &map);
  mapper.ProcessKeyFrame(kf[4]);
  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(mapper.stats().culled_keyframes, 0u);
  for (KeyFrame* keyframe : kf) EXPECT_FALSE(keyframe->bad) << "keyframe " << keyframe->id;
}

TEST(LocalMapperKeyFrameCulling, ACoarserScaleDoesNotCountAsAnObserver) {
  // The rule counts observers at the candidate's level + 1 or finer: five keyframes see the same
  // 40 points, kf0 and kf1 at level 0, kf2, kf3 and kf4 at level 2.
  const auto calibration = TestCalibration();
  test_support::DescriptorSource descriptors(9);
  const std::vector<Eigen::Vector3d> p_world = PlanePoints(0, 40);
  std::vector<cv::Mat> point_descriptors;
  for (std::size_t i = 0; i < p_world.size(); ++i) point_descriptors.push_back(descriptors.Next());
  Map map;
  std::vector<KeyFrame*> kf;
  std::vector<std::shared_ptr<MapPoint>> points;
  for (int k = 0; k < 5; ++k) {
    const Pose T_cam_world = CameraAt({0.015 * k, 0.0, 0.0});
    const int level = k <= 1 ? 0 : 2;
    auto created = MakeKeyFrame(&map, calibration,
                                MakeFeatures(*calibration, test_support::ProjectedKeypoints(
                                                               *calibration, T_cam_world, p_world,
                                                               point_descriptors, true, level)),
                                T_cam_world);
    const Map::WriteLock lock = map.LockForWriting();
    if (!points.empty()) created->map_points = points;
    KeyFrame* keyframe = map.AddKeyFrame(created, lock);
    if (points.empty()) {
      for (std::size_t i = 0; i < p_world.size(); ++i) {
        points.push_back(map.CreateMapPoint(p_world[i], keyframe, static_cast<int>(i), lock));
      }
    }
    for (const auto& point : points) map.UpdatePointStatistics(point.get(), lock);
    map.UpdateConnections(keyframe, lock);
    kf.push_back(keyframe);
  }
  LocalMapper mapper(NoBundleAdjustment(), &map);
  mapper.ProcessKeyFrame(kf[4]);
  const Map::ReadLock lock = map.LockForReading();
  // kf1 (level 0) has one other observer at level 1 or finer (kf0): kept.
  EXPECT_FALSE(kf[1]->bad);
  // kf2 and kf3 (level 2) have four other observers at level 3 or finer: both redundant.
  EXPECT_TRUE(kf[2]->bad);
  EXPECT_TRUE(kf[3]->bad);
  EXPECT_FALSE(kf[0]->bad);
}

// `keyframes` keyframes 1.5 cm apart, each with a keypoint at the projection of each of `count`
// points; kf0 creates the points. Every keyframe has its own random descriptors, so that fusion
// finds nothing and a point has only the observations a test gives it.
struct RecentPointsMap {
  Map map;
  std::vector<KeyFrame*> kf;
  std::vector<std::shared_ptr<MapPoint>> points;
};

void BuildRecentPoints(int keyframes, int count, RecentPointsMap* scene) {
  const auto calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = PlanePoints(0, count);
  for (int k = 0; k < keyframes; ++k) {
    test_support::DescriptorSource descriptors(static_cast<std::uint32_t>(3 + k));
    std::vector<cv::Mat> keypoint_descriptors;
    for (int i = 0; i < count; ++i) keypoint_descriptors.push_back(descriptors.Next());
    const Pose T_cam_world = CameraAt({0.015 * k, 0.0, 0.0});
    auto created = MakeKeyFrame(&scene->map, calibration,
                                MakeFeatures(*calibration, test_support::ProjectedKeypoints(
                                                               *calibration, T_cam_world, p_world,
                                                               keypoint_descriptors, true)),
                                T_cam_world);
    const Map::WriteLock lock = scene->map.LockForWriting();
    scene->kf.push_back(scene->map.AddKeyFrame(created, lock));
  }
  const Map::WriteLock lock = scene->map.LockForWriting();
  for (int i = 0; i < count; ++i) {
    scene->points.push_back(
        scene->map.CreateMapPoint(p_world[static_cast<std::size_t>(i)], scene->kf[0], i, lock));
  }
}

TEST(LocalMapperRecentPoints, PointsFoundInUnderAQuarterOfThePredictedFramesAreCulled) {
  RecentPointsMap scene;
  BuildRecentPoints(1, 3, &scene);
  scene.points[0]->visible = 10;
  scene.points[0]->found = 2;  // 0.2
  scene.points[1]->visible = 8;
  scene.points[1]->found = 2;  // exactly 0.25: kept
  scene.points[2]->visible = 10;
  scene.points[2]->found = 9;
  LocalMapper mapper(NoBundleAdjustment(), &scene.map);
  mapper.ProcessKeyFrame(scene.kf[0]);
  const Map::ReadLock lock = scene.map.LockForReading();
  EXPECT_TRUE(scene.points[0]->bad);
  EXPECT_FALSE(scene.points[1]->bad);
  EXPECT_FALSE(scene.points[2]->bad);
  EXPECT_EQ(scene.kf[0]->map_points[0], nullptr);
  EXPECT_EQ(mapper.stats().culled_points, 1u);
  EXPECT_EQ(scene.map.MapPointCount(), 2u);
}

TEST(LocalMapperRecentPoints, PointsStillSeenByOneKeyFrameTwoKeyFramesLaterAreCulled) {
  RecentPointsMap scene;
  BuildRecentPoints(3, 2, &scene);
  {
    // Point 1 is also seen by kf1 and kf2 (3 observations with depth: 6 > 3).
    const Map::WriteLock lock = scene.map.LockForWriting();
    scene.map.AddObservation(scene.points[1], scene.kf[1], 1, lock);
    scene.map.AddObservation(scene.points[1], scene.kf[2], 1, lock);
  }
  LocalMapper mapper(NoBundleAdjustment(), &scene.map);
  mapper.ProcessKeyFrame(scene.kf[0]);
  mapper.ProcessKeyFrame(scene.kf[1]);
  {
    // One keyframe after its creation a point with one observation (2 <= 3) is still kept.
    const Map::ReadLock lock = scene.map.LockForReading();
    EXPECT_FALSE(scene.points[0]->bad);
  }
  mapper.ProcessKeyFrame(scene.kf[2]);
  const Map::ReadLock lock = scene.map.LockForReading();
  EXPECT_TRUE(scene.points[0]->bad);
  EXPECT_FALSE(scene.points[1]->bad);
  EXPECT_EQ(mapper.stats().culled_points, 1u);
  EXPECT_EQ(mapper.stats().keyframes, 3u);
}

// kf0 and kf1 30 cm apart (more than the 8 cm baseline) see 20 shared map points (a
// covisibility edge) and 40 more points as keypoints without map points: with the same
// descriptor in both, the mapper's triangulation step pairs and triangulates them.
struct TriangulationScene {
  Map map;
  std::vector<KeyFrame*> kf;
  std::vector<Eigen::Vector3d> unmapped;  // the 40 points to triangulate
};

void BuildTriangulationScene(TriangulationScene* scene) {
  const auto calibration = TestCalibration();
  test_support::DescriptorSource descriptors(21);
  std::vector<Eigen::Vector3d> p_world = PlanePoints(0, 60);
  for (std::size_t i = 0; i < p_world.size(); ++i)
    p_world[i].z() += 0.1 * static_cast<double>(i % 4);
  std::vector<cv::Mat> point_descriptors;
  for (std::size_t i = 0; i < p_world.size(); ++i) point_descriptors.push_back(descriptors.Next());
  for (int k = 0; k < 2; ++k) {
    const Pose T_cam_world = CameraAt({0.3 * k, 0.0, 0.0});
    auto created = MakeKeyFrame(&scene->map, calibration,
                                MakeFeatures(*calibration, test_support::ProjectedKeypoints(
                                                               *calibration, T_cam_world, p_world,
                                                               point_descriptors, true)),
                                T_cam_world);
    const Map::WriteLock lock = scene->map.LockForWriting();
    scene->kf.push_back(scene->map.AddKeyFrame(created, lock));
  }
  const Map::WriteLock lock = scene->map.LockForWriting();
  for (int i = 0; i < 20; ++i) {
    const auto point =
        scene->map.CreateMapPoint(p_world[static_cast<std::size_t>(i)], scene->kf[0], i, lock);
    scene->map.AddObservation(point, scene->kf[1], i, lock);
    scene->map.UpdatePointStatistics(point.get(), lock);
  }
  scene->map.UpdateConnections(scene->kf[1], lock);
  scene->unmapped.assign(p_world.begin() + 20, p_world.end());
}

TEST(LocalMapperTriangulation, MatchedKeypointsOfACovisibleKeyFrameBecomePoints) {
  TriangulationScene scene;
  BuildTriangulationScene(&scene);
  LocalMapper mapper(NoBundleAdjustment(), &scene.map);
  mapper.ProcessKeyFrame(scene.kf[1]);
  EXPECT_EQ(mapper.stats().triangulated_points, 40u);
  const Map::ReadLock lock = scene.map.LockForReading();
  EXPECT_EQ(scene.map.MapPointCount(), 60u);
  for (std::size_t i = 20; i < 60; ++i) {
    const auto& point = scene.kf[1]->map_points[i];
    ASSERT_NE(point, nullptr) << "keypoint " << i;
    EXPECT_EQ(scene.kf[0]->map_points[i], point);
    EXPECT_LT((point->p_world - scene.unmapped[i - 20]).norm(), 1e-3) << "keypoint " << i;
  }
}

TEST(LocalMapperAfterClear, AKeyFrameOfAClearedMapAddsNothingToTheNewMap) {
  // The tracker clears the map (a young map lost) while the mapping thread may still hold the
  // old map's keyframes (queued or being processed): processing one must not put points into
  // the new map. FAILS (bug): Map::Clear leaves the old keyframes good and connected, so the
  // mapper triangulates 40 points into the cleared map, observed by no keyframe of it.
  TriangulationScene scene;
  BuildTriangulationScene(&scene);
  {
    const Map::WriteLock lock = scene.map.LockForWriting();
    scene.map.Clear(lock);
  }
  LocalMapper mapper(NoBundleAdjustment(), &scene.map);
  mapper.ProcessKeyFrame(scene.kf[1]);
  const Map::ReadLock lock = scene.map.LockForReading();
  EXPECT_EQ(scene.map.KeyFrameCount(), 0u);
  EXPECT_EQ(scene.map.MapPointCount(), 0u);
  EXPECT_EQ(mapper.stats().triangulated_points, 0u);
}

TEST(LocalMapperOptions, CheckRejectsOutOfRangeValues) {
  LocalMapperOptions options;
  EXPECT_NO_THROW(options.Check());
  options.min_found_ratio = 1.5;
  EXPECT_THROW(options.Check(), Error);
  options = LocalMapperOptions();
  options.redundant_observers = 0;
  EXPECT_THROW(options.Check(), Error);
  options = LocalMapperOptions();
  options.fuse_radius = 0.0;
  EXPECT_THROW(LocalMapper(options, nullptr), Error);
}

}  // namespace
}  // namespace rgbds::slam
