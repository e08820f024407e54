#include "rgbds/gaussian/gaussian_ply.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "ply_header.h"
#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"

// The body is written and read by copying float32 values as they lie in memory.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "gaussian_ply.cc assumes a little-endian host (PLY bodies are little-endian)");

namespace rgbds {
namespace {

constexpr int kMaxShDegree = 3;
// f_rest per colour channel in the written layout: bands 1..15 of degree 3.
constexpr int kWrittenRestPerChannel = (kMaxShDegree + 1) * (kMaxShDegree + 1) - 1;
// x y z, nx ny nz, f_dc_0..2, f_rest_0..44, opacity, scale_0..2, rot_0..3, sem_0..2.
constexpr int kWrittenFloatsPerVertex = 3 + 3 + 3 + 3 * kWrittenRestPerChannel + 1 + 3 + 4 + 3;
// Gaussians per buffered write or read: large enough for few system calls, small enough that a
// 2-million-Gaussian map is never held twice in memory.
constexpr std::size_t kVerticesPerChunk = 1 << 14;
// scale_0..2 closer than this (log units, i.e. a relative difference of 1e-5) count as isotropic:
// files converted through double precision differ in the last bits.
constexpr double kAnisotropyTolerance = 1e-5;

const char* const kShDegreeComment = "sh_degree";

int RestPerChannel(int sh_degree) { return (sh_degree + 1) * (sh_degree + 1) - 1; }

std::vector<std::string> WrittenPropertyNames() {
  std::vector<std::string> names = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
  for (int k = 0; k < 3 * kWrittenRestPerChannel; ++k) names.push_back(fmt::format("f_rest_{}", k));
  for (const char* name : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2",
                           "rot_3", "sem_0", "sem_1", "sem_2"}) {
    names.emplace_back(name);
  }
  return names;
}

void CheckModelArrays(const GaussianModel& model, const std::filesystem::path& path) {
  const std::size_t n = model.size();
  const std::size_t rest = 3 * static_cast<std::size_t>(RestPerChannel(model.sh_degree())) * n;
  const bool consistent = model.position_x.size() == n && model.position_y.size() == n &&
                          model.position_z.size() == n && model.opacity_logit.size() == n &&
                          model.sh_dc.size() == 3 * n && model.sh_rest.size() == rest &&
                          model.semantic.size() == 3 * n;
  RGBDS_CHECK(consistent,
              "{}: cannot write a Gaussian model whose arrays disagree in size ({} Gaussians, "
              "sh_dc {}, sh_rest {}, semantic {})",
              path.string(), n, model.sh_dc.size(), model.sh_rest.size(), model.semantic.size());
}

enum class ColourSource { kAppearance, kSemantic };

// One vertex record of the written layout.
void FillRecord(const GaussianModel& model, std::size_t i, ColourSource colour, float* record) {
  const int model_rest = RestPerChannel(model.sh_degree());
  float* out = record;
  *out++ = model.position_x[i];
  *out++ = model.position_y[i];
  *out++ = model.position_z[i];
  *out++ = 0.0f;  // normals: unused by splatting, present because viewers expect them
  *out++ = 0.0f;
  *out++ = 0.0f;
  for (int c = 0; c < 3; ++c) {
    *out++ = colour == ColourSource::kAppearance ? model.sh_dc[3 * i + c]
                                                 : (model.semantic[3 * i + c] - 0.5f) / kShC0;
  }
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < kWrittenRestPerChannel; ++k) {
      const bool stored = colour == ColourSource::kAppearance && k < model_rest;
      *out++ = stored ? model.sh_rest[(3 * i + c) * model_rest + k] : 0.0f;
    }
  }
  *out++ = model.opacity_logit[i];
  for (int axis = 0; axis < 3; ++axis) *out++ = model.log_radius[i];
  *out++ = 1.0f;  // identity rotation, w first: an isotropic Gaussian has none
  *out++ = 0.0f;
  *out++ = 0.0f;
  *out++ = 0.0f;
  for (int c = 0; c < 3; ++c) *out++ = model.semantic[3 * i + c];
}

