#include "rgbds/eval/semantic_metrics.h"

#include <algorithm>
#include <array>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <utility>

#include "rgbds/core/error.h"
#include "rgbds/io/image_io.h"

namespace rgbds {
namespace {

constexpr int kMaxClassId = 65535;  // CV_16UC1
constexpr int kMaxConfusionClasses = 4096;

// Candidate colours laid out by channel, so that the distance loop runs over plain arrays.
struct CandidateColours {
  std::vector<int> ids;
  std::vector<int> red, green, blue;
};

CandidateColours MakeCandidates(const SemanticPalette& palette,
                                const std::vector<int>& candidate_ids) {
  RGBDS_CHECK(!candidate_ids.empty(),
              "no candidate class ids to decode semantic colours into, expected the dataset's ids");
  CandidateColours candidates;
  std::map<std::array<std::uint8_t, 3>, int> id_of_colour;
  std::set<int> seen_ids;
  for (const int id : candidate_ids) {
    RGBDS_CHECK(id >= 0 && id <= kMaxClassId, "candidate class id {} is outside 0..{}", id,
                kMaxClassId);
    RGBDS_CHECK(seen_ids.insert(id).second, "candidate class id {} is listed twice", id);
    const std::array<std::uint8_t, 3> colour = palette.Color(id);
    const auto [existing, inserted] = id_of_colour.emplace(colour, id);
    RGBDS_CHECK(inserted,
                "candidate class ids {} and {} share the palette colour ({}, {}, {}), expected "
                "distinct colours (the decoding would be ambiguous)",
                existing->second, id, int{colour[0]}, int{colour[1]}, int{colour[2]});
    candidates.ids.push_back(id);
    candidates.red.push_back(colour[0]);
    candidates.green.push_back(colour[1]);
    candidates.blue.push_back(colour[2]);
  }
  return candidates;
}

// Index of the candidate nearest to (r, g, b) and its squared distance. Three plain loops
// (distances, their minimum, its first index) rather than one, so that the first two vectorise.
std::pair<int, int> Nearest(const CandidateColours& candidates, int r, int g, int b,
                            std::vector<int>& squared_distances) {
  const int count = static_cast<int>(candidates.ids.size());
  const int* __restrict red = candidates.red.data();
  const int* __restrict green = candidates.green.data();
  const int* __restrict blue = candidates.blue.data();
  int* __restrict distances = squared_distances.data();
  for (int i = 0; i < count; ++i) {
    const int dr = r - red[i];
    const int dg = g - green[i];
    const int db = b - blue[i];
    distances[i] = dr * dr + dg * dg + db * db;
  }
  int best = distances[0];
  for (int i = 1; i < count; ++i) best = std::min(best, distances[i]);
  int index = 0;
  while (distances[index] != best) ++index;
  return {index, best};
}

// A label image as CV_16UC1 (a copy-free header when it already is).
cv::Mat ToClassIds16(const cv::Mat& ids, const char* role) {
  RGBDS_CHECK(ids.type() == CV_8UC1 || ids.type() == CV_16UC1,
              "{} class ids are {}, expected 8- or 16-bit single-channel", role,
              DescribeImageType(ids));
  if (ids.type() == CV_16UC1) return ids;
  cv::Mat converted;
  ids.convertTo(converted, CV_16UC1);
  return converted;
}

}  // namespace

SemanticDecoding DecodeSemanticColours(const cv::Mat& rgb, const SemanticPalette& palette,
                                       const std::vector<int>& candidate_ids, double max_distance) {
  RGBDS_CHECK(rgb.type() == CV_8UC3 && !rgb.empty(),
              "rendered semantic image is {}, expected 8-bit 3-channel RGB colours",
              rgb.empty() ? std::string("empty") : DescribeImageType(rgb));
  RGBDS_CHECK(max_distance >= 0.0, "semantic colour max_distance is {}, expected >= 0",
              max_distance);
  const CandidateColours candidates = MakeCandidates(palette, candidate_ids);
  const double max_squared_distance = max_distance * max_distance;

  std::vector<int> squared_distances(candidates.ids.size());
  SemanticDecoding decoding;
  decoding.class_ids.create(rgb.size(), CV_16UC1);
  for (int row = 0; row < rgb.rows; ++row) {
    const cv::Vec3b* colours = rgb.ptr<cv::Vec3b>(row);
    std::uint16_t* ids = decoding.class_ids.ptr<std::uint16_t>(row);
    // Rendered class maps are mostly runs of one colour: reuse the previous pixel's answer.
    cv::Vec3b previous_colour = colours[0];
    auto [index, squared_distance] = Nearest(candidates, previous_colour[0], previous_colour[1],
                                             previous_colour[2], squared_distances);
    for (int col = 0; col < rgb.cols; ++col) {
      if (colours[col] != previous_colour) {
        previous_colour = colours[col];
        std::tie(index, squared_distance) =
            Nearest(candidates, previous_colour[0], previous_colour[1], previous_colour[2],
                    squared_distances);
      }
      ids[col] = static_cast<std::uint16_t>(candidates.ids[index]);
      if (squared_distance > max_squared_distance) ++decoding.unknown_pixels;
    }
  }
  return decoding;
}

std::vector<int> ClassIdsPresent(const cv::Mat& class_ids) {
  const cv::Mat ids = ToClassIds16(class_ids, "label image");
  std::vector<bool> present(kMaxClassId + 1, false);
  for (int row = 0; row < ids.rows; ++row) {
    const std::uint16_t* id_row = ids.ptr<std::uint16_t>(row);
    for (int col = 0; col < ids.cols; ++col) present[id_row[col]] = true;
  }
  std::vector<int> result;
  for (int id = 0; id <= kMaxClassId; ++id) {
    if (present[id]) result.push_back(id);
  }
  return result;
}

ConfusionMatrix::ConfusionMatrix(int num_classes) : num_classes_(num_classes) {
  RGBDS_CHECK(num_classes >= 2 && num_classes <= kMaxConfusionClasses,
              "confusion matrix of {} classes, expected 2..{} (void 0 and at least one class)",
              num_classes, kMaxConfusionClasses);
  counts_.assign(static_cast<std::size_t>(num_classes) * num_classes, 0);
}

void ConfusionMatrix::Accumulate(const cv::Mat& ground_truth_ids, const cv::Mat& predicted_ids) {
  RGBDS_CHECK(!ground_truth_ids.empty(), "ground-truth class ids are empty, expected an image");
  RGBDS_CHECK(predicted_ids.size() == ground_truth_ids.size(),
              "predicted class ids are {}x{}, expected {}x{} like the ground truth",
              predicted_ids.cols, predicted_ids.rows, ground_truth_ids.cols, ground_truth_ids.rows);
  const cv::Mat truth = ToClassIds16(ground_truth_ids, "ground-truth");
  const cv::Mat predicted = ToClassIds16(predicted_ids, "predicted");
  for (int row = 0; row < truth.rows; ++row) {
    const std::uint16_t* truth_row = truth.ptr<std::uint16_t>(row);
    const std::uint16_t* predicted_row = predicted.ptr<std::uint16_t>(row);
    for (int col = 0; col < truth.cols; ++col) {
      const int truth_id = truth_row[col];
      const int predicted_id = predicted_row[col];
      RGBDS_CHECK(truth_id < num_classes_,
                  "ground-truth class id {} at pixel (x {}, y {}) is outside 0..{} (the "
                  "confusion matrix's classes)",
                  truth_id, col, row, num_classes_ - 1);
      RGBDS_CHECK(predicted_id < num_classes_,
                  "predicted class id {} at pixel (x {}, y {}) is outside 0..{} (the confusion "
                  "matrix's classes)",
                  predicted_id, col, row, num_classes_ - 1);
      if (truth_id == 0) continue;
      ++counts_[static_cast<std::size_t>(truth_id) * num_classes_ + predicted_id];
    }
  }
}

std::uint64_t ConfusionMatrix::count(int ground_truth_id, int predicted_id) const {
  RGBDS_CHECK(ground_truth_id >= 0 && ground_truth_id < num_classes_ && predicted_id >= 0 &&
                  predicted_id < num_classes_,
              "confusion matrix entry ({}, {}) is outside 0..{}", ground_truth_id, predicted_id,
              num_classes_ - 1);
  return counts_[static_cast<std::size_t>(ground_truth_id) * num_classes_ + predicted_id];
}

SemanticScores ComputeSemanticScores(const ConfusionMatrix& confusion) {
  const int num_classes = confusion.num_classes();
  SemanticScores scores;
  std::uint64_t correct = 0;
  double iou_sum = 0.0;
  for (int class_id = 1; class_id < num_classes; ++class_id) {
    ClassIou entry;
    entry.class_id = class_id;
    entry.true_positives = confusion.count(class_id, class_id);
    for (int other = 0; other < num_classes; ++other) {
      if (other == class_id) continue;
      entry.false_negatives += confusion.count(class_id, other);
      // Row 0 (ground-truth void) is never counted, so it adds nothing here.
      entry.false_positives += confusion.count(other, class_id);
    }
    entry.ground_truth_pixels = entry.true_positives + entry.false_negatives;
    if (entry.ground_truth_pixels == 0 && entry.false_positives == 0) continue;
    entry.iou =
        static_cast<double>(entry.true_positives) /
        static_cast<double>(entry.true_positives + entry.false_positives + entry.false_negatives);
    entry.in_mean = entry.ground_truth_pixels > 0;
    if (entry.in_mean) {
      iou_sum += entry.iou;
      ++scores.classes_in_mean;
    }
    correct += entry.true_positives;
    scores.labelled_pixels += entry.ground_truth_pixels;
    scores.per_class.push_back(entry);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  scores.mean_iou = scores.classes_in_mean == 0 ? nan : iou_sum / scores.classes_in_mean;
  scores.pixel_accuracy =
      scores.labelled_pixels == 0
          ? nan
          : static_cast<double>(correct) / static_cast<double>(scores.labelled_pixels);
  return scores;
}

}  // namespace rgbds
