#include "rgbds/eval/run_evaluation.h"

#include <cmath>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "rgbds/eval/image_metrics.h"
#include "rgbds/eval/lpips.h"
#include "rgbds/eval/semantic_metrics.h"
#include "rgbds/eval/timing_summary.h"
#include "rgbds/io/association.h"
#include "rgbds/io/undistortion.h"

namespace rgbds {
namespace {

constexpr const char* kVersion = "0.1.0";

// JSON has no infinity or NaN: such values (identical images' PSNR, an empty mean) become null.
nlohmann::json Number(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

nlohmann::json Number(const std::optional<double>& value) {
  return value ? Number(*value) : nlohmann::json(nullptr);
}

nlohmann::json StatisticsJson(const ErrorStatistics& stats, double unit) {
  return {{"count", stats.count},
          {"rmse", Number(stats.rmse * unit)},
          {"mean", Number(stats.mean * unit)},
          {"median", Number(stats.median * unit)},
          {"std", Number(stats.std * unit)},
          {"min", Number(stats.min * unit)},
          {"max", Number(stats.max * unit)}};
}

nlohmann::json RelativePoseJson(const RelativePoseError& rpe) {
  if (rpe.pairs.empty()) return nullptr;
  return {{"delta", rpe.options.delta},
          {"delta_unit", rpe.options.delta_unit == RelativePoseDeltaUnit::kFrames ? "frames" : "m"},
          {"all_pairs", rpe.options.all_pairs},
          {"pairs", rpe.pairs.size()},
          {"translation_cm", StatisticsJson(rpe.translation, kCentimetresPerMetre)},
          {"rotation_deg", StatisticsJson(rpe.rotation_deg, 1.0)}};
}

nlohmann::json TrajectoryJson(const TrajectoryEvaluation& evaluation) {
  const AbsoluteTrajectoryError& ate = evaluation.ate;
  return {
      {"estimated_poses", evaluation.estimated_poses},
      {"reference_poses", evaluation.reference_poses},
      {"associated_poses", evaluation.associated_poses},
      {"max_time_difference_s", evaluation.options.max_time_difference},
      {"alignment", AlignmentName(ate.alignment.kind)},
      {"alignment_scale", ate.alignment.scale},
      {"ate_cm", StatisticsJson(ate.translation, kCentimetresPerMetre)},
      {"rpe_frames", RelativePoseJson(evaluation.rpe_frame)},
      {"rpe_distance", RelativePoseJson(evaluation.rpe_distance)},
      {"note",
       "ate_cm.rmse is the root mean square of the translational errors after alignment "
       "(TUM evaluate_ate.py, evo_ape -a); SplaTAM and SGS-SLAM print ate_cm.mean as 'ATE RMSE'"}};
}

nlohmann::json TimingJson(const RunFolder& run) {
  if (!run.timing()) return nullptr;
  const TimingSummary summary = SummariseTiming(*run.timing());
  return {{"tracked_frames", summary.tracked_frames},
          {"tracking_ms_median", Number(summary.tracking_ms_median)},
          {"tracking_ms_p95", Number(summary.tracking_ms_p95)},
          {"tracking_ms_mean", Number(summary.tracking_ms_mean)},
          {"tracking_fps", Number(summary.tracking_fps)},
          {"mapping_iterations_per_second", Number(summary.mapping_iterations_per_second)},
          {"mapping_fps", Number(summary.mapping_fps)},
          {"keyframes_mapped_per_second", Number(summary.keyframes_mapped_per_second)},
          {"wall_seconds", Number(summary.wall_seconds)},
          {"peak_memory_mb", Number(summary.peak_memory_mb)}};
}

// Sequence indices of the run's keyframes, matched by timestamp.
std::vector<std::size_t> KeyframeIndices(const RunFolder& run, const Dataset& dataset,
                                         double tolerance, std::vector<std::string>* warnings) {
  std::vector<std::size_t> indices;
  if (!run.keyframes()) return indices;
  std::vector<double> frame_times(dataset.size());
  for (std::size_t i = 0; i < dataset.size(); ++i) frame_times[i] = dataset.timestamp(i);
  std::size_t unmatched = 0;
  for (const StampedPose& keyframe : *run.keyframes()) {
    const std::optional<std::size_t> index =
        NearestTimestamp(frame_times, keyframe.timestamp, tolerance);
    if (index) {
      indices.push_back(*index);
    } else {
      ++unmatched;
    }
  }
  if (unmatched > 0) {
    warnings->push_back(
        fmt::format("{} of {} keyframes in keyframes.txt match no sequence frame within {} s",
                    unmatched, run.keyframes()->size(), tolerance));
  }
  return indices;
}

// What the renders of one frame gave; a missing render leaves its fields empty.
struct FrameScores {
  bool has_rgb = false;
  PsnrResult psnr;
  PsnrResult psnr_valid_depth;
  double ssim = 0.0;
  double ssim_zero_padded = 0.0;
  std::optional<double> lpips;
  std::optional<DepthL1Result> depth;
  cv::Mat predicted_ids;  // decoded semantic render (CV_16UC1), empty when none
  cv::Mat ground_truth_ids;
};

// Running means of per-frame figures (the published numbers are means over frames).
class Mean {
 public:
  void Add(double value) {
    if (std::isinf(value)) ++infinite_;
    if (!std::isfinite(value)) return;
    sum_ += value;
    ++count_;
  }
  std::size_t count() const { return count_; }
  nlohmann::json Json() const {
    if (infinite_ > 0 || count_ == 0) return nullptr;
    return sum_ / count_;
  }
  std::size_t infinite() const { return infinite_; }

 private:
  double sum_ = 0.0;
  std::size_t count_ = 0;
  std::size_t infinite_ = 0;
};

struct ProtocolAccumulator {
  EvaluationProtocol protocol;
  std::vector<std::size_t> frames;
  std::vector<std::size_t> missing_renders;
  Mean psnr, psnr_valid_depth, mean_channel_psnr, ssim, ssim_zero_padded, lpips;
  Mean depth_l1, depth_l1_unmasked;
  std::size_t depth_frames = 0;
  std::optional<ConfusionMatrix> confusion;
  std::size_t semantic_frames = 0;
};

std::vector<int> DecodeCandidates(const Dataset& dataset, const cv::Mat& ground_truth_ids) {
  // The palette's own classes when it is small enough to be a class list; otherwise (a default
  // palette over a large id range) the classes of this frame's ground truth and void.
  std::vector<int> candidates;
  if (dataset.palette().size() <= 512) {
    for (int id = 0; id < dataset.palette().size(); ++id) candidates.push_back(id);
  } else {
    candidates = ClassIdsPresent(ground_truth_ids);
    if (candidates.empty() || candidates.front() != 0) candidates.insert(candidates.begin(), 0);
  }
  return candidates;
}

double HalfSmallestColourDistance(const SemanticPalette& palette, const std::vector<int>& ids) {
  double smallest = 255.0 * std::sqrt(3.0);
  for (std::size_t a = 0; a < ids.size(); ++a) {
    for (std::size_t b = a + 1; b < ids.size(); ++b) {
      const auto ca = palette.Color(ids[a]);
      const auto cb = palette.Color(ids[b]);
      double squared = 0.0;
      for (int c = 0; c < 3; ++c) squared += (ca[c] - cb[c]) * double(ca[c] - cb[c]);
      smallest = std::min(smallest, std::sqrt(squared));
    }
  }
  return 0.5 * smallest;
}

// `undistorter` (null for an undistorted camera): the renders are pinhole images of the
// undistorted camera, so the ground truth is undistorted alike and the pixels without a source
// are left out (colour metrics through the mask, depth as missing, labels as void).
FrameScores ScoreFrame(const RunFolder& run, const Dataset& dataset, std::size_t index,
                       const RunEvaluationOptions& options, LpipsModel* lpips,
                       const Undistorter* undistorter, std::size_t* unknown_colour_pixels) {
  FrameScores scores;
  const cv::Mat rendered_rgb = run.LoadRgbRender(index);
  const cv::Mat rendered_depth = run.LoadDepthRender(index, options.png_depth_factor);
  const cv::Mat rendered_semantic = run.LoadSemanticRender(index);
  if (rendered_rgb.empty() && rendered_depth.empty() && rendered_semantic.empty()) return scores;
  FrameData frame = dataset.Load(index);
  cv::Mat mask;
  if (undistorter != nullptr) {
    frame.rgb = undistorter->Colour(frame.rgb);
    frame.depth = undistorter->Nearest(frame.depth);                // 0 outside: no measurement
    frame.semantic_ids = undistorter->Nearest(frame.semantic_ids);  // 0 outside: void
    mask = undistorter->mask();
  }
  const cv::Mat valid_depth = ValidDepthMask(frame.depth);
  if (!rendered_rgb.empty()) {
    scores.has_rgb = true;
    scores.psnr = ComputePsnr(rendered_rgb, frame.rgb, mask);
    scores.psnr_valid_depth = ComputePsnr(rendered_rgb, frame.rgb, valid_depth);
    SsimOptions ssim_options;
    scores.ssim = ComputeSsim(rendered_rgb, frame.rgb, ssim_options, mask);
    ssim_options.border = SsimBorder::kZeroPadded;
    scores.ssim_zero_padded = ComputeSsim(rendered_rgb, frame.rgb, ssim_options, mask);
    if (lpips != nullptr) {
      // LPIPS has no mask: outside it the render is given the reference's pixels.
      cv::Mat compared = rendered_rgb;
      if (!mask.empty() && rendered_rgb.type() == frame.rgb.type()) {
        compared = rendered_rgb.clone();
        frame.rgb.copyTo(compared, mask == 0);
      }
      scores.lpips = lpips->Distance(compared, frame.rgb);
    }
  }
  if (!rendered_depth.empty()) scores.depth = ComputeDepthL1(rendered_depth, frame.depth);
  if (!rendered_semantic.empty() && !frame.semantic_ids.empty()) {
    const std::vector<int> candidates = DecodeCandidates(dataset, frame.semantic_ids);
    const SemanticDecoding decoding =
        DecodeSemanticColours(rendered_semantic, dataset.palette(), candidates,
                              HalfSmallestColourDistance(dataset.palette(), candidates));
    *unknown_colour_pixels += decoding.unknown_pixels;
    scores.predicted_ids = decoding.class_ids;
    scores.ground_truth_ids = frame.semantic_ids;
  }
  return scores;
}

nlohmann::json SemanticJson(const ProtocolAccumulator& accumulator) {
  if (!accumulator.confusion) return nullptr;
  const SemanticScores scores = ComputeSemanticScores(*accumulator.confusion);
  nlohmann::json per_class = nlohmann::json::array();
  for (const ClassIou& entry : scores.per_class) {
    per_class.push_back({{"class_id", entry.class_id},
                         {"iou", Number(entry.iou)},
                         {"ground_truth_pixels", entry.ground_truth_pixels},
                         {"in_mean", entry.in_mean}});
  }
  return {{"frames", accumulator.semantic_frames},
          {"miou", Number(scores.mean_iou)},
          {"pixel_accuracy", Number(scores.pixel_accuracy)},
          {"classes_in_mean", scores.classes_in_mean},
          {"labelled_pixels", scores.labelled_pixels},
          {"per_class", per_class}};
}

nlohmann::json ProtocolJson(const ProtocolAccumulator& accumulator, const std::string& lpips_note) {
  nlohmann::json json = {
      {"protocol", accumulator.protocol.Name()},
      {"frames", accumulator.frames},
      {"rendered_frames", accumulator.psnr.count() + accumulator.psnr.infinite()},
      {"missing_renders", accumulator.missing_renders},
      {"psnr_db", accumulator.psnr.Json()},
      {"psnr_valid_depth_db", accumulator.psnr_valid_depth.Json()},
      {"mean_channel_psnr_db", accumulator.mean_channel_psnr.Json()},
      {"ssim", accumulator.ssim.Json()},
      {"ssim_3dgs", accumulator.ssim_zero_padded.Json()},
      {"lpips", accumulator.lpips.Json()},
      {"depth_frames", accumulator.depth_frames},
      {"depth_l1_cm", accumulator.depth_l1.Json()},
      {"depth_l1_unmasked_cm", accumulator.depth_l1_unmasked.Json()},
      {"semantic", SemanticJson(accumulator)}};
  if (!lpips_note.empty()) json["lpips_note"] = lpips_note;
  if (accumulator.psnr.infinite() > 0) {
    json["psnr_note"] = fmt::format(
        "{} rendered frame(s) equal their reference exactly (infinite PSNR): no finite mean",
        accumulator.psnr.infinite());
  }
  return json;
}

}  // namespace

void RunEvaluationOptions::Check() const {
  trajectory.Check();
  RGBDS_CHECK(png_depth_factor > 0.0,
              "PNG depth factor of the renders is {}, expected a positive value per metre",
              png_depth_factor);
  RGBDS_CHECK(keyframe_time_tolerance > 0.0,
              "keyframe time tolerance is {}, expected a positive time in seconds",
              keyframe_time_tolerance);
}

RunEvaluation EvaluateRun(const RunFolder& run, const Dataset& dataset,
                          const RunEvaluationOptions& options) {
  options.Check();
  RunEvaluation result;
  nlohmann::json& metrics = result.metrics;
  // Loaded first: a bad model path should fail before minutes of evaluation, not after.
  std::optional<LpipsModel> lpips;
  std::string lpips_note;
  if (!options.lpips_model.empty()) {
    lpips = LpipsModel::Load(options.lpips_model);
  } else {
    lpips_note = "no LPIPS model given (--lpips-model or Eval.lpipsModel): LPIPS not computed";
  }
  metrics["version"] = kVersion;
  metrics["run"] = run.root().string();
  metrics["dataset"] = {{"root", dataset.root().string()},
                        {"layout", LayoutName(dataset.layout())},
                        {"frames", dataset.size()}};

  const Trajectory reference = dataset.ReferenceTrajectory();
  RGBDS_CHECK(!reference.empty(), "{}: the dataset has no ground-truth poses to evaluate against",
              dataset.root().string());
  TrajectoryEvaluationOptions trajectory_options = options.trajectory;
  trajectory_options.estimate_name = (run.root() / "trajectory.txt").string();
  trajectory_options.reference_name = dataset.root().string() + " ground truth";
  metrics["trajectory"] =
      TrajectoryJson(EvaluateTrajectory(run.trajectory(), reference, trajectory_options));
  metrics["timing"] = TimingJson(run);
  const std::string exposure =
      run.timing() && run.timing()->exposure ? *run.timing()->exposure : std::string("off");
  metrics["exposure"] = {{"mode", exposure}};
  if (exposure != "off") {
    metrics["exposure"]["note"] =
        "each render is shown with the exposure (gain, bias) of the keyframe nearest in time; "
        "a keyframe's own render uses its own, and no exposure is fitted to an evaluation image";
  }

  // A distorted camera: renders and ground truth are compared in its undistorted pinhole twin.
  std::optional<Undistorter> undistorter;
  const PinholeCamera& camera = dataset.camera();
  if (!camera.distortion().IsZero()) {
    undistorter.emplace(camera);
    const Distortion& d = camera.distortion();
    const std::size_t pixels = static_cast<std::size_t>(camera.width()) * camera.height();
    metrics["undistortion"] = {
        {"applied", true},
        {"k1", d.k1},
        {"k2", d.k2},
        {"p1", d.p1},
        {"p2", d.p2},
        {"k3", d.k3},
        {"masked_pixels", pixels - undistorter->valid_pixels()},
        {"pixels", pixels},
        {"note",
         "renders are pinhole images of the undistorted camera; the ground truth is undistorted "
         "alike (colour bilinearly, depth and labels by nearest neighbour) and the pixels without "
         "a source are left out of every image metric"}};
  } else {
    metrics["undistortion"] = {{"applied", false}};
  }

  nlohmann::json images = nlohmann::json::object();
  if (!run.has_renders()) {
    metrics["images"] = nullptr;
    metrics["images_note"] =
        fmt::format("{} has no renders/ folder: image metrics skipped", run.root().string());
  } else {
    const std::vector<std::size_t> keyframes =
        KeyframeIndices(run, dataset, options.keyframe_time_tolerance, &result.warnings);
    std::vector<ProtocolAccumulator> accumulators;
    std::map<std::size_t, std::vector<std::size_t>> protocols_of_frame;
    for (const EvaluationProtocol& protocol : options.protocols) {
      if (protocol.NeedsKeyframes() && !run.keyframes()) {
        images[protocol.Name()] = {{"protocol", protocol.Name()},
                                   {"note", "the run has no keyframes.txt"}};
        continue;
      }
      ProtocolAccumulator accumulator;
      accumulator.protocol = protocol;
      accumulator.frames = protocol.SelectFrames(dataset.size(), keyframes);
      for (std::size_t frame : accumulator.frames) {
        protocols_of_frame[frame].push_back(accumulators.size());
      }
      accumulators.push_back(std::move(accumulator));
    }
    const int num_classes = std::max(2, std::min(4096, dataset.palette().size()));
    std::size_t unknown_colour_pixels = 0;
    // Each frame is loaded and scored once, whatever number of protocols include it.
    for (const auto& [frame, protocol_indices] : protocols_of_frame) {
      const FrameScores scores =
          ScoreFrame(run, dataset, frame, options, lpips ? &*lpips : nullptr,
                     undistorter ? &*undistorter : nullptr, &unknown_colour_pixels);
      for (std::size_t p : protocol_indices) {
        ProtocolAccumulator& accumulator = accumulators[p];
        if (!scores.has_rgb) {
          accumulator.missing_renders.push_back(frame);
        } else {
          accumulator.psnr.Add(scores.psnr.psnr_db);
          accumulator.psnr_valid_depth.Add(scores.psnr_valid_depth.psnr_db);
          accumulator.mean_channel_psnr.Add(scores.psnr.mean_channel_psnr_db);
          accumulator.ssim.Add(scores.ssim);
          accumulator.ssim_zero_padded.Add(scores.ssim_zero_padded);
          if (scores.lpips) accumulator.lpips.Add(*scores.lpips);
        }
        if (scores.depth) {
          ++accumulator.depth_frames;
          accumulator.depth_l1.Add(scores.depth->masked_l1_cm);
          accumulator.depth_l1_unmasked.Add(scores.depth->unmasked_l1_cm);
        }
        if (!scores.predicted_ids.empty()) {
          if (!accumulator.confusion) accumulator.confusion.emplace(num_classes);
          accumulator.confusion->Accumulate(scores.ground_truth_ids, scores.predicted_ids);
          ++accumulator.semantic_frames;
        }
      }
    }
    for (const ProtocolAccumulator& accumulator : accumulators) {
      if (!accumulator.missing_renders.empty()) {
        result.warnings.push_back(
            fmt::format("{}: {} of {} frames have no rgb render", accumulator.protocol.Name(),
                        accumulator.missing_renders.size(), accumulator.frames.size()));
      }
      images[accumulator.protocol.Name()] = ProtocolJson(accumulator, lpips_note);
    }
    if (unknown_colour_pixels > 0) {
      result.warnings.push_back(fmt::format(
          "{} semantic render pixels are farther than half the smallest palette distance from "
          "every class colour (decoded to the nearest class anyway)",
          unknown_colour_pixels));
    }
    metrics["images"] = images;
    metrics["unknown_semantic_colour_pixels"] = unknown_colour_pixels;
  }
  metrics["warnings"] = result.warnings;
  return result;
}

void WriteMetricsJson(const std::filesystem::path& path, const nlohmann::json& metrics) {
  WriteFileAtomically(path, [&](std::ostream& file) { file << metrics.dump(2) << "\n"; });
}

}  // namespace rgbds