void WritePly(const std::filesystem::path& path, const GaussianModel& model, ColourSource colour) {
  CheckModelArrays(model, path);
  WriteFileAtomically(path, [&](std::ostream& file) {
    const int degree = colour == ColourSource::kAppearance ? model.sh_degree() : 0;
    file << GaussianPlyHeader(model.size(), degree);
    std::vector<float> buffer(kVerticesPerChunk * kWrittenFloatsPerVertex);
    for (std::size_t first = 0; first < model.size(); first += kVerticesPerChunk) {
      const std::size_t count = std::min(kVerticesPerChunk, model.size() - first);
      for (std::size_t j = 0; j < count; ++j) {
        FillRecord(model, first + j, colour, buffer.data() + j * kWrittenFloatsPerVertex);
      }
      file.write(reinterpret_cast<const char*>(buffer.data()),
                 static_cast<std::streamsize>(count * kWrittenFloatsPerVertex * sizeof(float)));
    }
  });
}

// ---- reading ----

// Where one wanted value lies in a vertex record.
struct Field {
  std::string name;
  std::size_t property_index = 0;
  ply::ScalarType type = ply::ScalarType::kFloat32;
  std::size_t offset = 0;
};

// The vertex properties the reader uses, in this order: x y z f_dc_0..2 opacity scale_0..2,
// then sem_0..2 when present, then f_rest_0..R-1.
struct VertexFields {
  std::vector<Field> fields;
  bool has_semantic = false;
  int file_rest_per_channel = 0;

  static constexpr std::size_t kPosition = 0;
  static constexpr std::size_t kDc = 3;
  static constexpr std::size_t kOpacity = 6;
  static constexpr std::size_t kScale = 7;
  static constexpr std::size_t kSemantic = 10;
  std::size_t rest_begin() const { return has_semantic ? 13 : 10; }
};

std::optional<Field> FindField(const ply::Element& vertex, const std::string& name,
                               const std::filesystem::path& path) {
  const std::optional<std::size_t> index = vertex.Find(name);
  if (!index) return std::nullopt;
  const ply::Property& property = vertex.properties[*index];
  RGBDS_CHECK(!property.is_list, "{}: vertex property '{}' is a list, expected a float32 value",
              path.string(), name);
  RGBDS_CHECK(
      property.type == ply::ScalarType::kFloat32 || property.type == ply::ScalarType::kFloat64,
      "{}: vertex property '{}' is {}, expected float32 (or float64)", path.string(), name,
      ply::ScalarName(property.type));
  return Field{name, *index, property.type, property.offset};
}

