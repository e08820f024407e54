// Place-recognition (loop-detection) recall and precision of a bag-of-words vocabulary on a
// sequence with ground truth, to choose the default vocabulary from measurements.
//
// Every N-th frame is a "keyframe": ORB features with the settings' ORBextractor options (as the
// tracker extracts them) and its bag of words (slam::ComputeBagOfWords). Each query keyframe is
// scored against every earlier keyframe at least --min-gap seconds older (ORB-SLAM excludes the
// recent, covisible keyframes); the top-scoring one is the detection. Its score is normalised, as
// DBoW2 / DLoopDetector do, by the query's score against its immediate predecessor keyframe (the
// most similar a true revisit can be expected to look). Two keyframes show the same place when
// their ground-truth camera centres are within --place-distance and their optical axes within
// --place-angle. Per threshold on the normalised score:
//   precision = correct detections / detections
//   recall    = correct detections / queries with a true revisit among their candidates
// and, exactly (not on the threshold grid), the recall at 100 % precision for the normalised and
// the raw score: the correct detections scoring above every wrong one.
//
//   build/bench/rgbds_place_recognition --dataset DIR [--config FILE] [--vocabulary FILE]
//       [--every 5] [--max-frames N] [--min-gap 3] [--place-distance 0.3] [--place-angle 30]
//       [--threshold-step 0.1] [--json OUT]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/io/dataset.h"
#include "rgbds/slam/frame.h"

