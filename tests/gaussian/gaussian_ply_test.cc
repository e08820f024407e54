#include "rgbds/gaussian/gaussian_ply.h"

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// A fresh folder per test, removed afterwards.
class GaussianPlyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const ::testing::TestInfo* test = ::testing::UnitTest::GetInstance()->current_test_info();
    folder_ = std::filesystem::temp_directory_path() /
              fmt::format("rgbds_ply_{}_{}", test->name(), static_cast<long>(::getpid()));
    std::filesystem::remove_all(folder_);
    std::filesystem::create_directories(folder_);
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(folder_, ignored);
  }
  std::filesystem::path Path(const std::string& name) const { return folder_ / name; }

  std::filesystem::path folder_;
};

std::string ReadBytes(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(file), {});
}

void WriteBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << bytes;
  ASSERT_TRUE(file.good()) << path;
}

// Expects `read` to throw rgbds::Error whose message names `path` and contains `part`.
template <typename Read>
void ExpectErrorMentions(Read read, const std::filesystem::path& path, const std::string& part) {
  try {
    read();
    ADD_FAILURE() << "expected rgbds::Error for " << path;
  } catch (const Error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find(part), std::string::npos) << message << "\nexpected: " << part;
  }
}

// The float32 values of a file WriteGaussianPly wrote, vertex after vertex (65 per vertex).
std::vector<float> WrittenBody(const std::filesystem::path& path) {
  const std::string bytes = ReadBytes(path);
  const std::size_t body = bytes.find("end_header\n") + std::string("end_header\n").size();
  std::vector<float> values((bytes.size() - body) / sizeof(float));
  std::memcpy(values.data(), bytes.data() + body, values.size() * sizeof(float));
  return values;
}

// Offsets of the written layout's fields within one 65-float vertex record.
constexpr int kRecordFloats = 65;
constexpr int kDcOffset = 6;
constexpr int kRestOffset = 9;
constexpr int kOpacityOffset = 54;
constexpr int kScaleOffset = 55;
constexpr int kRotationOffset = 58;
constexpr int kSemanticOffset = 62;

// A model with every parameter distinct, so that any misplaced value shows.
GaussianModel MakeModel(int sh_degree, std::size_t count) {
  GaussianModel model(sh_degree, 100);
  model.Append(count);
  for (std::size_t i = 0; i < count; ++i) {
    const float base = static_cast<float>(i);
    model.position_x[i] = 0.1f + base;
    model.position_y[i] = -0.2f * base;
    model.position_z[i] = 1.5f + 0.25f * base;
    model.log_radius[i] = -3.0f + 0.125f * base;
    model.opacity_logit[i] = 0.7f - base;
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * i + c] = 0.3f * c - 0.1f * base;
      model.semantic[3 * i + c] = 0.1f * c + 0.05f * base;
    }
  }
  for (std::size_t k = 0; k < model.sh_rest.size(); ++k) {
    model.sh_rest[k] = 0.001f * static_cast<float>(k) - 0.2f;
  }
  return model;
}

void ExpectSameParameters(const GaussianModel& read, const GaussianModel& written) {
  EXPECT_EQ(read.sh_degree(), written.sh_degree());
  EXPECT_EQ(read.position_x, written.position_x);
  EXPECT_EQ(read.position_y, written.position_y);
  EXPECT_EQ(read.position_z, written.position_z);
  EXPECT_EQ(read.log_radius, written.log_radius);
  EXPECT_EQ(read.opacity_logit, written.opacity_logit);
  EXPECT_EQ(read.sh_dc, written.sh_dc);
  EXPECT_EQ(read.sh_rest, written.sh_rest);
  EXPECT_EQ(read.semantic, written.semantic);
}

TEST_F(GaussianPlyTest, HeaderListsTheStandardPropertiesInOrder) {
  std::string expected =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "comment sh_degree 2\n"
      "element vertex 7\n"
      "property float x\n"
      "property float y\n"
      "property float z\n"
      "property float nx\n"
      "property float ny\n"
      "property float nz\n"
      "property float f_dc_0\n"
      "property float f_dc_1\n"
      "property float f_dc_2\n";
  for (int k = 0; k < 45; ++k) expected += "property float f_rest_" + std::to_string(k) + "\n";
  expected +=
      "property float opacity\n"
      "property float scale_0\n"
      "property float scale_1\n"
      "property float scale_2\n"
      "property float rot_0\n"
      "property float rot_1\n"
      "property float rot_2\n"
      "property float rot_3\n"
      "property float sem_0\n"
      "property float sem_1\n"
      "property float sem_2\n"
      "end_header\n";
  EXPECT_EQ(GaussianPlyHeader(7, 2), expected);

  const GaussianModel model = MakeModel(2, 7);
  WriteGaussianPly(Path("map.ply"), model);
  const std::string bytes = ReadBytes(Path("map.ply"));
  EXPECT_EQ(bytes.substr(0, expected.size()), expected);
  EXPECT_EQ(bytes.size(), expected.size() + 7 * kRecordFloats * sizeof(float));
}

