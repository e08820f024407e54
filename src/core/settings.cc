#include "rgbds/core/settings.h"

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <unordered_set>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"

namespace rgbds {
namespace {

// Reads typed values out of the flat dotted-key map of an ORB-SLAM3 settings file, remembering
// which keys were consumed so that the rest can be reported as unknown.
class KeyReader {
 public:
  KeyReader(const YAML::Node& root, std::string source) : root_(root), source_(std::move(source)) {}

  bool Has(const std::string& key) const { return static_cast<bool>(root_[key]); }

  // Reads `key` into `value` when present; returns whether it was present. Throws rgbds::Error
  // for a value of the wrong type.
  bool Read(const std::string& key, double* value) { return ReadScalar(key, value, "a number"); }
  bool Read(const std::string& key, int* value) {
    return ReadScalar(key, value,
                      "an integer (ORB-SLAM3 reads this key as int: write e.g. 30, not 30.0)");
  }
  bool Read(const std::string& key, std::string* value) {
    return ReadScalar(key, value, "a string");
  }
  bool Read(const std::string& key, bool* value) {
    const YAML::Node node = Find(key);
    if (!node) return false;
    const std::string text = node.Scalar();
    if (text == "1" || text == "true" || text == "True") {
      *value = true;
    } else if (text == "0" || text == "false" || text == "False") {
      *value = false;
    } else {
      Fail(key, node, "a boolean (0, 1, true or false)");
    }
    return true;
  }

  template <typename T>
  void Require(const std::string& key, T* value, const std::string& why) {
    if (!Read(key, value)) {
      ThrowError("{}: required key '{}' is missing; expected {}", source_, key, why);
    }
  }

  // Marks every key with one of these prefixes as known without reading it.
  void IgnorePrefix(const std::string& prefix) { ignored_prefixes_.push_back(prefix); }

  std::vector<std::string> UnknownKeys() const {
    std::vector<std::string> unknown;
    for (const auto& entry : root_) {
      const std::string key = entry.first.as<std::string>();
      if (used_.count(key) != 0) continue;
      bool ignored = false;
      for (const std::string& prefix : ignored_prefixes_) {
        ignored = ignored || key.rfind(prefix, 0) == 0;
      }
      if (!ignored) unknown.push_back(key);
    }
    return unknown;
  }

 private:
  YAML::Node Find(const std::string& key) {
    used_.insert(key);
    const YAML::Node node = root_[key];
    if (node && !node.IsScalar()) Fail(key, node, "a single value");
    return node;
  }

  template <typename T>
  bool ReadScalar(const std::string& key, T* value, const char* expected) {
    const YAML::Node node = Find(key);
    if (!node) return false;
    // A quoted scalar (tag "!") is a string: ORB-SLAM3's cv::FileStorage rejects "517.3" for fx.
    const bool quoted = node.Tag() == "!";
    if constexpr (!std::is_same_v<T, std::string>) {
      if (quoted) Fail(key, node, expected);
    }
    try {
      *value = node.as<T>();
    } catch (const YAML::Exception&) {
      Fail(key, node, expected);
    }
    if constexpr (std::is_same_v<T, double>) {
      if (!std::isfinite(*value)) Fail(key, node, "a finite number");
    }
    return true;
  }

  [[noreturn]] void Fail(const std::string& key, const YAML::Node& node,
                         const std::string& expected) {
    const std::string text = node.IsScalar() ? "'" + node.Scalar() + "'" : "a list or map";
    ThrowError("{}:{}: key '{}' is {}, expected {}", source_, node.Mark().line + 1, key, text,
               expected);
  }

