#pragma once

// Shared by the CUDA back-end's tests: they run only where a CUDA device is present and skip with
// the reason elsewhere (CI builds them wherever nvcc exists; tools/gpu_check.sh runs them on a
// GPU).

#include <gtest/gtest.h>

#include "cuda/cuda_runtime.h"

#define RGBDS_REQUIRE_CUDA_DEVICE()                                                      \
  do {                                                                                   \
    if (::rgbds::cuda::DeviceCount() == 0) {                                             \
      GTEST_SKIP() << "no CUDA device (" << ::rgbds::cuda::NoDeviceReason()              \
                   << "): the CUDA back-end is built but cannot be run on this machine"; \
    }                                                                                    \
  } while (false)
