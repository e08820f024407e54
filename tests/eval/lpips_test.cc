#include "rgbds/eval/lpips.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "expect_error.h"
#include "onnx_test_model.h"
#include "random_image.h"
#include "rgbds/core/error.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

class LpipsModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    folder_ = fs::path(::testing::TempDir()) / (std::string("rgbds_lpips_") + info->name());
    fs::remove_all(folder_);
    fs::create_directories(folder_);
  }
  void TearDown() override { fs::remove_all(folder_); }

  fs::path WriteModel(const std::string& name, const test::OnnxGraph& graph) {
    const fs::path path = folder_ / name;
    test::WriteBinaryFile(path, test::EncodeOnnxModel(graph, 13));
    return path;
  }

  fs::path folder_;
};

using test::RandomImage;

// Mean over pixels and channels of f(u, v), u and v the two images on LPIPS' [-1, 1] scale.
template <typename Function>
double MeanOnLpipsScale(const cv::Mat& first, const cv::Mat& second, Function&& f) {
  double sum = 0.0;
  for (int row = 0; row < first.rows; ++row) {
    for (int col = 0; col < first.cols; ++col) {
      for (int c = 0; c < 3; ++c) {
        sum += f(first.at<cv::Vec3b>(row, col)[c] / 127.5 - 1.0,
                 second.at<cv::Vec3b>(row, col)[c] / 127.5 - 1.0);
      }
    }
  }
  return sum / (3.0 * first.total());
}

TEST_F(LpipsModelTest, RunsAHandWrittenTwoInputNetworkThroughOpenCv) {
  const int width = 8, height = 6;
  LpipsModel model =
      LpipsModel::Load(WriteModel("msd.onnx", test::MeanSquaredDifferenceGraph(height, width)));
  EXPECT_EQ(model.input_size(), cv::Size(width, height));

  const cv::Mat rendered = RandomImage(width, height, 11);
  const cv::Mat reference = RandomImage(width, height, 12);
  const double expected =
      MeanOnLpipsScale(rendered, reference, [](double u, double v) { return (u - v) * (u - v); });
  EXPECT_GT(expected, 0.1);
  EXPECT_NEAR(model.Distance(rendered, reference), expected, 1e-6 * expected);
  EXPECT_NEAR(model.Distance(reference, reference), 0.0, 1e-12);

  // [0, 1] float images are scaled by 2 v - 1: the same values as their 8-bit originals.
  cv::Mat rendered_float, reference_float;
  rendered.convertTo(rendered_float, CV_32FC3, 1.0 / 255.0);
  reference.convertTo(reference_float, CV_32FC3, 1.0 / 255.0);
  EXPECT_NEAR(model.Distance(rendered_float, reference_float), expected, 1e-6 * expected);
}

TEST_F(LpipsModelTest, FeedsTheRenderedImageToTheFirstInputWhateverTheNames) {
  // out = mean(first - second): its sign shows which image went where.
  const int width = 5, height = 4;
  test::OnnxGraph graph;
  graph.inputs = {{"image_a", {1, 3, height, width}}, {"image_b", {1, 3, height, width}}};
  graph.outputs = {{"distance", {1, 1, 1, 1}}};
  graph.nodes = {
      {"Sub", {"image_a", "image_b"}, {"difference"}, {}},
      {"ReduceMean",
       {"difference"},
       {"distance"},
       {test::OnnxIntsAttribute("axes", {1, 2, 3}), test::OnnxIntAttribute("keepdims", 1)}}};
  LpipsModel model = LpipsModel::Load(WriteModel("difference.onnx", graph));

  const cv::Mat bright(height, width, CV_8UC3, cv::Scalar(200, 150, 250));
  const cv::Mat dark(height, width, CV_8UC3, cv::Scalar(100, 50, 0));
  const double expected = ((200 - 100) + (150 - 50) + (250 - 0)) / 3.0 / 127.5;
  EXPECT_NEAR(model.Distance(bright, dark), expected, 1e-6);
  EXPECT_NEAR(model.Distance(dark, bright), -expected, 1e-6);
}

