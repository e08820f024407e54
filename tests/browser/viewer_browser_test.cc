// The map viewer in a real browser: headless Chromium (SwiftShader's WebGL2, no GPU needed) loads
// the page `rgbds_slam view` serves for a small synthetic run and is driven as a user would:
// the map is drawn, the semantic switch changes the picture to class colours, "go to keyframe 0"
// renders the keyframe's view with a PSNR against its image as good as the CPU rasterizer's, the
// static export works from another web server, and no console error or warning is logged.
//
//   rgbds_viewer_browser_test --rgbds_slam=BINARY --work=DIR [gtest options]
//
// The run is made once (synth + map at the ground-truth poses) in DIR. Every test skips where
// Chromium is absent (tools/install_deps.sh --browser installs it).

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "headless_chromium.h"
#include "rgbds/core/binary_file.h"
#include "rgbds/io/dataset.h"
#include "rgbds/viewer/viewer_server.h"
#include "rgbds/viewer/viewer_site.h"

// Last: it includes <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace rgbds::viewer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::HeadlessChromium;

std::string g_rgbds_slam;
fs::path g_work;

// The bounds, from the runs of this test on the synthetic map (see docs/user-guide.md "Viewing a
// run"). The page's keyframe view against the keyframe's image, relative to the CPU rasterizer's
// render of the same keyframe against it: the page renders the same map, so it may lose little
// (measured 2026-12-24: 25.90 dB against the CPU's 25.98, a 0.08 dB loss; the bound leaves
// 0.22 dB for another GL implementation's blending).
constexpr double kMaxPsnrLossAgainstCpuDb = 0.3;
// The page's render against the CPU rasterizer's (8-bit colours, 8-bit opacity in the .splat
// file, the GPU's blending order and precision): measured 43.3 dB; a 3.3 dB margin. A page that
// drew the splats a pixel off, with the wrong radius or blending order, falls far below it.
constexpr double kMinPsnrAgainstCpuRenderDb = 40.0;

int RunCommand(const std::string& command, const fs::path& log) {
  return std::system(fmt::format("{} > '{}' 2>&1", command, log.string()).c_str());
}

// The whole file ("" when it cannot be read).
std::string ReadText(const fs::path& path) {
  std::ifstream file(path);
  return std::string((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
}

std::string Tail(const fs::path& path) {
  const std::string all = ReadText(path);
  return all.size() > 2000 ? all.substr(all.size() - 2000) : all;
}

// The 8-bit RGBA pixels of a page hook's {width, height, rgba} (rgba an array or base64) as an
// RGB image.
cv::Mat PixelsOf(const json& value) {
  const int width = value.at("width"), height = value.at("height");
  std::vector<unsigned char> rgba;
  const json& data = value.at("rgba");
  if (data.is_string()) {
    rgba = testing::DecodeBase64(data.get<std::string>());
  } else {
    rgba = data.get<std::vector<unsigned char>>();
  }
  EXPECT_EQ(rgba.size(), static_cast<std::size_t>(width) * height * 4);
  rgba.resize(static_cast<std::size_t>(width) * height * 4);
  cv::Mat image(height, width, CV_8UC4, rgba.data());
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_RGBA2RGB);
  return rgb;
}

cv::Mat ReadRgb(const fs::path& path) {
  const cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  EXPECT_FALSE(bgr.empty()) << path;
  cv::Mat rgb;
  if (!bgr.empty()) cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

// The share of pixels farther than 30 (max channel difference) from the image's top-left pixel:
// how much of a canvas is not background.
double ForegroundShare(const cv::Mat& rgb) {
  const cv::Vec3b background = rgb.at<cv::Vec3b>(0, 0);
  std::size_t foreground = 0;
  for (int y = 0; y < rgb.rows; ++y) {
    for (int x = 0; x < rgb.cols; ++x) {
      const cv::Vec3b p = rgb.at<cv::Vec3b>(y, x);
      int difference = 0;
      for (int c = 0; c < 3; ++c) difference = std::max(difference, std::abs(p[c] - background[c]));
      if (difference > 30) ++foreground;
    }
  }
  return static_cast<double>(foreground) / static_cast<double>(rgb.total());
}

class ViewerBrowserTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::ChromiumOptions options;
    if (!HeadlessChromium::Available(options, &skip_reason_)) return;
    run_dir_ = g_work / "run";
    dataset_dir_ = g_work / "synth";
    // A run folder of an earlier test suite run is reused only when the same binary made it
    // (its checksum is stamped beside it): an older binary's map would test an older renderer.
    const fs::path stamp = g_work / "run.binary";
    const std::string binary_id = fmt::format("{:016x}", Fnv1a64OfFile(g_rgbds_slam));
    if (fs::exists(run_dir_ / "gaussians.ply") && ReadText(stamp) == binary_id) return;
    fs::remove_all(run_dir_);
    fs::remove_all(dataset_dir_);
    fs::remove(stamp);
    fs::create_directories(g_work);
    const fs::path log = g_work / "make_run.log";
    const int synth = RunCommand(fmt::format("'{}' synth --out '{}' --frames 12 --width 160 "
                                             "--height 120 --seed 3",
                                             g_rgbds_slam, dataset_dir_.string()),
                                 log);
    ASSERT_EQ(synth, 0) << Tail(log);
    const int map = RunCommand(
        fmt::format("'{}' map --config '{}/settings.yaml' --dataset '{}' --out '{}' --poses gt "
                    "--iterations-per-keyframe 60 --final-iterations 150 --device cpu",
                    g_rgbds_slam, dataset_dir_.string(), dataset_dir_.string(), run_dir_.string()),
        log);
    ASSERT_EQ(map, 0) << Tail(log);
    std::ofstream(stamp) << binary_id;
  }

  void SetUp() override {
    if (!skip_reason_.empty()) GTEST_SKIP() << skip_reason_;
    ASSERT_TRUE(fs::exists(run_dir_ / "gaussians.ply")) << "the run was not made";
    site_.emplace(ViewerSite::Build(run_dir_));
    ViewerServerOptions options;
    options.port = 0;
    server_.emplace(options);
    server_->Start(*site_);
    browser_.emplace();
  }

  void TearDown() override {
    if (!browser_) return;
    const auto errors = browser_->Errors();
    for (const auto& message : errors) ADD_FAILURE() << "console error: " << message;
    for (const auto& message : browser_->Warnings())
      ADD_FAILURE() << "console warning: " << message;
  }

  // Opens the viewer at `url` and waits until it has drawn the map.
  void Open(const std::string& url) {
    browser_->Navigate(url);
    ASSERT_EQ(browser_->Evaluate("window.rgbdsViewer.ready.then(() => true)"), true);
  }

  // Waits until the page has drawn two more frames.
  void WaitForFrames() {
    browser_->Evaluate(
        "new Promise(r => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))");
  }

  // The part of a screenshot the main canvas covers.
  cv::Mat CanvasShot() {
    const json box = browser_->Evaluate(
        "(() => { const r = document.getElementById('view').getBoundingClientRect();"
        " return [r.left, r.top, r.width, r.height]; })()");
    const cv::Mat shot = browser_->Screenshot();
    const cv::Rect rect(static_cast<int>(std::ceil(box[0].get<double>())),
                        static_cast<int>(std::ceil(box[1].get<double>())),
                        static_cast<int>(box[2].get<double>()) - 1,
                        static_cast<int>(box[3].get<double>()) - 1);
    EXPECT_GT(rect.area(), 100 * 100) << "the canvas is tiny or hidden";
    return shot(rect & cv::Rect(0, 0, shot.cols, shot.rows)).clone();
  }

  static inline std::string skip_reason_;
  static inline fs::path run_dir_;
  static inline fs::path dataset_dir_;
  std::optional<ViewerSite> site_;
  std::optional<ViewerServer> server_;
  std::optional<HeadlessChromium> browser_;
};

