// report.html of a run folder made here: a small Semantic-NeRF-layout dataset, a run whose
// estimate is the ground truth rigidly moved and slightly perturbed, renders, timing and the
// metrics EvaluateRun gives for them.
#include "rgbds/eval/html_report.h"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "expect_error.h"
#include "rgbds/eval/run_evaluation.h"
#include "rgbds/io/image_io.h"

namespace rgbds {
namespace {

namespace fs = std::filesystem;

constexpr int kReportWidth = 400;  // wider than the report's 320 px: images are downscaled
constexpr int kReportHeight = 240;
constexpr int kReportFrames = 10;
constexpr double kReportFps = 30.0;
constexpr const char* kImagePrefix = "<img src=\"data:image/png;base64,";

std::size_t Count(const std::string& text, const std::string& part) {
  std::size_t count = 0;
  for (std::size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) {
    ++count;
  }
  return count;
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A row of the page's two-column figure tables.
std::string FigureRowForTest(const std::string& name, const std::string& value) {
  return fmt::format("<tr><td class=\"name\">{}</td><td>{}</td></tr>", name, value);
}

// Strict RFC 4648 decoding; false for a character outside the alphabet or a bad length.
bool DecodeBase64(const std::string& text, std::vector<std::uint8_t>* bytes) {
  const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  if (text.size() % 4 != 0) return false;
  bytes->clear();
  for (std::size_t i = 0; i < text.size(); i += 4) {
    std::uint32_t group = 0;
    int padding = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      const char c = text[i + k];
      std::size_t value = 0;
      if (c == '=' && i + 4 == text.size() && k >= 2) {
        ++padding;
      } else {
        if (padding > 0) return false;
        value = alphabet.find(c);
        if (value == std::string::npos) return false;
      }
      group = (group << 6) | static_cast<std::uint32_t>(value);
    }
    bytes->push_back(static_cast<std::uint8_t>(group >> 16));
    if (padding < 2) bytes->push_back(static_cast<std::uint8_t>(group >> 8));
    if (padding < 1) bytes->push_back(static_cast<std::uint8_t>(group));
  }
  return true;
}

// The base64 payloads of the page's <img> data URIs.
std::vector<std::string> ImagePayloads(const std::string& html) {
  std::vector<std::string> payloads;
  const std::string prefix = kImagePrefix;
  for (std::size_t at = html.find(prefix); at != std::string::npos;
       at = html.find(prefix, at + 1)) {
    const std::size_t start = at + prefix.size();
    payloads.push_back(html.substr(start, html.find('"', start) - start));
  }
  return payloads;
}

// The dataset as given, without its ground truth.
class WithoutGroundTruth : public Dataset {
 public:
  explicit WithoutGroundTruth(std::unique_ptr<Dataset> dataset) : dataset_(std::move(dataset)) {
    root_ = dataset_->root();
    camera_ = dataset_->camera();
    for (std::size_t i = 0; i < dataset_->size(); ++i) {
      timestamps_.push_back(dataset_->timestamp(i));
    }
    ground_truth_.assign(dataset_->size(), std::nullopt);
    has_semantics_ = dataset_->has_semantics();
    palette_ = dataset_->palette();
  }
  DatasetLayout layout() const override { return dataset_->layout(); }
  FrameData Load(std::size_t index) const override {
    FrameData frame = dataset_->Load(index);
    frame.T_world_cam.reset();
    return frame;
  }

 private:
  std::unique_ptr<Dataset> dataset_;
};

class HtmlReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("rgbds_html_report_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    dataset_dir_ = root_ / "dataset";
    run_dir_ = root_ / "run";
    for (const char* folder : {"rgb", "depth", "semantic_class"}) {
      fs::create_directories(dataset_dir_ / folder);
    }
    fs::create_directories(run_dir_ / "renders");
    std::ofstream(dataset_dir_ / "semantic_palette.txt") << "# id r g b name\n"
                                                            "1 200 0 0 left\n"
                                                            "2 0 0 200 right\n";
    std::mt19937 random(7);
    std::uniform_int_distribution<int> grey(20, 200);
    std::normal_distribution<double> noise(0.0, 0.01);
    std::ofstream poses(dataset_dir_ / "traj_w_c.txt");
    poses.precision(17);
    Trajectory truth;
    for (int i = 0; i < kReportFrames; ++i) {
      // A walk along x and z (the top view is the x-z plane), little height change.
      const Pose T_world_cam =
          MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY())),
                   Eigen::Vector3d(0.2 * i, 0.01 * std::sin(i), 0.5 * std::sin(0.5 * i)));
      truth.push_back({i / kReportFps, T_world_cam});
      const Eigen::Matrix4d matrix = T_world_cam.matrix();
      for (int k = 0; k < 16; ++k) poses << matrix(k / 4, k % 4) << (k == 15 ? "\n" : " ");