VertexFields FindVertexFields(const ply::Element& vertex, const std::filesystem::path& path) {
  VertexFields result;
  std::vector<std::string> missing;
  for (const char* name :
       {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1", "scale_2"}) {
    std::optional<Field> field = FindField(vertex, name, path);
    if (field) {
      result.fields.push_back(*field);
    } else {
      missing.emplace_back(name);
    }
  }
  RGBDS_CHECK(missing.empty(),
              "{}: vertex element lacks the required 3DGS properties {} (expected x y z f_dc_0..2 "
              "opacity scale_0..2)",
              path.string(), fmt::join(missing, " "));

  std::array<std::optional<Field>, 3> semantic;
  for (int c = 0; c < 3; ++c) semantic[c] = FindField(vertex, fmt::format("sem_{}", c), path);
  const int semantic_count = static_cast<int>(
      std::count_if(semantic.begin(), semantic.end(), [](const auto& f) { return f.has_value(); }));
  RGBDS_CHECK(semantic_count == 0 || semantic_count == 3,
              "{}: vertex element has {} of sem_0..2, expected all three or none", path.string(),
              semantic_count);
  result.has_semantic = semantic_count == 3;
  if (result.has_semantic) {
    for (const auto& field : semantic) result.fields.push_back(*field);
  }

  const auto rest_count = static_cast<int>(
      std::count_if(vertex.properties.begin(), vertex.properties.end(),
                    [](const ply::Property& p) { return p.name.rfind("f_rest_", 0) == 0; }));
  RGBDS_CHECK(rest_count == 0 || rest_count == 9 || rest_count == 24 || rest_count == 45,
              "{}: vertex element has {} f_rest properties, expected 0, 9, 24 or 45 (SH degree "
              "0..3)",
              path.string(), rest_count);
  for (int k = 0; k < rest_count; ++k) {
    const std::string name = fmt::format("f_rest_{}", k);
    std::optional<Field> field = FindField(vertex, name, path);
    RGBDS_CHECK(field.has_value(), "{}: vertex element has {} f_rest properties but no {}",
                path.string(), rest_count, name);
    result.fields.push_back(*field);
  }
  result.file_rest_per_channel = rest_count / 3;
  return result;
}

int DegreeOfRestPerChannel(int rest_per_channel) {
  for (int degree = 0; degree <= kMaxShDegree; ++degree) {
    if (RestPerChannel(degree) == rest_per_channel) return degree;
  }
  return 0;
}

// The degree recorded by WriteGaussianPly's `comment sh_degree D`, if any.
std::optional<int> CommentedShDegree(const ply::Header& header) {
  for (const std::string& comment : header.comments) {
    const std::string prefix = std::string(kShDegreeComment) + " ";
    if (comment.rfind(prefix, 0) != 0) continue;
    int degree = -1;
    const char* begin = comment.data() + prefix.size();
    const char* end = comment.data() + comment.size();
    const auto [parsed_end, error] = std::from_chars(begin, end, degree);
    if (error == std::errc() && parsed_end == end && degree >= 0 && degree <= kMaxShDegree) {
      return degree;
    }
  }
  return std::nullopt;
}

// Copies one vertex's wanted values (in VertexFields order) into the model.
class VertexSink {
 public:
  VertexSink(GaussianModel* model, const VertexFields& fields, const std::filesystem::path& path)
      : model_(model), fields_(fields), path_(path) {}

  void Store(std::size_t i, const std::vector<double>& values) {
    for (std::size_t f = 0; f < values.size(); ++f) {
      RGBDS_CHECK(std::isfinite(values[f]), "{}: vertex {} has a non-finite {} ({})",
                  path_.string(), i, fields_.fields[f].name, values[f]);
    }
    model_->position_x[i] = static_cast<float>(values[VertexFields::kPosition]);
    model_->position_y[i] = static_cast<float>(values[VertexFields::kPosition + 1]);
    model_->position_z[i] = static_cast<float>(values[VertexFields::kPosition + 2]);
    for (int c = 0; c < 3; ++c) {
      model_->sh_dc[3 * i + c] = static_cast<float>(values[VertexFields::kDc + c]);
    }
    model_->opacity_logit[i] = static_cast<float>(values[VertexFields::kOpacity]);

    const double* scale = &values[VertexFields::kScale];
    const double spread =
        std::max({scale[0], scale[1], scale[2]}) - std::min({scale[0], scale[1], scale[2]});
    if (spread > kAnisotropyTolerance) ++anisotropic_count_;
    // In double the mean of three equal floats is exactly that float, so isotropic maps round
    // trip bit for bit.
    model_->log_radius[i] = static_cast<float>((scale[0] + scale[1] + scale[2]) / 3.0);

    if (fields_.has_semantic) {
      for (int c = 0; c < 3; ++c) {
        model_->semantic[3 * i + c] = static_cast<float>(values[VertexFields::kSemantic + c]);
      }
    }
    const int file_rest = fields_.file_rest_per_channel;
    const int model_rest = RestPerChannel(model_->sh_degree());
    const int copied_rest = std::min(file_rest, model_rest);
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < copied_rest; ++k) {
        model_->sh_rest[(3 * i + c) * model_rest + k] =
            static_cast<float>(values[fields_.rest_begin() + c * file_rest + k]);
      }
    }
  }

  std::size_t anisotropic_count() const { return anisotropic_count_; }

 private:
  GaussianModel* model_;
  const VertexFields& fields_;
  const std::filesystem::path& path_;
  std::size_t anisotropic_count_ = 0;
};

double DecodeBinary(const char* record, const Field& field) {
  if (field.type == ply::ScalarType::kFloat64) {
    double value = 0.0;
    std::memcpy(&value, record + field.offset, sizeof(value));
    return value;
  }
  float value = 0.0f;
  std::memcpy(&value, record + field.offset, sizeof(value));
  return value;
}

