#include "rgbds/eval/semantic_metrics.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "expect_error.h"
#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// ---------------------------------------------------------------------------------------------
// Colour decoding

TEST(DecodeSemanticColours, SnapsNearPaletteNoiseAndCountsUnknownColours) {
  // Default palette: 0 = (0, 0, 0), 1 = (128, 0, 0), 2 = (0, 128, 0), 3 = (128, 128, 0),
  // 5 = (128, 0, 128) (not a candidate).
  const SemanticPalette palette = SemanticPalette::Default(8);
  const std::vector<int> candidates = {0, 1, 2, 3};
  const cv::Mat rgb = (cv::Mat_<cv::Vec3b>(2, 3) << cv::Vec3b(130, 2, 1),  // 1, distance 3
                       cv::Vec3b(0, 120, 5),      // 2, distance sqrt(89) = 9.4
                       cv::Vec3b(125, 131, 0),    // 3, distance sqrt(18) = 4.2
                       cv::Vec3b(0, 0, 0),        // 0 exactly
                       cv::Vec3b(255, 255, 255),  // nearest 3 at sqrt(127^2+127^2+255^2) = 311.9
                       cv::Vec3b(128, 0, 128));   // id 5's colour: nearest candidate 1 at 128
  const SemanticDecoding decoding = DecodeSemanticColours(rgb, palette, candidates, 40.0);
  ASSERT_EQ(decoding.class_ids.type(), CV_16UC1);
  EXPECT_EQ(decoding.class_ids.at<std::uint16_t>(0, 0), 1);
  EXPECT_EQ(decoding.class_ids.at<std::uint16_t>(0, 1), 2);
  EXPECT_EQ(decoding.class_ids.at<std::uint16_t>(0, 2), 3);
  EXPECT_EQ(decoding.class_ids.at<std::uint16_t>(1, 0), 0);
  EXPECT_EQ(decoding.class_ids.at<std::uint16_t>(1, 1), 3);
  EXPECT_EQ(decoding.class_ids.at<std::uint16_t>(1, 2), 1);  // never 5: not a candidate
  EXPECT_EQ(decoding.unknown_pixels, 2u);

  // The threshold is inclusive and Euclidean: at max_distance 9 the (0, 120, 5) pixel (9.43)
  // becomes unknown too, at 9.5 it is not.
  EXPECT_EQ(DecodeSemanticColours(rgb, palette, candidates, 9.0).unknown_pixels, 3u);
  EXPECT_EQ(DecodeSemanticColours(rgb, palette, candidates, 9.5).unknown_pixels, 2u);
  EXPECT_EQ(DecodeSemanticColours(rgb, palette, candidates, 3.0).unknown_pixels, 4u);
}

TEST(DecodeSemanticColours, RunsOfOneColourDecodeLikeSinglePixels) {
  SemanticPalette palette = SemanticPalette::Default(4);
  palette.Set(7, {10, 200, 30}, "plant");
  cv::Mat rgb(3, 50, CV_8UC3, cv::Scalar(12, 198, 33));
  rgb(cv::Rect(20, 1, 10, 1)).setTo(cv::Scalar(128, 1, 0));
  const SemanticDecoding decoding = DecodeSemanticColours(rgb, palette, {1, 7}, 10.0);
  EXPECT_EQ(cv::countNonZero(decoding.class_ids == 7), 140);
  EXPECT_EQ(cv::countNonZero(decoding.class_ids == 1), 10);
  EXPECT_EQ(decoding.unknown_pixels, 0u);
}

