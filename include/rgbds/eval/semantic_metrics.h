#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbds/io/semantic_palette.h"

namespace rgbds {

// Semantic segmentation metrics of rendered class maps against the ground-truth labels. Class id 0
// is void: ground-truth void pixels are left out of every figure; a prediction of 0 is a wrong
// answer like any other.

// ---------------------------------------------------------------------------------------------
// Colour -> class id

struct SemanticDecoding {
  // CV_16UC1: the candidate id whose palette colour is nearest (squared RGB distance; ties go to
  // the candidate listed first) to each pixel, unknown pixels included.
  cv::Mat class_ids;
  // Pixels whose nearest candidate colour is farther than max_distance: colours of no class
  // (a blend at a boundary, an untrained region). They keep their nearest id, so the number is
  // a warning to report, not a mask.
  std::size_t unknown_pixels = 0;
};

// Decodes a rendered semantic colour image (CV_8UC3, RGB like SemanticPalette) to class ids by
// the nearest colour among `candidate_ids`' palette colours: only those ids can come out, so pass
// the classes the dataset defines (the ids listed in its palette file, or the ids present in its
// ground-truth labels, with 0 when a black = void render is possible), never the palette's whole
// default range. `max_distance` is the Euclidean RGB distance (0..255 per channel) beyond which a
// pixel counts as unknown; half the smallest distance between two candidate colours is a natural
// choice. Throws rgbds::Error for another image type, an empty candidate list, an id outside
// 0..65535, two candidates with the same colour (the decoding would be ambiguous) or a negative
// max_distance. Cost: one pass over the candidates per distinct colour run along a row.
SemanticDecoding DecodeSemanticColours(const cv::Mat& rgb, const SemanticPalette& palette,
                                       const std::vector<int>& candidate_ids, double max_distance);

// The sorted distinct ids of a CV_8UC1 or CV_16UC1 label image (0 included when present).
std::vector<int> ClassIdsPresent(const cv::Mat& class_ids);

// ---------------------------------------------------------------------------------------------
// Confusion matrix, IoU, pixel accuracy

// Pixel counts by (ground-truth id, predicted id), accumulated over frames; ground-truth void (0)
// pixels are not counted. Ids are 0..num_classes-1.
class ConfusionMatrix {
 public:
  // num_classes in 2..4096 (the matrix is dense: num_classes^2 counters).
  explicit ConfusionMatrix(int num_classes);

  // Adds one frame. Both images CV_8UC1 or CV_16UC1 of the same size; throws rgbds::Error for
  // another type, different sizes or an id >= num_classes (naming the pixel).
  void Accumulate(const cv::Mat& ground_truth_ids, const cv::Mat& predicted_ids);

  int num_classes() const { return num_classes_; }
  // Pixels of ground-truth class `ground_truth_id` predicted as `predicted_id` (0 for gt 0).
  std::uint64_t count(int ground_truth_id, int predicted_id) const;

 private:
  int num_classes_;
  std::vector<std::uint64_t> counts_;  // [num_classes, num_classes], row = ground truth
};

struct ClassIou {
  int class_id = 0;
  // Pixels of the class in the ground truth (TP + FN).
  std::uint64_t ground_truth_pixels = 0;
  // Correctly predicted pixels.
  std::uint64_t true_positives = 0;
  // Pixels predicted as this class whose ground truth is another non-void class.
  std::uint64_t false_positives = 0;
  // Ground-truth pixels of this class predicted as anything else, void included.
  std::uint64_t false_negatives = 0;
  // TP / (TP + FP + FN); 0 for a class predicted but absent from the ground truth.
  double iou = 0.0;
  // Whether the class enters mean_iou (ground_truth_pixels > 0).
  bool in_mean = false;
};

struct SemanticScores {
  // Mean of ClassIou::iou over the non-void classes present in the ground truth
  // (ground_truth_pixels > 0), from the confusion matrix accumulated over all frames (not a mean
  // of per-frame mIoUs). Classes only predicted are listed in per_class but not averaged (their
  // false positives already lower the IoU of the classes they were taken from). SNI-SLAM's
  // convention. NaN when the ground truth has no labelled pixel.
  double mean_iou = 0.0;
  // Correct pixels / labelled (non-void ground-truth) pixels. This, not an IoU, is what SGS-SLAM
  // reports as "mIoU" (after snapping rendered colours to the palette); the RGBDS-SLAM reference
  // script's "mIoU" is yet another number: the fraction of pixels whose grey levels agree
  // between the rendered and the ground-truth semantic colour images. Neither compares with
  // mean_iou. NaN when there is no labelled pixel.
  double pixel_accuracy = 0.0;
  // Non-void ground-truth pixels counted.
  std::uint64_t labelled_pixels = 0;
  // Classes averaged in mean_iou.
  int classes_in_mean = 0;
  // Every non-void class that occurs in the ground truth or the prediction, by id.
  std::vector<ClassIou> per_class;
};

SemanticScores ComputeSemanticScores(const ConfusionMatrix& confusion);

}  // namespace rgbds