TEST_F(ViewerBrowserTest, DrawsTheMapAndSwitchesToTheSemanticMap) {
  Open(server_->url());
  const json stats = browser_->Evaluate("window.rgbdsViewer.stats()");
  EXPECT_EQ(stats["gaussians"], site_->scene()["gaussians"]["count"]);
  const cv::Mat rgb = CanvasShot();
  cv::imwrite((g_work / "viewer_rgb.png").string(), [&] {
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    return bgr;
  }());
  const double rgb_share = ForegroundShare(rgb);
  EXPECT_GT(rgb_share, 0.2) << "the canvas is (nearly) blank";
  cv::Scalar mean, deviation;
  cv::meanStdDev(rgb, mean, deviation);
  EXPECT_GT(deviation[0] + deviation[1] + deviation[2], 30.0) << "the canvas is one flat colour";

  browser_->Click("#color-mode");
  EXPECT_EQ(browser_->Evaluate("window.rgbdsViewer.colorMode()"), "semantic");
  WaitForFrames();
  const cv::Mat semantic = CanvasShot();
  ASSERT_EQ(semantic.size(), rgb.size());
  cv::Mat difference;
  cv::absdiff(rgb, semantic, difference);
  const cv::Scalar mean_difference = cv::mean(difference);
  EXPECT_GT(mean_difference[0] + mean_difference[1] + mean_difference[2], 15.0)
      << "the semantic switch hardly changed the picture";

  // Most of the drawn pixels carry a class colour of the legend (blends at class borders and
  // thin Gaussians' edges do not).
  const json& classes = site_->scene()["classes"];
  ASSERT_FALSE(classes.empty());
  std::size_t drawn = 0, class_coloured = 0;
  const cv::Vec3b background = semantic.at<cv::Vec3b>(0, 0);
  for (int y = 0; y < semantic.rows; ++y) {
    for (int x = 0; x < semantic.cols; ++x) {
      const cv::Vec3b p = semantic.at<cv::Vec3b>(y, x);
      if (cv::norm(cv::Vec3i(p) - cv::Vec3i(background)) < 30) continue;
      ++drawn;
      for (const json& entry : classes) {
        const cv::Vec3i colour(entry["color"][0], entry["color"][1], entry["color"][2]);
        if (cv::norm(cv::Vec3i(p) - colour) < 40) {
          ++class_coloured;
          break;
        }
      }
    }
  }
  EXPECT_GT(static_cast<double>(class_coloured), 0.5 * static_cast<double>(drawn))
      << class_coloured << " of " << drawn << " drawn pixels carry a class colour";
  // The legend lists the scene's classes and is shown.
  EXPECT_EQ(browser_->Evaluate("(() => { const legend = document.getElementById('legend');"
                               " return legend !== null && legend.offsetParent !== null"
                               " && legend.querySelectorAll('li').length; })()"),
            classes.size());

  browser_->Click("#color-mode");
  EXPECT_EQ(browser_->Evaluate("window.rgbdsViewer.colorMode()"), "rgb");
}

