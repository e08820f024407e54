#include "rgbds/core/settings.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// ORB-SLAM3's own TUM1.yaml (File.version 1.0), abridged to the keys RGB-D uses plus its viewer
// keys.
const char* kOrbSlam3Tum1 = R"(%YAML:1.0

#--------------------------------------------------------------------------------------------
# System config
#--------------------------------------------------------------------------------------------
File.version: "1.0"
Camera.type: "PinHole"
Camera1.fx: 517.306408
Camera1.fy: 516.469215
Camera1.cx: 318.643040
Camera1.cy: 255.313989
Camera1.k1: 0.262383
Camera1.k2: -0.953104
Camera1.p1: -0.005358
Camera1.p2: 0.002628
Camera1.k3: 1.163314
Camera.width: 640
Camera.height: 480
Camera.fps: 30
Camera.RGB: 1
Stereo.ThDepth: 40.0
Stereo.b: 0.07732
RGBD.DepthMapFactor: 5000.0
ORBextractor.nFeatures: 1000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7
Viewer.KeyFrameSize: 0.05
Viewer.KeyFrameLineWidth: 1.0
Viewer.ViewpointF: 500.0
)";

// Replaces the line starting with `key:` (or appends when `value` names a new key).
std::string WithLine(const std::string& text, const std::string& key, const std::string& line) {
  std::string out;
  std::istringstream in(text);
  std::string current;
  bool replaced = false;
  while (std::getline(in, current)) {
    if (current.rfind(key + ":", 0) == 0) {
      if (!line.empty()) out += line + "\n";
      replaced = true;
    } else {
      out += current + "\n";
    }
  }
  if (!replaced && !line.empty()) out += line + "\n";
  return out;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseSettings(text, "bad.yaml");
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

TEST(Settings, ReadsOrbSlam3FileUnchanged) {
  const Settings settings = ParseSettings(kOrbSlam3Tum1, "TUM1.yaml");
  ASSERT_TRUE(settings.has_camera);
  const PinholeCamera& camera = settings.camera.camera;
  EXPECT_EQ(camera.width(), 640);
  EXPECT_EQ(camera.height(), 480);
  EXPECT_DOUBLE_EQ(camera.fx(), 517.306408);
  EXPECT_DOUBLE_EQ(camera.fy(), 516.469215);
  EXPECT_DOUBLE_EQ(camera.cx(), 318.643040);
  EXPECT_DOUBLE_EQ(camera.cy(), 255.313989);
  EXPECT_DOUBLE_EQ(camera.distortion().k1, 0.262383);
  EXPECT_DOUBLE_EQ(camera.distortion().k3, 1.163314);
  EXPECT_DOUBLE_EQ(settings.camera.fps, 30.0);
  EXPECT_TRUE(settings.camera.rgb_order);
  EXPECT_DOUBLE_EQ(settings.rgbd.depth_map_factor, 5000.0);
  EXPECT_DOUBLE_EQ(settings.rgbd.th_depth, 40.0);
  EXPECT_DOUBLE_EQ(settings.rgbd.baseline, 0.07732);
  EXPECT_EQ(settings.orb.n_features, 1000);
  EXPECT_EQ(settings.orb.n_levels, 8);
  EXPECT_EQ(settings.orb.min_th_fast, 7);
  EXPECT_TRUE(settings.warnings.empty()) << settings.warnings.front();
  // Defaults of this project's sections.
  EXPECT_EQ(settings.gaussian.pyramid_levels, 3);
  EXPECT_DOUBLE_EQ(settings.gaussian.lambda_rgb, 0.2);
  EXPECT_EQ(settings.gaussian.keyframe_image_cache_mb, 1024);
  EXPECT_EQ(settings.dataset.layout, "auto");
  EXPECT_DOUBLE_EQ(settings.eval.max_time_difference, 0.02);
  EXPECT_EQ(settings.eval.protocol, "");  // every-5 and non-keyframes side by side
  EXPECT_EQ(settings.eval.alignment, "se3");
}

TEST(Settings, RefusesAKeyGivenTwice) {
  // yaml-cpp would read the first and ignore the second: an appended override would do nothing.
  const std::string error =
      ErrorOf(std::string(kOrbSlam3Tum1) + "Gaussian.seedStride: 2\nGaussian.seedStride: 4\n");
  EXPECT_NE(error.find("key 'Gaussian.seedStride' is given a second time"), std::string::npos)
      << error;
  EXPECT_NE(error.find("first on line"), std::string::npos) << error;
}

TEST(Settings, ReadsProjectSectionsAndRescale) {
  std::string text = kOrbSlam3Tum1;
  text +=
      "Camera.newWidth: 320\nCamera.newHeight: 240\nDataset.layout: \"tum\"\n"
      "Dataset.maxTimeDifference: 0.03\nGaussian.pyramidLevels: 2\nGaussian.useSemantic: 0\n"
      "Gaussian.lambdaRgb: 0.3\nEval.protocol: \"non-keyframes\"\nEval.alignment: \"sim3\"\n"
      "Eval.rpeDistanceDelta: 0.5\nEval.rpeAllPairs: 1\nEval.lpipsModel: \"lpips.onnx\"\n"
      "Gaussian.keyframeImageCacheMB: 100\nGaussian.exposure: \"channel\"\n"
      "Gaussian.maxKeyframeLag: 0\n";
  const Settings settings = ParseSettings(text, "x.yaml");
  EXPECT_EQ(settings.gaussian.max_keyframe_lag, 0);
  EXPECT_EQ(ParseSettings(kOrbSlam3Tum1, "x.yaml").gaussian.max_keyframe_lag, 2);
  EXPECT_EQ(settings.gaussian.exposure, "channel");
  EXPECT_EQ(ParseSettings(kOrbSlam3Tum1, "x.yaml").gaussian.exposure, "off");  // the default
  EXPECT_EQ(settings.dataset.layout, "tum");
  EXPECT_DOUBLE_EQ(settings.dataset.max_time_difference, 0.03);
  EXPECT_EQ(settings.gaussian.pyramid_levels, 2);
  EXPECT_FALSE(settings.gaussian.use_semantic);
  EXPECT_DOUBLE_EQ(settings.gaussian.lambda_rgb, 0.3);
  EXPECT_EQ(settings.gaussian.keyframe_image_cache_mb, 100);
  EXPECT_EQ(settings.eval.protocol, "non-keyframes");
  EXPECT_EQ(settings.eval.alignment, "sim3");
  EXPECT_DOUBLE_EQ(settings.eval.rpe_distance_delta, 0.5);
  EXPECT_TRUE(settings.eval.rpe_all_pairs);
  EXPECT_EQ(settings.eval.lpips_model, "lpips.onnx");
  const PinholeCamera effective = settings.camera.EffectiveCamera();
  EXPECT_EQ(effective.width(), 320);
  EXPECT_DOUBLE_EQ(effective.fx(), 517.306408 / 2);
}

TEST(Settings, ReadsTheLearningRates) {
  const Settings defaults = ParseSettings(kOrbSlam3Tum1, "x.yaml");
  EXPECT_DOUBLE_EQ(defaults.gaussian.position_lr, 1.6e-4);  // 3DGS's rates by default
  EXPECT_DOUBLE_EQ(defaults.gaussian.opacity_lr, 5e-2);
  const Settings settings = ParseSettings(
      std::string(kOrbSlam3Tum1) +
          "Gaussian.positionLr: 3e-4\nGaussian.positionLrFinal: 3e-6\n"
          "Gaussian.positionLrSteps: 5000\nGaussian.radiusLr: 0.01\nGaussian.opacityLr: 0.1\n"
          "Gaussian.colourLr: 0.005\nGaussian.shRestLr: 0.0002\nGaussian.semanticLr: 0.004\n",
      "x.yaml");
  const GaussianOptions& gaussian = settings.gaussian;
  EXPECT_DOUBLE_EQ(gaussian.position_lr, 3e-4);
  EXPECT_DOUBLE_EQ(gaussian.position_lr_final, 3e-6);
  EXPECT_EQ(gaussian.position_lr_steps, 5000);
  EXPECT_DOUBLE_EQ(gaussian.radius_lr, 0.01);
  EXPECT_DOUBLE_EQ(gaussian.opacity_lr, 0.1);
  EXPECT_DOUBLE_EQ(gaussian.colour_lr, 0.005);
  EXPECT_DOUBLE_EQ(gaussian.sh_rest_lr, 0.0002);
  EXPECT_DOUBLE_EQ(gaussian.semantic_lr, 0.004);
}

TEST(Settings, ReadsTheTrackingKeys) {
  const Settings defaults = ParseSettings(kOrbSlam3Tum1, "x.yaml");
  EXPECT_FALSE(defaults.tracking.dense_depth);
  EXPECT_TRUE(defaults.tracking.depth_weights);
  EXPECT_TRUE(defaults.tracking.adaptive_depth_noise);
  const Settings settings = ParseSettings(
      std::string(kOrbSlam3Tum1) +
          "Tracking.denseDepth: true\nTracking.denseLevel: 1\nTracking.denseWeight: 0.5\n"
          "Tracking.depthWeights: false\nTracking.depthNoiseScale: 2.0\n"
          "Tracking.adaptiveDepthNoise: false\n",
      "x.yaml");
  const TrackingSettings& tracking = settings.tracking;
  EXPECT_TRUE(tracking.dense_depth);
  EXPECT_EQ(tracking.dense_level, 1);
  EXPECT_DOUBLE_EQ(tracking.dense_weight, 0.5);
  EXPECT_FALSE(tracking.depth_weights);
  EXPECT_DOUBLE_EQ(tracking.depth_noise_scale, 2.0);
  EXPECT_FALSE(tracking.adaptive_depth_noise);
}

TEST(Settings, ReadsOrbSlam2StyleKeys) {
  const char* text = R"(%YAML:1.0
Camera.fx: 535.4
Camera.fy: 539.2
Camera.cx: 320.1
Camera.cy: 247.6
Camera.k1: 0.0
Camera.width: 640
Camera.height: 480
Camera.fps: 30.0
Camera.bf: 40.0
Camera.RGB: 1
ThDepth: 40.0
DepthMapFactor: 5000.0
)";
  const Settings settings = ParseSettings(text, "TUM3.yaml");
  EXPECT_DOUBLE_EQ(settings.camera.camera.fx(), 535.4);
  EXPECT_DOUBLE_EQ(settings.rgbd.depth_map_factor, 5000.0);
  EXPECT_NEAR(settings.rgbd.baseline, 40.0 / 535.4, 1e-12);
  EXPECT_TRUE(settings.warnings.empty());
}

