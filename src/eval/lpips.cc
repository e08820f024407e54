#include "rgbds/eval/lpips.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <set>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <opencv2/dnn.hpp>

#include "rgbds/core/error.h"
#include "rgbds/io/image_io.h"

namespace rgbds {
namespace {

// ---------------------------------------------------------------------------------------------
// Just enough of the protobuf wire format to read the declared inputs and outputs of an ONNX
// graph, which OpenCV does not expose but the contract depends on (input order and fixed shape).

constexpr int kWireVarint = 0;
constexpr int kWireFixed64 = 1;
constexpr int kWireLengthDelimited = 2;
constexpr int kWireFixed32 = 5;

// onnx.proto field numbers.
constexpr int kModelGraph = 7;
constexpr int kGraphInitializer = 5;
constexpr int kGraphInput = 11;
constexpr int kGraphOutput = 12;
constexpr int kTensorProtoName = 8;
constexpr int kValueInfoName = 1;
constexpr int kValueInfoType = 2;
constexpr int kTypeTensorType = 1;
constexpr int kTensorElemType = 1;
constexpr int kTensorShape = 2;
constexpr int kShapeDim = 1;
constexpr int kDimensionValue = 1;
constexpr int kElemTypeFloat = 1;

struct ProtoField {
  int number = 0;
  int wire_type = 0;
  std::uint64_t varint = 0;  // kWireVarint
  std::string_view bytes;    // kWireLengthDelimited
};

// Iterates over the fields of one serialised message; throws rgbds::Error on malformed bytes.
class ProtoReader {
 public:
  explicit ProtoReader(std::string_view bytes) : bytes_(bytes) {}

  bool Next(ProtoField& field) {
    if (position_ == bytes_.size()) return false;
    const std::uint64_t key = ReadVarint();
    field.number = static_cast<int>(key >> 3);
    field.wire_type = static_cast<int>(key & 7);
    RGBDS_CHECK(field.number > 0, "malformed protobuf (field number 0)");
    switch (field.wire_type) {
      case kWireVarint:
        field.varint = ReadVarint();
        break;
      case kWireFixed64:
        Skip(8);
        break;
      case kWireFixed32:
        Skip(4);
        break;
      case kWireLengthDelimited: {
        const std::uint64_t length = ReadVarint();
        RGBDS_CHECK(length <= bytes_.size() - position_,
                    "malformed protobuf (a field runs past the end of the data)");
        field.bytes = bytes_.substr(position_, static_cast<std::size_t>(length));
        position_ += static_cast<std::size_t>(length);
        break;
      }
      default:
        ThrowError("malformed protobuf (wire type {})", field.wire_type);
    }
    return true;
  }

 private:
  std::uint64_t ReadVarint() {
    std::uint64_t value = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      RGBDS_CHECK(position_ < bytes_.size(), "malformed protobuf (truncated varint)");
      const auto byte = static_cast<std::uint8_t>(bytes_[position_++]);
      value |= static_cast<std::uint64_t>(byte & 0x7F) << shift;
      if ((byte & 0x80) == 0) return value;
    }
    ThrowError("malformed protobuf (varint longer than 10 bytes)");
  }

  void Skip(std::size_t count) {
    RGBDS_CHECK(count <= bytes_.size() - position_, "malformed protobuf (truncated field)");
    position_ += count;
  }