TEST_F(GaussianPlyTest, RoundTripDegreeZero) {
  const GaussianModel model = MakeModel(0, 5);
  WriteGaussianPly(Path("map.ply"), model);
  GaussianPlyInfo info;
  const GaussianModel read = ReadGaussianPly(Path("map.ply"), {}, &info);
  ExpectSameParameters(read, model);
  EXPECT_EQ(read.max_size(), 5u);  // default capacity: the file's count
  EXPECT_EQ(info.file_sh_degree, 0);
  EXPECT_TRUE(info.has_semantic);
  EXPECT_EQ(info.anisotropic_count, 0u);
  EXPECT_FALSE(std::filesystem::exists(Path("map.ply.tmp")));
}

TEST_F(GaussianPlyTest, RoundTripDegreeThree) {
  const GaussianModel model = MakeModel(3, 4);
  WriteGaussianPly(Path("map.ply"), model);
  GaussianPlyReadOptions options;
  options.max_size = 1000;
  const GaussianModel read = ReadGaussianPly(Path("map.ply"), options);
  ExpectSameParameters(read, model);
  EXPECT_EQ(read.max_size(), 1000u);
}

TEST_F(GaussianPlyTest, FixedFieldsOfTheStandardLayout) {
  const GaussianModel model = MakeModel(0, 2);
  WriteGaussianPly(Path("map.ply"), model);
  const std::vector<float> body = WrittenBody(Path("map.ply"));
  ASSERT_EQ(body.size(), 2u * kRecordFloats);
  for (std::size_t i = 0; i < 2; ++i) {
    const float* record = body.data() + i * kRecordFloats;
    EXPECT_EQ(record[0], model.position_x[i]);
    EXPECT_EQ(record[3], 0.0f);  // normals
    EXPECT_EQ(record[4], 0.0f);
    EXPECT_EQ(record[5], 0.0f);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(record[kDcOffset + c], model.sh_dc[3 * i + c]);
    for (int k = 0; k < 45; ++k) EXPECT_EQ(record[kRestOffset + k], 0.0f) << k;
    EXPECT_EQ(record[kOpacityOffset], model.opacity_logit[i]);
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_EQ(record[kScaleOffset + axis], model.log_radius[i]);
    }
    EXPECT_EQ(record[kRotationOffset], 1.0f);  // identity, w first
    EXPECT_EQ(record[kRotationOffset + 1], 0.0f);
    EXPECT_EQ(record[kRotationOffset + 2], 0.0f);
    EXPECT_EQ(record[kRotationOffset + 3], 0.0f);
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(record[kSemanticOffset + c], model.semantic[3 * i + c]);
    }
  }
}

TEST_F(GaussianPlyTest, ShRestIsWrittenChannelMajorWithFifteenBandsPerChannel) {
  // Degree 1: the model holds 3 bands per channel; the file always 15.
  GaussianModel model(1);
  model.Append(1);
  const int model_rest = 3;
  model.sh_rest[0 * model_rest + (2 - 1)] = 7.0f;  // red, band 2
  model.sh_rest[1 * model_rest + (1 - 1)] = 8.0f;  // green, band 1
  model.sh_rest[2 * model_rest + (3 - 1)] = 9.0f;  // blue, band 3
  WriteGaussianPly(Path("map.ply"), model);
  std::vector<float> body = WrittenBody(Path("map.ply"));
  const float* rest = body.data() + kRestOffset;
  for (int k = 0; k < 45; ++k) {
    const float expected = k == 1 ? 7.0f : k == 15 ? 8.0f : k == 32 ? 9.0f : 0.0f;
    EXPECT_EQ(rest[k], expected) << "f_rest_" << k;
  }

  // Degree 3: the last band of blue is the last field.
  GaussianModel degree3(3);
  degree3.Append(1);
  degree3.sh_rest[0 * 15 + 1] = 7.0f;   // red, band 2
  degree3.sh_rest[2 * 15 + 14] = 9.0f;  // blue, band 15
  WriteGaussianPly(Path("map3.ply"), degree3);
  body = WrittenBody(Path("map3.ply"));
  EXPECT_EQ(body[kRestOffset + 1], 7.0f);
  EXPECT_EQ(body[kRestOffset + 44], 9.0f);
}

