#include "onnx_test_model.h"

#include <fstream>
#include <stdexcept>

namespace rgbds::test {
namespace {

// Protobuf wire types used here.
constexpr int kVarint = 0;
constexpr int kLengthDelimited = 2;

// Field numbers of onnx.proto (ONNX IR version 7).
constexpr int kModelIrVersion = 1;
constexpr int kModelGraph = 7;
constexpr int kModelOpsetImport = 8;
constexpr int kOpsetDomain = 1;
constexpr int kOpsetVersion = 2;
constexpr int kGraphNode = 1;
constexpr int kGraphName = 2;
constexpr int kGraphInput = 11;
constexpr int kGraphOutput = 12;
constexpr int kNodeInput = 1;
constexpr int kNodeOutput = 2;
constexpr int kNodeName = 3;
constexpr int kNodeOpType = 4;
constexpr int kNodeAttribute = 5;
constexpr int kAttributeName = 1;
constexpr int kAttributeInt = 3;
constexpr int kAttributeInts = 8;
constexpr int kAttributeType = 20;
constexpr int kValueInfoName = 1;
constexpr int kValueInfoType = 2;
constexpr int kTypeTensorType = 1;
constexpr int kTensorElemType = 1;
constexpr int kTensorShape = 2;
constexpr int kShapeDim = 1;
constexpr int kDimensionValue = 1;
constexpr int kDimensionParam = 2;

// AttributeProto.AttributeType and TensorProto.DataType values.
constexpr std::int64_t kAttributeTypeInt = 2;
constexpr std::int64_t kAttributeTypeInts = 7;
constexpr std::int64_t kElemTypeFloat = 1;

void AppendVarint(std::string& out, std::uint64_t value) {
  while (value >= 0x80) {
    out.push_back(static_cast<char>((value & 0x7F) | 0x80));
    value >>= 7;
  }
  out.push_back(static_cast<char>(value));
}

void AppendKey(std::string& out, int field, int wire_type) {
  AppendVarint(out,
               (static_cast<std::uint64_t>(field) << 3) | static_cast<std::uint64_t>(wire_type));
}

// A varint field; negative int64 values are encoded as protobuf does, in ten bytes.
void AppendVarintField(std::string& out, int field, std::int64_t value) {
  AppendKey(out, field, kVarint);
  AppendVarint(out, static_cast<std::uint64_t>(value));
}

// A length-delimited field: a string, bytes or an embedded message.
void AppendBytesField(std::string& out, int field, const std::string& bytes) {
  AppendKey(out, field, kLengthDelimited);
  AppendVarint(out, bytes.size());
  out += bytes;
}

std::string EncodeTensorInfo(const OnnxTensorInfo& info) {
  std::string shape;
  for (std::size_t i = 0; i < info.shape.size(); ++i) {
    std::string dimension;
    if (info.shape[i] > 0) {
      AppendVarintField(dimension, kDimensionValue, info.shape[i]);
    } else {
      AppendBytesField(dimension, kDimensionParam, info.name + "_dim" + std::to_string(i));
    }
    AppendBytesField(shape, kShapeDim, dimension);
  }
  std::string tensor_type;
  AppendVarintField(tensor_type, kTensorElemType, kElemTypeFloat);
  AppendBytesField(tensor_type, kTensorShape, shape);
  std::string type;
  AppendBytesField(type, kTypeTensorType, tensor_type);
  std::string value_info;
  AppendBytesField(value_info, kValueInfoName, info.name);
  AppendBytesField(value_info, kValueInfoType, type);
  return value_info;
}

std::string EncodeNode(const OnnxNode& node, int index) {
  std::string encoded;
  for (const std::string& input : node.inputs) AppendBytesField(encoded, kNodeInput, input);
  for (const std::string& output : node.outputs) AppendBytesField(encoded, kNodeOutput, output);
  AppendBytesField(encoded, kNodeName, node.op_type + "_" + std::to_string(index));
  AppendBytesField(encoded, kNodeOpType, node.op_type);
  for (const std::string& attribute : node.attributes) {
    AppendBytesField(encoded, kNodeAttribute, attribute);
  }
  return encoded;
}

}  // namespace

std::string OnnxIntsAttribute(const std::string& name, const std::vector<std::int64_t>& values) {
  std::string attribute;
  AppendBytesField(attribute, kAttributeName, name);
  for (const std::int64_t value : values) AppendVarintField(attribute, kAttributeInts, value);
  AppendVarintField(attribute, kAttributeType, kAttributeTypeInts);
  return attribute;
}

std::string OnnxIntAttribute(const std::string& name, std::int64_t value) {
  std::string attribute;
  AppendBytesField(attribute, kAttributeName, name);
  AppendVarintField(attribute, kAttributeInt, value);
  AppendVarintField(attribute, kAttributeType, kAttributeTypeInt);
  return attribute;
}

std::string EncodeOnnxModel(const OnnxGraph& graph, int opset_version) {
  std::string encoded_graph;
  for (std::size_t i = 0; i < graph.nodes.size(); ++i) {
    AppendBytesField(encoded_graph, kGraphNode, EncodeNode(graph.nodes[i], static_cast<int>(i)));
  }
  AppendBytesField(encoded_graph, kGraphName, graph.name);
  for (const OnnxTensorInfo& input : graph.inputs) {
    AppendBytesField(encoded_graph, kGraphInput, EncodeTensorInfo(input));
  }
  for (const OnnxTensorInfo& output : graph.outputs) {
    AppendBytesField(encoded_graph, kGraphOutput, EncodeTensorInfo(output));
  }

  std::string opset;
  AppendBytesField(opset, kOpsetDomain, "");
  AppendVarintField(opset, kOpsetVersion, opset_version);

  std::string model;
  AppendVarintField(model, kModelIrVersion, 7);
  AppendBytesField(model, kModelGraph, encoded_graph);
  AppendBytesField(model, kModelOpsetImport, opset);
  return model;
}

OnnxGraph MeanSquaredDifferenceGraph(int height, int width, const std::string& first_input,
                                     const std::string& second_input) {
  const std::vector<std::int64_t> image_shape = {1, 3, height, width};
  OnnxGraph graph;
  graph.inputs = {{first_input, image_shape}, {second_input, image_shape}};
  graph.outputs = {{"distance", {1, 1, 1, 1}}};
  graph.nodes = {
      {"Sub", {first_input, second_input}, {"difference"}, {}},
      {"Mul", {"difference", "difference"}, {"squared_difference"}, {}},
      {"ReduceMean",
       {"squared_difference"},
       {"distance"},
       {OnnxIntsAttribute("axes", {1, 2, 3}), OnnxIntAttribute("keepdims", 1)}},
  };
  return graph;
}

void WriteBinaryFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream file(path, std::ios::binary);
  file.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!file) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace rgbds::test
