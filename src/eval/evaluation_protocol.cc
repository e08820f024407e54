#include "rgbds/eval/evaluation_protocol.h"

#include <algorithm>

#include "rgbds/core/error.h"

namespace rgbds {

EvaluationProtocol EvaluationProtocol::Parse(const std::string& name) {
  EvaluationProtocol protocol;
  if (name == "all") {
    protocol.kind = Kind::kAll;
  } else if (name == "keyframes") {
    protocol.kind = Kind::kKeyframes;
  } else if (name == "non-keyframes") {
    protocol.kind = Kind::kNonKeyframes;
  } else {
    const std::string prefix = "every-";
    const std::string digits = name.rfind(prefix, 0) == 0 ? name.substr(prefix.size()) : "";
    const bool numeric = !digits.empty() && digits.size() <= 6 &&
                         digits.find_first_not_of("0123456789") == std::string::npos;
    RGBDS_CHECK(numeric && std::stoi(digits) > 0,
                "evaluation protocol '{}': expected every-N (N > 0), all, keyframes or "
                "non-keyframes",
                name);
    protocol.kind = Kind::kEveryN;
    protocol.every_n = std::stoi(digits);
  }
  return protocol;
}

std::string EvaluationProtocol::Name() const {
  switch (kind) {
    case Kind::kEveryN:
      return "every-" + std::to_string(every_n);
    case Kind::kAll:
      return "all";
    case Kind::kKeyframes:
      return "keyframes";
    case Kind::kNonKeyframes:
      return "non-keyframes";
  }
  return "";
}

std::vector<std::size_t> EvaluationProtocol::SelectFrames(
    std::size_t frame_count, const std::vector<std::size_t>& keyframe_indices) const {
  std::vector<bool> is_keyframe(frame_count, false);
  for (std::size_t index : keyframe_indices) {
    if (index < frame_count) is_keyframe[index] = true;
  }
  std::vector<std::size_t> frames;
  for (std::size_t i = 0; i < frame_count; ++i) {
    bool selected = false;
    switch (kind) {
      case Kind::kEveryN:
        selected = i % static_cast<std::size_t>(every_n) == 0;
        break;
      case Kind::kAll:
        selected = true;
        break;
      case Kind::kKeyframes:
        selected = is_keyframe[i];
        break;
      case Kind::kNonKeyframes:
        selected = !is_keyframe[i];
        break;
    }
    if (selected) frames.push_back(i);
  }
  return frames;
}

}  // namespace rgbds
