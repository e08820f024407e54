#pragma once

#include <array>
#include <cstdint>

namespace rgbds::features {

// One binary test of the steered BRIEF descriptor: bit = I(first) < I(second), with both points
// given in the keypoint's oriented frame (x along the intensity centroid), in pixels of the
// keypoint's pyramid level.
struct BriefTest {
  std::int8_t first_x;
  std::int8_t first_y;
  std::int8_t second_x;
  std::int8_t second_y;
};

constexpr int kBriefTests = 256;
// Every test point lies in the disc of this radius, so that a test rotated by any angle stays
// inside the orientation patch (and inside the image for keypoints kept kEdgeThreshold px away).
constexpr int kBriefPatternRadius = 15;
// The side of the patch ORB keypoints are oriented and described in.
constexpr int kOrbPatchSize = 2 * kBriefPatternRadius + 1;
// The seed of the std::mt19937 that draws the pattern. Changing it (or the drawing procedure)
// changes every descriptor, so any vocabulary or stored map built with the old pattern becomes
// useless: brief_pattern_test pins a checksum of the pattern to catch that.
constexpr std::uint32_t kBriefPatternSeed = 0x5eed0b12u;

// The project's own 256-test pattern, computed once. 2048 candidate tests are drawn with both
// points i.i.d. Gaussian around the keypoint, sigma = patch size / 5 (the BRIEF paper's "G II"),
// rounded to whole pixels and truncated to the disc of radius kBriefPatternRadius (coincident
// points and repeated tests redrawn). 256 of them are then picked greedily as in ORB's learned
// pattern, most balanced first, each nearly uncorrelated with those kept, but with the statistics
// of a model instead of training patches: the blurred patch as a Gaussian random field (squared
// exponential covariance) plus a mean ramp along the orientation axis that steering creates. On
// TUM frames this gives fewer wrong ratio-test matches than the plain draw (about 40 % fewer).
// The Gaussian comes from the generator's raw 32-bit outputs through Box-Muller
// (std::normal_distribution's algorithm is implementation-defined), so the pattern is the same
// with any standard library.
const std::array<BriefTest, kBriefTests>& BriefPattern();

}  // namespace rgbds::features