TEST_F(GaussianPlyTest, ReadingAtAnotherDegreeKeepsTheSharedBands) {
  const GaussianModel model = MakeModel(3, 2);
  WriteGaussianPly(Path("map.ply"), model);
  GaussianPlyReadOptions options;
  options.sh_degree = 1;
  GaussianPlyInfo info;
  const GaussianModel lower = ReadGaussianPly(Path("map.ply"), options, &info);
  EXPECT_EQ(info.file_sh_degree, 3);
  ASSERT_EQ(lower.sh_degree(), 1);
  ASSERT_EQ(lower.sh_rest.size(), 2u * 3 * 3);
  for (std::size_t i = 0; i < 2; ++i) {
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(lower.sh_rest[(3 * i + c) * 3 + k], model.sh_rest[(3 * i + c) * 15 + k]);
      }
    }
  }

  WriteGaussianPly(Path("lower.ply"), lower);
  options.sh_degree = 3;
  const GaussianModel higher = ReadGaussianPly(Path("lower.ply"), options);
  ASSERT_EQ(higher.sh_rest.size(), 2u * 3 * 15);
  for (int k = 0; k < 15; ++k) {
    EXPECT_EQ(higher.sh_rest[(3 * 1 + 2) * 15 + k], k < 3 ? lower.sh_rest[(3 * 1 + 2) * 3 + k] : 0)
        << k;
  }
}

TEST_F(GaussianPlyTest, SemanticPlyHoldsTheSemanticColourInTheColourFields) {
  const GaussianModel model = MakeModel(2, 3);
  WriteSemanticGaussianPly(Path("gaussians_semantic.ply"), model);
  const std::vector<float> body = WrittenBody(Path("gaussians_semantic.ply"));
  ASSERT_EQ(body.size(), 3u * kRecordFloats);
  for (std::size_t i = 0; i < 3; ++i) {
    const float* record = body.data() + i * kRecordFloats;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(0.5f + kShC0 * record[kDcOffset + c], model.semantic[3 * i + c], 1e-6f);
      EXPECT_EQ(record[kSemanticOffset + c], model.semantic[3 * i + c]);
    }
    for (int k = 0; k < 45; ++k) EXPECT_EQ(record[kRestOffset + k], 0.0f);
    EXPECT_EQ(record[kOpacityOffset], model.opacity_logit[i]);
    EXPECT_EQ(record[kScaleOffset], model.log_radius[i]);
  }
  GaussianPlyInfo info;
  const GaussianModel read = ReadGaussianPly(Path("gaussians_semantic.ply"), {}, &info);
  EXPECT_EQ(info.file_sh_degree, 0);
  EXPECT_EQ(read.position_z, model.position_z);
}

