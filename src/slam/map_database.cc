#include "rgbds/slam/map_database.h"

#include <algorithm>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/binary_file.h"
#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"
#include "rgbds/features/orb_extractor.h"

namespace rgbds::slam {
namespace {

// Version 2 adds the depth-aware weights (FrameCalibration::depth_weights and the noise model)
// after each calibration's scale tables; version 1 files read as ORB-SLAM's weighting (off).
constexpr BinaryFileKind kSparseMapKind{{'R', 'G', 'B', 'D', 'S', 'S', 'P', 'M'}, "sparse map", 2};
constexpr std::int64_t kNone = -1;

// --- Writing ---

void WritePose(const Pose& pose, BinaryFileWriter* out) {
  for (int row = 0; row < 3; ++row) {
    for (int column = 0; column < 4; ++column) out->F64(pose.matrix()(row, column));
  }
}

void WriteFloats(const std::vector<float>& values, BinaryFileWriter* out) { out->Array(values); }

void WriteCalibration(const FrameCalibration& calibration, BinaryFileWriter* out) {
  const PinholeCamera& camera = calibration.camera;
  out->I32(camera.width());
  out->I32(camera.height());
  const Distortion& d = camera.distortion();
  for (const double value :
       {camera.fx(), camera.fy(), camera.cx(), camera.cy(), d.k1, d.k2, d.p1, d.p2, d.k3}) {
    out->F64(value);
  }
  const RgbdIntrinsics& k = calibration.intrinsics;
  for (const double value : {k.fx, k.fy, k.cx, k.cy, k.bf}) out->F64(value);
  const features::ImageBounds& b = calibration.bounds;
  for (const float value : {b.min_x, b.min_y, b.max_x, b.max_y}) out->F32(value);
  out->F64(calibration.th_depth);
  out->I32(calibration.levels);
  out->F64(calibration.scale_factor);
  out->F64(calibration.log_scale_factor);
  WriteFloats(calibration.scale_factors, out);
  WriteFloats(calibration.level_sigma2, out);
  WriteFloats(calibration.inverse_level_sigma2, out);
  out->Bool(calibration.depth_weights);
  const DepthNoiseModel& noise = calibration.depth_noise;
  for (const double value : {noise.constant, noise.quadratic, noise.offset}) out->F64(value);
}

void WriteFeatures(const FrameFeatures& features, std::int64_t keyframe_id, const std::string& name,
                   BinaryFileWriter* out) {
  const std::size_t n = features.size();
  RGBDS_CHECK(features.undistorted.size() == n && features.depth.size() == n &&
                  features.u_right.size() == n &&
                  (n == 0 || (features.descriptors.rows == static_cast<int>(n) &&
                              features.descriptors.type() == CV_8UC1)),
              "{}: keyframe {} has {} keypoints but {} undistorted positions, {} depths, {} "
              "u_right values and {} descriptor rows (type {}): its features are inconsistent",
              name, keyframe_id, n, features.undistorted.size(), features.depth.size(),
              features.u_right.size(), features.descriptors.rows, features.descriptors.type());
  out->U64(n);
  for (const cv::KeyPoint& keypoint : features.keypoints) {
    for (const float value :
         {keypoint.pt.x, keypoint.pt.y, keypoint.size, keypoint.angle, keypoint.response}) {
      out->F32(value);
    }
    out->I32(keypoint.octave);
    out->I32(keypoint.class_id);
  }
  for (std::size_t i = 0; i < n; ++i) {
    out->F32(features.undistorted[i].x());
    out->F32(features.undistorted[i].y());
    out->F32(features.depth[i]);
    out->F32(features.u_right[i]);
  }
  const int width = n == 0 ? 0 : features.descriptors.cols;
  out->U32(static_cast<std::uint32_t>(width));
  for (int row = 0; row < static_cast<int>(n); ++row) {
    out->Bytes(features.descriptors.ptr<std::uint8_t>(row), static_cast<std::size_t>(width));
  }
  const cv::Mat& thumbnail = features.thumbnail;
  RGBDS_CHECK(thumbnail.empty() || thumbnail.type() == CV_32FC1,
              "{}: keyframe {} has a thumbnail of type {}, expected CV_32FC1", name, keyframe_id,
              thumbnail.type());
  out->I32(thumbnail.rows);
  out->I32(thumbnail.cols);
  for (int row = 0; row < thumbnail.rows; ++row) {
    out->Bytes(thumbnail.ptr<float>(row), sizeof(float) * static_cast<std::size_t>(thumbnail.cols));
  }
}

// What of the map gets saved, and the ids links are written with.
class SavedSet {
 public:
  explicit SavedSet(const Map& map) {
    for (KeyFrame* keyframe : map.KeyFrames()) {
      good_.insert(keyframe);
      keyframes_.push_back(keyframe);
    }
    for (KeyFrame* keyframe : map.CulledKeyFrames()) {
      if (LeadsToMap(keyframe)) keyframes_.push_back(keyframe);
    }
    std::sort(keyframes_.begin(), keyframes_.end(), KeyFrameIdLess{});
    saved_.insert(keyframes_.begin(), keyframes_.end());
    points_ = map.MapPoints();
    for (const auto& point : points_) saved_points_.insert(point.get());
  }

  const std::vector<KeyFrame*>& keyframes() const { return keyframes_; }
  const std::vector<std::shared_ptr<MapPoint>>& points() const { return points_; }
  std::size_t good_keyframes() const { return good_.size(); }

  // The id a link to `keyframe` is saved with (kNone for none, or one that is not saved).
  std::int64_t IdOf(const KeyFrame* keyframe) {
    if (keyframe == nullptr) return kNone;
    if (saved_.count(keyframe) == 0) {
      ++dropped_links_;
      return kNone;
    }
    return keyframe->id;
  }
  bool Saved(const KeyFrame* keyframe) const { return saved_.count(keyframe) != 0; }
  std::int64_t IdOf(const std::shared_ptr<MapPoint>& point) {
    if (point == nullptr) return kNone;
    if (saved_points_.count(point.get()) == 0) return kNone;
    return point->id;
  }
  void CountDropped() { ++dropped_links_; }
  std::size_t dropped_links() const { return dropped_links_; }

 private:
  // Whether a culled keyframe's parents lead to a good keyframe of this map (a culled keyframe
  // of a map that Map::Clear abandoned does not).
  bool LeadsToMap(const KeyFrame* keyframe) const {
    const KeyFrame* current = keyframe;
    for (std::size_t steps = 0; current->bad && current->parent != nullptr; ++steps) {
      if (steps > (1u << 24)) return false;  // a cycle: no root
      current = current->parent;
    }
    return good_.count(current) != 0;
  }

