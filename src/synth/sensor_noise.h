#pragma once

#include <cstdint>

#include "renderer.h"

namespace rgbds::synth {

// Kinect-like degradations of a rendered frame, in place:
//  * depth: axial Gaussian noise sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m (Nguyen et al. 2012),
//    holes on the far side of depth discontinuities (with ragged borders), at grazing incidence
//    (dropping gradually from 75 to 85 degrees), beyond 4 m, and in a few random blobs;
//  * colour: Gaussian noise with sigma 2/255 per channel.
// Every random value is a hash of (seed, frame_index, pixel, purpose), so the result does not
// depend on the thread count.
void ApplySensorNoise(std::uint64_t seed, int frame_index, int threads, RenderedFrame* frame);

// The axial depth noise of the model above, in metres.
double AxialDepthSigma(double depth);

}  // namespace rgbds::synth