  YAML::Node root_;
  std::string source_;
  std::unordered_set<std::string> used_;
  std::vector<std::string> ignored_prefixes_;
};

void ParseCamera(KeyReader& reader, Settings* settings) {
  CameraOptions& camera = settings->camera;
  // ORB-SLAM3 (File.version "1.0") writes Camera1.*; ORB-SLAM2-era files write Camera.* — both
  // are still in circulation, so both are read (Camera1.* wins).
  const bool new_style = reader.Has("File.version") || reader.Has("Camera1.fx") ||
                         reader.Has("Camera1.fy") || reader.Has("Camera1.cx") ||
                         reader.Has("Camera1.cy");
  settings->orb_slam3_style = new_style;
  const std::string prefix = new_style ? "Camera1." : "Camera.";
  const bool any_intrinsic = reader.Has(prefix + "fx") || reader.Has(prefix + "fy") ||
                             reader.Has(prefix + "cx") || reader.Has(prefix + "cy");
  reader.Read("Camera.type", &camera.type);
  if (!any_intrinsic) {
    // Dataset-only or evaluation-only settings: the layout provides the camera.
    for (const char* key : {"Camera.width", "Camera.height"}) {
      int ignored = 0;
      if (reader.Read(key, &ignored)) {
        ThrowError("{}: '{}' is given without intrinsics; expected {}fx/fy/cx/cy as well",
                   settings->source.string(), key, prefix);
      }
    }
    return;
  }
  settings->has_camera = true;
  const char* why = "camera intrinsics with fx, fy, cx, cy, width and height";
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  reader.Require(prefix + "fx", &fx, why);
  reader.Require(prefix + "fy", &fy, why);
  reader.Require(prefix + "cx", &cx, why);
  reader.Require(prefix + "cy", &cy, why);
  reader.Require("Camera.width", &width, why);
  reader.Require("Camera.height", &height, why);
  Distortion distortion;
  reader.Read(prefix + "k1", &distortion.k1);
  reader.Read(prefix + "k2", &distortion.k2);
  reader.Read(prefix + "p1", &distortion.p1);
  reader.Read(prefix + "p2", &distortion.p2);
  reader.Read(prefix + "k3", &distortion.k3);
  camera.camera = PinholeCamera(width, height, fx, fy, cx, cy, distortion);
  reader.Read("Camera.newWidth", &camera.new_width);
  reader.Read("Camera.newHeight", &camera.new_height);
  reader.Read("Camera.fps", &camera.fps);
  int rgb_order = camera.rgb_order ? 1 : 0;
  reader.Read("Camera.RGB", &rgb_order);
  if (rgb_order != 0 && rgb_order != 1) {
    ThrowError("{}: key 'Camera.RGB' is {}, expected 0 (BGR) or 1 (RGB)", settings->source.string(),
               rgb_order);
  }
  camera.rgb_order = rgb_order == 1;
}

void ParseRgbd(KeyReader& reader, Settings* settings) {
  RgbdOptions& rgbd = settings->rgbd;
  const char* why = "the stored depth value per metre for RGB-D input (e.g. 5000 for TUM)";
  if (settings->has_camera) {
    reader.Require(settings->orb_slam3_style ? "RGBD.DepthMapFactor" : "DepthMapFactor",
                   &rgbd.depth_map_factor, why);
  } else if (!reader.Read("RGBD.DepthMapFactor", &rgbd.depth_map_factor)) {
    reader.Read("DepthMapFactor", &rgbd.depth_map_factor);
  }
  if (!reader.Read("Stereo.ThDepth", &rgbd.th_depth)) reader.Read("ThDepth", &rgbd.th_depth);
  if (!reader.Read("Stereo.b", &rgbd.baseline)) {
    double bf = 0.0;
    if (reader.Read("Camera.bf", &bf) && settings->has_camera) {
      rgbd.baseline = bf / settings->camera.camera.fx();
    }
  }
}

void ParseOrb(KeyReader& reader, OrbOptions* orb) {
  reader.Read("ORBextractor.nFeatures", &orb->n_features);
  reader.Read("ORBextractor.scaleFactor", &orb->scale_factor);
  reader.Read("ORBextractor.nLevels", &orb->n_levels);
  reader.Read("ORBextractor.iniThFAST", &orb->ini_th_fast);
  reader.Read("ORBextractor.minThFAST", &orb->min_th_fast);
}

void ParseDataset(KeyReader& reader, DatasetOptions* dataset) {
  reader.Read("Dataset.layout", &dataset->layout);
  reader.Read("Dataset.maxTimeDifference", &dataset->max_time_difference);
  reader.Read("Dataset.associationFile", &dataset->association_file);
  reader.Read("Dataset.scannetLabelMap", &dataset->scannet_label_map);
}

void ParseGaussian(KeyReader& reader, GaussianOptions* gaussian) {
  reader.Read("Gaussian.pyramidLevels", &gaussian->pyramid_levels);
  reader.Read("Gaussian.lambdaRgb", &gaussian->lambda_rgb);
  reader.Read("Gaussian.lambdaSemantic", &gaussian->lambda_semantic);
  reader.Read("Gaussian.useDepth", &gaussian->use_depth);
  reader.Read("Gaussian.useSemantic", &gaussian->use_semantic);
  reader.Read("Gaussian.depthWeight", &gaussian->depth_weight);
  reader.Read("Gaussian.semanticWeight", &gaussian->semantic_weight);
  reader.Read("Gaussian.shDegree", &gaussian->sh_degree);
  reader.Read("Gaussian.iterationsPerKeyframe", &gaussian->iterations_per_keyframe);
  reader.Read("Gaussian.finalIterations", &gaussian->final_iterations);
  reader.Read("Gaussian.maxKeyframeLag", &gaussian->max_keyframe_lag);
  reader.Read("Gaussian.maxGaussians", &gaussian->max_gaussians);
  reader.Read("Gaussian.keyframeImageCacheMB", &gaussian->keyframe_image_cache_mb);
  reader.Read("Gaussian.keyframeEvery", &gaussian->keyframe_every);
  reader.Read("Gaussian.keyframeTranslation", &gaussian->keyframe_translation);
  reader.Read("Gaussian.keyframeRotation", &gaussian->keyframe_rotation);
  reader.Read("Gaussian.seedStride", &gaussian->seed_stride);
  reader.Read("Gaussian.seedDetailStride", &gaussian->seed_detail_stride);
  reader.Read("Gaussian.seedDetailContrast", &gaussian->seed_detail_contrast);
  reader.Read("Gaussian.seedFlatContrast", &gaussian->seed_flat_contrast);
  reader.Read("Gaussian.seedColourError", &gaussian->seed_colour_error);
  reader.Read("Gaussian.coarseUsesPerLevel", &gaussian->coarse_uses_per_level);
  reader.Read("Gaussian.densifyInterval", &gaussian->densify_interval);
  reader.Read("Gaussian.densifyGradient", &gaussian->densify_gradient);
  reader.Read("Gaussian.pruneOpacity", &gaussian->prune_opacity);
  reader.Read("Gaussian.pruneContribution", &gaussian->prune_contribution);
  reader.Read("Gaussian.exposure", &gaussian->exposure);
  reader.Read("Gaussian.positionLr", &gaussian->position_lr);
  reader.Read("Gaussian.positionLrFinal", &gaussian->position_lr_final);
  reader.Read("Gaussian.positionLrSteps", &gaussian->position_lr_steps);
  reader.Read("Gaussian.radiusLr", &gaussian->radius_lr);
  reader.Read("Gaussian.opacityLr", &gaussian->opacity_lr);
  reader.Read("Gaussian.colourLr", &gaussian->colour_lr);
  reader.Read("Gaussian.shRestLr", &gaussian->sh_rest_lr);
  reader.Read("Gaussian.semanticLr", &gaussian->semantic_lr);
}

void ParseTracking(KeyReader& reader, TrackingSettings* tracking) {
  reader.Read("Tracking.denseDepth", &tracking->dense_depth);
  reader.Read("Tracking.denseLevel", &tracking->dense_level);
  reader.Read("Tracking.denseWeight", &tracking->dense_weight);
  reader.Read("Tracking.depthWeights", &tracking->depth_weights);
  reader.Read("Tracking.depthNoiseScale", &tracking->depth_noise_scale);
  reader.Read("Tracking.adaptiveDepthNoise", &tracking->adaptive_depth_noise);
}

void ParseEval(KeyReader& reader, EvalOptions* eval) {
  reader.Read("Eval.maxTimeDifference", &eval->max_time_difference);
  reader.Read("Eval.protocol", &eval->protocol);
  reader.Read("Eval.alignment", &eval->alignment);
  reader.Read("Eval.rpeFrameDelta", &eval->rpe_frame_delta);
  reader.Read("Eval.rpeDistanceDelta", &eval->rpe_distance_delta);
  reader.Read("Eval.rpeAllPairs", &eval->rpe_all_pairs);
  reader.Read("Eval.lpipsModel", &eval->lpips_model);
}

}  // namespace

PinholeCamera CameraOptions::EffectiveCamera() const {
  if (new_width > 0 && new_height > 0) return camera.Resized(new_width, new_height);
  return camera;
}

void CameraOptions::Check() const {
  RGBDS_CHECK(type == "PinHole", "key 'Camera.type' is '{}', expected \"PinHole\" (RGB-D input)",
              type);
  camera.Check("Camera1/Camera.width/height");
  RGBDS_CHECK((new_width == 0) == (new_height == 0) && new_width >= 0 && new_height >= 0,
              "keys 'Camera.newWidth/newHeight' are {}x{}, expected both positive or both absent",
              new_width, new_height);
  RGBDS_CHECK(fps > 0.0, "key 'Camera.fps' is {}, expected a positive frame rate", fps);
}

void RgbdOptions::Check() const {
  RGBDS_CHECK(depth_map_factor > 0.0,
              "key 'RGBD.DepthMapFactor' is {}, expected a positive depth value per metre",
              depth_map_factor);
  RGBDS_CHECK(th_depth > 0.0, "key 'Stereo.ThDepth' is {}, expected a positive threshold",
              th_depth);
  RGBDS_CHECK(baseline > 0.0, "key 'Stereo.b' is {}, expected a positive baseline in metres",
              baseline);
}

void OrbOptions::Check() const {
  RGBDS_CHECK(n_features > 0, "key 'ORBextractor.nFeatures' is {}, expected a positive count",
              n_features);
  RGBDS_CHECK(scale_factor > 1.0 && scale_factor < 4.0,
              "key 'ORBextractor.scaleFactor' is {}, expected a value in (1, 4)", scale_factor);
  RGBDS_CHECK(n_levels >= 1 && n_levels <= 32, "key 'ORBextractor.nLevels' is {}, expected 1 to 32",
              n_levels);
  RGBDS_CHECK(ini_th_fast > 0 && ini_th_fast < 256,
              "key 'ORBextractor.iniThFAST' is {}, expected 1 to 255", ini_th_fast);
  RGBDS_CHECK(min_th_fast > 0 && min_th_fast <= ini_th_fast,
              "key 'ORBextractor.minThFAST' is {}, expected 1 to iniThFAST ({})", min_th_fast,
              ini_th_fast);
}

void DatasetOptions::Check() const {
  static const std::set<std::string> kLayouts = {
      "auto", "replica-nice", "replica-semantic-nerf", "replica-sgs", "scannet", "tum", "7scenes"};
  RGBDS_CHECK(kLayouts.count(layout) != 0,
              "key 'Dataset.layout' is '{}', expected one of auto, replica-nice, "
              "replica-semantic-nerf, replica-sgs, scannet, tum, 7scenes",
              layout);
  RGBDS_CHECK(max_time_difference > 0.0,
              "key 'Dataset.maxTimeDifference' is {}, expected a positive time in seconds",
              max_time_difference);
}

void GaussianOptions::Check() const {
  RGBDS_CHECK(pyramid_levels >= 1 && pyramid_levels <= 8,
              "key 'Gaussian.pyramidLevels' is {}, expected 1 to 8", pyramid_levels);
  RGBDS_CHECK(lambda_rgb >= 0.0 && lambda_rgb <= 1.0,
              "key 'Gaussian.lambdaRgb' is {}, expected a weight in [0, 1]", lambda_rgb);
  RGBDS_CHECK(lambda_semantic >= 0.0 && lambda_semantic <= 1.0,
              "key 'Gaussian.lambdaSemantic' is {}, expected a weight in [0, 1]", lambda_semantic);
  RGBDS_CHECK(depth_weight >= 0.0 && std::isfinite(depth_weight),
              "key 'Gaussian.depthWeight' is {}, expected a non-negative weight", depth_weight);
  RGBDS_CHECK(semantic_weight >= 0.0 && std::isfinite(semantic_weight),
              "key 'Gaussian.semanticWeight' is {}, expected a non-negative weight",
              semantic_weight);
  RGBDS_CHECK(sh_degree >= 0 && sh_degree <= 3, "key 'Gaussian.shDegree' is {}, expected 0 to 3",
              sh_degree);
  RGBDS_CHECK(iterations_per_keyframe >= 0,
              "key 'Gaussian.iterationsPerKeyframe' is {}, expected a non-negative count",
              iterations_per_keyframe);
  RGBDS_CHECK(final_iterations >= 0,
              "key 'Gaussian.finalIterations' is {}, expected a non-negative count",
              final_iterations);
  RGBDS_CHECK(max_keyframe_lag >= 0,
              "key 'Gaussian.maxKeyframeLag' is {}, expected a non-negative keyframe count "
              "(0 = never wait)",
              max_keyframe_lag);
  RGBDS_CHECK(max_gaussians > 0, "key 'Gaussian.maxGaussians' is {}, expected a positive count",
              max_gaussians);
  RGBDS_CHECK(keyframe_image_cache_mb > 0,
              "key 'Gaussian.keyframeImageCacheMB' is {}, expected a positive size in MiB",
              keyframe_image_cache_mb);
  RGBDS_CHECK(keyframe_every >= 0,
              "key 'Gaussian.keyframeEvery' is {}, expected a non-negative frame count",
              keyframe_every);
  RGBDS_CHECK(
      keyframe_translation >= 0.0,
      "key 'Gaussian.keyframeTranslation' is {}, expected a non-negative distance in metres",
      keyframe_translation);
  RGBDS_CHECK(keyframe_rotation >= 0.0 && keyframe_rotation <= 180.0,
              "key 'Gaussian.keyframeRotation' is {}, expected 0 to 180 degrees",
              keyframe_rotation);
  RGBDS_CHECK(keyframe_every > 0 || keyframe_translation > 0.0 || keyframe_rotation > 0.0,
              "keys 'Gaussian.keyframeEvery/keyframeTranslation/keyframeRotation' are all 0, "
              "expected at least one keyframe rule");
  RGBDS_CHECK(seed_stride >= 1 && seed_stride <= 64,
              "key 'Gaussian.seedStride' is {}, expected 1 to 64 pixels", seed_stride);
  RGBDS_CHECK(
      seed_detail_stride == 0 || (seed_detail_stride >= 1 && seed_detail_stride < seed_stride),
      "key 'Gaussian.seedDetailStride' is {}, expected 0 (off) or 1 to "
      "Gaussian.seedStride - 1 = {}",
      seed_detail_stride, seed_stride - 1);
  RGBDS_CHECK(seed_detail_contrast >= 0.0 && seed_detail_contrast <= 1.0,
              "key 'Gaussian.seedDetailContrast' is {}, expected 0 to 1", seed_detail_contrast);
  RGBDS_CHECK(seed_flat_contrast >= 0.0 && seed_flat_contrast <= 1.0,
              "key 'Gaussian.seedFlatContrast' is {}, expected 0 (off) to 1", seed_flat_contrast);
  RGBDS_CHECK(seed_colour_error >= 0.0 && seed_colour_error <= 1.0,
              "key 'Gaussian.seedColourError' is {}, expected 0 (off) to 1", seed_colour_error);
  RGBDS_CHECK(coarse_uses_per_level >= 0,
              "key 'Gaussian.coarseUsesPerLevel' is {}, expected a non-negative count",
              coarse_uses_per_level);
  RGBDS_CHECK(densify_interval >= 0,
              "key 'Gaussian.densifyInterval' is {}, expected a non-negative count",
              densify_interval);
  RGBDS_CHECK(densify_gradient > 0.0,
              "key 'Gaussian.densifyGradient' is {}, expected a positive gradient",
              densify_gradient);
  RGBDS_CHECK(prune_opacity >= 0.0 && prune_opacity < 1.0,
              "key 'Gaussian.pruneOpacity' is {}, expected an opacity in [0, 1)", prune_opacity);
  RGBDS_CHECK(std::isfinite(prune_contribution) && prune_contribution >= 0.0,
              "key 'Gaussian.pruneContribution' is {}, expected 0 (off) or a positive number of "
              "pixels",
              prune_contribution);
  RGBDS_CHECK(exposure == "off" || exposure == "global" || exposure == "channel",
              "key 'Gaussian.exposure' is '{}', expected off, global or channel", exposure);
  const std::pair<const char*, double> rates[] = {
      {"positionLr", position_lr}, {"positionLrFinal", position_lr_final},
      {"radiusLr", radius_lr},     {"opacityLr", opacity_lr},
      {"colourLr", colour_lr},     {"shRestLr", sh_rest_lr},
      {"semanticLr", semantic_lr}};
  for (const auto& [key, rate] : rates) {
    RGBDS_CHECK(std::isfinite(rate) && rate > 0.0 && rate < 10.0,
                "key 'Gaussian.{}' is {}, expected a learning rate in (0, 10)", key, rate);
  }
  RGBDS_CHECK(position_lr_steps >= 1,
              "key 'Gaussian.positionLrSteps' is {}, expected a positive step count",
              position_lr_steps);
}

void TrackingSettings::Check() const {
  RGBDS_CHECK(dense_level >= 0 && dense_level <= 5,
              "key 'Tracking.denseLevel' is {}, expected 0..5 (the depth images are subsampled "
              "2^level times)",
              dense_level);
  RGBDS_CHECK(std::isfinite(dense_weight) && dense_weight > 0.0,
              "key 'Tracking.denseWeight' is {}, expected a finite weight > 0", dense_weight);
  RGBDS_CHECK(std::isfinite(depth_noise_scale) && depth_noise_scale > 0.0,
              "key 'Tracking.depthNoiseScale' is {}, expected a finite factor > 0",
              depth_noise_scale);
}

void EvalOptions::Check() const {
  RGBDS_CHECK(max_time_difference > 0.0,
              "key 'Eval.maxTimeDifference' is {}, expected a positive time in seconds",
              max_time_difference);
  const bool every_n = protocol.rfind("every-", 0) == 0 && protocol.size() > 6 &&
                       protocol.find_first_not_of("0123456789", 6) == std::string::npos &&
                       std::stoi(protocol.substr(6)) > 0;
  RGBDS_CHECK(protocol.empty() || every_n || protocol == "all" || protocol == "keyframes" ||
                  protocol == "non-keyframes",
              "key 'Eval.protocol' is '{}', expected every-N (N > 0), all, keyframes or "
              "non-keyframes",
              protocol);
  RGBDS_CHECK(alignment == "se3" || alignment == "sim3" || alignment == "none",
              "key 'Eval.alignment' is '{}', expected se3, sim3 or none", alignment);
  RGBDS_CHECK(rpe_frame_delta >= 0, "key 'Eval.rpeFrameDelta' is {}, expected 0 (off) or more",
              rpe_frame_delta);
  RGBDS_CHECK(std::isfinite(rpe_distance_delta) && rpe_distance_delta >= 0.0,
              "key 'Eval.rpeDistanceDelta' is {}, expected 0 (off) or a distance in metres",
              rpe_distance_delta);
}

void Settings::Check() const {
  try {
    if (has_camera) camera.Check();
    rgbd.Check();
    orb.Check();
    dataset.Check();
    gaussian.Check();
    tracking.Check();
    eval.Check();
  } catch (const Error& error) {
    throw Error(fmt::format("{}: {}", source.empty() ? "settings" : source.string(), error.what()));
  }
}

Settings ParseSettings(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& error) {
    ThrowError("{}:{}: not a valid YAML settings file: {}", source_name, error.mark.line + 1,
               error.msg);
  }
  if (!root || root.IsNull()) ThrowError("{}: the settings file is empty", source_name);
  if (!root.IsMap()) {
    ThrowError("{}: expected a map of 'Key.name: value' lines at the top level", source_name);
  }
  // YAML allows a list or a map as a key ("? [a, b]: 1"); a settings key is always one word.
  // A key given twice is refused: yaml-cpp would read the first and silently ignore the other
  // (a line appended to override a value would do nothing).
  std::map<std::string, int> first_line;
  for (const auto& entry : root) {
    if (!entry.first.IsScalar()) {
      ThrowError("{}:{}: a key is a list or map, expected a single 'Key.name'", source_name,
                 entry.first.Mark().line + 1);
    }
    const int line = entry.first.Mark().line + 1;
    const auto [where, inserted] = first_line.emplace(entry.first.Scalar(), line);
    if (!inserted) {
      ThrowError(
          "{}:{}: key '{}' is given a second time (first on line {}), expected each key "
          "once (edit the first instead of adding another)",
          source_name, line, entry.first.Scalar(), where->second);
    }
  }

