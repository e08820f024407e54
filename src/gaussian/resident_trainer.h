#pragma once

// What GaussianMapper hands to a compute device that keeps the model in its own memory: the
// per-iteration loop (render, loss, backward, densification statistics, Adam) and rendering,
// with the model, the optimiser's moments and the densification statistics resident across
// iterations. The mapper keeps the host copy for what it does itself (seeding, densify and prune,
// saving) and moves the state across only when one side needs what the other changed.

#include <cstdint>
#include <memory>
#include <vector>

#include "rgbds/core/pose.h"
#include "rgbds/gaussian/adam.h"
#include "rgbds/gaussian/gaussian_mapper.h"
#include "rgbds/gaussian/image_pyramid.h"
#include "rgbds/gaussian/losses.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// The mapper's per-Gaussian densification statistics (rows like the model's).
struct DensifyStatistics {
  std::vector<float>* gradient_sum;
  std::vector<std::uint32_t>* visible_count;
  std::vector<long long>* last_visible;
};

class ResidentTrainer {
 public:
  virtual ~ResidentTrainer() = default;

  // Host to device: the model, the optimiser's step and moments, the statistics.
  virtual void Upload(const GaussianModel& model, const AdamOptimizer& optimizer,
                      const DensifyStatistics& statistics) = 0;
  // Device to host, into arrays of the same sizes (the host never resizes while the device copy
  // is newer).
  virtual void Download(GaussianModel* model, AdamOptimizer* optimizer,
                        const DensifyStatistics& statistics) = 0;

  // One training iteration against level `level` of keyframe `keyframe_id` (its images uploaded
  // on first use and kept): forward, loss, backward, statistics (stamped `iteration`), Adam.
  virtual TrainingLossTerms Iterate(std::uint32_t keyframe_id, int level,
                                    const ImagePyramidLevel& images, const RenderView& view,
                                    long long iteration) = 0;
  // Frees the device copies of keyframe `keyframe_id`'s images (the mapper released its
  // pyramids); the next Iterate() on it uploads them again.
  virtual void ReleaseKeyframeImages(std::uint32_t keyframe_id) = 0;
  // Renders the resident model.
  virtual void Render(const RenderView& view, RenderOutput* output) = 0;
  // UpdateKeyframePose on the resident model: Gaussians anchored to `keyframe_id` move by
  // `correction` (world to world).
  virtual void MoveAnchored(std::uint32_t keyframe_id, const Pose& correction) = 0;
  // Device memory held (model, moments, statistics, keyframe images, working buffers), bytes.
  virtual std::size_t device_bytes() const = 0;
};

// The CUDA trainer; throws rgbds::Error where CUDA cannot be used (compute_device.h).
std::unique_ptr<ResidentTrainer> MakeCudaTrainer(const GaussianMapperOptions& options);

}  // namespace rgbds