  std::string_view bytes_;
  std::size_t position_ = 0;
};

// A graph input or output as declared: name, element type and shape (-1 = not a fixed number).
struct DeclaredTensor {
  std::string name;
  int elem_type = 0;
  bool has_shape = false;
  std::vector<std::int64_t> dims;
};

std::string_view LastMessageField(std::string_view message, int number) {
  std::string_view last;
  ProtoReader reader(message);
  ProtoField field;
  while (reader.Next(field)) {
    if (field.number == number && field.wire_type == kWireLengthDelimited) last = field.bytes;
  }
  return last;
}

DeclaredTensor ParseValueInfo(std::string_view value_info) {
  DeclaredTensor tensor;
  ProtoReader reader(value_info);
  ProtoField field;
  while (reader.Next(field)) {
    if (field.wire_type != kWireLengthDelimited) continue;
    if (field.number == kValueInfoName) tensor.name = std::string(field.bytes);
    if (field.number != kValueInfoType) continue;
    const std::string_view tensor_type = LastMessageField(field.bytes, kTypeTensorType);
    ProtoReader tensor_reader(tensor_type);
    ProtoField tensor_field;
    while (tensor_reader.Next(tensor_field)) {
      if (tensor_field.number == kTensorElemType && tensor_field.wire_type == kWireVarint) {
        tensor.elem_type = static_cast<int>(tensor_field.varint);
      }
      if (tensor_field.number != kTensorShape || tensor_field.wire_type != kWireLengthDelimited) {
        continue;
      }
      tensor.has_shape = true;
      tensor.dims.clear();
      ProtoReader shape_reader(tensor_field.bytes);
      ProtoField dim_field;
      while (shape_reader.Next(dim_field)) {
        if (dim_field.number != kShapeDim || dim_field.wire_type != kWireLengthDelimited) continue;
        std::int64_t dim = -1;
        ProtoReader dimension_reader(dim_field.bytes);
        ProtoField value_field;
        while (dimension_reader.Next(value_field)) {
          if (value_field.number == kDimensionValue && value_field.wire_type == kWireVarint) {
            dim = static_cast<std::int64_t>(value_field.varint);
          }
        }
        tensor.dims.push_back(dim > 0 ? dim : -1);
      }
    }
  }
  return tensor;
}

struct DeclaredGraph {
  std::vector<DeclaredTensor> inputs;  // initializers left out
  std::vector<DeclaredTensor> outputs;
};

DeclaredGraph ParseModelInterface(std::string_view model) {
  const std::string_view graph = LastMessageField(model, kModelGraph);
  RGBDS_CHECK(!graph.empty(), "no graph");
  std::set<std::string> initializer_names;
  std::vector<DeclaredTensor> declared_inputs;
  DeclaredGraph result;
  ProtoReader reader(graph);
  ProtoField field;
  while (reader.Next(field)) {
    if (field.wire_type != kWireLengthDelimited) continue;
    if (field.number == kGraphInitializer) {
      const std::string_view name = LastMessageField(field.bytes, kTensorProtoName);
      initializer_names.emplace(name);
    } else if (field.number == kGraphInput) {
      declared_inputs.push_back(ParseValueInfo(field.bytes));
    } else if (field.number == kGraphOutput) {
      result.outputs.push_back(ParseValueInfo(field.bytes));
    }
  }
  for (DeclaredTensor& input : declared_inputs) {
    if (initializer_names.count(input.name) == 0) result.inputs.push_back(std::move(input));
  }
  return result;
}

std::string DescribeShape(const DeclaredTensor& tensor) {
  if (!tensor.has_shape) return "no declared shape";
  std::vector<std::string> dims;
  for (const std::int64_t dim : tensor.dims) dims.push_back(dim > 0 ? std::to_string(dim) : "?");
  return fmt::format("shape {}", fmt::join(dims, "x"));
}

// Checks one declared input against the contract and returns its size (W x H).
cv::Size CheckInput(const DeclaredTensor& input, const char* role) {
  RGBDS_CHECK(input.elem_type == kElemTypeFloat,
              "input '{}' ({}) has element type {}, expected 1 (float)", input.name, role,
              input.elem_type);
  const bool fixed = input.has_shape && input.dims.size() == 4 && input.dims[0] == 1 &&
                     input.dims[1] == 3 && input.dims[2] > 0 && input.dims[3] > 0;
  RGBDS_CHECK(fixed,
              "input '{}' ({}) has {}, expected a fixed 1x3xHxW shape (OpenCV 4.6 bakes the "
              "declared shape into the network; export without dynamic axes, at the evaluation "
              "image size)",
              input.name, role, DescribeShape(input));
  return {static_cast<int>(input.dims[3]), static_cast<int>(input.dims[2])};
}

// OpenCV's multi-line error text as one line (errors are printed as one line).
std::string OneLine(const std::string& text) {
  std::string line;
  for (const char c : text) {
    if (c == '\n' || c == '\r') {
      if (!line.empty() && line.back() != ' ') line += ' ';
    } else {
      line += c;
    }
  }
  while (!line.empty() && line.back() == ' ') line.pop_back();
  return line;
}

std::string ReadFileBytes(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  RGBDS_CHECK(static_cast<bool>(file), "{}: cannot open the LPIPS model, expected a readable file",
              path.string());
  std::string bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  RGBDS_CHECK(!file.bad(), "{}: cannot read the LPIPS model", path.string());
  return bytes;
}

// 1x3xHxW float blob of an RGB image on [-1, 1].
cv::Mat ToLpipsBlob(const cv::Mat& image, const char* role) {
  double scale = 0.0;
  if (image.type() == CV_8UC3) {
    scale = 1.0 / 127.5;
  } else if (image.type() == CV_32FC3) {
    RGBDS_CHECK(cv::checkRange(image), "{} image holds NaN or infinite values, expected [0, 1]",
                role);
    scale = 2.0;
  } else {
    ThrowError("{} image is {}, expected 8-bit 3-channel or 32-bit float 3-channel RGB", role,
               DescribeImageType(image));
  }
  const int shape[] = {1, 3, image.rows, image.cols};
  cv::Mat blob(4, shape, CV_32F);
  std::vector<cv::Mat> planes;
  for (int c = 0; c < 3; ++c) planes.emplace_back(image.rows, image.cols, CV_32F, blob.ptr(0, c));
  std::vector<cv::Mat> channels;
  cv::split(image, channels);
  for (int c = 0; c < 3; ++c) channels[c].convertTo(planes[c], CV_32F, scale, -1.0);
  return blob;
}

}  // namespace

