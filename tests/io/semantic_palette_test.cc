#include "rgbds/io/semantic_palette.h"

#include <set>

#include <gtest/gtest.h>

#include "io_test_support.h"

namespace rgbds {
namespace {

using test::TempDir;
using test::WriteText;

double ColourDistance(const std::array<std::uint8_t, 3>& a, const std::array<std::uint8_t, 3>& b) {
  double sum = 0.0;
  for (int c = 0; c < 3; ++c) sum += (a[c] - b[c]) * (a[c] - b[c]);
  return std::sqrt(sum);
}

TEST(SemanticPalette, DefaultIsDeterministicDistinctAndVoidBlack) {
  const SemanticPalette palette = SemanticPalette::Default();
  EXPECT_EQ(palette.size(), 256);
  EXPECT_EQ(palette.Color(0), (std::array<std::uint8_t, 3>{0, 0, 0}));
  // The PASCAL VOC colour map.
  EXPECT_EQ(palette.Color(1), (std::array<std::uint8_t, 3>{128, 0, 0}));
  EXPECT_EQ(palette.Color(2), (std::array<std::uint8_t, 3>{0, 128, 0}));
  EXPECT_EQ(palette.Color(15), (std::array<std::uint8_t, 3>{192, 128, 128}));
  std::set<std::array<std::uint8_t, 3>> colours;
  for (int id = 0; id < palette.size(); ++id) colours.insert(palette.Color(id));
  EXPECT_EQ(colours.size(), 256u);
  // The first 40 classes (NYU40-sized label sets) stay far apart.
  double closest = 1e9;
  for (int a = 1; a <= 40; ++a) {
    for (int b = a + 1; b <= 40; ++b) {
      closest = std::min(closest, ColourDistance(palette.Color(a), palette.Color(b)));
    }
  }
  EXPECT_GE(closest, 64.0);
  EXPECT_EQ(SemanticPalette::Default(10).Color(7), palette.Color(7));
}

TEST(SemanticPalette, IdsBeyondThePaletteGetGeneratedColours) {
  const SemanticPalette palette = SemanticPalette::Default(8);
  EXPECT_EQ(palette.Color(300), SemanticPalette::Default(400).Color(300));
  EXPECT_NE(palette.Color(300), palette.Color(301));
  EXPECT_RGBDS_ERROR(palette.at(8), "semantic class id 8 is not in the palette");
}

TEST(SemanticPalette, SetGrowsAndKeepsNames) {
  SemanticPalette palette = SemanticPalette::Default(4);
  palette.Set(10, {1, 2, 3}, "chair");
  EXPECT_EQ(palette.size(), 11);
  EXPECT_EQ(palette.at(10).name, "chair");
  EXPECT_EQ(palette.Color(10), (std::array<std::uint8_t, 3>{1, 2, 3}));
  EXPECT_EQ(palette.Color(7), SemanticPalette::Default().Color(7));
}

TEST(SemanticPalette, SaveLoadRoundTrip) {
  TempDir dir;
  SemanticPalette palette = SemanticPalette::Default(12);
  palette.Set(3, {10, 20, 30}, "wall plug");
  palette.Set(5, {255, 0, 7}, "floor");
  palette.Save(dir / "semantic_palette.txt");
  const SemanticPalette loaded = SemanticPalette::Load(dir / "semantic_palette.txt");
  ASSERT_EQ(loaded.size(), palette.size());
  for (int id = 0; id < palette.size(); ++id) {
    EXPECT_EQ(loaded.at(id).rgb, palette.at(id).rgb) << id;
    EXPECT_EQ(loaded.at(id).name, palette.at(id).name) << id;
  }
}

TEST(SemanticPalette, LoadFillsUnlistedIdsWithDefaults) {
  TempDir dir;
  WriteText(dir / "p.txt", "# id r g b name\n2 9 8 7 sofa\n\n5 1 1 1\n");
  const SemanticPalette palette = SemanticPalette::Load(dir / "p.txt");
  EXPECT_EQ(palette.size(), 6);
  EXPECT_EQ(palette.Color(2), (std::array<std::uint8_t, 3>{9, 8, 7}));
  EXPECT_EQ(palette.at(2).name, "sofa");
  EXPECT_EQ(palette.Color(4), SemanticPalette::Default().Color(4));
  EXPECT_EQ(palette.Color(0), (std::array<std::uint8_t, 3>{0, 0, 0}));
}

TEST(SemanticPalette, LoadErrorsNameFileAndLine) {
  TempDir dir;
  WriteText(dir / "short.txt", "1 2 3 4\n2 3 4\n");
  EXPECT_RGBDS_ERROR(SemanticPalette::Load(dir / "short.txt"), "short.txt:2: found 3 fields");
  WriteText(dir / "range.txt", "1 2 300 4\n");
  EXPECT_RGBDS_ERROR(SemanticPalette::Load(dir / "range.txt"), "range.txt:1: colour channel '300'");
  WriteText(dir / "id.txt", "-1 2 3 4\n");
  EXPECT_RGBDS_ERROR(SemanticPalette::Load(dir / "id.txt"), "id.txt:1: class id '-1'");
  EXPECT_RGBDS_ERROR(SemanticPalette::Load(dir / "absent.txt"), "absent.txt does not exist");
}

TEST(SemanticPalette, ColorizeEightAndSixteenBitIds) {
  SemanticPalette palette = SemanticPalette::Default();
  palette.Set(3, {1, 2, 3});
  cv::Mat ids16 = (cv::Mat_<std::uint16_t>(2, 2) << 0, 3, 1, 1000);
  const cv::Mat colours = palette.Colorize(ids16);
  ASSERT_EQ(colours.type(), CV_8UC3);
  EXPECT_EQ(colours.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(colours.at<cv::Vec3b>(0, 1), cv::Vec3b(1, 2, 3));
  EXPECT_EQ(colours.at<cv::Vec3b>(1, 0), cv::Vec3b(128, 0, 0));
  const std::array<std::uint8_t, 3> far = palette.Color(1000);
  EXPECT_EQ(colours.at<cv::Vec3b>(1, 1), cv::Vec3b(far[0], far[1], far[2]));

  cv::Mat ids8 = (cv::Mat_<std::uint8_t>(1, 2) << 3, 2);
  const cv::Mat colours8 = palette.Colorize(ids8);
  EXPECT_EQ(colours8.at<cv::Vec3b>(0, 0), cv::Vec3b(1, 2, 3));
  EXPECT_EQ(colours8.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 128, 0));

  EXPECT_RGBDS_ERROR(palette.Colorize(cv::Mat(2, 2, CV_32FC1)), "CV_16UC1 or CV_8UC1");
}

}  // namespace
}  // namespace rgbds
