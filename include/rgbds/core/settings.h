#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "rgbds/core/camera.h"

namespace rgbds {

// Settings are read from one YAML file: an ORB-SLAM3 RGB-D settings file (File.version "1.0")
// unchanged, plus this project's own sections (Dataset.*, Gaussian.*, Eval.*) as further dotted
// keys in the same file. The file is parsed once, in settings.cc, into these structs; every field
// has a default and one comment, and Check() throws rgbds::Error naming the key and the
// expectation.

// ORB-SLAM3's Camera.* / Camera1.* keys.
struct CameraOptions {
  // Camera.type; only "PinHole" is supported for RGB-D.
  std::string type = "PinHole";
  // Camera1.fx/fy/cx/cy, Camera.width/height and the optional Camera1.k1 k2 p1 p2 k3.
  PinholeCamera camera;
  // Camera.newWidth/newHeight: rescale the input images to this size (0 = keep).
  int new_width = 0;
  int new_height = 0;
  // Camera.fps: frame rate, used for timestamps of layouts without any and for --realtime.
  double fps = 30.0;
  // Camera.RGB: true when the images are stored RGB (1), false for BGR (0).
  bool rgb_order = true;

  // The camera after the optional rescale to newWidth x newHeight.
  PinholeCamera EffectiveCamera() const;
  void Check() const;
};

// ORB-SLAM3's RGBD.* / Stereo.* keys.
struct RgbdOptions {
  // RGBD.DepthMapFactor: stored depth value per metre (5000 for TUM, 1000 for millimetres).
  double depth_map_factor = 1000.0;
  // Stereo.ThDepth: close/far threshold in units of the baseline (close points < ThDepth * b).
  double th_depth = 40.0;
  // Stereo.b: virtual stereo baseline in metres (bf = b * fx).
  double baseline = 0.08;

  void Check() const;
};

// ORB-SLAM3's ORBextractor.* keys.
struct OrbOptions {
  int n_features = 1000;      // ORBextractor.nFeatures
  double scale_factor = 1.2;  // ORBextractor.scaleFactor, between pyramid levels
  int n_levels = 8;           // ORBextractor.nLevels
  int ini_th_fast = 20;       // ORBextractor.iniThFAST
  int min_th_fast = 7;        // ORBextractor.minThFAST, used where a cell finds nothing at ini

  void Check() const;
};

// This project's Dataset.* keys.
struct DatasetOptions {
  // Dataset.layout: auto, replica-nice, replica-semantic-nerf, replica-sgs, scannet, tum, 7scenes.
  std::string layout = "auto";
  // Dataset.maxTimeDifference: TUM rgb/depth/ground-truth association limit in seconds.
  double max_time_difference = 0.02;
  // Dataset.associationFile: optional TUM association file (relative to the dataset folder).
  std::string association_file;
  // Dataset.scannetLabelMap: optional scannetv2-labels.combined.tsv (ScanNet ids -> NYU40).
  std::string scannet_label_map;