TEST(Settings, UnknownKeyIsAWarning) {
  const Settings settings =
      ParseSettings(std::string(kOrbSlam3Tum1) + "Gaussian.pyramidLevel: 3\n", "typo.yaml");
  ASSERT_EQ(settings.warnings.size(), 1u);
  EXPECT_NE(settings.warnings[0].find("Gaussian.pyramidLevel"), std::string::npos);
  EXPECT_NE(settings.warnings[0].find("typo.yaml"), std::string::npos);
}

TEST(Settings, AnUnknownExposureModeIsAnError) {
  const std::string error = ErrorOf(std::string(kOrbSlam3Tum1) + "Gaussian.exposure: \"auto\"\n");
  EXPECT_NE(error.find("bad.yaml"), std::string::npos) << error;
  EXPECT_NE(error.find("'Gaussian.exposure' is 'auto', expected off, global or channel"),
            std::string::npos)
      << error;
}

TEST(Settings, AKeyThatIsAListOrMapIsAnError) {
  // Found by the settings fuzzer: a complex key reached yaml-cpp's as<std::string>(), which threw
  // its own exception type past the parser.
  for (const char* text :
       {"File.version: \"1.0\"\n? [a, b]\n: 1\n", "%YAML:1.0\n? WrittenLayout: rgb/rgb_N.png\n"}) {
    const std::string error = ErrorOf(text);
    EXPECT_NE(error.find("bad.yaml:"), std::string::npos) << text;
    EXPECT_NE(error.find("a key is a list or map"), std::string::npos) << error;
  }
}

