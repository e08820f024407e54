#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "rgbds/gaussian/float_image.h"
#include "rgbds/gaussian/gaussian_model.h"

namespace rgbds {

// The view to render: intrinsics of the image (any pyramid level: pass camera.PyramidLevel(l))
// and the world-to-camera pose. Distortion is ignored (render undistorted images).
struct RenderView {
  PinholeCamera camera;
  Pose T_cam_world = Pose::Identity();
};

struct RasterizerOptions {
  int tile_size = 16;                 // square screen tiles, pixels
  float near = 0.01f;                 // Gaussians with z <= near are culled (metres)
  float far = 100.0f;                 // and those with z >= far
  std::array<float, 3> background{};  // RGB behind the Gaussians (added with weight T_final)
  int threads = 0;                    // OpenMP threads (0 = OpenMP's default)

  void Check() const;  // throws rgbds::Error for a value out of range
};

// Everything one forward pass produces, planar (see FloatImage).
struct RenderOutput {
  FloatImage rgb;       // [3, H, W] sum_i T_i a_i c_i + T_final * background
  FloatImage depth;     // [1, H, W] expected depth sum_i T_i a_i z_i (not normalised)
  FloatImage alpha;     // [1, H, W] accumulated alpha 1 - T_final (depth / alpha = mean depth)
  FloatImage semantic;  // [3, H, W] sum_i T_i a_i s_i (no background)
  std::vector<std::uint32_t> contributors;  // [H * W] Gaussians composited at each pixel
};

// dL/d(outputs) for the backward pass; an empty image means a zero gradient for that output.
struct RenderOutputGradients {
  FloatImage rgb, depth, alpha, semantic;
};

// dL/d(parameters), laid out exactly like GaussianModel's arrays (same names, same strides).
struct GaussianGradients {
  std::vector<float> position_x, position_y, position_z;
  std::vector<float> log_radius;
  std::vector<float> opacity_logit;
  std::vector<float> sh_dc;
  std::vector<float> sh_rest;
  std::vector<float> semantic;
  // Per Gaussian, the sum over pixels of its blend weight T alpha in the views of the Backward()
  // calls since the last reset: how much of the images it made (in pixels; 1 = one pixel's
  // whole colour). Written where has_contribution is true (the CPU back-end); sized like
  // opacity_logit.
  std::vector<float> contribution;
  bool has_contribution = false;
  // The rows that Backward() calls since the last reset may have made non-zero, ascending and
  // unique: the Gaussians in view. A back-end that does not track them sets all_rows instead.
  // Sparse consumers (AdamOptimizer::StepRows, the mapper's statistics) read only these rows.
  std::vector<std::uint32_t> rows;
  bool all_rows = false;

  // Sizes every array like `model`'s and sets it to zero (no reallocation when large enough);
  // no row is listed.
  void ResetFor(const GaussianModel& model);
  // Zeroes the listed rows only (every row with all_rows) and clears the list: O(rows), for
  // arrays already sized for the model.
  void ClearRows();
  // Adds `visible` (ascending, unique) to `rows`.
  void AddRows(const std::vector<std::uint32_t>& visible);
};

// Figures of the last Forward() / Backward() (for benchmarks and logs; zero where a back-end
// does not count them).
struct RasterizerStats {
  std::size_t gaussians = 0;          // in the model
  std::size_t visible_gaussians = 0;  // in front of the camera, opaque enough, on screen
  std::size_t tile_pairs = 0;         // (Gaussian, tile) entries of the per-tile lists
  // (Gaussian, pixel) evaluations of the compositing loop: the lanes the vector loop computes,
  // i.e. every pixel of the tile rows it visits for the Gaussian (rows that no pixel of the
  // Gaussian's support reaches, and rows whose pixels have all stopped, are skipped and not
  // counted), and those that composited.
  std::uint64_t forward_pixel_evaluations = 0;
  std::uint64_t forward_contributions = 0;
  std::uint64_t backward_pixel_evaluations = 0;
  // Working memory held beyond the parameters and the images, in bytes: what Forward() keeps for
  // Backward() (projected Gaussians, sort keys, tile lists) and what Backward() adds (gradient
  // accumulators), each the allocated capacity.
  std::size_t forward_working_bytes = 0;
  std::size_t backward_working_bytes = 0;
  std::size_t per_pixel_working_bytes = 0;  // final transmittance, last contributor
  int threads = 0;                          // OpenMP threads used
};

// Isotropic Gaussian splatting (the projection, compositing and gradient rules are in
// cpu_rasterizer.h). One interface, several back-ends (CPU now, CUDA later).
//
// Forward() keeps in the rasterizer what Backward() needs (per-tile sorted lists, per-pixel final
// transmittance), so Backward() must follow Forward() of the same model and view, and a
// rasterizer object is used by one thread at a time. Working buffers are reused across calls.
class Rasterizer {
 public:
  virtual ~Rasterizer() = default;
  virtual void Forward(const GaussianModel& model, const RenderView& view,
                       RenderOutput* output) = 0;
  // Forward() that reads only the rows `candidates` (ascending, unique) of `model`: the same
  // outputs as Forward() whenever no other row is visible in `view` (ViewCuller::Candidates
  // guarantees it), at a cost that follows the candidates instead of the model. Backward()
  // then works as after Forward(). The default renders the whole model (back-ends that keep it
  // dense, e.g. CUDA).
  virtual void ForwardCandidates(const GaussianModel& model, const RenderView& view,
                                 const std::vector<std::uint32_t>& candidates,
                                 RenderOutput* output) {
    (void)candidates;
    Forward(model, view, output);
  }
  // Adds dL/d(parameters) of the last Forward() into `gradients` (sized by ResetFor()) and
  // lists the rows it wrote in gradients->rows (or sets all_rows).
  virtual void Backward(const GaussianModel& model, const RenderView& view,
                        const RenderOutput& output, const RenderOutputGradients& output_gradients,
                        GaussianGradients* gradients) = 0;
  virtual RasterizerStats stats() const { return {}; }
};

std::unique_ptr<Rasterizer> MakeCpuRasterizer(const RasterizerOptions& options = {});

}  // namespace rgbds