  std::unordered_set<const KeyFrame*> good_;
  std::vector<KeyFrame*> keyframes_;
  std::unordered_set<const KeyFrame*> saved_;
  std::vector<std::shared_ptr<MapPoint>> points_;
  std::unordered_set<const MapPoint*> saved_points_;
  std::size_t dropped_links_ = 0;
};

template <typename Set>
void WriteKeyFrameIds(const Set& keyframes, SavedSet* saved, BinaryFileWriter* out) {
  std::vector<std::int64_t> ids;
  for (const KeyFrame* keyframe : keyframes) {
    if (saved->Saved(keyframe)) {
      ids.push_back(keyframe->id);
    } else {
      saved->CountDropped();
    }
  }
  out->Array(ids);
}

void WriteKeyFrame(const KeyFrame& keyframe, std::uint32_t calibration_index,
                   const std::string& name, SavedSet* saved, BinaryFileWriter* out) {
  out->I64(keyframe.id);
  out->I64(keyframe.frame_id);
  out->U64(keyframe.frame_index);
  out->F64(keyframe.timestamp);
  out->Bool(keyframe.bad);
  out->U32(calibration_index);
  WritePose(keyframe.T_cam_world, out);
  WritePose(keyframe.T_cam_parent, out);
  out->I64(saved->IdOf(keyframe.parent));
  WriteKeyFrameIds(keyframe.children, saved, out);
  WriteKeyFrameIds(keyframe.loop_edges, saved, out);
  std::vector<std::pair<std::int64_t, int>> weights;
  for (const auto& [other, weight] : keyframe.connection_weights) {
    if (saved->Saved(other)) {
      weights.emplace_back(other->id, weight);
    } else {
      saved->CountDropped();
    }
  }
  out->U64(weights.size());
  for (const auto& [id, weight] : weights) {
    out->I64(id);
    out->I32(weight);
  }
  WriteKeyFrameIds(keyframe.covisible_by_weight, saved, out);
  WriteFeatures(*keyframe.features, keyframe.id, name, out);
  RGBDS_CHECK(keyframe.map_points.size() == keyframe.size(),
              "{}: keyframe {} has {} map point slots for {} keypoints", name, keyframe.id,
              keyframe.map_points.size(), keyframe.size());
  for (const auto& point : keyframe.map_points) {
    out->I64(point != nullptr && !point->bad ? saved->IdOf(point) : kNone);
  }
}

void WriteMapPoint(const MapPoint& point, SavedSet* saved, BinaryFileWriter* out) {
  out->I64(point.id);
  out->I64(point.first_keyframe_id);
  for (int axis = 0; axis < 3; ++axis) out->F64(point.p_world[axis]);
  const bool has_descriptor = point.descriptor.total() == features::kOrbDescriptorBytes &&
                              point.descriptor.type() == CV_8UC1 && point.descriptor.isContinuous();
  out->Bool(has_descriptor);
  std::uint8_t descriptor[features::kOrbDescriptorBytes] = {};
  if (has_descriptor)
    std::copy_n(point.descriptor.ptr<std::uint8_t>(), sizeof(descriptor), descriptor);
  out->Bytes(descriptor, sizeof(descriptor));
  for (int axis = 0; axis < 3; ++axis) out->F64(point.normal[axis]);
  out->F64(point.min_distance);
  out->F64(point.max_distance);
  out->I64(saved->IdOf(point.reference_keyframe));
  out->I32(point.observation_count);
  out->I32(point.visible.load());
  out->I32(point.found.load());
  std::vector<std::pair<std::int64_t, int>> observations;
  for (const auto& [keyframe, index] : point.observations) {
    if (saved->Saved(keyframe)) {
      observations.emplace_back(keyframe->id, index);
    } else {
      saved->CountDropped();
    }
  }
  out->U64(observations.size());
  for (const auto& [id, index] : observations) {
    out->I64(id);
    out->I32(index);
  }
}

// Encodes the map (the caller holds a read lock).
SparseMapInfo EncodeSparseMap(const Map& map, const features::Vocabulary* vocabulary,
                              const std::string& name, std::ostream* out) {
  SavedSet saved(map);
  SparseMapInfo info;
  info.format_version = kSparseMapKind.version;
  info.keyframes = saved.good_keyframes();
  info.culled_keyframes = saved.keyframes().size() - saved.good_keyframes();
  info.map_points = saved.points().size();
  info.next_keyframe_id = map.KeyFrameIdCounter();
  info.next_point_id = map.MapPointIdCounter();
  if (vocabulary != nullptr && !vocabulary->empty()) {
    info.vocabulary_fingerprint = vocabulary->Fingerprint();
    info.vocabulary_words = vocabulary->WordCount();
  }

  // The calibrations in order of first use.
  std::vector<const FrameCalibration*> calibrations;
  std::unordered_map<const FrameCalibration*, std::uint32_t> calibration_index;
  for (const KeyFrame* keyframe : saved.keyframes()) {
    const FrameCalibration* calibration = keyframe->calibration.get();
    RGBDS_CHECK(calibration != nullptr, "{}: keyframe {} has no calibration", name, keyframe->id);
    if (calibration_index.emplace(calibration, calibrations.size()).second) {
      calibrations.push_back(calibration);
    }
  }
  if (!calibrations.empty()) info.camera = calibrations.front()->camera;

  BinaryFileWriter writer(out, kSparseMapKind, name);
  writer.U64(info.vocabulary_fingerprint);
  writer.U64(info.vocabulary_words);
  writer.I64(info.next_keyframe_id);
  writer.I64(info.next_point_id);
  writer.I64(saved.IdOf(map.FirstKeyFrame()));
  writer.U64(calibrations.size());
  for (const FrameCalibration* calibration : calibrations) WriteCalibration(*calibration, &writer);
  writer.U64(saved.keyframes().size());
  for (const KeyFrame* keyframe : saved.keyframes()) {
    WriteKeyFrame(*keyframe, calibration_index.at(keyframe->calibration.get()), name, &saved,
                  &writer);
  }
  writer.U64(saved.points().size());
  for (const auto& point : saved.points()) WriteMapPoint(*point, &saved, &writer);
  writer.Finish();
  if (saved.dropped_links() > 0) {
    spdlog::warn("{}: {} links to keyframes outside the map were left out", name,
                 saved.dropped_links());
  }
  return info;
}

// --- Reading ---

Pose ReadPose(BinaryFileReader* in, const char* what, std::int64_t keyframe_id) {
  Pose pose = Pose::Identity();
  for (int row = 0; row < 3; ++row) {
    for (int column = 0; column < 4; ++column) pose.matrix()(row, column) = in->F64();
  }
  if (!pose.matrix().allFinite()) in->Fail("keyframe {} has a non-finite {}", keyframe_id, what);
  return pose;
}

std::vector<float> ReadLevels(BinaryFileReader* in, int levels, const char* what) {
  std::vector<float> values = in->Array<float>();
  if (values.size() != static_cast<std::size_t>(levels)) {
    in->Fail("calibration has {} {} for {} pyramid levels", values.size(), what, levels);
  }
  return values;
}

std::shared_ptr<const FrameCalibration> ReadCalibration(BinaryFileReader* in) {
  auto calibration = std::make_shared<FrameCalibration>();
  const int width = in->I32();
  const int height = in->I32();
  double values[9];
  for (double& value : values) value = in->F64();
  calibration->camera =
      PinholeCamera(width, height, values[0], values[1], values[2], values[3],
                    Distortion{values[4], values[5], values[6], values[7], values[8]});
  calibration->camera.Check(in->name() + " calibration");
  RgbdIntrinsics& k = calibration->intrinsics;
  k.fx = in->F64();
  k.fy = in->F64();
  k.cx = in->F64();
  k.cy = in->F64();
  k.bf = in->F64();
  features::ImageBounds& b = calibration->bounds;
  b.min_x = in->F32();
  b.min_y = in->F32();
  b.max_x = in->F32();
  b.max_y = in->F32();
  if (!(b.max_x > b.min_x && b.max_y > b.min_y)) {
    in->Fail("calibration bounds [{}, {}] x [{}, {}] are empty", b.min_x, b.max_x, b.min_y,
             b.max_y);
  }
  calibration->th_depth = in->F64();
  calibration->levels = in->I32();
  if (calibration->levels < 1 || calibration->levels > 64) {
    in->Fail("calibration has {} pyramid levels, expected 1 to 64", calibration->levels);
  }
  calibration->scale_factor = in->F64();
  calibration->log_scale_factor = in->F64();
  calibration->scale_factors = ReadLevels(in, calibration->levels, "scale factors");
  calibration->level_sigma2 = ReadLevels(in, calibration->levels, "level sigma^2");
  calibration->inverse_level_sigma2 = ReadLevels(in, calibration->levels, "inverse sigma^2");
  calibration->depth_weights = false;
  if (in->version() >= 2) {
    calibration->depth_weights = in->Bool();
    DepthNoiseModel& noise = calibration->depth_noise;
    noise.constant = in->F64();
    noise.quadratic = in->F64();
    noise.offset = in->F64();
    try {
      noise.Check();
    } catch (const Error& error) {
      in->Fail("calibration: {}", error.what());
    }
  }
  return calibration;
}

std::shared_ptr<const FrameFeatures> ReadFeatures(BinaryFileReader* in,
                                                  const FrameCalibration& calibration,
                                                  std::int64_t keyframe_id) {
  auto features = std::make_shared<FrameFeatures>();
  constexpr std::size_t kKeypointBytes = 7 * 4 + 4 * 4;
  const std::size_t n = in->Count(kKeypointBytes);
  features->keypoints.resize(n);
  std::vector<int> levels(n);
  for (std::size_t i = 0; i < n; ++i) {
    cv::KeyPoint& keypoint = features->keypoints[i];
    keypoint.pt.x = in->F32();
    keypoint.pt.y = in->F32();
    keypoint.size = in->F32();
    keypoint.angle = in->F32();
    keypoint.response = in->F32();
    keypoint.octave = in->I32();
    keypoint.class_id = in->I32();
    if (keypoint.octave < 0 || keypoint.octave >= calibration.levels) {
      in->Fail("keyframe {} keypoint {} is on level {}, expected 0 to {}", keyframe_id, i,
               keypoint.octave, calibration.levels - 1);
    }
    levels[i] = keypoint.octave;
  }
  features->undistorted.resize(n);
  features->depth.resize(n);
  features->u_right.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float x = in->F32();
    const float y = in->F32();
    features->undistorted[i] = Eigen::Vector2f(x, y);
    features->depth[i] = in->F32();
    features->u_right[i] = in->F32();
  }
  const std::uint32_t width = in->U32();
  if (n > 0 && width != static_cast<std::uint32_t>(features::kOrbDescriptorBytes)) {
    in->Fail("keyframe {} has descriptors of {} bytes, expected {}", keyframe_id, width,
             features::kOrbDescriptorBytes);
  }
  if (n > 0) {
    features->descriptors = cv::Mat(static_cast<int>(n), static_cast<int>(width), CV_8UC1);
    in->Bytes(features->descriptors.data, n * width);
  }
  const int rows = in->I32();
  const int columns = in->I32();
  if (rows < 0 || columns < 0 || rows > 4096 || columns > 4096) {
    in->Fail("keyframe {} has a {} x {} thumbnail", keyframe_id, columns, rows);
  }
  if (rows > 0 && columns > 0) {
    features->thumbnail = cv::Mat(rows, columns, CV_32FC1);
    in->Bytes(features->thumbnail.data,
              sizeof(float) * static_cast<std::size_t>(rows) * static_cast<std::size_t>(columns));
  }
  features->grid = features::FeatureGrid(features->undistorted, levels, calibration.bounds);
  return features;
}

std::vector<std::int64_t> ReadIds(BinaryFileReader* in) { return in->Array<std::int64_t>(); }

// A keyframe as read, with its links still as ids.
struct KeyFrameRecord {
  std::shared_ptr<KeyFrame> keyframe;
  std::int64_t parent = kNone;
  std::vector<std::int64_t> children;
  std::vector<std::int64_t> loop_edges;
  std::vector<std::pair<std::int64_t, int>> weights;
  std::vector<std::int64_t> covisible_by_weight;
  std::vector<std::int64_t> map_points;
};

KeyFrameRecord ReadKeyFrame(
    BinaryFileReader* in, const std::vector<std::shared_ptr<const FrameCalibration>>& calibrations,
    const features::Vocabulary* vocabulary) {
  Frame frame;
  const std::int64_t id = in->I64();
  frame.id = in->I64();
  frame.frame_index = static_cast<std::size_t>(in->U64());
  frame.timestamp = in->F64();
  const bool bad = in->Bool();
  const std::uint32_t calibration = in->U32();
  if (calibration >= calibrations.size()) {
    in->Fail("keyframe {} uses calibration {}, the file has {}", id, calibration,
             calibrations.size());
  }
  frame.calibration = calibrations[calibration];
  frame.T_cam_world = ReadPose(in, "T_cam_world", id);
  const Pose T_cam_parent = ReadPose(in, "T_cam_parent", id);

  KeyFrameRecord record;
  record.parent = in->I64();
  record.children = ReadIds(in);
  record.loop_edges = ReadIds(in);
  const std::size_t weights = in->Count(12);
  for (std::size_t i = 0; i < weights; ++i) {
    const std::int64_t other = in->I64();
    record.weights.emplace_back(other, in->I32());
  }
  record.covisible_by_weight = ReadIds(in);
  frame.features = ReadFeatures(in, *frame.calibration, id);
  record.map_points.resize(frame.features->size());
  for (std::int64_t& point : record.map_points) point = in->I64();

  // Culled keyframes are out of the database: they need no bag of words.
  std::shared_ptr<const features::BagOfWords> bow;
  if (!bad && vocabulary != nullptr && !vocabulary->empty()) {
    bow = std::make_shared<const features::BagOfWords>(
        ComputeBagOfWords(*vocabulary, *frame.features));
  }
  record.keyframe = std::make_shared<KeyFrame>(id, frame, KeyFrameImages{}, std::move(bow));
  record.keyframe->bad = bad;
  record.keyframe->T_cam_parent = T_cam_parent;
  return record;
}

// Everything of a file, linked, before it enters a map.
struct DecodedMap {
  SparseMapInfo info;
  std::int64_t first_keyframe = kNone;
  std::vector<std::shared_ptr<KeyFrame>> keyframes;  // by id
  std::vector<std::shared_ptr<MapPoint>> points;     // by id
  KeyFrame* first = nullptr;
};

void CheckVocabulary(const features::Vocabulary* vocabulary, const std::string& name,
                     SparseMapInfo* info) {
  const bool have = vocabulary != nullptr && !vocabulary->empty();
  const std::uint64_t fingerprint = have ? vocabulary->Fingerprint() : 0;
  if (info->vocabulary_fingerprint == 0) {
    if (have) {
      spdlog::info("{}: saved without a vocabulary; keyframes get bags of words from the given one",
                   name);
    }
    return;
  }
  if (!have) {
    info->vocabulary_mismatch = true;
    info->warnings.push_back(fmt::format(
        "{}: saved with vocabulary {:016x} ({} words) but loaded without one: keyframes get no "
        "bag of words (relocalisation ranks keyframes by thumbnail, loop closing finds no "
        "candidate)",
        name, info->vocabulary_fingerprint, info->vocabulary_words));
  } else if (fingerprint != info->vocabulary_fingerprint) {
    info->vocabulary_mismatch = true;
    info->warnings.push_back(fmt::format(
        "{}: saved with vocabulary {:016x} ({} words), loaded with {:016x} ({} words): bags of "
        "words were recomputed with the given vocabulary, so place-recognition scores differ "
        "from the saving run",
        name, info->vocabulary_fingerprint, info->vocabulary_words, fingerprint,
        vocabulary->WordCount()));
  }
}

DecodedMap DecodeSparseMap(BinaryFileReader* in, const features::Vocabulary* vocabulary) {
  DecodedMap decoded;
  SparseMapInfo& info = decoded.info;
  info.format_version = in->version();
  info.vocabulary_fingerprint = in->U64();
  info.vocabulary_words = in->U64();
  CheckVocabulary(vocabulary, in->name(), &info);
  info.next_keyframe_id = in->I64();
  info.next_point_id = in->I64();
  decoded.first_keyframe = in->I64();

  std::vector<std::shared_ptr<const FrameCalibration>> calibrations(in->Count(1));
  for (auto& calibration : calibrations) calibration = ReadCalibration(in);
  if (!calibrations.empty()) info.camera = calibrations.front()->camera;

  std::vector<KeyFrameRecord> records(in->Count(1));
  std::unordered_map<std::int64_t, KeyFrame*> keyframes;
  for (KeyFrameRecord& record : records) {
    record = ReadKeyFrame(in, calibrations, vocabulary);
    const std::int64_t id = record.keyframe->id;
    if (!keyframes.emplace(id, record.keyframe.get()).second) {
      in->Fail("keyframe {} appears twice", id);
    }
    // The counter is above every id the map issued; kept so for keyframes made elsewhere.
    info.next_keyframe_id = std::max(info.next_keyframe_id, id + 1);
  }
  const auto keyframe_of = [&](std::int64_t id, std::int64_t from, const char* link) {
    const auto found = keyframes.find(id);
    if (found == keyframes.end()) {
      in->Fail("keyframe {} links ({}) to keyframe {}, which is not in the file", from, link, id);
    }
    return found->second;
  };

  for (KeyFrameRecord& record : records) {
    KeyFrame* keyframe = record.keyframe.get();
    if (record.parent != kNone)
      keyframe->parent = keyframe_of(record.parent, keyframe->id, "parent");
    for (const std::int64_t id : record.children) {
      keyframe->children.insert(keyframe_of(id, keyframe->id, "child"));
    }
    for (const std::int64_t id : record.loop_edges) {
      keyframe->loop_edges.insert(keyframe_of(id, keyframe->id, "loop edge"));
    }
    for (const auto& [id, weight] : record.weights) {
      keyframe->connection_weights.emplace(keyframe_of(id, keyframe->id, "covisibility"), weight);
    }
    for (const std::int64_t id : record.covisible_by_weight) {
      keyframe->covisible_by_weight.push_back(keyframe_of(id, keyframe->id, "covisibility order"));
    }
    if (keyframe->bad) {
      ++info.culled_keyframes;
    } else {
      ++info.keyframes;
    }
  }
  if (decoded.first_keyframe != kNone) {
    decoded.first = keyframe_of(decoded.first_keyframe, decoded.first_keyframe, "root");
    if (decoded.first->bad) in->Fail("the first keyframe {} is flagged culled", decoded.first->id);
  } else if (info.keyframes > 0) {
    in->Fail("the map has {} keyframes but no first keyframe", info.keyframes);
  }

  const std::size_t point_count = in->Count(1);
  std::unordered_map<std::int64_t, std::shared_ptr<MapPoint>> points;
  for (std::size_t p = 0; p < point_count; ++p) {
    const std::int64_t id = in->I64();
    const std::int64_t first_keyframe_id = in->I64();
    Eigen::Vector3d p_world;
    for (int axis = 0; axis < 3; ++axis) p_world[axis] = in->F64();
    auto point = std::make_shared<MapPoint>(id, p_world, first_keyframe_id);
    if (!points.emplace(id, point).second) in->Fail("map point {} appears twice", id);
    info.next_point_id = std::max(info.next_point_id, id + 1);
    const bool has_descriptor = in->Bool();
    std::uint8_t descriptor[features::kOrbDescriptorBytes];
    in->Bytes(descriptor, sizeof(descriptor));
    if (has_descriptor) {
      point->descriptor = cv::Mat(1, features::kOrbDescriptorBytes, CV_8UC1);
      std::copy_n(descriptor, sizeof(descriptor), point->descriptor.ptr<std::uint8_t>());
    }
    for (int axis = 0; axis < 3; ++axis) point->normal[axis] = in->F64();
    point->min_distance = in->F64();
    point->max_distance = in->F64();
    const std::int64_t reference = in->I64();
    if (reference != kNone)
      point->reference_keyframe = keyframe_of(reference, -1, "map point reference");
    point->observation_count = in->I32();
    point->visible = in->I32();
    point->found = in->I32();
    const std::size_t observations = in->Count(12);
    for (std::size_t o = 0; o < observations; ++o) {
      KeyFrame* keyframe = keyframe_of(in->I64(), -1, "map point observation");
      const int index = in->I32();
      if (index < 0 || static_cast<std::size_t>(index) >= keyframe->size()) {
        in->Fail("map point {} is observed at keypoint {} of keyframe {}, which has {}", id, index,
                 keyframe->id, keyframe->size());
      }
      point->observations.emplace(keyframe, index);
    }
    decoded.points.push_back(std::move(point));
  }
  in->ExpectEnd();

  for (KeyFrameRecord& record : records) {
    KeyFrame* keyframe = record.keyframe.get();
    for (std::size_t i = 0; i < record.map_points.size(); ++i) {
      const std::int64_t id = record.map_points[i];
      if (id == kNone) continue;
      const auto found = points.find(id);
      if (found == points.end()) {
        in->Fail("keyframe {} keypoint {} refers to map point {}, which is not in the file",
                 keyframe->id, i, id);
      }
      keyframe->map_points[i] = found->second;
    }
    decoded.keyframes.push_back(std::move(record.keyframe));
  }
  std::sort(decoded.keyframes.begin(), decoded.keyframes.end(),
            [](const auto& a, const auto& b) { return a->id < b->id; });
  std::sort(decoded.points.begin(), decoded.points.end(),
            [](const auto& a, const auto& b) { return a->id < b->id; });
  info.map_points = decoded.points.size();
  return decoded;
}

void CheckEmpty(const Map& map, const std::string& name) {
  RGBDS_CHECK(map.KeyFrameCount() == 0 && map.MapPointCount() == 0 && map.CulledKeyFrames().empty(),
              "{}: cannot load into a map that already holds {} keyframes, {} culled keyframes "
              "and {} map points, expected an empty map",
              name, map.KeyFrameCount(), map.CulledKeyFrames().size(), map.MapPointCount());
}

}  // namespace