      cv::Mat rgb(kReportHeight, kReportWidth, CV_8UC3);
      for (int v = 0; v < kReportHeight; ++v) {
        for (int u = 0; u < kReportWidth; ++u) {
          rgb.at<cv::Vec3b>(v, u) = cv::Vec3b(grey(random), grey(random), grey(random));
        }
      }
      WriteRgbImage(dataset_dir_ / "rgb" / fmt::format("rgb_{}.png", i), rgb);
      cv::Mat depth(kReportHeight, kReportWidth, CV_32FC1, cv::Scalar(1.5f));
      depth(cv::Rect(0, 0, 40, 40)) = 0.0f;
      WriteDepthImage(dataset_dir_ / "depth" / fmt::format("depth_{}.png", i), depth, 1000.0);
      cv::Mat labels(kReportHeight, kReportWidth, CV_8UC1, cv::Scalar(2));
      labels(cv::Rect(0, 0, kReportWidth / 2, kReportHeight)) = 1;
      WriteLabelImage(dataset_dir_ / "semantic_class" / fmt::format("semantic_class_{}.png", i),
                      labels);

      WriteRgbImage(run_dir_ / "renders" / fmt::format("rgb_{}.png", i),
                    rgb + cv::Scalar(10, 10, 10));
      WriteDepthImage(run_dir_ / "renders" / fmt::format("depth_{}.png", i),
                      cv::Mat(kReportHeight, kReportWidth, CV_32FC1, cv::Scalar(1.6f)), 1000.0);
      cv::Mat semantic(kReportHeight, kReportWidth, CV_8UC3, cv::Scalar(0, 0, 200));
      semantic(cv::Rect(0, 0, kReportWidth / 2, kReportHeight)) = cv::Scalar(200, 0, 0);
      WriteRgbImage(run_dir_ / "renders" / fmt::format("semantic_{}.png", i), semantic);
    }
    poses.close();
    const Pose motion =
        MakePose(Eigen::Quaterniond(0.4, -0.2, 0.8, 0.1).normalized(), Eigen::Vector3d(3, -1, 2));
    Trajectory estimate = truth;
    for (StampedPose& pose : estimate) {
      pose.T_world_cam.translation() += Eigen::Vector3d(noise(random), noise(random), 0.0);
      pose.T_world_cam = motion * pose.T_world_cam;
    }
    WriteTumTrajectory(run_dir_ / "trajectory.txt", estimate);
    WriteTumTrajectory(run_dir_ / "keyframes.txt", {estimate[0], estimate[4], estimate[8]});
    WriteTiming(R"({"tracking_ms": [10, 30, 20, 25, 15], "mapping_iterations": 200,
        "mapping_seconds": 4, "frames": 10,
        "mapping_timeline": [
          {"seconds": 1.0, "frames": 3, "keyframes": 1, "gaussians": 1200, "iterations": 40},
          {"seconds": 2.0, "frames": 6, "keyframes": 2, "gaussians": 2500, "iterations": 95},
          {"seconds": 3.0, "frames": 10, "keyframes": 3, "gaussians": 3100, "iterations": 150}]})");
  }
  void TearDown() override { fs::remove_all(root_); }

  void WriteTiming(const std::string& json) { std::ofstream(run_dir_ / "timing.json") << json; }

  std::unique_ptr<Dataset> OpenTestDataset() const { return OpenDataset(dataset_dir_); }

  fs::path root_, dataset_dir_, run_dir_;
};