TEST_F(ViewerBrowserTest, GoesToAKeyframeAndComparesItsRenderWithItsImage) {
  Open(server_->url());
  browser_->Evaluate("document.getElementById('goto-keyframe-input').value = '0'; true");
  browser_->Click("#goto-keyframe-button");
  // The panel prints the PSNR once its render and the keyframe's image are in.
  json shown;
  for (int attempt = 0; attempt < 300; ++attempt) {
    shown = browser_->Evaluate(
        "(() => { const t = document.getElementById('psnr').textContent;"
        " const m = t.match(/([0-9]+\\.[0-9]+)/); return m ? parseFloat(m[1]) : null; })()");
    if (shown.is_number()) break;
    browser_->Evaluate("new Promise(r => setTimeout(() => r(true), 100))");
  }
  ASSERT_TRUE(shown.is_number()) << "no PSNR in #psnr";
  EXPECT_EQ(browser_->Evaluate("document.getElementById('side-by-side').offsetParent !== null"),
            true);
  WaitForFrames();
  const cv::Mat shot = browser_->Screenshot();
  cv::Mat bgr;
  cv::cvtColor(shot, bgr, cv::COLOR_RGB2BGR);
  cv::imwrite((g_work / "viewer.png").string(), bgr);  // the README's screenshot

  const double psnr = browser_->Evaluate("window.rgbdsViewer.keyframePsnr(0)").get<double>();
  EXPECT_NEAR(psnr, shown.get<double>(), 0.05) << "the panel shows another PSNR";

  // The same figure from the CPU rasterizer: its render of frame 0 (keyframe 0) against the
  // dataset's frame 0.
  const json& keyframe = site_->scene()["keyframes"][0];
  ASSERT_EQ(keyframe["frame"], 0);
  const cv::Mat image = ReadRgb(dataset_dir_ / "rgb" / "rgb_0.png");
  const cv::Mat cpu_render = ReadRgb(run_dir_ / "renders" / "rgb_0.png");
  const double cpu_psnr = cv::PSNR(cpu_render, image);
  RecordProperty("viewer_keyframe_psnr_db", std::to_string(psnr));
  RecordProperty("cpu_keyframe_psnr_db", std::to_string(cpu_psnr));
  std::printf("keyframe 0 against its image: viewer %.2f dB, CPU rasterizer %.2f dB\n", psnr,
              cpu_psnr);
  EXPECT_GT(psnr, cpu_psnr - kMaxPsnrLossAgainstCpuDb);

  // The page's render and its image, pixel for pixel against the CPU's.
  const cv::Mat page_render = PixelsOf(browser_->Evaluate("window.rgbdsViewer.renderKeyframe(0)"));
  const cv::Mat page_image = PixelsOf(browser_->Evaluate("window.rgbdsViewer.keyframeImage(0)"));
  ASSERT_EQ(page_render.size(), cpu_render.size());
  ASSERT_EQ(page_image.size(), image.size());
  EXPECT_EQ(cv::norm(page_image, image, cv::NORM_INF), 0.0) << "the page's keyframe image differs";
  const double render_psnr = cv::PSNR(page_render, cpu_render);
  std::printf("keyframe 0: the page's render against the CPU rasterizer's: %.2f dB\n", render_psnr);
  EXPECT_GT(render_psnr, kMinPsnrAgainstCpuRenderDb);
  EXPECT_NEAR(cv::PSNR(page_render, image), psnr, 0.05);
}

TEST_F(ViewerBrowserTest, TheStaticExportWorksFromAnotherWebServer) {
  const fs::path exported = g_work / "export";
  site_->Export(exported);
  // A plain static file server (not ours) serving the folder.
  httplib::Server files;
  ASSERT_TRUE(files.set_mount_point("/shared/map", exported.string()));
  const int port = files.bind_to_any_port("127.0.0.1");
  ASSERT_GT(port, 0);
  std::thread thread([&files] { files.listen_after_bind(); });
  while (!files.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  Open(fmt::format("http://127.0.0.1:{}/shared/map/index.html", port));
  EXPECT_GT(ForegroundShare(CanvasShot()), 0.2);
  EXPECT_GT(browser_->Evaluate("window.rgbdsViewer.keyframePsnr(0)").get<double>(), 15.0);
  files.stop();
  thread.join();
}

}  // namespace
}  // namespace rgbds::viewer

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    const std::string argument = argv[i];
    if (argument.rfind("--rgbds_slam=", 0) == 0) rgbds::viewer::g_rgbds_slam = argument.substr(13);
    if (argument.rfind("--work=", 0) == 0) rgbds::viewer::g_work = argument.substr(7);
  }
  if (rgbds::viewer::g_rgbds_slam.empty() || rgbds::viewer::g_work.empty()) {
    std::fprintf(stderr, "usage: %s --rgbds_slam=BINARY --work=DIR [gtest options]\n", argv[0]);
    return 2;
  }
  return RUN_ALL_TESTS();
}