TEST_F(GaussianPlyTest, ReadsHandWrittenAsciiWithAnyPropertyOrder) {
  // Degree 1 (9 f_rest), extra properties (normals, an 8-bit colour), no semantic colour, CRLF
  // line ends and a second element before the vertices.
  std::string text =
      "ply\r\n"
      "format ascii 1.0\r\n"
      "comment written by hand\r\n"
      "element camera 1\r\n"
      "property float focal\r\n"
      "property list uchar int ids\r\n"
      "element vertex 2\r\n"
      "property float opacity\r\n"
      "property uchar red\r\n"
      "property float z\r\n"
      "property float scale_2\r\n"
      "property float y\r\n"
      "property float scale_0\r\n"
      "property float x\r\n"
      "property float scale_1\r\n"
      "property float f_dc_2\r\n"
      "property float f_dc_1\r\n"
      "property float f_dc_0\r\n"
      "property float nx\r\n";
  for (int k = 0; k < 9; ++k) text += "property float f_rest_" + std::to_string(k) + "\r\n";
  text +=
      "end_header\r\n"
      "525.0 3 7 8 9\r\n"
      "0.5 255 3.0 -1.0 2.0 -1.0 1.0 -1.0 0.3 0.2 0.1 0 1 2 3 4 5 6 7 8 9\r\n"
      "-2 0 4.5 -3 -0.5 -1 0.25 -2 -0.3 -0.2 -0.1 1 -1 -2 -3 -4 -5 -6 -7 -8 -9\r\n";
  WriteBytes(Path("hand.ply"), text);

  GaussianPlyInfo info;
  const GaussianModel model = ReadGaussianPly(Path("hand.ply"), {}, &info);
  ASSERT_EQ(model.size(), 2u);
  EXPECT_EQ(model.sh_degree(), 1);
  EXPECT_EQ(info.file_sh_degree, 1);
  EXPECT_FALSE(info.has_semantic);
  EXPECT_EQ(info.anisotropic_count, 1u);  // the second Gaussian's scales are -1, -2, -3
  EXPECT_EQ(model.position_x, (std::vector<float>{1.0f, 0.25f}));
  EXPECT_EQ(model.position_y, (std::vector<float>{2.0f, -0.5f}));
  EXPECT_EQ(model.position_z, (std::vector<float>{3.0f, 4.5f}));
  EXPECT_EQ(model.opacity_logit, (std::vector<float>{0.5f, -2.0f}));
  EXPECT_EQ(model.log_radius[0], -1.0f);
  EXPECT_FLOAT_EQ(model.log_radius[1], -2.0f);  // mean of the logs -3 -1 -2
  EXPECT_EQ(model.sh_dc, (std::vector<float>{0.1f, 0.2f, 0.3f, -0.1f, -0.2f, -0.3f}));
  EXPECT_EQ(model.sh_rest, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9,  //
                                               -1, -2, -3, -4, -5, -6, -7, -8, -9}));
  EXPECT_EQ(model.semantic, std::vector<float>(6, 0.0f));
}

// A binary little-endian PLY of one vertex element whose properties and values the test chooses.
struct BinaryProperty {
  std::string name;
  std::string type;  // "float", "double" or "uchar"
};

std::string BinaryPly(const std::vector<BinaryProperty>& properties,
                      const std::vector<std::vector<double>>& vertices,
                      const std::string& format = "binary_little_endian") {
  std::string text =
      "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(vertices.size()) + "\n";
  for (const BinaryProperty& property : properties) {
    text += "property " + property.type + " " + property.name + "\n";
  }
  text += "end_header\n";
  for (const std::vector<double>& values : vertices) {
    for (std::size_t p = 0; p < properties.size(); ++p) {
      const std::string& type = properties[p].type;
      if (type == "double") {
        text.append(reinterpret_cast<const char*>(&values[p]), sizeof(double));
      } else if (type == "uchar") {
        text.push_back(static_cast<char>(static_cast<std::uint8_t>(values[p])));
      } else {
        const float value = static_cast<float>(values[p]);
        text.append(reinterpret_cast<const char*>(&value), sizeof(float));
      }
    }
  }
  return text;
}

const std::vector<BinaryProperty> kShuffledProperties = {
    {"rot_3", "float"}, {"scale_1", "float"}, {"f_dc_1", "float"},   {"sem_2", "float"},
    {"x", "float"},     {"alpha", "uchar"},   {"opacity", "double"}, {"sem_0", "float"},
    {"rot_0", "float"}, {"z", "float"},       {"scale_0", "float"},  {"f_dc_0", "float"},
    {"y", "float"},     {"sem_1", "float"},   {"f_dc_2", "float"},   {"scale_2", "float"}};