namespace rgbds {
namespace {

using Clock = std::chrono::steady_clock;

// DLoopDetector's guard: a query scoring less than this against its predecessor (a frame with
// almost no usable words) has no meaningful normalised score and detects nothing.
constexpr double kMinPredecessorScore = 0.005;
constexpr double kMaxThreshold = 3.0;

struct Arguments {
  std::string dataset_dir;
  std::string config;
  std::string vocabulary;  // empty: the embedded DefaultVocabulary()
  int every = 5;
  std::size_t max_frames = 0;  // 0 = all
  double min_gap_seconds = 3.0;
  double place_distance_m = 0.3;
  double place_angle_deg = 30.0;
  double threshold_step = 0.1;
  std::string json;
};

struct KeyFrameSample {
  std::size_t frame_index = 0;
  double timestamp = 0.0;
  Pose T_world_cam;
  features::BowVector words;
};

struct QueryResult {
  std::size_t keyframe = 0;   // index into the keyframe list
  std::size_t candidate = 0;  // the top-scoring candidate (index into the keyframe list)
  double raw_score = 0.0;
  double predecessor_score = 0.0;
  std::optional<double> normalised_score;  // none below kMinPredecessorScore
  bool has_revisit = false;                // some candidate shows the same place
  bool correct = false;                    // the top candidate shows the same place
};

struct SweepRow {
  double threshold = 0.0;
  int detections = 0;
  int correct = 0;
  std::optional<double> precision;  // none without a detection
  std::optional<double> recall;     // none without a query that has a revisit
};

// The recall reachable with no wrong detection, and the lowest threshold giving it.
struct FullPrecisionRecall {
  std::optional<double> recall;
  std::optional<double> threshold;  // none when no correct detection beats every wrong one
};

struct Timing {
  double extraction_ms = 0.0;  // mean per keyframe
  double transform_ms = 0.0;   // mean per keyframe
  double score_us = 0.0;       // mean per Vocabulary::Score call
  std::size_t score_calls = 0;
};

bool SamePlace(const KeyFrameSample& a, const KeyFrameSample& b, const Arguments& arguments) {
  const double distance = (a.T_world_cam.translation() - b.T_world_cam.translation()).norm();
  const Eigen::Vector3d axis_a = a.T_world_cam.rotation().col(2);
  const Eigen::Vector3d axis_b = b.T_world_cam.rotation().col(2);
  const double angle_deg =
      std::acos(std::clamp(axis_a.dot(axis_b), -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
  return distance <= arguments.place_distance_m && angle_deg <= arguments.place_angle_deg;
}

double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Keyframes (every N-th frame with ground truth) with their bags of words. `skipped` counts the
// every-N frames without ground truth.
std::vector<KeyFrameSample> ExtractKeyFrames(const Dataset& dataset, const Settings& settings,
                                             const features::Vocabulary& vocabulary,
                                             const Arguments& arguments, Timing* timing,
                                             std::size_t* skipped) {
  features::OrbExtractor extractor(features::OrbExtractorOptions::FromSettings(settings.orb));
  const std::shared_ptr<const slam::FrameCalibration> calibration = slam::FrameCalibration::Make(
      dataset.camera(), settings.rgbd.baseline, settings.rgbd.th_depth, extractor);
  const std::size_t frames =
      arguments.max_frames > 0 ? std::min(arguments.max_frames, dataset.size()) : dataset.size();
  std::vector<KeyFrameSample> keyframes;
  *skipped = 0;
  for (std::size_t index = 0; index < frames; index += static_cast<std::size_t>(arguments.every)) {
    if (!dataset.ground_truth(index)) {
      ++*skipped;
      continue;
    }
    const FrameData frame = dataset.Load(index);
    const Clock::time_point extraction_start = Clock::now();
    const std::shared_ptr<const slam::FrameFeatures> frame_features =
        slam::ExtractFrameFeatures(*calibration, &extractor, frame.rgb, frame.depth);
    timing->extraction_ms += MillisecondsSince(extraction_start);
    const Clock::time_point transform_start = Clock::now();
    features::BagOfWords bow = slam::ComputeBagOfWords(vocabulary, *frame_features);
    timing->transform_ms += MillisecondsSince(transform_start);
    keyframes.push_back({index, frame.timestamp, *frame.T_world_cam, std::move(bow.words)});
  }
  const double n = static_cast<double>(std::max<std::size_t>(1, keyframes.size()));
  timing->extraction_ms /= n;
  timing->transform_ms /= n;
  return keyframes;
}

std::vector<QueryResult> RunQueries(const std::vector<KeyFrameSample>& keyframes,
                                    const Arguments& arguments, Timing* timing) {
  std::vector<QueryResult> results;
  double score_ms = 0.0;
  for (std::size_t q = 1; q < keyframes.size(); ++q) {
    const KeyFrameSample& query = keyframes[q];
    // Candidates are the keyframes [0, end): keyframes are in time order.
    std::size_t end = 0;
    while (end < q && query.timestamp - keyframes[end].timestamp >= arguments.min_gap_seconds) {
      ++end;
    }
    if (end == 0) continue;
    QueryResult result;
    result.keyframe = q;
    const Clock::time_point start = Clock::now();
    result.predecessor_score = features::Vocabulary::Score(query.words, keyframes[q - 1].words);
    result.raw_score = -1.0;
    for (std::size_t c = 0; c < end; ++c) {
      const double score = features::Vocabulary::Score(query.words, keyframes[c].words);
      if (score > result.raw_score) {
        result.raw_score = score;
        result.candidate = c;
      }
    }
    score_ms += MillisecondsSince(start);
    timing->score_calls += end + 1;
    for (std::size_t c = 0; c < end && !result.has_revisit; ++c) {
      result.has_revisit = SamePlace(query, keyframes[c], arguments);
    }
    result.correct = SamePlace(query, keyframes[result.candidate], arguments);
    if (result.predecessor_score >= kMinPredecessorScore) {
      result.normalised_score = result.raw_score / result.predecessor_score;
    }
    results.push_back(result);
  }
  timing->score_us =
      timing->score_calls > 0 ? 1000.0 * score_ms / static_cast<double>(timing->score_calls) : 0.0;
  return results;
}

int CountRevisits(const std::vector<QueryResult>& results) {
  return static_cast<int>(std::count_if(results.begin(), results.end(),
                                        [](const QueryResult& r) { return r.has_revisit; }));
}

std::vector<SweepRow> Sweep(const std::vector<QueryResult>& results, double step) {
  const int revisits = CountRevisits(results);
  std::vector<SweepRow> rows;
  const int steps = static_cast<int>(std::floor(kMaxThreshold / step + 1e-9));
  for (int i = 1; i <= steps; ++i) {
    SweepRow row;
    row.threshold = i * step;
    for (const QueryResult& result : results) {
      if (!result.normalised_score || *result.normalised_score < row.threshold) continue;
      ++row.detections;
      row.correct += result.correct ? 1 : 0;
    }
    if (row.detections > 0) row.precision = static_cast<double>(row.correct) / row.detections;
    if (revisits > 0) row.recall = static_cast<double>(row.correct) / revisits;
    rows.push_back(row);
  }
  return rows;
}

// `score` gives a query's score (none: never detected). Correct detections scoring strictly
// above the best wrong one are all that a threshold can keep without a wrong detection.
template <typename ScoreOf>
FullPrecisionRecall RecallAtFullPrecision(const std::vector<QueryResult>& results, ScoreOf score) {
  FullPrecisionRecall full;
  const int revisits = CountRevisits(results);
  if (revisits == 0) return full;
  double best_wrong = 0.0;  // a score of 0 shares no word: never a detection
  for (const QueryResult& result : results) {
    const std::optional<double> s = score(result);
    if (s && !result.correct) best_wrong = std::max(best_wrong, *s);
  }
  int kept = 0;
  for (const QueryResult& result : results) {
    const std::optional<double> s = score(result);
    if (!s || !result.correct || *s <= best_wrong) continue;
    ++kept;
    full.threshold = full.threshold ? std::min(*full.threshold, *s) : *s;
  }
  full.recall = static_cast<double>(kept) / revisits;
  return full;
}

std::string Percent(const std::optional<double>& value) {
  return value ? fmt::format("{:.1f}", 100.0 * *value) : std::string("-");
}

std::string Number(const std::optional<double>& value) {
  return value ? fmt::format("{:.3f}", *value) : std::string("-");
}

nlohmann::json ToJson(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

nlohmann::json ToJson(const FullPrecisionRecall& full) {
  return {{"recall", ToJson(full.recall)}, {"threshold", ToJson(full.threshold)}};
}

int Run(const Arguments& arguments) {
  RGBDS_CHECK(arguments.every >= 1, "--every is {}, expected >= 1", arguments.every);
  RGBDS_CHECK(arguments.min_gap_seconds >= 0.0, "--min-gap is {}, expected >= 0 seconds",
              arguments.min_gap_seconds);
  RGBDS_CHECK(arguments.place_distance_m > 0.0, "--place-distance is {}, expected > 0 metres",
              arguments.place_distance_m);
  RGBDS_CHECK(arguments.place_angle_deg > 0.0 && arguments.place_angle_deg <= 180.0,
              "--place-angle is {}, expected in (0, 180] degrees", arguments.place_angle_deg);
  RGBDS_CHECK(arguments.threshold_step > 0.0 && arguments.threshold_step <= kMaxThreshold,
              "--threshold-step is {}, expected in (0, {}]", arguments.threshold_step,
              kMaxThreshold);

  Settings settings;
  DatasetOpenOptions open_options;
  if (!arguments.config.empty()) {
    settings = LoadSettings(arguments.config);
    open_options.settings = &settings;
  }
  const std::unique_ptr<Dataset> dataset = OpenDataset(arguments.dataset_dir, open_options);
  std::optional<features::Vocabulary> loaded;
  if (!arguments.vocabulary.empty()) loaded = features::Vocabulary::Load(arguments.vocabulary);
  const features::Vocabulary& vocabulary = loaded ? *loaded : features::DefaultVocabulary();
  const std::string vocabulary_name =
      arguments.vocabulary.empty() ? std::string("embedded default") : arguments.vocabulary;

  Timing timing;
  std::size_t without_ground_truth = 0;
  const std::vector<KeyFrameSample> keyframes =
      ExtractKeyFrames(*dataset, settings, vocabulary, arguments, &timing, &without_ground_truth);
  RGBDS_CHECK(keyframes.size() >= 2,
              "{}: {} keyframes with ground truth (every {} frames), expected at least 2",
              arguments.dataset_dir, keyframes.size(), arguments.every);
  const std::vector<QueryResult> results = RunQueries(keyframes, arguments, &timing);
  const int revisits = CountRevisits(results);
  const std::vector<SweepRow> rows = Sweep(results, arguments.threshold_step);
  const FullPrecisionRecall normalised_full =
      RecallAtFullPrecision(results, [](const QueryResult& r) { return r.normalised_score; });
  const FullPrecisionRecall raw_full = RecallAtFullPrecision(
      results, [](const QueryResult& r) { return std::optional<double>(r.raw_score); });
  const int top1_correct = static_cast<int>(std::count_if(
      results.begin(), results.end(), [](const QueryResult& r) { return r.correct; }));

  fmt::print("vocabulary: {} ({})\n", vocabulary_name, vocabulary.Describe());
  fmt::print("sequence:   {}, {} keyframes (every {} frames", arguments.dataset_dir,
             keyframes.size(), arguments.every);
  if (without_ground_truth > 0)
    fmt::print(", {} without ground truth skipped", without_ground_truth);
  fmt::print(")\n");
  fmt::print(
      "protocol:   candidates >= {:.1f} s older; same place: <= {:.2f} m and <= {:.0f} deg\n",
      arguments.min_gap_seconds, arguments.place_distance_m, arguments.place_angle_deg);
  fmt::print("queries:    {}, {} with a true revisit; top candidate correct for {}\n",
             results.size(), revisits, top1_correct);
  fmt::print("timing:     ORB {:.2f} ms, Transform {:.3f} ms per keyframe; Score {:.2f} us\n",
             timing.extraction_ms, timing.transform_ms, timing.score_us);
  fmt::print("recall at 100% precision: normalised {} % (threshold {}), raw {} % (threshold {})\n",
             Percent(normalised_full.recall), Number(normalised_full.threshold),
             Percent(raw_full.recall), Number(raw_full.threshold));
  fmt::print("{:>9} {:>10} {:>8} {:>11} {:>8}\n", "threshold", "detections", "correct",
             "precision%", "recall%");
  // Rows past the first without a detection would all read the same (the JSON has them).
  for (const SweepRow& row : rows) {
    fmt::print("{:>9.2f} {:>10} {:>8} {:>11} {:>8}\n", row.threshold, row.detections, row.correct,
               Percent(row.precision), Percent(row.recall));
    if (row.detections == 0) {
      fmt::print("{:>9} no detection at higher thresholds\n", "");
      break;
    }
  }

  if (!arguments.json.empty()) {
    nlohmann::json json;
    json["vocabulary"] = {{"file", vocabulary_name},
                          {"description", vocabulary.Describe()},
                          {"branching", vocabulary.branching()},
                          {"depth", vocabulary.depth()},
                          {"words", vocabulary.WordCount()}};
    json["dataset"] = arguments.dataset_dir;
    json["config"] = arguments.config;
    json["options"] = {{"every", arguments.every},
                       {"max_frames", arguments.max_frames},
                       {"min_gap_seconds", arguments.min_gap_seconds},
                       {"place_distance_m", arguments.place_distance_m},
                       {"place_angle_deg", arguments.place_angle_deg}};
    json["keyframes"] = keyframes.size();
    json["keyframes_without_ground_truth"] = without_ground_truth;
    json["queries"] = results.size();
    json["queries_with_revisit"] = revisits;
    json["top_candidate_correct"] = top1_correct;
    json["recall_at_full_precision"] = {{"normalised", ToJson(normalised_full)},
                                        {"raw", ToJson(raw_full)}};
    json["timing"] = {{"orb_ms_per_keyframe", timing.extraction_ms},
                      {"transform_ms_per_keyframe", timing.transform_ms},
                      {"score_us_per_call", timing.score_us},
                      {"score_calls", timing.score_calls}};
    nlohmann::json sweep = nlohmann::json::array();
    for (const SweepRow& row : rows) {
      sweep.push_back({{"threshold", row.threshold},
                       {"detections", row.detections},
                       {"correct", row.correct},
                       {"precision", ToJson(row.precision)},
                       {"recall", ToJson(row.recall)}});
    }
    json["sweep"] = sweep;
    nlohmann::json per_query = nlohmann::json::array();
    for (const QueryResult& result : results) {
      per_query.push_back({{"frame", keyframes[result.keyframe].frame_index},
                           {"candidate_frame", keyframes[result.candidate].frame_index},
                           {"raw_score", result.raw_score},
                           {"predecessor_score", result.predecessor_score},
                           {"normalised_score", ToJson(result.normalised_score)},
                           {"has_revisit", result.has_revisit},
                           {"correct", result.correct}});
    }
    json["per_query"] = per_query;
    WriteFileAtomically(arguments.json,
                        [&](std::ostream& out) { out << std::setw(2) << json << '\n'; });
  }
  return 0;
}

}  // namespace
}  // namespace rgbds

int main(int argc, char** argv) {
  rgbds::Arguments arguments;
  CLI::App app{"Place-recognition recall and precision of a bag-of-words vocabulary"};
  app.add_option("--dataset", arguments.dataset_dir, "Dataset folder (with ground truth)")
      ->required();
  app.add_option("--config", arguments.config,
                 "Settings file (camera, ORBextractor.*); optional for layouts that carry their "
                 "own intrinsics");
  app.add_option("--vocabulary", arguments.vocabulary,
                 "Vocabulary file (binary or ORB-SLAM text; default: the embedded one)");
  app.add_option("--every", arguments.every, "One keyframe every N frames")->capture_default_str();
  app.add_option("--max-frames", arguments.max_frames, "Only the first N frames (0 = all)");
  app.add_option("--min-gap", arguments.min_gap_seconds,
                 "Seconds: candidates closer in time to the query are excluded")
      ->capture_default_str();
  app.add_option("--place-distance", arguments.place_distance_m,
                 "Metres between camera centres for the same place")
      ->capture_default_str();
  app.add_option("--place-angle", arguments.place_angle_deg,
                 "Degrees between optical axes for the same place")
      ->capture_default_str();
  app.add_option("--threshold-step", arguments.threshold_step,
                 "Step of the normalised-score thresholds (step .. 3)")
      ->capture_default_str();
  app.add_option("--json", arguments.json, "Write the figures as JSON to this file");
  CLI11_PARSE(app, argc, argv);
  try {
    return rgbds::Run(arguments);
  } catch (const rgbds::Error& error) {
    std::fprintf(stderr, "rgbds_place_recognition: error: %s\n", error.what());
    return 1;
  }
}
