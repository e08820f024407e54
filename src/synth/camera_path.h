#pragma once

#include "rgbds/core/pose.h"

namespace rgbds::synth {

// The handheld camera path through the synthetic room: a closed smooth loop around the table at
// eye height, looking mostly across the room, with smooth yaw, pitch and roll variations.
// `phase` in [0, 1) is the position along the loop (phase 0 and 1 give the same pose), so frame i
// of n is at phase i / n and the last frame comes back next to the first. Returns T_world_cam with
// OpenCV camera axes (x right, y down, z forward), world z up.
Pose CameraPathPose(double phase);

}  // namespace rgbds::synth