TEST(DecodeSemanticColours, RejectsAmbiguousOrInvalidCandidatesAndOtherImageTypes) {
  SemanticPalette palette = SemanticPalette::Default(8);
  palette.Set(4, {128, 0, 0});  // the colour of id 1
  const cv::Mat rgb(2, 2, CV_8UC3, cv::Scalar::all(0));
  EXPECT_NE(ErrorMessage([&] {
              DecodeSemanticColours(rgb, palette, {0, 1, 4}, 10.0);
            }).find("candidate class ids 1 and 4 share the palette colour (128, 0, 0)"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              DecodeSemanticColours(rgb, palette, {}, 10.0);
            }).find("no candidate class ids"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              DecodeSemanticColours(rgb, palette, {2, 70000}, 10.0);
            }).find("candidate class id 70000 is outside 0..65535"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              DecodeSemanticColours(rgb, palette, {2, 2}, 10.0);
            }).find("listed twice"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              DecodeSemanticColours(cv::Mat(2, 2, CV_8UC1), palette, {1}, 1.0);
            }).find("rendered semantic image is 8-bit single-channel, expected 8-bit 3-channel"),
            std::string::npos);
}

TEST(ClassIdsPresent, ListsTheDistinctIdsInOrder) {
  const cv::Mat ids = (cv::Mat_<std::uint16_t>(2, 3) << 7, 0, 7, 300, 2, 0);
  EXPECT_EQ(ClassIdsPresent(ids), (std::vector<int>{0, 2, 7, 300}));
  const cv::Mat bytes = (cv::Mat_<std::uint8_t>(1, 3) << 5, 5, 1);
  EXPECT_EQ(ClassIdsPresent(bytes), (std::vector<int>{1, 5}));
}

// ---------------------------------------------------------------------------------------------
// Confusion matrix and scores

// A hand-labelled 2x4 frame with classes 1, 2, 3 (3 absent from the ground truth) and void 0:
//   ground truth   1 1 2 0      prediction   1 3 2 1
//                  2 2 1 0                   2 1 0 3
// Pixels (gt -> predicted): 1->1, 1->3, 2->2, (0->1 ignored), 2->2, 2->1, 1->0, (0->3 ignored).
//   class 1: TP 1, FN 2 (->3, ->0), FP 1 (gt 2 predicted 1): IoU 1 / (1 + 1 + 2) = 1/4
//   class 2: TP 2, FN 1 (->1),       FP 0:                  IoU 2 / (2 + 0 + 1) = 2/3
//   class 3: TP 0, FN 0,             FP 1 (gt 1 predicted 3): IoU 0, absent from the gt: not
//            averaged
//   mIoU = (1/4 + 2/3) / 2 = 11/24; pixel accuracy = (1 + 2) / 6 labelled pixels = 1/2.
//   (Averaging class 3 as well would give 11/36, the mistake this convention avoids.)
const cv::Mat& HandLabelledTruth() {
  static const cv::Mat truth = (cv::Mat_<std::uint8_t>(2, 4) << 1, 1, 2, 0, 2, 2, 1, 0);
  return truth;
}
const cv::Mat& HandLabelledPrediction() {
  static const cv::Mat prediction = (cv::Mat_<std::uint16_t>(2, 4) << 1, 3, 2, 1, 2, 1, 0, 3);
  return prediction;
}

void ExpectHandLabelledScores(const SemanticScores& scores, std::uint64_t frames) {
  EXPECT_DOUBLE_EQ(scores.mean_iou, 11.0 / 24.0);
  EXPECT_DOUBLE_EQ(scores.pixel_accuracy, 0.5);
  EXPECT_EQ(scores.labelled_pixels, 6u * frames);
  EXPECT_EQ(scores.classes_in_mean, 2);
  ASSERT_EQ(scores.per_class.size(), 3u);

  const ClassIou& first = scores.per_class[0];
  EXPECT_EQ(first.class_id, 1);
  EXPECT_EQ(first.true_positives, 1u * frames);
  EXPECT_EQ(first.false_negatives, 2u * frames);
  EXPECT_EQ(first.false_positives, 1u * frames);
  EXPECT_EQ(first.ground_truth_pixels, 3u * frames);
  EXPECT_DOUBLE_EQ(first.iou, 0.25);
  EXPECT_TRUE(first.in_mean);

  const ClassIou& second = scores.per_class[1];
  EXPECT_EQ(second.class_id, 2);
  EXPECT_DOUBLE_EQ(second.iou, 2.0 / 3.0);
  EXPECT_EQ(second.false_positives, 0u);
  EXPECT_TRUE(second.in_mean);

  const ClassIou& third = scores.per_class[2];
  EXPECT_EQ(third.class_id, 3);
  EXPECT_EQ(third.ground_truth_pixels, 0u);
  EXPECT_EQ(third.false_positives, 1u * frames);
  EXPECT_DOUBLE_EQ(third.iou, 0.0);
  EXPECT_FALSE(third.in_mean);
}