TEST_F(GaussianPlyTest, ReadsShuffledBinaryWithAnisotropicScales) {
  const std::vector<std::vector<double>> vertices = {
      // rot_3 s1 dc1 sem2 x alpha opacity sem0 rot_0 z s0 dc0 y sem1 dc2 s2
      {0.6, -2.0, 0.2, 0.9, 1.0, 200, 1.25, 0.7, 0.8, 3.0, -1.0, 0.1, 2.0, 0.8, 0.3, -3.0},
      {0.0, -1.5, -0.2, 0.3, -1.0, 10, -0.5, 0.1, 1.0, 5.0, -1.5, -0.1, -2.0, 0.2, -0.3, -1.5}};
  WriteBytes(Path("shuffled.ply"), BinaryPly(kShuffledProperties, vertices));

  GaussianPlyInfo info;
  const GaussianModel model = ReadGaussianPly(Path("shuffled.ply"), {}, &info);
  ASSERT_EQ(model.size(), 2u);
  EXPECT_EQ(model.sh_degree(), 0);
  EXPECT_TRUE(info.has_semantic);
  EXPECT_EQ(info.anisotropic_count, 1u);
  EXPECT_EQ(model.position_x, (std::vector<float>{1.0f, -1.0f}));
  EXPECT_EQ(model.position_y, (std::vector<float>{2.0f, -2.0f}));
  EXPECT_EQ(model.position_z, (std::vector<float>{3.0f, 5.0f}));
  EXPECT_EQ(model.opacity_logit, (std::vector<float>{1.25f, -0.5f}));  // read from float64
  EXPECT_FLOAT_EQ(model.log_radius[0], -2.0f);                         // mean of -1, -2, -3
  EXPECT_EQ(model.log_radius[1], -1.5f);
  EXPECT_EQ(model.sh_dc, (std::vector<float>{0.1f, 0.2f, 0.3f, -0.1f, -0.2f, -0.3f}));
  EXPECT_EQ(model.semantic, (std::vector<float>{0.7f, 0.8f, 0.9f, 0.1f, 0.2f, 0.3f}));
}