TEST_F(HtmlReportTest, PageHoldsTheFiguresPlotsAndImages) {
  const std::unique_ptr<Dataset> dataset = OpenTestDataset();
  const RunFolder run = RunFolder::Read(run_dir_);
  const nlohmann::json metrics = EvaluateRun(run, *dataset).metrics;
  HtmlReportOptions options;
  options.max_image_frames = 4;
  const fs::path out_file = run_dir_ / "report.html";
  WriteHtmlReport(run, *dataset, metrics, options, out_file);
  std::ifstream file(out_file);
  std::stringstream contents;
  contents << file.rdbuf();
  const std::string html = contents.str();
  EXPECT_EQ(html, BuildHtmlReport(run, *dataset, metrics, options));
  EXPECT_FALSE(fs::exists(run_dir_ / "report.html.tmp"));

  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_TRUE(Contains(html, "</html>"));
  EXPECT_TRUE(Contains(html, "<title>RGBDS-SLAM run run</title>"));
  for (const char* section : {"<section id=\"metrics\">", "<section id=\"trajectory\">",
                              "<section id=\"timing\">", "<section id=\"images\">"}) {
    EXPECT_EQ(Count(html, section), 1u) << section;
  }
  // The figures of metrics.json, as the page rounds them.
  const nlohmann::json& trajectory = metrics["trajectory"];
  const double ate_rmse = trajectory["ate_cm"]["rmse"].get<double>();
  EXPECT_GT(ate_rmse, 0.1);  // the perturbation is visible
  EXPECT_TRUE(Contains(html, fmt::format("<td>{:.3f}</td>", ate_rmse)));
  EXPECT_TRUE(Contains(
      html, fmt::format("<td>{:.3f}</td>",
                        trajectory["rpe_frames"]["translation_cm"]["rmse"].get<double>())));
  EXPECT_TRUE(Contains(html, fmt::format("RMSE {:.3f} cm", ate_rmse)));  // the error plot's line
  EXPECT_TRUE(Contains(html, "<td>10 of 10</td>"));
  EXPECT_TRUE(Contains(html, "<td>se3</td>"));
  for (const char* protocol : {"every-5", "non-keyframes"}) {
    const nlohmann::json& images = metrics["images"][protocol];
    EXPECT_TRUE(Contains(html, fmt::format("<td class=\"name\">{}</td>", protocol)));
    EXPECT_TRUE(Contains(html, fmt::format("<td>{:.2f}</td>", images["psnr_db"].get<double>())));
    EXPECT_TRUE(Contains(html, fmt::format("<td>{:.4f}</td>", images["ssim"].get<double>())));
    EXPECT_TRUE(
        Contains(html, fmt::format("<td>{:.3f}</td>", images["depth_l1_cm"].get<double>())));
    EXPECT_NEAR(images["semantic"]["miou"].get<double>(), 1.0, 1e-12);
  }
  EXPECT_TRUE(Contains(html, "<td>1.0000</td>"));  // mIoU and pixel accuracy
  EXPECT_TRUE(Contains(html, "<td>n/a</td>"));     // LPIPS without a model
  EXPECT_TRUE(Contains(html, "no LPIPS model given"));
  EXPECT_TRUE(Contains(html, FigureRowForTest("tracking time median (ms)", "20.00")));
  EXPECT_TRUE(Contains(html, FigureRowForTest("mapping iterations per second", "50.0")));
  EXPECT_TRUE(Contains(html, FigureRowForTest("Gaussians (last timeline sample)", "3100")));

  // Plots: top view (x-z), error per frame, tracking time, iterations/s, Gaussians.
  EXPECT_EQ(Count(html, "<svg class=\"plot\""), 5u);
  EXPECT_TRUE(Contains(html, "Trajectory from above (x-z plane)"));
  EXPECT_TRUE(Contains(html, "estimate (se3-aligned)"));
  EXPECT_TRUE(Contains(html, "Mapping iterations per second over time"));
  EXPECT_TRUE(Contains(html, "Gaussian count over time"));
  EXPECT_FALSE(Contains(html, "no mapping_timeline"));

  // Frames 0, 3, 6 and 9 of the 10 rendered, six images each, PNGs at most 320 px wide.
  for (int frame : {0, 3, 6, 9}) {
    EXPECT_TRUE(Contains(html, fmt::format("id=\"frame-{}\"", frame))) << frame;
  }
  EXPECT_EQ(Count(html, "<figure class=\"frame\""), 4u);
  EXPECT_EQ(Count(html, "<img"), 24u);
  const std::vector<std::string> payloads = ImagePayloads(html);
  ASSERT_EQ(payloads.size(), 24u);
  for (const std::string& payload : payloads) {
    std::vector<std::uint8_t> png;
    ASSERT_TRUE(DecodeBase64(payload, &png));
    ASSERT_GE(png.size(), 8u);
    EXPECT_EQ(std::vector<std::uint8_t>(png.begin(), png.begin() + 8),
              (std::vector<std::uint8_t>{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'}));
    const cv::Mat image = cv::imdecode(png, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty());
    EXPECT_EQ(image.cols, 320);
    EXPECT_EQ(image.rows, 192);
  }
  EXPECT_TRUE(Contains(html, "depth 1.50 m"));  // one scale over both depth images
  EXPECT_TRUE(Contains(html, "1.60 m"));

  // Self-contained: no resource of the network, no script.
  EXPECT_FALSE(Contains(html, "http://"));
  EXPECT_FALSE(Contains(html, "https://"));
  EXPECT_FALSE(Contains(html, "<script"));
  EXPECT_FALSE(Contains(html, "<link"));
}

TEST_F(HtmlReportTest, EveryTextIsEscaped) {
  const std::unique_ptr<Dataset> dataset = OpenTestDataset();
  const RunFolder run = RunFolder::Read(run_dir_);
  nlohmann::json metrics = EvaluateRun(run, *dataset).metrics;
  metrics["warnings"].push_back("<img src=x onerror=alert(1)>");
  metrics["images"]["</table><b>"] = {{"note", "\"quoted\" & <b>bold</b>"}};
  HtmlReportOptions options;
  options.title = "<script>alert('title')</script> & \"more\"";
  options.max_image_frames = 1;
  const std::string html = BuildHtmlReport(run, *dataset, metrics, options);
  EXPECT_FALSE(Contains(html, "<script"));
  EXPECT_FALSE(Contains(html, "<b>"));
  EXPECT_FALSE(Contains(html, "<img src=x"));
  EXPECT_EQ(Count(html, "<img"), 6u);
  EXPECT_EQ(
      Count(html, "&lt;script&gt;alert(&#39;title&#39;)&lt;/script&gt; &amp; &quot;more&quot;"),
      2u);  // <title> and <h1>
  EXPECT_TRUE(Contains(html, "&lt;img src=x onerror=alert(1)&gt;"));
  EXPECT_TRUE(Contains(html, "&lt;/table&gt;&lt;b&gt;"));
  EXPECT_TRUE(Contains(html, "&quot;quoted&quot; &amp; &lt;b&gt;bold&lt;/b&gt;"));
}

TEST_F(HtmlReportTest, MissingGroundTruthRendersAndTimingAreSaidNotFatal) {
  fs::remove_all(run_dir_ / "renders");
  fs::remove(run_dir_ / "timing.json");
  const WithoutGroundTruth dataset(OpenTestDataset());
  const RunFolder run = RunFolder::Read(run_dir_);
  const std::string html = BuildHtmlReport(run, dataset, nlohmann::json());
  EXPECT_TRUE(Contains(html, "No metrics were given"));
  EXPECT_TRUE(Contains(html, "The dataset has no ground truth"));
  EXPECT_TRUE(Contains(html, "no renders/ folder"));
  EXPECT_TRUE(Contains(html, "no timing.json"));
  EXPECT_TRUE(Contains(html, "<td>n/a of n/a</td>"));
  EXPECT_FALSE(Contains(html, "<td>0.000</td>"));
  // The estimate alone, as it is; no error plot.
  EXPECT_EQ(Count(html, "<svg class=\"plot\""), 1u);
  EXPECT_TRUE(Contains(html, "Trajectory from above"));
  EXPECT_FALSE(Contains(html, "aligned)"));
  EXPECT_EQ(Count(html, "<img"), 0u);
  for (const char* section :
       {"id=\"metrics\"", "id=\"trajectory\"", "id=\"timing\"", "id=\"images\""}) {
    EXPECT_TRUE(Contains(html, section)) << section;
  }
}

TEST_F(HtmlReportTest, PartialRendersAndTimingShowWhatThereIs) {
  fs::remove_all(run_dir_ / "renders");
  fs::create_directories(run_dir_ / "renders");
  for (int frame : {2, 7}) {
    WriteRgbImage(run_dir_ / "renders" / fmt::format("rgb_{}.png", frame),
                  cv::Mat(kReportHeight, kReportWidth, CV_8UC3, cv::Scalar(90, 90, 90)));
  }
  // Files that are not renders of a frame of the dataset are no frames.
  WriteRgbImage(run_dir_ / "renders" / "rgb_99.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar(1)));
  std::ofstream(run_dir_ / "renders" / "notes.txt") << "rgb_5.png\n";
  WriteTiming(R"({"tracking_ms": [12, 14]})");
  const std::unique_ptr<Dataset> dataset = OpenTestDataset();
  const RunFolder run = RunFolder::Read(run_dir_);
  const std::string html = BuildHtmlReport(run, *dataset, EvaluateRun(run, *dataset).metrics);
  EXPECT_EQ(Count(html, "<figure class=\"frame\""), 2u);
  EXPECT_TRUE(Contains(html, "id=\"frame-2\""));
  EXPECT_TRUE(Contains(html, "id=\"frame-7\""));
  // Per frame: the RGB render and the dataset's RGB, depth and semantics.
  EXPECT_EQ(Count(html, "<img"), 8u);
  EXPECT_EQ(Count(html, "no depth render"), 2u);
  EXPECT_EQ(Count(html, "no semantic render"), 2u);
  EXPECT_TRUE(Contains(html, "no mapping_timeline"));
  EXPECT_EQ(Count(html, "<svg class=\"plot\""), 3u);  // top view, errors, tracking time
}

TEST_F(HtmlReportTest, MalformedInputIsAnErrorNamingIt) {
  WriteTiming(R"({"mapping_timeline": {"seconds": 1}})");
  EXPECT_ERROR_MENTIONS(RunFolder::Read(run_dir_), "timing.json", "'mapping_timeline'",
                        "expected an array");
  WriteTiming(R"({"mapping_timeline": [{"seconds": 1, "frames": 2, "keyframes": 1,
                                        "iterations": 5}]})");
  EXPECT_ERROR_MENTIONS(RunFolder::Read(run_dir_), "timing.json", "entry 0", "'gaussians'");
  WriteTiming(R"({"mapping_timeline": [{"seconds": 1, "frames": 2, "keyframes": 1,
                                        "gaussians": -4, "iterations": 5}]})");
  EXPECT_ERROR_MENTIONS(RunFolder::Read(run_dir_), "timing.json", "'gaussians' is -4",
                        "non-negative number");
  WriteTiming(R"({"mapping_timeline": [
      {"seconds": 2, "frames": 2, "keyframes": 1, "gaussians": 4, "iterations": 5},
      {"seconds": 1, "frames": 3, "keyframes": 1, "gaussians": 4, "iterations": 9}]})");
  EXPECT_ERROR_MENTIONS(RunFolder::Read(run_dir_), "timing.json", "entry 1", "time order");
  WriteTiming(R"({"mapping_timeline": [3]})");
  EXPECT_ERROR_MENTIONS(RunFolder::Read(run_dir_), "timing.json", "entry 0", "expected an object");

  WriteTiming(R"({"mapping_timeline": []})");
  const RunFolder run = RunFolder::Read(run_dir_);
  EXPECT_TRUE(run.timing()->mapping_timeline.empty());
  const std::unique_ptr<Dataset> dataset = OpenTestDataset();
  nlohmann::json metrics = EvaluateRun(run, *dataset).metrics;
  metrics["trajectory"]["ate_cm"]["rmse"] = "small";
  EXPECT_ERROR_MENTIONS(BuildHtmlReport(run, *dataset, metrics), "metrics.json",
                        "'trajectory.ate_cm.rmse'", "expected a number");
  EXPECT_ERROR_MENTIONS(BuildHtmlReport(run, *dataset, nlohmann::json::array()), "metrics.json",
                        "expected a JSON object");
  HtmlReportOptions options;
  options.max_image_width = 0;
  EXPECT_ERROR_MENTIONS(BuildHtmlReport(run, *dataset, {}, options), "max_image_width");
  // A render that exists but does not decode names its file.
  std::ofstream(run_dir_ / "renders" / "rgb_0.png") << "not a png";
  EXPECT_ERROR_MENTIONS(BuildHtmlReport(run, *dataset, {}), "rgb_0.png");
}

}  // namespace
}  // namespace rgbds
