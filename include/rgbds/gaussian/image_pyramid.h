#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/gaussian/float_image.h"

namespace rgbds {

// The images of one keyframe as the reader gives them (see FrameData in rgbds/io/dataset.h);
// every non-empty image must have the camera's size.
struct ImagePyramidInput {
  cv::Mat rgb;           // CV_8UC3 (divided by 255) or CV_32FC3 in [0, 1]; channel order kept
  cv::Mat depth;         // CV_32FC1 metres; <= 0 or not finite = no measurement; may be empty
  cv::Mat semantic_rgb;  // CV_8UC3 or CV_32FC3 semantic colour, like rgb; may be empty
  cv::Mat semantic_ids;  // CV_16UC1 class ids; may be empty
  // CV_8UC1, non-zero where the pixels are real (e.g. Undistorter::mask()); empty = all are.
  // The pixels outside take part in no training loss.
  cv::Mat mask = cv::Mat();
};

struct ImagePyramidOptions {
  // Levels built: level 0 is the full resolution, level l has the size of
  // camera.PyramidLevel(l), i.e. lround(W 0.5^l) x lround(H 0.5^l) (at least 1 x 1).
  int levels = 3;

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// One level: its camera and the images resampled to camera.width() x camera.height().
struct ImagePyramidLevel {
  PinholeCamera camera;  // the input camera's PyramidLevel(level)
  FloatImage rgb;        // [3, H, W] in [0, 1]
  FloatImage depth;      // [1, H, W] metres, 0 where no valid input pixel falls; empty if no input
  FloatImage semantic;   // [3, H, W] semantic colour in [0, 1]; empty if no input
  cv::Mat semantic_ids;  // CV_16UC1 [H, W] class ids; empty if no input
  FloatImage mask;       // [1, H, W] 1 where valid, 0 where not; empty if no input mask
};

// RGB, depth and semantic pyramids of one keyframe, built together once, with the intrinsics of
// every level.
//
// Resampling. Level l has camera.PyramidLevel(l)'s size W_l x H_l, and its pixel (i, j) covers
// the level-0 area [i W_0/W_l, (i+1) W_0/W_l) x [j H_0/H_l, (j+1) H_0/H_l) (level-0 pixel (u, v)
// covering [u, u+1) x [v, v+1)). Every level is resampled from level 0 over that footprint with
// exact area weights (cv::resize INTER_AREA semantics, computed with integer overlaps), which is
// the geometry of PinholeCamera::Resized: a pixel centre u_l maps to
// u_0 = (u_l + 0.5) W_0/W_l - 0.5 = (u_l + 0.5) 2^l - 0.5 when the sizes halve exactly. When they
// do (640x480 -> 320x240 -> 160x120) every footprint is a 2^l x 2^l block, and each level equals
// the 2x2 average of the previous one. Odd sizes (e.g. 5 -> 3 -> 1, where halving level 1 would
// give 2, not PyramidLevel's lround(5/4) = 1) get fractional edge weights instead of a dropped or
// duplicated row, so the images and the intrinsics always agree.
//   rgb, semantic colour: area-weighted means.
//   depth: area-weighted mean of the valid level-0 pixels only (invalid input becomes 0 at level 0
//          too), 0 where none is valid, so holes neither drag depth towards 0 nor spread.
//   class ids: the id with the largest covered area; ties go to the smaller id. No id is special
//          (0 = void competes like any other).
//   mask: 1 where every level-0 pixel of the footprint is valid, 0 elsewhere (a coarse pixel
//          that mixes in an invalid one is invalid).
class ImagePyramid {
 public:
  ImagePyramid() = default;

  // Throws rgbds::Error for an invalid camera, an unsupported image type or a size that differs
  // from the camera's (every input is checked before anything is written, so a failed Rebuild
  // leaves the pyramid as it was).
  static ImagePyramid Build(const PinholeCamera& camera, const ImagePyramidInput& input,
                            const ImagePyramidOptions& options = {});
  // The same into this object, reusing its buffers: fresh multi-megabyte allocations cost more
  // in page faults than the resampling itself, so a caller that recycles pyramids (a pool, a
  // sliding window) should rebuild rather than build.
  void Rebuild(const PinholeCamera& camera, const ImagePyramidInput& input,
               const ImagePyramidOptions& options = {});

  int levels() const { return static_cast<int>(levels_.size()); }
  const ImagePyramidLevel& level(int index) const;

 private:
  std::vector<ImagePyramidLevel> levels_;
};

}  // namespace rgbds