  void Check() const;
};

// This project's Gaussian.* keys (GaussianMapping). Later modules extend this section.
struct GaussianOptions {
  int pyramid_levels = 3;        // Gaussian.pyramidLevels: image pyramid levels (coarse to fine)
  double lambda_rgb = 0.2;       // Gaussian.lambdaRgb: SSIM weight of the RGB loss
  double lambda_semantic = 0.2;  // Gaussian.lambdaSemantic: SSIM weight of the semantic loss
  bool use_depth = true;         // Gaussian.useDepth: depth L1 term on/off
  bool use_semantic = true;      // Gaussian.useSemantic: semantic term on/off
  double depth_weight = 1.0;     // Gaussian.depthWeight: factor of the depth term in the loss
  double semantic_weight = 1.0;  // Gaussian.semanticWeight: factor of the semantic term
  int sh_degree = 0;             // Gaussian.shDegree: colour SH degree 0..3
  // Gaussian.iterationsPerKeyframe: optimiser steps after each new keyframe while streaming.
  int iterations_per_keyframe = 50;
  // Gaussian.finalIterations: refinement steps over all keyframes after the last frame.
  int final_iterations = 1000;
  // Gaussian.maxKeyframeLag: `run` (threaded, not --realtime) waits before the next frame while
  // more keyframes than this have not been taken in by GaussianMapping, so mapping keeps pace
  // with the stream (0 = never wait: mapping catches up after the last frame).
  int max_keyframe_lag = 2;
  // Gaussian.maxGaussians: the Gaussian budget; densification stops and the least opaque are
  // pruned beyond it, so memory stays bounded on long sequences.
  int max_gaussians = 2000000;
  // Gaussian.keyframeImageCacheMB: memory of the keyframes' image pyramids kept resident (MiB);
  // beyond it the least recently used are released and reloaded from the dataset when trained on
  // again. 1024: ~85 keyframes at 640x480 with semantics (~12 MB each), more than the sequences
  // of this project's figures hold, so they never reload, while a long run stays under 1 GiB.
  int keyframe_image_cache_mb = 1024;
  // Gaussian.keyframeEvery: `map` takes every k-th frame as a keyframe (0 = only by motion).
  int keyframe_every = 5;
  // Gaussian.keyframeTranslation / keyframeRotation: `map` also takes a frame that moved this far
  // (metres / degrees) from the last keyframe (0 = off).
  double keyframe_translation = 0.0;
  double keyframe_rotation = 0.0;
  // Gaussian.seedStride: pixel stride of the seeding grid on a new keyframe (level 0 pixels).
  int seed_stride = 1;
  // Gaussian.seedDetailStride: stride of the seeding grid where the image has detail (luminance
  // range over a grid pixel's own pixels above Gaussian.seedDetailContrast); 0 = off.
  int seed_detail_stride = 0;
  double seed_detail_contrast = 0.1;
  // Gaussian.seedFlatContrast: a 2x2-grid-pixel cell varying less than this gets one seed of
  // twice the radius (0 = off).
  double seed_flat_contrast = 0.0;
  // Gaussian.seedColourError: also seed where the map explains alpha and depth but its colour is
  // off by more than this (0..1, max over channels; 0 = off).
  double seed_colour_error = 0.0;
  // Gaussian.coarseUsesPerLevel: a keyframe's first uses per pyramid level, coarsest first, before
  // it is trained at full resolution (0 = always full resolution: pyramid off).
  int coarse_uses_per_level = 3;
  // Gaussian.densifyInterval: iterations between densify-and-prune passes (0 = never).
  int densify_interval = 100;
  // Gaussian.densifyGradient: mean view-space position gradient (per pixel) above which a
  // Gaussian is cloned or split.
  double densify_gradient = 0.002;
  // Gaussian.pruneOpacity: Gaussians less opaque than this are pruned.
  double prune_opacity = 0.005;
  // Gaussian.pruneContribution: a Gaussian on screen in 3 or more training views since the last
  // densify pass that never made more than this many pixels' worth of one of them (its blend
  // weights summed) is pruned: hidden or too faint to matter (0 = off).
  double prune_contribution = 0.0;
  // Gaussian.positionLr / positionLrFinal / positionLrSteps: the position step size (metres per
  // step), decayed log-linearly from the first to the second over that many optimiser steps and
  // held there (3DGS's schedule: 1.6e-4 to 1.6e-6 over 30000 steps).
  double position_lr = 1.6e-4;
  double position_lr_final = 1.6e-6;
  int position_lr_steps = 30000;
  // Gaussian.radiusLr, opacityLr, colourLr, shRestLr, semanticLr: Adam rates of the log radius,
  // the opacity logit, the colour's SH DC term, its higher SH terms and the semantic colour.
  // 3DGS's rates, except the radius and colour ones at 4x (3DGS: 5e-3 and 2.5e-3): a SLAM map
  // gets a few hundred steps per Gaussian, not 30000, and these two gained most per step in
  // the ablation (docs/benchmarks.md: +0.9 dB on the synthetic sequence, +1.5 dB on TUM fr1/rpy at equal
  // iterations; tools/ablation.sh).
  double radius_lr = 2e-2;
  double opacity_lr = 5e-2;
  double colour_lr = 1e-2;
  double sh_rest_lr = 1.25e-4;
  double semantic_lr = 2.5e-3;
  // Gaussian.exposure: per-keyframe exposure compensation of the rendered colour: off, global
  // (one gain and bias per keyframe) or channel (one per colour channel).
  std::string exposure = "off";