struct LpipsModel::Impl {
  std::filesystem::path path;
  cv::dnn::Net net;
  std::string rendered_input;
  std::string reference_input;
  cv::Size input_size;
};

LpipsModel::LpipsModel(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
LpipsModel::LpipsModel(LpipsModel&&) noexcept = default;
LpipsModel& LpipsModel::operator=(LpipsModel&&) noexcept = default;
LpipsModel::~LpipsModel() = default;

LpipsModel LpipsModel::Load(const std::filesystem::path& onnx_path) {
  RGBDS_CHECK(std::filesystem::is_regular_file(onnx_path),
              "{}: no such LPIPS model file, expected an ONNX model", onnx_path.string());
  const std::string bytes = ReadFileBytes(onnx_path);

  DeclaredGraph graph;
  try {
    graph = ParseModelInterface(bytes);
  } catch (const Error& error) {
    ThrowError("{}: not an ONNX model ({}), expected an LPIPS network exported to ONNX",
               onnx_path.string(), error.what());
  }
  auto impl = std::make_unique<Impl>();
  impl->path = onnx_path;
  try {
    RGBDS_CHECK(graph.inputs.size() == 2,
                "the graph has {} inputs, expected 2 (rendered and reference image)",
                graph.inputs.size());
    RGBDS_CHECK(graph.outputs.size() == 1, "the graph has {} outputs, expected 1 (the distance)",
                graph.outputs.size());
    const cv::Size rendered_size = CheckInput(graph.inputs[0], "rendered image");
    const cv::Size reference_size = CheckInput(graph.inputs[1], "reference image");
    RGBDS_CHECK(rendered_size == reference_size,
                "inputs '{}' and '{}' have different sizes {}x{} and {}x{}, expected one size",
                graph.inputs[0].name, graph.inputs[1].name, rendered_size.width,
                rendered_size.height, reference_size.width, reference_size.height);
    impl->rendered_input = graph.inputs[0].name;
    impl->reference_input = graph.inputs[1].name;
    impl->input_size = rendered_size;
  } catch (const Error& error) {
    ThrowError("{}: {}", onnx_path.string(), error.what());
  }
  try {
    impl->net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  } catch (const cv::Exception& error) {
    ThrowError("{}: OpenCV cannot import the ONNX model ({})", onnx_path.string(),
               OneLine(error.err));
  }
  RGBDS_CHECK(!impl->net.empty(), "{}: OpenCV imported an empty network from the ONNX model",
              onnx_path.string());
  impl->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  return LpipsModel(std::move(impl));
}

double LpipsModel::Distance(const cv::Mat& rendered, const cv::Mat& reference) {
  const cv::Size& size = impl_->input_size;
  RGBDS_CHECK(!reference.empty(), "reference image is empty, expected {}x{}", size.width,
              size.height);
  RGBDS_CHECK(rendered.size() == reference.size(),
              "rendered image is {}x{}, expected {}x{} like the reference", rendered.cols,
              rendered.rows, reference.cols, reference.rows);
  RGBDS_CHECK(reference.size() == size,
              "images are {}x{}, expected {}x{}: the input size of LPIPS model {} (export the "
              "model at the evaluation image size)",
              reference.cols, reference.rows, size.width, size.height, impl_->path.string());
  const cv::Mat rendered_blob = ToLpipsBlob(rendered, "rendered");
  const cv::Mat reference_blob = ToLpipsBlob(reference, "reference");

  cv::Mat output;
  try {
    impl_->net.setInput(rendered_blob, impl_->rendered_input);
    impl_->net.setInput(reference_blob, impl_->reference_input);
    output = impl_->net.forward();
  } catch (const cv::Exception& error) {
    ThrowError("{}: the LPIPS network failed to run ({})", impl_->path.string(),
               OneLine(error.err));
  }
  RGBDS_CHECK(output.depth() == CV_32F && output.total() > 0 && output.isContinuous(),
              "{}: the LPIPS network's output is {} with {} elements, expected float values",
              impl_->path.string(), cv::typeToString(output.type()), output.total());
  const float* values = output.ptr<float>();
  double sum = 0.0;
  for (std::size_t i = 0; i < output.total(); ++i) sum += values[i];
  const double distance = sum / static_cast<double>(output.total());
  RGBDS_CHECK(std::isfinite(distance),
              "{}: the LPIPS network's output is {}, expected a finite "
              "distance",
              impl_->path.string(), distance);
  return distance;
}

const std::filesystem::path& LpipsModel::path() const { return impl_->path; }

cv::Size LpipsModel::input_size() const { return impl_->input_size; }

}  // namespace rgbds
