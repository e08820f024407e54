#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {

// Conservative view culling of a GaussianModel by chunks of consecutive rows, so that a training
// iteration or a render touches only the Gaussians that can be in view.
//
// The rows are cut into chunks of `chunk_rows` consecutive rows. Each chunk keeps an axis-aligned
// box that holds every member's sphere of radius 3.01 r around its centre (the rasterizer's
// on-screen test, cpu_rasterizer.cc: SortByDepth) and a binary tree holds the unions of
// neighbouring chunks' boxes. Candidates() walks the tree from the root: a subtree whose box lies
// outside one plane of the view's frustum (between near and far, the image widened by 2 pixels on
// every side, one more than the rasterizer's own 1-pixel margin) is skipped whole, one inside every
// plane is taken whole, so the cost grows with the chunks near the frustum's border, not with the
// map. Every Gaussian the rasterizer could draw lies in a candidate chunk (proof in
// view_culler.cc), so rendering only the candidates gives the very image of the whole model.
//
// The boxes are as current as the last Rebuild()/Refit(): whoever moves, adds or removes Gaussians
// refits (GaussianMapper does after each optimiser step, pose correction, seeding and densify).
// Chunks are tight when consecutive rows are near each other in space, which the mapper keeps by
// seeding in image blocks and appending clones and split children in their parents' order.
class ViewCuller {
 public:
  // `threads`: OpenMP threads of Rebuild() and Refit() (0 = OpenMP's default).
  explicit ViewCuller(std::size_t chunk_rows = 256, int threads = 0);

  std::size_t chunk_rows() const { return chunk_rows_; }
  std::size_t chunks() const { return chunks_; }
  std::size_t rows() const { return rows_; }  // the model's size at the last Rebuild()

  // Recomputes every chunk for `model` (after rows were appended, removed or moved at large).
  void Rebuild(const GaussianModel& model);
  // Recomputes the chunks that hold any of `rows` (ascending; e.g. those an optimiser step
  // changed). The model must have the size of the last Rebuild().
  void Refit(const GaussianModel& model, const std::vector<std::uint32_t>& rows);
  // Recomputes chunk c of each c where changed[c] != 0 (changed has chunks() entries).
  void RefitChunks(const GaussianModel& model, const std::vector<std::uint8_t>& changed);

  // The rows of every chunk that may hold a Gaussian visible in `view` (rendered with `options`'
  // near and far), ascending, into `rows` (its capacity is reused).
  void Candidates(const RenderView& view, const RasterizerOptions& options,
                  std::vector<std::uint32_t>* rows) const;

 private:
  // A box in world coordinates; empty when lo > hi.
  struct Box {
    double lo[3], hi[3];
  };
  Box ChunkBox(const GaussianModel& model, std::size_t chunk) const;
  void UpdateTree();
  void RefitList(const GaussianModel& model);  // the chunks in changed_list_

  std::vector<std::uint32_t> changed_list_;  // chunks to refit (reused)

  std::size_t chunk_rows_;
  int threads_;
  std::size_t rows_ = 0;
  std::size_t chunks_ = 0;
  std::size_t leaves_ = 1;  // a power of two >= chunks_; node k has children 2k and 2k + 1
  std::vector<Box> nodes_;  // [2 leaves]: node 1 is the root, leaf c is node leaves_ + c
};

}  // namespace rgbds