  void Check() const;
};

// This project's Tracking.* keys: the dense depth term of the frame pose (issue 24).
struct TrackingSettings {
  // Tracking.denseDepth: refine each frame's pose with its depth image against the last
  // keyframe's (point-to-plane), in the same optimisation as the feature reprojections.
  bool dense_depth = false;
  // Tracking.denseLevel: the depth images are subsampled 2^level times (2: 160x120 at 640x480).
  int dense_level = 2;
  // Tracking.denseWeight: scales the dense residuals' information against the reprojections'.
  double dense_weight = 1.0;
  // Tracking.depthWeights: a keypoint's depth is weighted by the depth camera's noise model in
  // pose optimisation and bundle adjustment (false: like one more pixel coordinate, as ORB-SLAM).
  bool depth_weights = true;
  // Tracking.depthNoiseScale: multiplies the depth noise model's sigma (Kinect v1 by default:
  // 1.2 mm + 1.9 mm (z - 0.4)^2), for sensors or registrations noisier or cleaner than that.
  double depth_noise_scale = 1.0;
  // Tracking.adaptiveDepthNoise: per frame, the pose optimisation widens the depth sigmas where
  // the frame's depths disagree with the map more than the noise model says (colour and depth
  // taken apart in fast motion), instead of rejecting the matches (PoseOptimizationOptions).
  bool adaptive_depth_noise = true;

  void Check() const;
};

// This project's Eval.* keys.
struct EvalOptions {
  // Eval.maxTimeDifference: trajectory association limit in seconds (TUM's evaluate_ate default).
  double max_time_difference = 0.02;
  // Eval.protocol: which frames image metrics use: every-N, all, keyframes, non-keyframes.
  // Empty (the default): report every-5 and non-keyframes side by side.
  std::string protocol;
  // Eval.alignment: trajectory alignment before ATE: se3 (TUM/evo -a), sim3 (evo -as) or none.
  std::string alignment = "se3";
  // Eval.rpeFrameDelta: RPE spacing in associated frames (evo's default 1); 0 = off.
  int rpe_frame_delta = 1;
  // Eval.rpeDistanceDelta: RPE spacing in metres of ground-truth path; 0 = off.
  double rpe_distance_delta = 0.1;
  // Eval.rpeAllPairs: RPE from every pose instead of consecutive, non-overlapping pairs.
  bool rpe_all_pairs = false;
  // Eval.lpipsModel: ONNX LPIPS model (relative paths are relative to the settings file).
  std::string lpips_model;

  void Check() const;
};

struct Settings {
  std::filesystem::path source;  // the file these settings were read from ("" for defaults)
  bool has_camera = false;       // whether the file gave camera intrinsics
  bool orb_slam3_style = true;   // Camera1.* / RGBD.* keys (false: ORB-SLAM2-era Camera.* keys)
  CameraOptions camera;
  RgbdOptions rgbd;
  OrbOptions orb;
  DatasetOptions dataset;
  GaussianOptions gaussian;
  TrackingSettings tracking;
  EvalOptions eval;
  // Non-fatal findings (unknown keys); also logged as warnings when the file is read.
  std::vector<std::string> warnings;

  // Throws rgbds::Error naming the source file and the offending key.
  void Check() const;
};

// Reads and checks a settings file. Throws rgbds::Error naming the file, the key, the value and
// what was expected for: unreadable files, YAML syntax errors, a missing required key
// (Camera1.fx/fy/cx/cy, Camera.width/height, RGBD.DepthMapFactor when any Camera1 key is given),
// a wrong type (e.g. a float where ORB-SLAM3 expects an int) and out-of-range values.
Settings LoadSettings(const std::filesystem::path& path);

// The same from text; `source_name` is used in messages.
Settings ParseSettings(const std::string& yaml_text, const std::string& source_name);

}  // namespace rgbds