[[noreturn]] void ThrowTruncated(const std::filesystem::path& path, std::size_t complete,
                                 std::size_t expected) {
  ThrowError("{}: body holds {} of {} vertices (truncated file)", path.string(), complete,
             expected);
}

void ReadBinaryBody(std::ifstream& file, const ply::Header& header, std::size_t vertex_index,
                    const VertexFields& fields, const std::filesystem::path& path,
                    VertexSink* sink) {
  const ply::Element& vertex = header.elements[vertex_index];
  RGBDS_CHECK(!vertex.has_list,
              "{}: the vertex element holds a list property, which a 3DGS PLY never has",
              path.string());
  std::size_t skipped_bytes = 0;
  for (std::size_t e = 0; e < vertex_index; ++e) {
    const ply::Element& element = header.elements[e];
    RGBDS_CHECK(!element.has_list || element.count == 0,
                "{}: element '{}' before the vertex element holds list properties (unsupported "
                "in a binary 3DGS PLY)",
                path.string(), element.name);
    skipped_bytes += element.count * element.record_size;
  }
  const std::uintmax_t file_size = std::filesystem::file_size(path);
  const std::uintmax_t vertex_begin = header.body_offset + skipped_bytes;
  const std::uintmax_t available = file_size > vertex_begin ? file_size - vertex_begin : 0;
  const std::size_t record_size = vertex.record_size;
  if (available < static_cast<std::uintmax_t>(vertex.count) * record_size) {
    ThrowTruncated(path, static_cast<std::size_t>(available / record_size), vertex.count);
  }
  file.seekg(static_cast<std::streamoff>(vertex_begin));

  std::vector<char> buffer(kVerticesPerChunk * record_size);
  std::vector<double> values(fields.fields.size());
  for (std::size_t first = 0; first < vertex.count; first += kVerticesPerChunk) {
    const std::size_t count = std::min(kVerticesPerChunk, vertex.count - first);
    file.read(buffer.data(), static_cast<std::streamsize>(count * record_size));
    if (!file) {
      ThrowTruncated(path, first + static_cast<std::size_t>(file.gcount()) / record_size,
                     vertex.count);
    }
    for (std::size_t j = 0; j < count; ++j) {
      const char* record = buffer.data() + j * record_size;
      for (std::size_t f = 0; f < values.size(); ++f) {
        values[f] = DecodeBinary(record, fields.fields[f]);
      }
      sink->Store(first + j, values);
    }
  }
}

void ReadAsciiBody(std::ifstream& file, const ply::Header& header, std::size_t vertex_index,
                   const VertexFields& fields, const std::filesystem::path& path,
                   VertexSink* sink) {
  const ply::Element& vertex = header.elements[vertex_index];
  RGBDS_CHECK(!vertex.has_list,
              "{}: the vertex element holds a list property, which a 3DGS PLY never has",
              path.string());
  std::string token;
  for (std::size_t e = 0; e < vertex_index; ++e) {
    const ply::Element& element = header.elements[e];
    for (std::size_t r = 0; r < element.count; ++r) {
      for (const ply::Property& property : element.properties) {
        RGBDS_CHECK(static_cast<bool>(file >> token),
                    "{}: body ends inside element '{}' (before the vertices)", path.string(),
                    element.name);
        if (!property.is_list) continue;
        std::size_t items = 0;
        const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), items);
        RGBDS_CHECK(error == std::errc() && end == token.data() + token.size(),
                    "{}: list length '{}' in element '{}' is not a count", path.string(), token,
                    element.name);
        for (std::size_t item = 0; item < items; ++item) {
          RGBDS_CHECK(static_cast<bool>(file >> token), "{}: body ends inside element '{}'",
                      path.string(), element.name);
        }
      }
    }
  }

  // Per property of the record: which wanted value it fills, if any.
  std::vector<int> wanted_slot(vertex.properties.size(), -1);
  for (std::size_t f = 0; f < fields.fields.size(); ++f) {
    wanted_slot[fields.fields[f].property_index] = static_cast<int>(f);
  }
  std::vector<double> values(fields.fields.size());
  for (std::size_t i = 0; i < vertex.count; ++i) {
    for (std::size_t p = 0; p < vertex.properties.size(); ++p) {
      if (!(file >> token)) ThrowTruncated(path, i, vertex.count);
      if (wanted_slot[p] < 0) continue;
      double value = 0.0;
      const auto [end, error] = std::from_chars(token.data(), token.data() + token.size(), value);
      RGBDS_CHECK(error == std::errc() && end == token.data() + token.size(),
                  "{}: vertex {}: {} is '{}', expected a number", path.string(), i,
                  vertex.properties[p].name, token);
      values[static_cast<std::size_t>(wanted_slot[p])] = value;
    }
    sink->Store(i, values);
  }
}

}  // namespace