SparseMapInfo WriteSparseMap(const Map& map, const features::Vocabulary* vocabulary,
                             std::ostream& out, const std::string& name) {
  std::ostringstream encoded(std::ios::binary);
  SparseMapInfo info;
  {
    const Map::ReadLock lock = map.LockForReading();
    info = EncodeSparseMap(map, vocabulary, name, &encoded);
  }
  const std::string bytes = encoded.str();
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  RGBDS_CHECK(static_cast<bool>(out), "{}: write failed (disk full?)", name);
  return info;
}

SparseMapInfo SaveSparseMap(const Map& map, const features::Vocabulary* vocabulary,
                            const std::filesystem::path& path) {
  SparseMapInfo info;
  WriteFileAtomically(
      path, [&](std::ostream& out) { info = WriteSparseMap(map, vocabulary, out, path.string()); });
  return info;
}

SparseMapInfo LoadSparseMap(const std::filesystem::path& path,
                            const features::Vocabulary* vocabulary, Map* map) {
  const std::string name = path.string();
  {
    const Map::ReadLock lock = map->LockForReading();
    CheckEmpty(*map, name);
  }
  BinaryFileReader reader = BinaryFileReader::Open(path, kSparseMapKind);
  DecodedMap decoded = DecodeSparseMap(&reader, vocabulary);
  {
    Map::WriteLock lock = map->LockForWriting();
    CheckEmpty(*map, name);
    for (auto& keyframe : decoded.keyframes) map->RestoreKeyFrame(std::move(keyframe), lock);
    for (auto& point : decoded.points) map->RestoreMapPoint(std::move(point), lock);
    map->RestoreRootAndIds(decoded.first, decoded.info.next_keyframe_id, decoded.info.next_point_id,
                           lock);
  }
  for (const std::string& warning : decoded.info.warnings) spdlog::warn("{}", warning);
  spdlog::info("{}: loaded {} keyframes (and {} culled ones for their poses), {} map points", name,
               decoded.info.keyframes, decoded.info.culled_keyframes, decoded.info.map_points);
  return decoded.info;
}