TEST(Settings, DatasetOnlyFileHasNoCamera) {
  const Settings settings = ParseSettings("Dataset.layout: \"7scenes\"\n", "d.yaml");
  EXPECT_FALSE(settings.has_camera);
  EXPECT_EQ(settings.dataset.layout, "7scenes");
}

struct BadCase {
  const char* name;
  std::string key;   // line to replace (or add)
  std::string line;  // replacement ("" deletes the key)
  std::string must_mention;
};

class SettingsErrors : public ::testing::TestWithParam<BadCase> {};

TEST_P(SettingsErrors, NameTheFileTheKeyAndTheExpectation) {
  const BadCase& bad = GetParam();
  const std::string message = ErrorOf(WithLine(kOrbSlam3Tum1, bad.key, bad.line));
  ASSERT_FALSE(message.empty()) << bad.name << ": no error";
  EXPECT_NE(message.find("bad.yaml"), std::string::npos) << message;
  EXPECT_NE(message.find(bad.must_mention), std::string::npos) << message;
  EXPECT_NE(message.find("expected"), std::string::npos) << message;
}

INSTANTIATE_TEST_SUITE_P(
    Corpus, SettingsErrors,
    ::testing::Values(
        BadCase{"missing_fx", "Camera1.fx", "", "Camera1.fx"},
        BadCase{"missing_width", "Camera.width", "", "Camera.width"},
        BadCase{"missing_depth_factor", "RGBD.DepthMapFactor", "", "RGBD.DepthMapFactor"},
        BadCase{"fx_not_a_number", "Camera1.fx", "Camera1.fx: abc", "Camera1.fx"},
        BadCase{"fx_quoted", "Camera1.fx", "Camera1.fx: \"517.3\"", "Camera1.fx"},
        BadCase{"width_float", "Camera.width", "Camera.width: 640.0", "integer"},
        BadCase{"features_float", "ORBextractor.nFeatures", "ORBextractor.nFeatures: 1000.5",
                "ORBextractor.nFeatures"},
        BadCase{"negative_fx", "Camera1.fx", "Camera1.fx: -517.3", "fx"},
        BadCase{"zero_depth_factor", "RGBD.DepthMapFactor", "RGBD.DepthMapFactor: 0.0",
                "RGBD.DepthMapFactor"},
        BadCase{"nan_fy", "Camera1.fy", "Camera1.fy: .nan", "Camera1.fy"},
        BadCase{"bad_rgb", "Camera.RGB", "Camera.RGB: 2", "Camera.RGB"},
        BadCase{"bad_type", "Camera.type", "Camera.type: \"KannalaBrandt8\"", "Camera.type"},
        BadCase{"bad_version", "File.version", "File.version: \"2.0\"", "File.version"},
        BadCase{"bad_scale_factor", "ORBextractor.scaleFactor", "ORBextractor.scaleFactor: 1.0",
                "scaleFactor"},
        BadCase{"min_above_ini", "ORBextractor.minThFAST", "ORBextractor.minThFAST: 30",
                "minThFAST"},
        BadCase{"bad_layout", "Dataset.layout", "Dataset.layout: \"kitti\"", "Dataset.layout"},
        BadCase{"bad_levels", "Gaussian.pyramidLevels", "Gaussian.pyramidLevels: 0",
                "Gaussian.pyramidLevels"},
        BadCase{"bad_bool", "Gaussian.useDepth", "Gaussian.useDepth: maybe", "Gaussian.useDepth"},
        BadCase{"negative_depth_weight", "Gaussian.depthWeight", "Gaussian.depthWeight: -0.5",
                "Gaussian.depthWeight"},
        BadCase{"zero_seed_stride", "Gaussian.seedStride", "Gaussian.seedStride: 0",
                "Gaussian.seedStride"},
        BadCase{"negative_keyframe_lag", "Gaussian.maxKeyframeLag", "Gaussian.maxKeyframeLag: -1",
                "Gaussian.maxKeyframeLag"},
        BadCase{"zero_image_cache", "Gaussian.keyframeImageCacheMB",
                "Gaussian.keyframeImageCacheMB: 0", "Gaussian.keyframeImageCacheMB"},
        BadCase{"negative_image_cache", "Gaussian.keyframeImageCacheMB",
                "Gaussian.keyframeImageCacheMB: -5", "Gaussian.keyframeImageCacheMB"},
        BadCase{"no_keyframe_rule", "Gaussian.keyframeEvery", "Gaussian.keyframeEvery: 0",
                "keyframeEvery"},
        BadCase{"zero_position_lr", "Gaussian.positionLr", "Gaussian.positionLr: 0",
                "'Gaussian.positionLr' is 0, expected a learning rate"},
        BadCase{"negative_opacity_lr", "Gaussian.opacityLr", "Gaussian.opacityLr: -0.1",
                "'Gaussian.opacityLr' is -0.1"},
        BadCase{"zero_lr_steps", "Gaussian.positionLrSteps", "Gaussian.positionLrSteps: 0",
                "'Gaussian.positionLrSteps' is 0"},
        BadCase{"bad_protocol", "Eval.protocol", "Eval.protocol: \"every-0\"", "Eval.protocol"},
        BadCase{"bad_alignment", "Eval.alignment", "Eval.alignment: \"affine\"", "Eval.alignment"},
        BadCase{"negative_rpe_delta", "Eval.rpeFrameDelta", "Eval.rpeFrameDelta: -1",
                "Eval.rpeFrameDelta"},
        BadCase{"list_value", "Camera1.cx", "Camera1.cx: [1, 2]", "Camera1.cx"},
        BadCase{"half_rescale", "Camera.newWidth", "Camera.newWidth: 320", "newWidth"}),
    [](const ::testing::TestParamInfo<BadCase>& param_info) {
      return std::string(param_info.param.name);
    });

TEST(Settings, SyntaxErrorAndMissingFileNameTheFile) {
  EXPECT_NE(ErrorOf("Camera1.fx: [1, 2\n").find("bad.yaml"), std::string::npos);
  EXPECT_NE(ErrorOf("").find("empty"), std::string::npos);
  try {
    LoadSettings("/nonexistent/settings.yaml");
    FAIL() << "expected rgbds::Error";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent/settings.yaml"), std::string::npos);
  }
}

TEST(Settings, EveryShippedConfigParsesWithoutWarnings) {
  const std::filesystem::path config_dir = std::filesystem::path(RGBDS_SOURCE_DIR) / "config";
  int count = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(config_dir)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const Settings settings = LoadSettings(entry.path());
    EXPECT_TRUE(settings.has_camera);
    EXPECT_TRUE(settings.warnings.empty()) << settings.warnings.front();
    ++count;
  }
  EXPECT_GE(count, 8);
}

}  // namespace
}  // namespace rgbds
