#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "rgbds/core/pose.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/slam/frame.h"
#include "rgbds/slam/map_point.h"

namespace rgbds::slam {

// Images a keyframe keeps for GaussianMapping (empty members when the caller did not keep them;
// `frame_index` then lets it reload them from the dataset).
struct KeyFrameImages {
  cv::Mat rgb;           // CV_8UC3 RGB
  cv::Mat depth;         // CV_32FC1 metres
  cv::Mat semantic_rgb;  // CV_8UC3, may be empty
  cv::Mat semantic_ids;  // CV_16UC1, may be empty
};

// A keyframe of the map database.
//
// Thread safety: the members marked immutable are set at construction and may be read without a
// lock. Every other member is guarded by the owning Map's mutex (Map::ReadLock / WriteLock). The
// scratch marks are each used by one thread only.
class KeyFrame {
 public:
  // `bow`: the keypoints' bag of words (null without a vocabulary: the keyframe is then not
  // searchable for relocalisation or loops).
  KeyFrame(std::int64_t id, const Frame& frame, KeyFrameImages images,
           std::shared_ptr<const features::BagOfWords> bow = nullptr);

  // Immutable.
  const std::int64_t id;
  const std::int64_t frame_id;
  const std::size_t frame_index;
  const double timestamp;
  const std::shared_ptr<const FrameCalibration> calibration;
  const KeyFrameImages images;

  // Guarded by the map's mutex.
  //
  // The keypoints and their bag of words: set at construction and never changed, except that
  // Map::SetBad releases them (features becomes empty, bow null, map_points empty), so that the
  // culled keyframes a long run accumulates keep only their place in the spanning tree. Read
  // them under a map lock, after checking `bad`, or through a copy of the pointer taken so.
  std::shared_ptr<const FrameFeatures> features;
  std::shared_ptr<const features::BagOfWords> bow;
  Pose T_cam_world = Pose::Identity();
  std::vector<std::shared_ptr<MapPoint>> map_points;  // per keypoint, null when none
  bool bad = false;
  // Covisibility: keyframes sharing at least kCovisibilityMinWeight points, with the count.
  std::map<KeyFrame*, int, KeyFrameIdLess> connection_weights;
  std::vector<KeyFrame*> covisible_by_weight;  // connection_weights sorted by weight, then id
  // Spanning tree (the first keyframe is the root).
  KeyFrame* parent = nullptr;
  std::set<KeyFrame*, KeyFrameIdLess> children;
  // Set when the keyframe is culled: its pose relative to its parent, so that frames referenced
  // to it still follow later corrections of the parent.
  Pose T_cam_parent = Pose::Identity();
  // Keyframes it was joined to by a closed loop (kept in the essential graph; never culled).
  std::set<KeyFrame*, KeyFrameIdLess> loop_edges;
  // Set by Map::FollowPose: its pose updates are reported also once it is culled.
  bool pose_followed = false;

  // Scratch marks.
  std::int64_t track_reference_for_frame = -1;
  std::int64_t fuse_target_for_keyframe = -1;
  std::int64_t local_ba_for_keyframe = -1;
  std::int64_t fixed_ba_for_keyframe = -1;

  static constexpr int kCovisibilityMinWeight = 15;

  std::size_t size() const { return features->size(); }
  // Releases the keypoints, bag of words and map point slots of a culled keyframe (the map does
  // it, under its write lock).
  void ReleaseMatchingData();
  Pose T_world_cam() const { return T_cam_world.inverse(); }
  Eigen::Vector3d CameraCentre() const { return T_cam_world.inverse().translation(); }

  // Map points that are not bad; with min_observations > 0 only those observed that often.
  int TrackedMapPoints(int min_observations) const;
  std::vector<std::shared_ptr<MapPoint>> ValidMapPoints() const;
  // The `n` keyframes with the most shared points (fewer when it has fewer neighbours).
  std::vector<KeyFrame*> BestCovisibles(std::size_t n) const;
  // Depth of the point below which half of the keyframe's map points lie (in its camera).
  double MedianSceneDepth() const;
};

}  // namespace rgbds::slam