MapFolderFile SparseMapFile(const Map& map, const features::Vocabulary* vocabulary) {
  return {kSparseMapFile, [&map, vocabulary](std::ostream& out, MapManifest* manifest) {
            const SparseMapInfo info = WriteSparseMap(map, vocabulary, out, kSparseMapFile);
            manifest->counts["keyframes"] = static_cast<std::int64_t>(info.keyframes);
            manifest->counts["culled_keyframes"] = static_cast<std::int64_t>(info.culled_keyframes);
            manifest->counts["map_points"] = static_cast<std::int64_t>(info.map_points);
            manifest->counts["next_keyframe_id"] = info.next_keyframe_id;
            manifest->counts["next_point_id"] = info.next_point_id;
            if (info.camera) manifest->camera = info.camera;
            manifest->vocabulary_fingerprint = info.vocabulary_fingerprint;
            manifest->vocabulary_words = info.vocabulary_words;
          }};
}

MapManifest SaveMapDatabase(const std::filesystem::path& folder, const Map& map,
                            const features::Vocabulary* vocabulary,
                            const std::vector<MapFolderFile>& more_files) {
  std::vector<MapFolderFile> files = {SparseMapFile(map, vocabulary)};
  files.insert(files.end(), more_files.begin(), more_files.end());
  return SaveMapFolder(folder, files);
}

SparseMapInfo LoadMapDatabase(const std::filesystem::path& folder,
                              const features::Vocabulary* vocabulary, Map* map,
                              MapManifest* manifest) {
  MapManifest read = ReadMapFolder(folder);
  RGBDS_CHECK(read.Find(kSparseMapFile) != nullptr, "{}: the manifest lists no {}",
              (folder / kMapManifestFile).string(), kSparseMapFile);
  SparseMapInfo info = LoadSparseMap(folder / kSparseMapFile, vocabulary, map);
  if (manifest != nullptr) *manifest = std::move(read);
  return info;
}

}  // namespace rgbds::slam