std::string GaussianPlyHeader(std::size_t vertex_count, int sh_degree) {
  std::string header = "ply\nformat binary_little_endian 1.0\n";
  header += fmt::format("comment {} {}\n", kShDegreeComment, sh_degree);
  header += fmt::format("element vertex {}\n", vertex_count);
  for (const std::string& name : WrittenPropertyNames()) header += "property float " + name + "\n";
  header += "end_header\n";
  return header;
}

void WriteGaussianPly(const std::filesystem::path& path, const GaussianModel& model) {
  WritePly(path, model, ColourSource::kAppearance);
}

void WriteSemanticGaussianPly(const std::filesystem::path& path, const GaussianModel& model) {
  WritePly(path, model, ColourSource::kSemantic);
}

GaussianModel ReadGaussianPly(const std::filesystem::path& path,
                              const GaussianPlyReadOptions& options, GaussianPlyInfo* info) {
  const std::string file_name = path.string();
  RGBDS_CHECK(options.sh_degree >= -1 && options.sh_degree <= kMaxShDegree,
              "reading {}: SH degree {} requested, expected -1 (the file's) or 0..3", file_name,
              options.sh_degree);
  std::error_code status_error;
  const std::filesystem::file_status status = std::filesystem::status(path, status_error);
  RGBDS_CHECK(std::filesystem::exists(status), "{}: no such file (expected a 3DGS PLY map)",
              file_name);
  RGBDS_CHECK(!std::filesystem::is_directory(status), "{}: is a folder, expected a 3DGS PLY file",
              file_name);
  std::ifstream file(path, std::ios::binary);
  RGBDS_CHECK(static_cast<bool>(file), "{}: cannot open for reading", file_name);

  const ply::Header header = ply::ReadHeader(file, path);
  std::optional<std::size_t> vertex_index;
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    if (header.elements[e].name == "vertex") {
      vertex_index = e;
      break;
    }
  }
  RGBDS_CHECK(vertex_index.has_value(), "{}: PLY has no vertex element (expected a 3DGS map)",
              file_name);
  const ply::Element& vertex = header.elements[*vertex_index];
  const VertexFields fields = FindVertexFields(vertex, path);

  const int file_degree =
      CommentedShDegree(header).value_or(DegreeOfRestPerChannel(fields.file_rest_per_channel));
  const int model_degree = options.sh_degree >= 0 ? options.sh_degree : file_degree;
  const std::size_t capacity =
      options.max_size > 0 ? options.max_size : std::max<std::size_t>(vertex.count, 1);
  RGBDS_CHECK(vertex.count <= capacity,
              "{}: holds {} Gaussians, more than the capacity of {} (Gaussian.maxGaussians)",
              file_name, vertex.count, capacity);
  GaussianModel model(model_degree, capacity);
  model.Reserve(vertex.count);
  model.Append(vertex.count);

  VertexSink sink(&model, fields, path);
  if (header.format == ply::Format::kBinaryLittleEndian) {
    ReadBinaryBody(file, header, *vertex_index, fields, path, &sink);
  } else {
    ReadAsciiBody(file, header, *vertex_index, fields, path, &sink);
  }
  if (sink.anisotropic_count() > 0) {
    spdlog::warn(
        "{}: {} of {} Gaussians are anisotropic (scale_0..2 differ); this map is isotropic, so "
        "each uses the mean of its three log scales and its rotation is dropped",
        file_name, sink.anisotropic_count(), vertex.count);
  }
  if (info != nullptr) {
    info->file_sh_degree = file_degree;
    info->has_semantic = fields.has_semantic;
    info->anisotropic_count = sink.anisotropic_count();
  }
  return model;
}

}  // namespace rgbds
