// The ORB matcher's searches (orb_matcher.h) on hand-built frames and keyframes whose answer is
// known: which keypoint gets which map point, which candidates are rejected (descriptor distance,
// ratio test, search window, image bounds, pyramid level, disparity, epipolar line), the
// orientation-consistency filter, and Fuse's additions and merges. Keypoints sit at the exact
// projections of chosen world points; every point has its own random descriptor and its keypoints
// a copy with a chosen number of bits flipped, so a keypoint can only match the point it was made
// for (random descriptors differ in about 128 bits, the thresholds are 50 and 100).
#include "rgbds/slam/orb_matcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "rgbds/core/pose.h"
#include "rgbds/slam/frame.h"
#include "rgbds/slam/keyframe.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/map_point.h"
#include "slam_test_support.h"

namespace rgbds::slam {
namespace {

using test_support::CameraAt;
using test_support::DescriptorSource;
using test_support::FlipBits;
using test_support::KeypointSpec;
using test_support::MakeFeatures;
using test_support::MakeKeyFrame;
using test_support::ProjectedKeypoints;
using test_support::TestCalibration;

using Calibration = std::shared_ptr<const FrameCalibration>;

// `count` points on the plane z = 2 m along a diagonal, 8 cm apart in x and 6 cm in y: from a
// camera at the origin 20 px apart in u and 15 px in v, so that each point is alone in its search
// window and on its image row (a sideways epipolar line).
std::vector<Eigen::Vector3d> DiagonalPoints(int count) {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) points.emplace_back(-0.6 + 0.08 * i, -0.45 + 0.06 * i, 2.0);
  return points;
}

std::vector<cv::Mat> RandomDescriptors(std::uint32_t seed, int count) {
  DescriptorSource source(seed);
  std::vector<cv::Mat> descriptors;
  for (int i = 0; i < count; ++i) descriptors.push_back(source.Next());
  return descriptors;
}

// Every descriptor of `descriptors` with `bits` bits flipped.
std::vector<cv::Mat> Flipped(const std::vector<cv::Mat>& descriptors, int bits) {
  std::vector<cv::Mat> flipped;
  for (const cv::Mat& descriptor : descriptors) flipped.push_back(FlipBits(descriptor, 0, bits));
  return flipped;
}

// A keyframe added to `map` at T_cam_world with the keypoints `specs`; `observed` (empty, or one
// entry per keypoint, null for none) holds the existing points its keypoints observe.
KeyFrame* AddTestKeyFrame(Map* map, const Calibration& calibration, const Pose& T_cam_world,
                          const std::vector<KeypointSpec>& specs,
                          const std::vector<std::shared_ptr<MapPoint>>& observed = {}) {
  auto created = MakeKeyFrame(map, calibration, MakeFeatures(*calibration, specs), T_cam_world);
  if (!observed.empty()) created->map_points = observed;
  const Map::WriteLock lock = map->LockForWriting();
  KeyFrame* keyframe = map->AddKeyFrame(created, lock);
  for (const auto& point : observed) {
    if (point != nullptr) map->UpdatePointStatistics(point.get(), lock);
  }
  return keyframe;
}

// A keyframe that creates one map point per keypoint: point i at p_world[i], with keypoint i's
// descriptor and a scale range from its level and distance.
struct Observer {
  KeyFrame* keyframe = nullptr;
  std::vector<std::shared_ptr<MapPoint>> points;
};

Observer Observe(Map* map, const Calibration& calibration, const Pose& T_cam_world,
                 const std::vector<Eigen::Vector3d>& p_world,
                 const std::vector<KeypointSpec>& specs) {
  Observer observer;
  observer.keyframe = AddTestKeyFrame(map, calibration, T_cam_world, specs);
  const Map::WriteLock lock = map->LockForWriting();
  for (std::size_t i = 0; i < p_world.size(); ++i) {
    observer.points.push_back(
        map->CreateMapPoint(p_world[i], observer.keyframe, static_cast<int>(i), lock));
  }
  return observer;
}

// A tracked frame at T_cam_world with the given keypoints, none matched yet.
Frame FrameWith(const Calibration& calibration, std::shared_ptr<const FrameFeatures> features,
                const Pose& T_cam_world) {
  Frame frame;
  frame.calibration = calibration;
  frame.features = std::move(features);
  frame.map_points.assign(frame.size(), nullptr);
  frame.outlier.assign(frame.size(), false);
  frame.T_cam_world = T_cam_world;
  return frame;
}

// `features` with keypoint i turned to angles[i] degrees (MakeFeatures leaves every angle at 0).
std::shared_ptr<const FrameFeatures> Turned(const FrameFeatures& features,
                                            const std::vector<float>& angles) {
  auto turned = std::make_shared<FrameFeatures>(features);
  for (std::size_t i = 0; i < angles.size(); ++i) turned->keypoints[i].angle = angles[i];
  return turned;
}

// The keypoints of `p_world` seen from T_cam_world with depth, their descriptors 10 bits off
// `descriptors` and keypoint i turned to angles[i] degrees: the second view of a rotation check.
std::shared_ptr<const FrameFeatures> TurnedView(const Calibration& calibration,
                                                const Pose& T_cam_world,
                                                const std::vector<Eigen::Vector3d>& p_world,
                                                const std::vector<cv::Mat>& descriptors,
                                                const std::vector<float>& angles) {
  return Turned(*MakeFeatures(*calibration, ProjectedKeypoints(*calibration, T_cam_world, p_world,
                                                               Flipped(descriptors, 10), true)),
                angles);
}

// `spec` moved by `du` pixels along its row, without depth, with another descriptor: a second
// candidate in the same search window.
KeypointSpec Beside(const KeypointSpec& spec, float du, const cv::Mat& descriptor) {
  KeypointSpec beside = spec;
  beside.pixel.x() += du;
  beside.depth = -1.0f;
  beside.descriptor = descriptor;
  return beside;
}

// The id of the point in each entry, -1 where there is none.
std::vector<std::int64_t> MatchedIds(const std::vector<std::shared_ptr<MapPoint>>& points) {
  std::vector<std::int64_t> ids;
  for (const auto& point : points) ids.push_back(point == nullptr ? -1 : point->id);
  return ids;
}

// --- SearchByProjection: the last frame's points into the current frame (motion model) ---

// The window's half-size at level 0, in pixels.
constexpr double kFrameRadius = 7.0;

TEST(OrbMatcherSearchByProjection, EachPointOfTheLastFrameGetsItsKeypointInTheCurrentFrame) {
  const Calibration calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(12);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(1, 12);
  Map map;
  const Pose T_last = CameraAt(Eigen::Vector3d::Zero());
  const Observer observer =
      Observe(&map, calibration, T_last, p_world,
              ProjectedKeypoints(*calibration, T_last, p_world, descriptors, true));
  Frame last = FrameWith(calibration, observer.keyframe->features, T_last);
  last.map_points = observer.points;
  // The current keypoints in reverse order, point k's 4 + 8 k bits (up to 92) from its descriptor.
  const Pose T_current = CameraAt({0.03, 0.0, 0.0});
  std::vector<KeypointSpec> specs =
      ProjectedKeypoints(*calibration, T_current, p_world, descriptors, true);
  for (int k = 0; k < 12; ++k) specs[k].descriptor = FlipBits(descriptors[k], 0, 4 + 8 * k);
  std::reverse(specs.begin(), specs.end());
  Frame current = FrameWith(calibration, MakeFeatures(*calibration, specs), T_current);

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(SearchByProjection(last, kFrameRadius, &current), 12);
  std::vector<std::int64_t> expected;
  for (int k = 11; k >= 0; --k) expected.push_back(observer.points[k]->id);
  EXPECT_EQ(MatchedIds(current.map_points), expected);
}

TEST(OrbMatcherSearchByProjection, CandidatesBreakingARuleAreRejected) {
  const Calibration calibration = TestCalibration();
  std::vector<Eigen::Vector3d> p_world = DiagonalPoints(12);
  // In the last image (u = 4.5), out of the current one (u = -3).
  p_world[10] = Eigen::Vector3d(-1.26, 0.0, 2.0);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(2, 12);
  Map map;
  const Pose T_last = CameraAt(Eigen::Vector3d::Zero());
  const Observer observer =
      Observe(&map, calibration, T_last, p_world,
              ProjectedKeypoints(*calibration, T_last, p_world, descriptors, true));
  const std::vector<std::shared_ptr<MapPoint>>& points = observer.points;
  Frame last = FrameWith(calibration, observer.keyframe->features, T_last);
  last.map_points = points;
  last.map_points[11] = nullptr;  // point 11 only occupies a current keypoint
  last.outlier[6] = true;

  // Current keypoint k at point k's projection, 10 bits from its descriptor, unless said otherwise.
  const Pose T_current = CameraAt({0.03, 0.0, 0.0});
  std::vector<KeypointSpec> specs =
      ProjectedKeypoints(*calibration, T_current, p_world, Flipped(descriptors, 10), true);
  specs.resize(11);
  specs[0].descriptor = FlipBits(descriptors[0], 0, 100);  // at the threshold
  specs[1].descriptor = FlipBits(descriptors[1], 0, 101);  // over it
  specs[2] = Beside(specs[2], 6.0f, specs[2].descriptor);  // inside the 7 px window
  specs[3] = Beside(specs[3], 8.0f, specs[3].descriptor);  // outside it
  specs[4].level = 2;     // the last keypoint's level 0 + 2: not searched sideways
  specs[5].level = 1;     // + 1: searched
  specs[7].depth = 1.0f;  // its disparity 20 px more than the point's
  // Two candidates for point 9: the keypoint 3 px away has the closer descriptor.
  specs[9].descriptor = FlipBits(descriptors[9], 0, 30);
  specs.push_back(Beside(specs[9], 3.0f, FlipBits(descriptors[9], 0, 5)));
  Frame current = FrameWith(calibration, MakeFeatures(*calibration, specs), T_current);
  current.map_points[8] = points[11];  // already matched to a point with observations

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(SearchByProjection(last, kFrameRadius, &current), 4);
  std::vector<std::int64_t> expected(specs.size(), -1);
  expected[0] = points[0]->id;
  expected[2] = points[2]->id;
  expected[5] = points[5]->id;
  expected[8] = points[11]->id;
  expected[11] = points[9]->id;
  EXPECT_EQ(MatchedIds(current.map_points), expected);
}

// The levels of the current keypoints matched after the camera moved from the origin to `centre`:
// the last frame sees 8 points at level 2, the current frame has keypoint k, at level k, at point
// k's exact projection.
std::vector<int> MatchedLevelsAfterMoving(const Eigen::Vector3d& centre) {
  const Calibration calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(8);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(3, 8);
  Map map;
  const Pose T_last = CameraAt(Eigen::Vector3d::Zero());
  const Observer observer =
      Observe(&map, calibration, T_last, p_world,
              ProjectedKeypoints(*calibration, T_last, p_world, descriptors, true, 2));
  Frame last = FrameWith(calibration, observer.keyframe->features, T_last);
  last.map_points = observer.points;
  const Pose T_current = CameraAt(centre);
  std::vector<KeypointSpec> specs =
      ProjectedKeypoints(*calibration, T_current, p_world, descriptors, true);
  for (int level = 0; level < 8; ++level) specs[level].level = level;
  Frame current = FrameWith(calibration, MakeFeatures(*calibration, specs), T_current);

  const Map::ReadLock lock = map.LockForReading();
  SearchByProjection(last, kFrameRadius, &current);
  std::vector<int> levels;
  for (std::size_t k = 0; k < current.size(); ++k) {
    if (current.map_points[k] == nullptr) continue;
    EXPECT_EQ(current.map_points[k], observer.points[k]) << "keypoint " << k;
    levels.push_back(static_cast<int>(k));
  }
  return levels;
}

TEST(OrbMatcherSearchByProjection, SearchedLevelsFollowTheMotionAlongTheOpticalAxis) {
  // Sideways, or forwards by less than a baseline (8 cm): the last level and its neighbours.
  EXPECT_EQ(MatchedLevelsAfterMoving({0.03, 0.0, 0.0}), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(MatchedLevelsAfterMoving({0.0, 0.0, 0.05}), (std::vector<int>{1, 2, 3}));
  // Forwards the points look larger: the last level and every coarser one.
  EXPECT_EQ(MatchedLevelsAfterMoving({0.0, 0.0, 0.3}), (std::vector<int>{2, 3, 4, 5, 6, 7}));
  // Backwards: the last level and every finer one.
  EXPECT_EQ(MatchedLevelsAfterMoving({0.0, 0.0, -0.3}), (std::vector<int>{0, 1, 2}));
}

TEST(OrbMatcherSearchByProjection, AMatchWhoseRotationDisagreesIsDropped) {
  const Calibration calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(12);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(4, 12);
  Map map;
  const Pose T_last = CameraAt(Eigen::Vector3d::Zero());
  const Observer observer =
      Observe(&map, calibration, T_last, p_world,
              ProjectedKeypoints(*calibration, T_last, p_world, descriptors, true));
  Frame last = FrameWith(
      calibration, Turned(*observer.keyframe->features, std::vector<float>(12, 10.0f)), T_last);
  last.map_points = observer.points;
  // Every keypoint turned by 40 degrees, but keypoint 5 by 180.
  std::vector<float> angles(12, 50.0f);
  angles[5] = 190.0f;
  const Pose T_current = CameraAt({0.03, 0.0, 0.0});
  Frame current = FrameWith(
      calibration, TurnedView(calibration, T_current, p_world, descriptors, angles), T_current);

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(SearchByProjection(last, kFrameRadius, &current), 11);
  std::vector<std::int64_t> expected = MatchedIds(observer.points);
  expected[5] = -1;
  EXPECT_EQ(MatchedIds(current.map_points), expected);
}

// --- SearchLocalPoints: the local map's points at their predicted projections ---

TEST(OrbMatcherSearchLocalPoints, EachPointIsMatchedInItsWindowAndWrongCandidatesAreRejected) {
  const Calibration calibration = TestCalibration();
  constexpr int kCases = 15;
  // Points 0..14 and one more that occupies a keypoint.
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(kCases + 1);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(5, kCases + 1);
  Map map;
  const Pose T_source = CameraAt(Eigen::Vector3d::Zero());
  const Observer observer =
      Observe(&map, calibration, T_source, p_world,
              ProjectedKeypoints(*calibration, T_source, p_world, descriptors, true));
  const std::vector<std::shared_ptr<MapPoint>>& points = observer.points;
  {
    const Map::WriteLock lock = map.LockForWriting();
    map.SetBad(points[11].get(), lock);  // culled since the local map was gathered
  }

  // Point k predicted at (40 + 40 k, 240), 2 m away (disparity 20 px), at level 0 and seen
  // head-on (a 2.5 px window with radius factor 1); keypoint k there, without depth, 10 bits from
  // the point's descriptor; unless said otherwise.
  std::vector<std::pair<std::shared_ptr<MapPoint>, PointProjection>> in_view;
  std::vector<KeypointSpec> specs;
  for (int k = 0; k < kCases; ++k) {
    PointProjection projection;
    projection.pixel = Eigen::Vector2d(40.0 + 40.0 * k, 240.0);
    projection.u_right = projection.pixel.x() - 20.0;
    in_view.emplace_back(points[k], projection);
    KeypointSpec spec;
    spec.pixel = projection.pixel.cast<float>();
    spec.descriptor = FlipBits(descriptors[k], 0, 10);
    specs.push_back(spec);
  }
  specs[1].pixel.x() += 3.0f;        // outside the head-on window
  in_view[2].second.view_cos = 0.9;  // seen obliquely: a 4 px window
  specs[2].pixel.x() += 3.0f;
  // Predicted at level 2: levels 1 and 2 are searched.
  for (int k : {3, 4, 5}) in_view[k].second.level = 2;
  specs[3].level = 3;
  specs[4].level = 1;
  specs[5].level = 0;
  specs[6].descriptor = FlipBits(descriptors[6], 0, 101);  // over the threshold
  specs[7].descriptor = FlipBits(descriptors[7], 0, 100);  // at it
  // Ratio test (0.8) between two candidates on one level: 40 against 48 is ambiguous, 30 against
  // 48 is not; between two levels it does not apply.
  specs[8].descriptor = FlipBits(descriptors[8], 0, 40);
  specs[9].descriptor = FlipBits(descriptors[9], 0, 48);
  in_view[10].second.level = 1;
  specs[10].level = 1;
  specs[10].descriptor = FlipBits(descriptors[10], 0, 40);
  specs[12].depth = 1.0f;  // disparity 40 px instead of the predicted 20
  specs.push_back(Beside(specs[8], 2.0f, FlipBits(descriptors[8], 100, 48)));    // 15
  specs.push_back(Beside(specs[9], 2.0f, FlipBits(descriptors[9], 100, 30)));    // 16
  specs.push_back(Beside(specs[10], 2.0f, FlipBits(descriptors[10], 100, 48)));  // 17
  specs.back().level = 0;
  Frame current = FrameWith(calibration, MakeFeatures(*calibration, specs), T_source);
  // Keypoint 13 is taken by a point with observations, keypoint 14 only by one without.
  current.map_points[13] = points[kCases];
  current.map_points[14] = std::make_shared<MapPoint>(1000, p_world[14], 0);

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(SearchLocalPoints(in_view, 1.0, &current), 7);
  std::vector<std::int64_t> expected(specs.size(), -1);
  for (int k : {0, 2, 4, 7, 10, 14}) expected[k] = points[k]->id;
  expected[13] = points[kCases]->id;
  expected[16] = points[9]->id;
  EXPECT_EQ(MatchedIds(current.map_points), expected);
}

// --- SearchByDescriptors: a keyframe's points by descriptor alone ---

TEST(OrbMatcherSearchByDescriptors, KeyFramePointsAreMatchedOneToOneWithinTheThresholds) {
  const Calibration calibration = TestCalibration();
  constexpr int kPoints = 15;
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(kPoints);
  std::vector<cv::Mat> descriptors = RandomDescriptors(6, kPoints + 1);
  // Points 8 and 9 are 10 bits apart, and one keypoint 20 and 10 bits from them; so are points
  // 13 and 14, and one keypoint 10 and 20 bits from them.
  descriptors[9] = FlipBits(descriptors[8], 100, 10);
  descriptors[14] = FlipBits(descriptors[13], 100, 10);
  Map map;
  const Pose T_keyframe = CameraAt(Eigen::Vector3d::Zero());
  const std::vector<cv::Mat> keyframe_descriptors(descriptors.begin(),
                                                  descriptors.begin() + kPoints);
  const Observer observer =
      Observe(&map, calibration, T_keyframe, p_world,
              ProjectedKeypoints(*calibration, T_keyframe, p_world, keyframe_descriptors, true));
  const std::vector<std::shared_ptr<MapPoint>>& points = observer.points;
  const std::vector<Eigen::Vector3d> elsewhere = {{0.8, 0.3, 2.0}};
  const Pose T_elsewhere = CameraAt({0.5, 0.0, 0.0});
  const std::shared_ptr<MapPoint> other =
      Observe(
          &map, calibration, T_elsewhere, elsewhere,
          ProjectedKeypoints(*calibration, T_elsewhere, elsewhere, {descriptors[kPoints]}, true))
          .points[0];
  {
    const Map::WriteLock lock = map.LockForWriting();
    map.EraseObservation(points[6].get(), observer.keyframe, lock);  // keypoint 6 loses its point
  }

  // Where the current keypoints are does not matter; what they hold does.
  const std::vector<cv::Mat> current_descriptors = {
      FlipBits(descriptors[3], 0, 35),    // 0
      FlipBits(descriptors[0], 0, 5),     // 1
      FlipBits(descriptors[7], 0, 20),    // 2: with 8, ambiguous for point 7 (ratio 0.75)
      FlipBits(descriptors[1], 0, 15),    // 3
      FlipBits(descriptors[4], 0, 50),    // 4: at the threshold
      FlipBits(descriptors[5], 0, 51),    // 5: over it
      descriptors[6],                     // 6: the keyframe's keypoint 6 has no point
      FlipBits(descriptors[2], 0, 25),    // 7
      FlipBits(descriptors[7], 100, 24),  // 8
      FlipBits(descriptors[9], 0, 10),    // 9: 20 bits from point 8, 10 from point 9
      descriptors[10],                    // 10: taken by `other`
      FlipBits(descriptors[12], 0, 45),   // 11
      descriptors[11],                    // 12
      FlipBits(descriptors[13], 0, 10),   // 13: 10 bits from point 13, 20 from point 14
  };
  std::vector<KeypointSpec> specs;
  for (std::size_t i = 0; i < current_descriptors.size(); ++i) {
    KeypointSpec spec;
    spec.pixel = Eigen::Vector2f(30.0f + 40.0f * static_cast<float>(i), 100.0f);
    spec.descriptor = current_descriptors[i];
    specs.push_back(spec);
  }
  Frame current =
      FrameWith(calibration, MakeFeatures(*calibration, specs), CameraAt({0.03, 0.0, 0.0}));
  current.map_points[10] = other;

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(SearchByDescriptors(*observer.keyframe, 0.75f, &current), 9);
  // (current keypoint, keyframe point)
  const std::vector<std::pair<int, int>> matched = {{0, 3}, {1, 0},   {3, 1},   {4, 4},  {7, 2},
                                                    {9, 9}, {11, 12}, {12, 11}, {13, 13}};
  std::vector<std::int64_t> expected(specs.size(), -1);
  for (const auto& [keypoint, point] : matched) expected[keypoint] = points[point]->id;
  expected[10] = other->id;
  EXPECT_EQ(MatchedIds(current.map_points), expected);
}

TEST(OrbMatcherSearchByDescriptors, AMatchWhoseRotationDisagreesIsDropped) {
  const Calibration calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(12);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(7, 12);
  Map map;
  const Pose T_keyframe = CameraAt(Eigen::Vector3d::Zero());
  const Observer observer =
      Observe(&map, calibration, T_keyframe, p_world,
              ProjectedKeypoints(*calibration, T_keyframe, p_world, descriptors, true));
  // Every keypoint turned by 300 degrees from the keyframe's (at 0), but keypoint 7 by 100.
  std::vector<float> angles(12, 300.0f);
  angles[7] = 100.0f;
  const Pose T_current = CameraAt({0.03, 0.0, 0.0});
  Frame current = FrameWith(
      calibration, TurnedView(calibration, T_current, p_world, descriptors, angles), T_current);

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(SearchByDescriptors(*observer.keyframe, 0.75f, &current), 11);
  std::vector<std::int64_t> expected = MatchedIds(observer.points);
  expected[7] = -1;
  EXPECT_EQ(MatchedIds(current.map_points), expected);
}

// --- SearchByProjection: points into a keyframe at a given pose (loop verification) ---

TEST(OrbMatcherSearchByProjectionIntoKeyFrame, PointsAreMatchedAtTheGivenPose) {
  const Calibration calibration = TestCalibration();
  constexpr int kPoints = 15;
  std::vector<Eigen::Vector3d> p_world = DiagonalPoints(kPoints);
  p_world[14] = Eigen::Vector3d(-1.6, 0.0, 2.0);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(8, kPoints + 1);
  Map map;
  // Points 0..12 are created from the origin (8 and 9 at level 1: their scale range is 20 %
  // longer), point 13 from 80 cm in front of it (its scale range ends at 1.16 m), point 14 from
  // 50 cm to the left.
  const Pose T_origin = CameraAt(Eigen::Vector3d::Zero());
  const std::vector<Eigen::Vector3d> seen_from_origin(p_world.begin(), p_world.begin() + 13);
  std::vector<KeypointSpec> origin_specs =
      ProjectedKeypoints(*calibration, T_origin, seen_from_origin,
                         std::vector<cv::Mat>(descriptors.begin(), descriptors.begin() + 13), true);
  origin_specs[8].level = 1;
  origin_specs[9].level = 1;
  std::vector<std::shared_ptr<MapPoint>> points =
      Observe(&map, calibration, T_origin, seen_from_origin, origin_specs).points;
  for (const int k : {13, 14}) {
    const Pose T_observer =
        CameraAt(k == 13 ? Eigen::Vector3d(0.0, 0.0, 1.2) : Eigen::Vector3d(-0.5, 0.0, 0.0));
    points.push_back(
        Observe(&map, calibration, T_observer, {p_world[k]},
                ProjectedKeypoints(*calibration, T_observer, {p_world[k]}, {descriptors[k]}, true))
            .points[0]);
  }
  const std::vector<Eigen::Vector3d> elsewhere = {{0.8, 0.3, 2.0}};
  const Pose T_elsewhere = CameraAt({0.5, 0.0, 0.0});
  const std::shared_ptr<MapPoint> other =
      Observe(
          &map, calibration, T_elsewhere, elsewhere,
          ProjectedKeypoints(*calibration, T_elsewhere, elsewhere, {descriptors[kPoints]}, true))
          .points[0];

  // The keyframe's keypoint k at point k's projection from the loop pose, at level 0, 10 bits
  // from its descriptor, unless said otherwise, and keypoint 15 away from every point. The
  // keyframe's own pose is 30 cm off: the search must use the pose it is given.
  const Pose T_loop = CameraAt({0.04, 0.0, -0.1});
  std::vector<KeypointSpec> specs =
      ProjectedKeypoints(*calibration, T_loop, p_world, Flipped(descriptors, 10), true);
  specs[4].descriptor = FlipBits(descriptors[4], 0, 50);  // at the threshold
  specs[5].descriptor = FlipBits(descriptors[5], 0, 51);  // over it
  specs[6].pixel.x() += 6.0f;                             // outside the 5 px window
  specs[7].pixel.x() += 4.0f;                             // inside it
  specs[8].level = 2;  // predicted level 1: levels 0 and 1 are searched
  KeypointSpec away;
  away.pixel = Eigen::Vector2f(600.0f, 40.0f);
  away.descriptor = RandomDescriptors(9, 1)[0];
  specs.push_back(away);
  KeyFrame* keyframe = AddTestKeyFrame(&map, calibration, CameraAt({0.3, 0.0, 0.0}), specs);
  std::vector<std::shared_ptr<MapPoint>> matches(specs.size(), nullptr);
  matches[15] = points[10];  // point 10 is already matched
  matches[11] = other;       // keypoint 11 is already taken
  {
    const Map::WriteLock lock = map.LockForWriting();
    map.SetBad(points[12].get(), lock);
  }

  const Map::ReadLock lock = map.LockForReading();
  EXPECT_EQ(SearchByProjection(*keyframe, T_loop, points, 5.0, &matches), 7);
  std::vector<std::int64_t> expected(specs.size(), -1);
  for (int k : {0, 1, 2, 3, 4, 7, 9}) expected[k] = points[k]->id;
  expected[11] = other->id;
  expected[15] = points[10]->id;
  EXPECT_EQ(MatchedIds(matches), expected);
}

// --- SearchForTriangulation: free keypoint pairs along epipolar lines ---

// Pairs in ascending order.
std::vector<std::pair<int, int>> Sorted(std::vector<std::pair<int, int>> pairs) {
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

TEST(OrbMatcherSearchForTriangulation, FreeKeypointsArePairedAlongTheirEpipolarLines) {
  const Calibration calibration = TestCalibration();
  constexpr int kPoints = 17;
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(kPoints);
  std::vector<cv::Mat> descriptors = RandomDescriptors(10, kPoints + 2);
  // One-to-one: a's keypoints 13 and 14 are 10 bits apart and on one epipolar line, with one
  // keypoint of b there, 20 bits from 13 and 10 from 14; so are 15 and 16, b's keypoint 10 bits
  // from 15 and 20 from 16.
  descriptors[14] = FlipBits(descriptors[13], 100, 10);
  descriptors[16] = FlipBits(descriptors[15], 100, 10);
  // b is 10 cm to the right of a: epipolar lines are image rows, the epipole at infinity.
  const Pose T_a = CameraAt(Eigen::Vector3d::Zero());
  const Pose T_b = CameraAt({0.1, 0.0, 0.0});
  const std::vector<cv::Mat> point_descriptors(descriptors.begin(), descriptors.begin() + kPoints);
  std::vector<KeypointSpec> a_specs =
      ProjectedKeypoints(*calibration, T_a, p_world, point_descriptors, true);
  a_specs[14].pixel.y() = a_specs[13].pixel.y();
  a_specs[16].pixel.y() = a_specs[15].pixel.y();
  // b's keypoint for point k (index 16 - k) at its projection, 10 bits from its descriptor,
  // unless said otherwise.
  std::vector<KeypointSpec> b_specs =
      ProjectedKeypoints(*calibration, T_b, p_world, Flipped(point_descriptors, 10), true);
  b_specs[4].descriptor = FlipBits(descriptors[4], 0, 50);  // at the threshold
  b_specs[5].descriptor = FlipBits(descriptors[5], 0, 51);  // over it
  // Off the epipolar line: within 1.96 px at level 0, 2.82 px at level 2 (3.84 sigma^2).
  b_specs[6].pixel.y() += 1.5f;
  b_specs[7].pixel.y() += 2.5f;
  b_specs[8].pixel.y() += 2.5f;
  b_specs[8].level = 2;
  // Ratio test (0.6) with a second keypoint on the line (below): 20 against 24 is ambiguous,
  // 8 against 24 is not.
  b_specs[11].descriptor = FlipBits(descriptors[11], 0, 20);
  b_specs[12].descriptor = FlipBits(descriptors[12], 0, 24);
  b_specs[13].descriptor = FlipBits(descriptors[14], 0, 10);
  b_specs[15].descriptor = FlipBits(descriptors[15], 0, 10);
  // Match nothing.
  b_specs[14].descriptor = descriptors[kPoints];
  b_specs[16].descriptor = descriptors[kPoints + 1];
  const KeypointSpec second_for_11 = Beside(b_specs[11], 40.0f, FlipBits(descriptors[11], 100, 24));
  const KeypointSpec better_for_12 = Beside(b_specs[12], 40.0f, FlipBits(descriptors[12], 100, 8));
  std::reverse(b_specs.begin(), b_specs.end());
  b_specs.push_back(second_for_11);  // 17
  b_specs.push_back(better_for_12);  // 18
  Map map;
  KeyFrame* a = AddTestKeyFrame(&map, calibration, T_a, a_specs);
  KeyFrame* b = AddTestKeyFrame(&map, calibration, T_b, b_specs);
  {
    // a's keypoint for point 9 and b's for point 10 already have map points.
    const Map::WriteLock lock = map.LockForWriting();
    map.CreateMapPoint(p_world[9], a, 9, lock);
    map.CreateMapPoint(p_world[10], b, 16 - 10, lock);
  }

  const Map::ReadLock lock = map.LockForReading();
  const std::vector<std::pair<int, int>> expected = {{0, 16}, {1, 15}, {2, 14},  {3, 13}, {4, 12},
                                                     {6, 10}, {8, 8},  {12, 18}, {14, 3}, {15, 1}};
  EXPECT_EQ(Sorted(SearchForTriangulation(*a, *b)), expected);
}

TEST(OrbMatcherSearchForTriangulation, APairWhoseRotationDisagreesIsDropped) {
  const Calibration calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(12);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(11, 12);
  const Pose T_a = CameraAt(Eigen::Vector3d::Zero());
  const Pose T_b = CameraAt({0.1, 0.0, 0.0});
  // b's keypoints turned by 40 degrees from a's (at 0), but keypoint 4 by 200.
  std::vector<float> angles(12, 40.0f);
  angles[4] = 200.0f;
  Map map;
  KeyFrame* a = AddTestKeyFrame(&map, calibration, T_a,
                                ProjectedKeypoints(*calibration, T_a, p_world, descriptors, true));
  auto b_created = MakeKeyFrame(&map, calibration,
                                TurnedView(calibration, T_b, p_world, descriptors, angles), T_b);
  KeyFrame* b = nullptr;
  {
    const Map::WriteLock lock = map.LockForWriting();
    b = map.AddKeyFrame(b_created, lock);
  }

  const Map::ReadLock lock = map.LockForReading();
  std::vector<std::pair<int, int>> expected;
  for (int k = 0; k < 12; ++k) {
    if (k != 4) expected.emplace_back(k, k);
  }
  EXPECT_EQ(Sorted(SearchForTriangulation(*a, *b)), expected);
}

// The pairs between a camera at the origin and one at `b_centre` on its optical axis, for three
// points 2 m away: 0 and 1 project within 10 px of the epipole, the image centre, 2 far from it.
// Only a's keypoint 1 has depth; b's have none.
std::vector<std::pair<int, int>> PairsNearTheEpipole(const Eigen::Vector3d& b_centre) {
  const Calibration calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = {
      {0.02, 0.01, 2.0}, {-0.01, 0.02, 2.0}, {0.4, 0.3, 2.0}};
  const std::vector<cv::Mat> descriptors = RandomDescriptors(12, 3);
  const Pose T_a = CameraAt(Eigen::Vector3d::Zero());
  const Pose T_b = CameraAt(b_centre);
  std::vector<KeypointSpec> a_specs =
      ProjectedKeypoints(*calibration, T_a, p_world, descriptors, false);
  a_specs[1].depth = 2.0f;
  Map map;
  KeyFrame* a = AddTestKeyFrame(&map, calibration, T_a, a_specs);
  KeyFrame* b = AddTestKeyFrame(
      &map, calibration, T_b,
      ProjectedKeypoints(*calibration, T_b, p_world, Flipped(descriptors, 10), false));
  const Map::ReadLock lock = map.LockForReading();
  return Sorted(SearchForTriangulation(*a, *b));
}

TEST(OrbMatcherSearchForTriangulation, AKeypointWithoutDepthIsNotPairedNearTheEpipole) {
  const std::vector<std::pair<int, int>> expected = {{1, 1}, {2, 2}};
  // b behind a: a's centre is in front of b.
  EXPECT_EQ(PairsNearTheEpipole({0.0, 0.0, -0.3}), expected);
  // b in front of a: a's centre is behind b; the epipole is the same pixel.
  EXPECT_EQ(PairsNearTheEpipole({0.0, 0.0, 0.3}), expected);
}

// --- Fuse: points projected into a keyframe, added to free keypoints or merged ---

TEST(OrbMatcherFuse, FreeKeypointsGetThePointAndDuplicatesKeepTheBetterObservedOne) {
  const Calibration calibration = TestCalibration();
  constexpr int kPoints = 9;
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(kPoints);
  // Point k's descriptor in the target keyframe; its other observers see it 10 bits away.
  const std::vector<cv::Mat> descriptors = RandomDescriptors(13, kPoints);
  Map map;
  // s1 at the origin creates the points fused into the target.
  const Pose T_s1 = CameraAt(Eigen::Vector3d::Zero());
  const Observer s1 =
      Observe(&map, calibration, T_s1, p_world,
              ProjectedKeypoints(*calibration, T_s1, p_world, Flipped(descriptors, 10), true));
  const std::vector<std::shared_ptr<MapPoint>>& points = s1.points;
  // s2, 2 cm to the right, creates `kept` (a duplicate of point 1) and observes point 2.
  const Pose T_s2 = CameraAt({0.02, 0.0, 0.0});
  const std::vector<Eigen::Vector3d> s2_world = {p_world[1], p_world[2]};
  KeyFrame* s2 =
      AddTestKeyFrame(&map, calibration, T_s2,
                      ProjectedKeypoints(*calibration, T_s2, s2_world,
                                         {descriptors[1], FlipBits(descriptors[2], 0, 10)}, true),
                      {nullptr, points[2]});
  std::shared_ptr<MapPoint> kept;
  {
    const Map::WriteLock lock = map.LockForWriting();
    kept = map.CreateMapPoint(p_world[1], s2, 0, lock);
  }

  // The target keyframe, 4 cm right of and 10 cm behind s1: its keypoint k at point k's
  // projection, with depth, at level 0, unless said otherwise. Keypoint 1 observes `kept`,
  // keypoint 2 `replaced` (created below), keypoint 7 point 7.
  const Pose T_target = CameraAt({0.04, 0.0, -0.1});
  std::vector<KeypointSpec> specs =
      ProjectedKeypoints(*calibration, T_target, p_world, descriptors, true);
  specs[3].descriptor = FlipBits(descriptors[3], 100, 41);  // 51 bits from point 3's
  specs[4].level = 2;  // predicted level 0: only level 0 is searched
  // 2 px off: chi-square 8 with depth (over 7.815), 4 without (under 5.991).
  specs[5].pixel.x() += 2.0f;
  specs[6].pixel.x() += 2.0f;
  specs[6].depth = -1.0f;
  std::vector<std::shared_ptr<MapPoint>> observed(kPoints, nullptr);
  observed[1] = kept;
  observed[7] = points[7];
  KeyFrame* target = AddTestKeyFrame(&map, calibration, T_target, specs, observed);
  std::shared_ptr<MapPoint> replaced;
  {
    const Map::WriteLock lock = map.LockForWriting();
    replaced = map.CreateMapPoint(p_world[2], target, 2, lock);
    map.SetBad(points[8].get(), lock);
  }
  // Observations, each with depth counting 2: point 1 has 2 against kept's 4 (s2 and the
  // target), point 2 has 4 (s1 and s2) against replaced's 2.
  {
    const Map::ReadLock lock = map.LockForReading();
    ASSERT_EQ(points[1]->observation_count, 2);
    ASSERT_EQ(kept->observation_count, 4);
    ASSERT_EQ(points[2]->observation_count, 4);
    ASSERT_EQ(replaced->observation_count, 2);
  }

  const Map::WriteLock lock = map.LockForWriting();
  EXPECT_EQ(Fuse(target, points, 3.0, &map, lock), 4);
  const std::vector<std::int64_t> expected = {
      points[0]->id, kept->id, points[2]->id, -1, -1, -1, points[6]->id, points[7]->id, -1};
  EXPECT_EQ(MatchedIds(target->map_points), expected);
  // Added to free keypoints: 0 with depth, 6 without.
  EXPECT_EQ(points[0]->observations.at(target), 0);
  EXPECT_EQ(points[0]->observation_count, 4);
  EXPECT_EQ(points[6]->observations.at(target), 6);
  EXPECT_EQ(points[6]->observation_count, 3);
  // Point 1 merged into kept, which takes over its observation in s1.
  EXPECT_TRUE(points[1]->bad);
  EXPECT_EQ(points[1]->replaced_by, kept);
  EXPECT_EQ(s1.keyframe->map_points[1], kept);
  EXPECT_EQ(kept->observations.size(), 3u);
  EXPECT_EQ(kept->observations.at(s1.keyframe), 1);
  // replaced merged into point 2.
  EXPECT_TRUE(replaced->bad);
  EXPECT_EQ(replaced->replaced_by, points[2]);
  EXPECT_EQ(points[2]->observations.at(target), 2);
  EXPECT_EQ(points[2]->observation_count, 6);
  // The rejected points keep their one observation.
  for (int k : {3, 4, 5}) EXPECT_EQ(points[k]->observations.size(), 1u) << "point " << k;
  EXPECT_TRUE(points[8]->observations.empty());
}

TEST(OrbMatcherFindFusions, TheSearchUsesTheGivenPoseAndStaleFusionsAreNotApplied) {
  const Calibration calibration = TestCalibration();
  const std::vector<Eigen::Vector3d> p_world = DiagonalPoints(4);
  const std::vector<cv::Mat> descriptors = RandomDescriptors(14, 4);
  Map map;
  const Pose T_source = CameraAt(Eigen::Vector3d::Zero());
  const std::vector<std::shared_ptr<MapPoint>> points =
      Observe(&map, calibration, T_source, p_world,
              ProjectedKeypoints(*calibration, T_source, p_world, Flipped(descriptors, 10), true))
          .points;
  // The keyframe's keypoints are where the points project from the pose it is about to get;
  // keypoint 4, 10 px below point 2's, is outside every window.
  const Pose T_next = CameraAt({0.04, 0.0, -0.1});
  std::vector<KeypointSpec> specs =
      ProjectedKeypoints(*calibration, T_next, p_world, descriptors, true);
  KeypointSpec below = specs[2];
  below.pixel.y() += 10.0f;
  specs.push_back(below);
  KeyFrame* keyframe = AddTestKeyFrame(&map, calibration, CameraAt({0.3, 0.0, 0.0}), specs);

  std::vector<Fusion> fusions;
  {
    const Map::ReadLock lock = map.LockForReading();
    EXPECT_TRUE(FindFusions(*keyframe, keyframe->T_cam_world, points, 3.0).empty());
    fusions = FindFusions(*keyframe, T_next, points, 3.0);
  }
  ASSERT_EQ(fusions.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(fusions[k].point, points[k]) << "fusion " << k;
    EXPECT_EQ(fusions[k].index, k) << "fusion " << k;
  }
  // Between the search and the change: point 1 is culled, point 2 matched to keypoint 4.
  const Map::WriteLock lock = map.LockForWriting();
  map.SetBad(points[1].get(), lock);
  map.AddObservation(points[2], keyframe, 4, lock);
  EXPECT_EQ(ApplyFusions(keyframe, fusions, &map, lock), 2);
  const std::vector<std::int64_t> expected = {points[0]->id, -1, -1, points[3]->id, points[2]->id};
  EXPECT_EQ(MatchedIds(keyframe->map_points), expected);
  EXPECT_EQ(points[2]->observations.at(keyframe), 4);
}

}  // namespace
}  // namespace rgbds::slam
