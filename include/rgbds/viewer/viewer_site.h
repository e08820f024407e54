#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rgbds/core/settings.h"
#include "rgbds/gaussian/gaussian_model.h"
#include "rgbds/io/dataset.h"

namespace rgbds::viewer {

// The browser viewer of a run folder as a static site: the page (web/viewer/, built into the
// binary) and the run's data converted for it. `rgbds_slam view` serves it, `--export` writes it.
//
//   index.html, style.css, js/*.js   the page (no third-party code, nothing from the network)
//   scene.json          camera, trajectories (estimate; ground truth aligned to it), keyframes,
//                       class legend, counts and metrics (docs in docs/user-guide.md "Viewing a run")
//   gaussians.splat     the Gaussian map, 32 bytes per Gaussian (EncodeSplat)
//   semantic.rgba       the semantic colour of each Gaussian, 4 bytes (EncodeSemanticRgba)
//   points.bin          the sparse map, float32 x y z per point
//   keyframes/K.png     the input image of the K-th keyframe of keyframes.txt, when the dataset
//                       is reachable

// The antimatter15 `.splat` layout (read by common web splat viewers), one 32-byte record per
// Gaussian, little-endian: float32 x y z; float32 sx sy sz (standard deviation in metres,
// exp(log_radius), equal: the map is isotropic); uint8 r g b (clamp(0.5 + C0 f_dc, 0, 1) * 255
// rounded: the view-independent colour) and a (sigmoid(opacity_logit) * 255 rounded); uint8
// rotation w x y z (q * 128 + 128 clamped to 0..255: the identity, 255 128 128 128). The model's
// order.
inline constexpr std::size_t kSplatRecordBytes = 32;
std::string EncodeSplat(const GaussianModel& model);
// uint8 r g b 255 per Gaussian: the semantic colour * 255 rounded, the model's order.
std::string EncodeSemanticRgba(const GaussianModel& model);

// One file of the site.
struct SiteFile {
  std::string content_type;  // "text/html; charset=utf-8", "application/json", ...
  std::shared_ptr<const std::string> bytes;
};

struct ViewerSiteOptions {
  // The run's dataset, for the keyframe images and the ground truth. Empty: the folder the run
  // recorded (RUN/map/source.json, else metrics.json's dataset.root) when it still exists; a run
  // is viewable without it (no keyframe images, no ground truth).
  std::filesystem::path dataset_dir;
  DatasetLayout layout = DatasetLayout::kAuto;  // kAuto: the recorded layout, else detected
  const Settings* settings = nullptr;           // the dataset's settings (camera, resize), if any
};

class ViewerSite {
 public:
  // Reads RUN_DIR: gaussians.ply (required), trajectory.txt (required), keyframes.txt,
  // points.ply, map/manifest.json (the camera), map/source.json and metrics.json (all optional),
  // and the dataset. Throws rgbds::Error naming the file for a missing run folder or map and for
  // malformed files; a dataset that cannot be opened is not an error (see warnings()).
  static ViewerSite Build(const std::filesystem::path& run_dir,
                          const ViewerSiteOptions& options = {});

  // The file at a site path ("index.html", "js/main.js", "keyframes/3.png"; no leading '/'),
  // std::nullopt when the site has no such file. Keyframe images are read and encoded on first
  // use, then kept. Thread-safe. Throws rgbds::Error when a keyframe image cannot be read.
  std::optional<SiteFile> Find(const std::string& path) const;
  // Every path of the site, sorted.
  std::vector<std::string> Paths() const;
  const nlohmann::json& scene() const;
  // What the site lacks and why ("the dataset /data/x does not exist: no keyframe images ...").
  const std::vector<std::string>& warnings() const;

  // Writes every file of the site into `folder`: a new folder, an empty one or an earlier export
  // (a folder whose scene.json is a viewer scene), which is replaced as a whole: the files go to
  // a sibling folder first that takes its place once complete, so a failed export leaves the
  // earlier one intact. Throws rgbds::Error naming the folder for any other existing path and
  // for a failed write.
  void Export(const std::filesystem::path& folder) const;

 private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace rgbds::viewer