  Settings settings;
  settings.source = source_name;
  KeyReader reader(root, source_name);
  std::string version;
  reader.Read("File.version", &version);
  if (!version.empty() && version != "1.0") {
    ThrowError("{}: key 'File.version' is '{}', expected \"1.0\" (ORB-SLAM3 settings)", source_name,
               version);
  }
  ParseCamera(reader, &settings);
  ParseRgbd(reader, &settings);
  ParseOrb(reader, &settings.orb);
  ParseDataset(reader, &settings.dataset);
  ParseGaussian(reader, &settings.gaussian);
  ParseTracking(reader, &settings.tracking);
  ParseEval(reader, &settings.eval);
  // Keys that only matter to ORB-SLAM3's viewer, IMU, stereo or atlas code: accepted silently so
  // that its files read unchanged.
  for (const char* prefix : {"Viewer.", "IMU.", "System.", "Camera2.", "Stereo.", "LoopClosing.",
                             "Camera.bFishEye", "Camera.bf", "ThDepth", "DepthMapFactor"}) {
    reader.IgnorePrefix(prefix);
  }
  for (const std::string& key : reader.UnknownKeys()) {
    settings.warnings.push_back(fmt::format("{}: unknown key '{}' ignored", source_name, key));
    spdlog::warn("{}", settings.warnings.back());
  }
  settings.Check();
  return settings;
}

Settings LoadSettings(const std::filesystem::path& path) {
  std::ifstream file(path);
  if (!file) {
    ThrowError("{}: cannot open the settings file (missing or unreadable)", path.string());
  }
  std::ostringstream text;
  text << file.rdbuf();
  return ParseSettings(text.str(), path.string());
}

}  // namespace rgbds