TEST_F(GaussianPlyTest, BrokenFilesNameTheFileAndTheProblem) {
  const auto read = [](const std::filesystem::path& path) {
    return [path]() { ReadGaussianPly(path); };
  };
  ExpectErrorMentions(read(Path("absent.ply")), Path("absent.ply"), "no such file");
  ExpectErrorMentions(read(folder_), folder_, "is a folder");

  WriteBytes(Path("empty.ply"), "");
  ExpectErrorMentions(read(Path("empty.ply")), Path("empty.ply"), "empty file");

  WriteBytes(Path("image.ply"), std::string("\x89PNG\r\n\x1a\n", 8) + std::string(20000, 'x'));
  ExpectErrorMentions(read(Path("image.ply")), Path("image.ply"), "not a PLY");

  const std::vector<std::vector<double>> one_vertex = {std::vector<double>(16, 0.5)};
  WriteBytes(Path("big.ply"), BinaryPly(kShuffledProperties, one_vertex, "binary_big_endian"));
  ExpectErrorMentions(read(Path("big.ply")), Path("big.ply"), "binary_big_endian");

  WriteBytes(Path("no_end.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
  ExpectErrorMentions(read(Path("no_end.ply")), Path("no_end.ply"), "without end_header");

  WriteBytes(Path("faces.ply"),
             "ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\n"
             "end_header\n");
  ExpectErrorMentions(read(Path("faces.ply")), Path("faces.ply"), "no vertex element");

  std::vector<BinaryProperty> without_opacity_and_scale;
  for (const BinaryProperty& property : kShuffledProperties) {
    if (property.name != "opacity" && property.name != "scale_1") {
      without_opacity_and_scale.push_back(property);
    }
  }
  WriteBytes(Path("missing.ply"),
             BinaryPly(without_opacity_and_scale, {std::vector<double>(14, 0.5)}));
  ExpectErrorMentions(read(Path("missing.ply")), Path("missing.ply"), "opacity scale_1");

  std::vector<BinaryProperty> uchar_opacity = kShuffledProperties;
  uchar_opacity[6].type = "uchar";
  WriteBytes(Path("uchar.ply"), BinaryPly(uchar_opacity, one_vertex));
  ExpectErrorMentions(read(Path("uchar.ply")), Path("uchar.ply"),
                      "'opacity' is uint8, expected float32");

  std::vector<BinaryProperty> odd_rest = kShuffledProperties;
  for (int k = 0; k < 4; ++k) odd_rest.push_back({"f_rest_" + std::to_string(k), "float"});
  WriteBytes(Path("rest.ply"), BinaryPly(odd_rest, {std::vector<double>(20, 0.5)}));
  ExpectErrorMentions(read(Path("rest.ply")), Path("rest.ply"), "4 f_rest properties");

  // Three 65-byte records promised (14 floats, a uchar, a double), 95 bytes present.
  const std::string truncated = BinaryPly(
      kShuffledProperties, std::vector<std::vector<double>>(3, std::vector<double>(16, 0.5)));
  WriteBytes(Path("truncated.ply"), truncated.substr(0, truncated.size() - 100));
  ExpectErrorMentions(read(Path("truncated.ply")), Path("truncated.ply"),
                      "body holds 1 of 3 vertices");

  WriteBytes(Path("short.ply"),
             "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
             "property float z\nproperty float f_dc_0\nproperty float f_dc_1\nproperty float "
             "f_dc_2\nproperty float opacity\nproperty float scale_0\nproperty float scale_1\n"
             "property float scale_2\nend_header\n1 2 3 4 5 6 7 8 9 10\n1 2 3\n");
  ExpectErrorMentions(read(Path("short.ply")), Path("short.ply"), "body holds 1 of 2 vertices");

  WriteBytes(Path("word.ply"),
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
             "property float z\nproperty float f_dc_0\nproperty float f_dc_1\nproperty float "
             "f_dc_2\nproperty float opacity\nproperty float scale_0\nproperty float scale_1\n"
             "property float scale_2\nend_header\n1 2 three 4 5 6 7 8 9 10\n");
  ExpectErrorMentions(read(Path("word.ply")), Path("word.ply"), "z is 'three'");

  WriteBytes(Path("nan.ply"),
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
             "property float z\nproperty float f_dc_0\nproperty float f_dc_1\nproperty float "
             "f_dc_2\nproperty float opacity\nproperty float scale_0\nproperty float scale_1\n"
             "property float scale_2\nend_header\n1 2 3 4 5 6 nan 8 9 10\n");
  ExpectErrorMentions(read(Path("nan.ply")), Path("nan.ply"), "non-finite opacity");
}

TEST_F(GaussianPlyTest, CommentsAfterAnyLeadingWhitespaceAreRead) {
  // WriteGaussianPly stores 45 f_rest at degree 2 and says so in a comment: with the comment
  // indented by spaces and a tab it must still be read (else the f_rest count says degree 3).
  WriteGaussianPly(Path("map.ply"), MakeModel(2, 3));
  std::string bytes = ReadBytes(Path("map.ply"));
  const std::string comment = "comment sh_degree 2\n";
  const std::size_t at = bytes.find(comment);
  ASSERT_NE(at, std::string::npos);
  bytes.insert(at, " \t");
  WriteBytes(Path("indented.ply"), bytes);
  GaussianPlyInfo info;
  ReadGaussianPly(Path("indented.ply"), {}, &info);
  EXPECT_EQ(info.file_sh_degree, 2);

  // A fuzzer's finding: a carriage return before a bare "comment" once read past the line's end.
  WriteBytes(Path("bare.ply"), std::string("ply\n \rcomment\r\n\r\r\r\n\n\r\n\r"));
  ExpectErrorMentions([this]() { ReadGaussianPly(Path("bare.ply")); }, Path("bare.ply"),
                      "without end_header");
}
TEST_F(GaussianPlyTest, CapacitySmallerThanTheFileIsAnError) {
  WriteGaussianPly(Path("map.ply"), MakeModel(0, 5));
  GaussianPlyReadOptions options;
  options.max_size = 4;
  ExpectErrorMentions([&]() { ReadGaussianPly(Path("map.ply"), options); }, Path("map.ply"),
                      "more than the capacity of 4");
}

TEST_F(GaussianPlyTest, WritesAtomically) {
  WriteGaussianPly(Path("map.ply"), MakeModel(0, 5));
  // A failed write leaves neither a partial map nor its temporary file behind.
  const std::filesystem::path unwritable = Path("missing_folder") / "map.ply";
  ExpectErrorMentions([&]() { WriteGaussianPly(unwritable, MakeModel(0, 1)); },
                      unwritable.string() + ".tmp", "cannot write");
  EXPECT_FALSE(std::filesystem::exists(unwritable));
  // Rewriting replaces the earlier map as a whole.
  WriteGaussianPly(Path("map.ply"), MakeModel(0, 2));
  EXPECT_EQ(ReadGaussianPly(Path("map.ply")).size(), 2u);
  EXPECT_FALSE(std::filesystem::exists(Path("map.ply.tmp")));

  GaussianModel inconsistent = MakeModel(0, 2);
  inconsistent.semantic.pop_back();
  ExpectErrorMentions([&]() { WriteGaussianPly(Path("bad.ply"), inconsistent); }, Path("bad.ply"),
                      "disagree in size");
  EXPECT_FALSE(std::filesystem::exists(Path("bad.ply")));
}

TEST_F(GaussianPlyTest, EmptyModelRoundTrips) {
  WriteGaussianPly(Path("empty_map.ply"), GaussianModel(0));
  EXPECT_EQ(ReadGaussianPly(Path("empty_map.ply")).size(), 0u);
}

}  // namespace
}  // namespace rgbds
