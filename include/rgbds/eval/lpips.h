#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace rgbds {

// LPIPS (Zhang et al. 2018) through OpenCV's DNN module, from an ONNX model the user supplies
// (none ships with the project; without one the evaluation reports LPIPS as null).
//
// Model contract, checked by Load():
//  * The graph has exactly two inputs besides its initializers, float tensors of fixed shape
//    1x3xHxW: the first is fed the rendered image, the second the reference (the order of the
//    `lpips.LPIPS.forward(in0, in1)` arguments; the names do not matter). Each holds an RGB image
//    scaled to [-1, 1] (value / 127.5 - 1 for 8-bit images, 2 v - 1 for [0, 1] floats): LPIPS'
//    own convention, i.e. `normalize=False`. (SplaTAM's `normalize=True` call on [0, 1] images
//    performs the same scaling inside the network, so the distances are the same.)
//  * H and W are fixed numbers, and the images evaluated must be exactly HxW: OpenCV 4.6's ONNX
//    importer bakes the declared input shape into layers such as ReduceMean, so a model declared
//    for one size silently gives wrong values at another, and dynamic (named) dimensions give NaN.
//    Export at the evaluation resolution, e.g. torch.onnx.export(lpips.LPIPS(net='alex'),
//    (x0, x1), "lpips_alex.onnx", opset_version=13) with x0, x1 of shape 1x3xHxW, no dynamic_axes.
//  * One output (typically 1x1x1x1); the distance is the mean of its elements.
class LpipsModel {
 public:
  // Reads and imports the model. Throws rgbds::Error naming the file when it is missing, is not an
  // ONNX model OpenCV can import, or breaks the contract above.
  static LpipsModel Load(const std::filesystem::path& onnx_path);

  LpipsModel(LpipsModel&&) noexcept;
  LpipsModel& operator=(LpipsModel&&) noexcept;
  ~LpipsModel();

  // The LPIPS distance of `rendered` to `reference` (lower is more similar): both CV_8UC3 or
  // CV_32FC3 on [0, 1], RGB channel order, of the model's input size. Throws rgbds::Error for
  // another type or size, or when the network's output is not finite. Not thread-safe: the
  // network keeps its buffers between calls.
  double Distance(const cv::Mat& rendered, const cv::Mat& reference);

  const std::filesystem::path& path() const;
  // The model's fixed input size (W x H).
  cv::Size input_size() const;

 private:
  struct Impl;
  explicit LpipsModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbds
