// Tests of the text files the synthetic sequence writes (private header of src/synth).
#include "sequence_writer.h"

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/settings.h"

namespace rgbds::synth {
namespace {

std::vector<std::string> NonCommentLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream stream(text);
  for (std::string line; std::getline(stream, line);) {
    if (!line.empty() && line[0] != '#') lines.push_back(line);
  }
  return lines;
}

TEST(SynthSettings, ConfigFileIsTheSettingsOfTheDefaultSequence) {
  const SyntheticOptions options;
  const std::string generated = SettingsYamlText(options, SyntheticCamera(options));
  std::ifstream file(std::string(RGBDS_SOURCE_DIR) + "/config/synthetic.yaml");
  ASSERT_TRUE(file.good()) << "config/synthetic.yaml is missing";
  std::ostringstream config;
  config << file.rdbuf();
  EXPECT_EQ(NonCommentLines(config.str()), NonCommentLines(generated))
      << "regenerate config/synthetic.yaml from settings.yaml of `rgbds_slam synth`";
  EXPECT_NO_THROW(ParseSettings(config.str(), "config/synthetic.yaml"));
}

TEST(SynthSettings, MarksTheFolderAndKeepsRealsReal) {
  SyntheticOptions options;
  options.width = 641;  // cx = 320: still written as a real
  options.height = 361;
  const std::string text = SettingsYamlText(options, SyntheticCamera(options));
  EXPECT_EQ(NonCommentLines(text).front(), "%YAML:1.0");
  EXPECT_NE(text.find(kSettingsMarker), std::string::npos);
  EXPECT_NE(text.find("Camera1.fx: 320.5\n"), std::string::npos) << text;
  EXPECT_NE(text.find("Camera1.cx: 320.0\n"), std::string::npos) << text;
  EXPECT_NE(text.find("Camera1.cy: 180.0\n"), std::string::npos) << text;
  const Settings settings = ParseSettings(text, "generated");
  EXPECT_EQ(settings.camera.camera.width(), 641);
  EXPECT_DOUBLE_EQ(settings.camera.camera.cy(), 180.0);
}

TEST(SynthSettings, FeatureBudgetFollowsTheImageSize) {
  const auto features = [](int width, int height) {
    SyntheticOptions options;
    options.width = width;
    options.height = height;
    const std::string text = SettingsYamlText(options, SyntheticCamera(options));
    const std::size_t at = text.find("ORBextractor.nFeatures: ");
    return std::stoi(text.substr(at + std::string("ORBextractor.nFeatures: ").size()));
  };
  EXPECT_EQ(features(640, 480), 1000);
  EXPECT_GT(features(1200, 680), 1500);  // Replica's ORB-SLAM3 setting is 1600
  EXPECT_LT(features(320, 240), 1000);
}

TEST(SynthTrajectoryText, RoundTripsEveryBit) {
  const std::vector<Pose> poses = SyntheticTrajectory(SyntheticOptions());
  std::istringstream text(MatrixTrajectoryText(poses));
  for (const Pose& pose : poses) {
    for (int k = 0; k < 16; ++k) {
      double value = 0.0;
      ASSERT_TRUE(text >> value);
      EXPECT_EQ(value, pose.matrix()(k / 4, k % 4));  // row-major, exact
    }
  }
  double extra = 0.0;
  EXPECT_FALSE(text >> extra);
}

}  // namespace
}  // namespace rgbds::synth