TEST(ConfusionMatrix, HandLabelledFrameGivesHandComputedScores) {
  ConfusionMatrix confusion(4);
  confusion.Accumulate(HandLabelledTruth(), HandLabelledPrediction());
  EXPECT_EQ(confusion.count(1, 1), 1u);
  EXPECT_EQ(confusion.count(1, 3), 1u);
  EXPECT_EQ(confusion.count(1, 0), 1u);
  EXPECT_EQ(confusion.count(2, 2), 2u);
  EXPECT_EQ(confusion.count(2, 1), 1u);
  EXPECT_EQ(confusion.count(0, 1), 0u);  // ground-truth void is not counted
  EXPECT_EQ(confusion.count(0, 3), 0u);
  ExpectHandLabelledScores(ComputeSemanticScores(confusion), 1);
}

TEST(ConfusionMatrix, AccumulatesOverFrames) {
  ConfusionMatrix confusion(4);
  confusion.Accumulate(HandLabelledTruth(), HandLabelledPrediction());
  confusion.Accumulate(HandLabelledTruth(), HandLabelledPrediction());
  ExpectHandLabelledScores(ComputeSemanticScores(confusion), 2);
}

TEST(ConfusionMatrix, EmptyOrAllVoidGroundTruthGivesNaN) {
  ConfusionMatrix confusion(3);
  confusion.Accumulate(cv::Mat::zeros(2, 2, CV_8UC1), cv::Mat::ones(2, 2, CV_8UC1));
  const SemanticScores scores = ComputeSemanticScores(confusion);
  EXPECT_TRUE(std::isnan(scores.mean_iou));
  EXPECT_TRUE(std::isnan(scores.pixel_accuracy));
  EXPECT_EQ(scores.labelled_pixels, 0u);
  EXPECT_TRUE(scores.per_class.empty());
}

TEST(ConfusionMatrix, RejectsMismatchedSizesTypesAndIdsOutOfRange) {
  ConfusionMatrix confusion(4);
  EXPECT_EQ(ErrorMessage([&] {
              confusion.Accumulate(cv::Mat::zeros(480, 640, CV_16UC1),
                                   cv::Mat::zeros(240, 320, CV_16UC1));
            }),
            "predicted class ids are 320x240, expected 640x480 like the ground truth");
  EXPECT_NE(ErrorMessage([&] {
              confusion.Accumulate(cv::Mat::zeros(2, 2, CV_16UC1), cv::Mat::zeros(2, 2, CV_32FC1));
            }).find("predicted class ids are 32-bit float single-channel"),
            std::string::npos);
  cv::Mat predicted = cv::Mat::zeros(2, 3, CV_16UC1);
  predicted.at<std::uint16_t>(1, 2) = 4;
  EXPECT_NE(ErrorMessage([&] {
              confusion.Accumulate(cv::Mat::ones(2, 3, CV_16UC1), predicted);
            }).find("predicted class id 4 at pixel (x 2, y 1) is outside 0..3"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([] { ConfusionMatrix too_small(1); }).find("expected 2..4096"),
            std::string::npos);
}

}  // namespace
}  // namespace rgbds
