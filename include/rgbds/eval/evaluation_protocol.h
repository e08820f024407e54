#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace rgbds {

// Which frames of a sequence the image metrics are computed on. Recorded by name in
// metrics.json together with the frame list, so a number never travels without its protocol.
//
//   every-N        frame 0 and every N-th frame of the sequence, keyframes included, rendered at
//                  the estimated pose (SplaTAM / SGS-SLAM use every-5)
//   all            every frame (Photo-SLAM evaluates all tracked frames)
//   keyframes      the keyframes only: training views (the RGBDS-SLAM reference code's protocol;
//                  flatters the map, since these are the images it was fitted to)
//   non-keyframes  every frame that is not a keyframe: held-out views, the honest novel-view number
struct EvaluationProtocol {
  enum class Kind { kEveryN, kAll, kKeyframes, kNonKeyframes };
  Kind kind = Kind::kEveryN;
  int every_n = 5;  // for kEveryN

  // "every-5", "all", "keyframes", "non-keyframes". Throws rgbds::Error naming the value and the
  // accepted forms.
  static EvaluationProtocol Parse(const std::string& name);
  std::string Name() const;
  bool NeedsKeyframes() const { return kind == Kind::kKeyframes || kind == Kind::kNonKeyframes; }

  // The frame indices (ascending) of a sequence of `frame_count` frames this protocol evaluates;
  // `keyframe_indices` are the sequence indices of the keyframes (used by the keyframe kinds).
  std::vector<std::size_t> SelectFrames(std::size_t frame_count,
                                        const std::vector<std::size_t>& keyframe_indices) const;
};

}  // namespace rgbds
