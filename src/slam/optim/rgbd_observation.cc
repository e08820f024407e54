#include "rgbds/slam/optim/rgbd_observation.h"

#include <cmath>

#include "rgbds/core/error.h"

namespace rgbds::slam {

void RgbdIntrinsics::Check() const {
  RGBDS_CHECK(std::isfinite(fx) && fx > 0.0 && std::isfinite(fy) && fy > 0.0,
              "RGB-D intrinsics: focal lengths are fx={} fy={}, expected finite and > 0", fx, fy);
  RGBDS_CHECK(std::isfinite(cx) && std::isfinite(cy),
              "RGB-D intrinsics: principal point is ({}, {}), expected finite", cx, cy);
  RGBDS_CHECK(std::isfinite(bf) && bf >= 0.0,
              "RGB-D intrinsics: bf (baseline * fx) is {}, expected finite and >= 0", bf);
}

}  // namespace rgbds::slam
