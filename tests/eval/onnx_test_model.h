#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace rgbds::test {

// A hand-written encoder of the few ONNX protobuf messages a tiny test network needs, so that the
// LPIPS code path (OpenCV's ONNX importer, two named inputs, one output) is tested without a model
// file in the repository and without the protobuf compiler.

// One graph node: `op_type` applied to `inputs`, producing `outputs`; `attributes` are encoded
// AttributeProto messages (OnnxIntsAttribute, OnnxIntAttribute).
struct OnnxNode {
  std::string op_type;
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::vector<std::string> attributes;
};

// A float tensor declared as a graph input or output: its name and its shape, where a dimension
// <= 0 is dynamic (a named dim_param, as torch.onnx.export's dynamic_axes writes it).
struct OnnxTensorInfo {
  std::string name;
  std::vector<std::int64_t> shape;
};

// A graph with float inputs, outputs and nodes, no initializers.
struct OnnxGraph {
  std::string name = "test_graph";
  std::vector<OnnxNode> nodes;
  std::vector<OnnxTensorInfo> inputs;
  std::vector<OnnxTensorInfo> outputs;
};

std::string OnnxIntsAttribute(const std::string& name, const std::vector<std::int64_t>& values);
std::string OnnxIntAttribute(const std::string& name, std::int64_t value);

// The serialised ModelProto: ir_version 7, default-domain opset `opset_version`.
std::string EncodeOnnxModel(const OnnxGraph& graph, int opset_version = 11);

// The network out = ReduceMean((in0 - in1) * (in0 - in1), axes [1, 2, 3], keepdims 1) on two
// 1x3xHxW inputs named `first_input` and `second_input`: the mean squared difference, whose
// value the tests compute independently.
OnnxGraph MeanSquaredDifferenceGraph(int height, int width, const std::string& first_input = "in0",
                                     const std::string& second_input = "in1");

// Writes `bytes` to `path` (binary); throws std::runtime_error when that fails.
void WriteBinaryFile(const std::filesystem::path& path, const std::string& bytes);

}  // namespace rgbds::test
