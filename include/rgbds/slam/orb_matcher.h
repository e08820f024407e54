#pragma once

#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "rgbds/core/pose.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/slam/frame.h"
#include "rgbds/slam/keyframe.h"
#include "rgbds/slam/map.h"
#include "rgbds/slam/map_point.h"

namespace rgbds::slam {

// Descriptor searches between frames, keyframes and map points (ORB-SLAM's matcher). Every
// function reads map data: the caller holds the map's read lock (Fuse: the write lock).

// Where a map point falls in a frame predicted at `T_cam_world`, when it is in view there.
struct PointProjection {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  double u_right = 0.0;
  int level = 0;          // predicted pyramid level from the distance
  double view_cos = 1.0;  // cosine between the viewing ray and the point's mean normal
};
// False when the point is behind the camera, outside the undistorted image, outside its
// scale-invariance range or seen at more than 60 degrees from its mean viewing direction.
bool ProjectIntoView(const MapPoint& point, const Pose& T_cam_world,
                     const FrameCalibration& calibration, PointProjection* projection);
// The same with the camera centre (T_cam_world^-1 translation) given, for loops over many points.
bool ProjectIntoView(const MapPoint& point, const Pose& T_cam_world, const Eigen::Vector3d& centre,
                     const FrameCalibration& calibration, PointProjection* projection);

// Motion-model tracking: the last frame's matched points projected into `current` (at its
// predicted pose) and matched in a window of radius_factor * scale of the last keypoint's level;
// the search range in levels follows the camera's forward/backward motion. Orientation
// consistency is enforced. Returns the number of new matches.
int SearchByProjection(const Frame& last, double radius_factor, Frame* current);

// Local-map tracking: each point with its projection (from ProjectIntoView) matched in a window
// of radius_factor * (2.5 or 4 by view angle) * scale of the predicted level, with the ratio test
// on the same level. Keypoints already matched to a point are skipped.
int SearchLocalPoints(
    const std::vector<std::pair<std::shared_ptr<MapPoint>, PointProjection>>& points,
    double radius_factor, Frame* current);

// Matches the keyframe's map points to the frame's keypoints by descriptor alone (no pose
// needed: reference-keyframe tracking and relocalisation until a vocabulary is available), best
// distance below kHammingThresholdLow, ratio test, one-to-one, orientation consistency.
int SearchByDescriptors(const KeyFrame& keyframe, float ratio, Frame* current);

// Relocalisation: the keyframe's map points matched to the frame's keypoints by descriptor
// within the same vocabulary node (the bags' direct indices), best distance below
// kHammingThresholdLow, ratio test, one-to-one, orientation consistency. `frame_bow` is the
// frame's bag of words; the keyframe must have one. Returns the number of matches.
int SearchByBow(const KeyFrame& keyframe, const features::BagOfWords& frame_bow, float ratio,
                Frame* current);

// Loop verification: for each keypoint of `a` with a map point, the map point of `b` whose
// keypoint matches it by descriptor within the same vocabulary node (same rules as above).
// `matches` gets one entry per keypoint of a (null: none). Returns the number of matches.
int SearchByBow(const KeyFrame& a, const KeyFrame& b, float ratio,
                std::vector<std::shared_ptr<MapPoint>>* matches);

// Loop verification: `points` projected into `keyframe` at the pose `T_cam_world` (the loop's
// corrected pose) and matched in a window of radius_factor * scale of the predicted level to its
// keypoints not yet in `matches` (one entry per keypoint, null: none), by best distance below
// kHammingThresholdLow. Points already in `matches` are skipped. Returns the number of new
// matches.
int SearchByProjection(const KeyFrame& keyframe, const Pose& T_cam_world,
                       const std::vector<std::shared_ptr<MapPoint>>& points, double radius_factor,
                       std::vector<std::shared_ptr<MapPoint>>* matches);

// Candidate pairs (index in a, index in b) of keypoints without map points in either keyframe
// that satisfy the epipolar constraint (3.84 sigma^2 of b's level), best distance below
// kHammingThresholdLow with the ratio test, orientation consistency.
std::vector<std::pair<int, int>> SearchForTriangulation(const KeyFrame& a, const KeyFrame& b);

// Projects `points` into `keyframe` and, per point, either adds it as an observation of the best
// unmatched keypoint or fuses it with the point already there (the one with more observations is
// kept). Returns the number of fusions plus additions. The caller holds the write lock.
int Fuse(KeyFrame* keyframe, const std::vector<std::shared_ptr<MapPoint>>& points,
         double radius_factor, Map* map, const Map::WriteLock& lock);

// Fuse() in two halves, so that a caller can search under a read lock (with the pose the
// keyframe is about to get) and change the map under a short write lock afterwards.
struct Fusion {
  std::shared_ptr<MapPoint> point;
  int index = -1;  // the keyframe's keypoint it projects onto
};
std::vector<Fusion> FindFusions(const KeyFrame& keyframe, const Pose& T_cam_world,
                                const std::vector<std::shared_ptr<MapPoint>>& points,
                                double radius_factor);
// Applies the fusions still valid (the point not bad, not yet observed by the keyframe); returns
// how many.
int ApplyFusions(KeyFrame* keyframe, const std::vector<Fusion>& fusions, Map* map,
                 const Map::WriteLock& lock);

}  // namespace rgbds::slam