TEST_F(LpipsModelTest, RejectsImagesOfAnotherSizeThanTheModelInput) {
  LpipsModel model =
      LpipsModel::Load(WriteModel("msd.onnx", test::MeanSquaredDifferenceGraph(6, 8)));
  const cv::Mat image = RandomImage(10, 6, 1);
  const std::string message = ErrorMessage([&] { model.Distance(image, image); });
  EXPECT_NE(message.find("images are 10x6, expected 8x6: the input size of LPIPS model"),
            std::string::npos)
      << message;
  EXPECT_NE(ErrorMessage([&] {
              model.Distance(RandomImage(8, 5, 1), RandomImage(8, 6, 2));
            }).find("rendered image is 8x5, expected 8x6 like the reference"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              model.Distance(cv::Mat(6, 8, CV_8UC1, cv::Scalar(0)), cv::Mat(6, 8, CV_8UC1));
            }).find("rendered image is 8-bit single-channel"),
            std::string::npos);
}

TEST_F(LpipsModelTest, MissingFileIsAnErrorNamingIt) {
  const fs::path missing = folder_ / "no_such_model.onnx";
  const std::string message = ErrorMessage([&] { LpipsModel::Load(missing); });
  EXPECT_NE(message.find(missing.string()), std::string::npos) << message;
  EXPECT_NE(message.find("no such LPIPS model file"), std::string::npos) << message;
}

TEST_F(LpipsModelTest, NonOnnxFileIsAnErrorNamingIt) {
  const fs::path text = folder_ / "notes.onnx";
  test::WriteBinaryFile(text, "this is not an ONNX model\n");
  const std::string message = ErrorMessage([&] { LpipsModel::Load(text); });
  EXPECT_NE(message.find(text.string()), std::string::npos) << message;
  EXPECT_NE(message.find("malformed protobuf"), std::string::npos) << message;

  const fs::path empty = folder_ / "empty.onnx";
  test::WriteBinaryFile(empty, "");
  EXPECT_NE(ErrorMessage([&] { LpipsModel::Load(empty); }).find("not an ONNX model (no graph)"),
            std::string::npos);
}

TEST_F(LpipsModelTest, RejectsModelsThatBreakTheContract) {
  // Dynamic height and width: OpenCV 4.6 would import it and compute NaN.
  const fs::path dynamic = WriteModel("dynamic.onnx", test::MeanSquaredDifferenceGraph(0, 0));
  const std::string message = ErrorMessage([&] { LpipsModel::Load(dynamic); });
  EXPECT_NE(message.find(dynamic.string()), std::string::npos) << message;
  EXPECT_NE(message.find("has shape 1x3x?x?, expected a fixed 1x3xHxW shape"), std::string::npos)
      << message;

  test::OnnxGraph one_input;
  one_input.inputs = {{"in0", {1, 3, 4, 4}}};
  one_input.outputs = {{"distance", {1, 1, 1, 1}}};
  one_input.nodes = {
      {"ReduceMean",
       {"in0"},
       {"distance"},
       {test::OnnxIntsAttribute("axes", {1, 2, 3}), test::OnnxIntAttribute("keepdims", 1)}}};
  EXPECT_NE(ErrorMessage([&] {
              LpipsModel::Load(WriteModel("one_input.onnx", one_input));
            }).find("the graph has 1 inputs, expected 2"),
            std::string::npos);

  test::OnnxGraph unsupported = test::MeanSquaredDifferenceGraph(4, 4);
  unsupported.nodes[1].op_type = "NoSuchOperator";
  const fs::path unsupported_path = WriteModel("unsupported.onnx", unsupported);
  const std::string import_message = ErrorMessage([&] { LpipsModel::Load(unsupported_path); });
  EXPECT_NE(
      import_message.find(unsupported_path.string() + ": OpenCV cannot import the ONNX model"),
      std::string::npos)
      << import_message;

  test::OnnxGraph grey = test::MeanSquaredDifferenceGraph(4, 4);
  grey.inputs[1].shape = {1, 1, 4, 4};
  EXPECT_NE(ErrorMessage([&] {
              LpipsModel::Load(WriteModel("grey.onnx", grey));
            }).find("input 'in1' (reference image) has shape 1x1x4x4"),
            std::string::npos);
}

}  // namespace
}  // namespace rgbds
