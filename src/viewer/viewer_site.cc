#include "rgbds/viewer/viewer_site.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <system_error>
#include <utility>

#include <unistd.h>

#include <fmt/format.h>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ply_header.h"
#include "rgbds/core/error.h"
#include "rgbds/eval/run_folder.h"
#include "rgbds/eval/semantic_metrics.h"
#include "rgbds/eval/trajectory_alignment.h"
#include "rgbds/gaussian/gaussian_ply.h"
#include "rgbds/io/association.h"
#include "rgbds/slam/map_folder.h"
#include "viewer_assets.h"

namespace rgbds::viewer {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kShC0 = 0.28209479177387814;
// Keyframe timestamps are written with 6 decimals: a keyframe is the frame within a millisecond.
constexpr double kKeyframeTimeTolerance = 1e-3;
// Classes covering fewer Gaussians than this share of the map are left out of the legend.
constexpr double kLegendMinShare = 1e-4;

std::uint8_t ToByte(double unit) {
  return static_cast<std::uint8_t>(std::lround(std::clamp(unit, 0.0, 1.0) * 255.0));
}

void AppendFloat(std::string* out, float value) {
  char bytes[sizeof(float)];
  std::memcpy(bytes, &value, sizeof(float));  // little-endian hosts only (x86-64, aarch64)
  out->append(bytes, sizeof(float));
}

std::string ContentType(const std::string& path) {
  const auto ends_with = [&path](const char* suffix) {
    const std::size_t n = std::strlen(suffix);
    return path.size() >= n && path.compare(path.size() - n, n, suffix) == 0;
  };
  if (ends_with(".html")) return "text/html; charset=utf-8";
  if (ends_with(".css")) return "text/css; charset=utf-8";
  if (ends_with(".js")) return "text/javascript; charset=utf-8";
  if (ends_with(".json")) return "application/json";
  if (ends_with(".jpg")) return "image/jpeg";
  if (ends_with(".png")) return "image/png";
  return "application/octet-stream";
}

json PoseJson(const Pose& T_world_cam) {
  const Eigen::Vector3d t = T_world_cam.translation();
  Eigen::Quaterniond q(T_world_cam.rotation());
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return json::array({t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()});
}

json TrajectoryJson(const Trajectory& trajectory) {
  json rows = json::array();
  for (const StampedPose& pose : trajectory) {
    json row = PoseJson(pose.T_world_cam);
    row.insert(row.begin(), pose.timestamp);
    rows.push_back(std::move(row));
  }
  return rows;
}

std::optional<json> ReadJsonFile(const fs::path& path) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) return std::nullopt;
  std::ifstream file(path);
  RGBDS_CHECK(static_cast<bool>(file), "{}: cannot open the file", path.string());
  try {
    return json::parse(file);
  } catch (const json::exception& parse_error) {
    ThrowError("{}: not valid JSON ({})", path.string(), parse_error.what());
  }
}

// The dataset the run recorded: map/source.json {"dataset", "layout"}, else metrics.json's
// {"dataset": {"root", "layout"}} (`metrics`: RUN/metrics.json, an empty object when absent).
std::pair<fs::path, std::string> RecordedDataset(const fs::path& run_dir, const json& metrics) {
  if (const auto source = ReadJsonFile(run_dir / "map" / "source.json")) {
    if (source->is_object() && source->value("dataset", json()).is_string()) {
      return {source->at("dataset").get<std::string>(), source->value("layout", "")};
    }
  }
  const json dataset = metrics.is_object() ? metrics.value("dataset", json()) : json();
  if (dataset.is_object() && dataset.value("root", json()).is_string()) {
    return {dataset.at("root").get<std::string>(), dataset.value("layout", "")};
  }
  return {};
}

// The sparse map of points.ply (any PLY whose vertices have float or double x y z) as float32
// x y z triples.
std::string ReadPointPositions(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  RGBDS_CHECK(static_cast<bool>(file), "{}: cannot open the sparse map", path.string());
  const ply::Header header = ply::ReadHeader(file, path);
  RGBDS_CHECK(header.format == ply::Format::kBinaryLittleEndian,
              "{}: an ascii PLY, expected the binary sparse map `rgbds_slam run` writes",
              path.string());
  RGBDS_CHECK(!header.elements.empty() && header.elements[0].name == "vertex" &&
                  !header.elements[0].has_list,
              "{}: expected a first element 'vertex' without list properties", path.string());
  const ply::Element& vertices = header.elements[0];
  std::array<const ply::Property*, 3> axes{};
  const char* names[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const auto index = vertices.Find(names[a]);
    RGBDS_CHECK(index.has_value(), "{}: the vertices have no '{}' property", path.string(),
                names[a]);
    axes[a] = &vertices.properties[*index];
    RGBDS_CHECK(
        axes[a]->type == ply::ScalarType::kFloat32 || axes[a]->type == ply::ScalarType::kFloat64,
        "{}: property '{}' is {}, expected float32 or float64", path.string(), names[a],
        ply::ScalarName(axes[a]->type));
  }
  std::string record(vertices.record_size, '\0');
  std::string positions;
  positions.reserve(vertices.count * 3 * sizeof(float));
  for (std::size_t k = 0; k < vertices.count; ++k) {
    file.read(record.data(), static_cast<std::streamsize>(record.size()));
    RGBDS_CHECK(static_cast<bool>(file), "{}: body holds {} of {} vertices", path.string(), k,
                vertices.count);
    for (const ply::Property* axis : axes) {
      double value = 0.0;
      if (axis->type == ply::ScalarType::kFloat32) {
        float narrow = 0.0f;
        std::memcpy(&narrow, record.data() + axis->offset, sizeof(float));
        value = narrow;
      } else {
        std::memcpy(&value, record.data() + axis->offset, sizeof(double));
      }
      RGBDS_CHECK(std::isfinite(value), "{}: vertex {} has a non-finite coordinate", path.string(),
                  k);
      AppendFloat(&positions, static_cast<float>(value));
    }
  }
  return positions;
}

// The ground truth in the estimate's world: associated by timestamp, SE(3)-aligned (the map is
// drawn in the estimate's world). Empty when fewer than 3 poses associate.
Trajectory AlignedGroundTruth(const Dataset& dataset, const Trajectory& estimate) {
  const Trajectory reference = GroundTruthTrajectory(dataset);
  std::vector<double> reference_times, estimate_times;
  for (const StampedPose& pose : reference) reference_times.push_back(pose.timestamp);
  for (const StampedPose& pose : estimate) estimate_times.push_back(pose.timestamp);
  const auto pairs = AssociateTimestamps(reference_times, estimate_times, 0.02);
  if (pairs.size() < 3) return {};
  Eigen::Matrix3Xd reference_positions(3, pairs.size()), estimate_positions(3, pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    reference_positions.col(k) = reference[pairs[k].first].T_world_cam.translation();
    estimate_positions.col(k) = estimate[pairs[k].second].T_world_cam.translation();
  }
  // Aligns the reference onto the estimate (the opposite of evaluation's direction).
  const TrajectoryAlignment alignment =
      AlignPositions(reference_positions, estimate_positions, AlignmentKind::kSE3);
  Trajectory aligned;
  for (const StampedPose& pose : reference) {
    aligned.push_back({pose.timestamp, alignment.Apply(pose.T_world_cam)});
  }
  return aligned;
}

// The classes the map shows: each Gaussian's semantic colour snapped to the nearest palette
// colour; classes holding at least kLegendMinShare of the Gaussians, in id order.
json LegendClasses(const GaussianModel& model, const SemanticPalette& palette) {
  // The evaluation's decoder, on the Gaussians' colours as one image row. A class whose colour an
  // earlier id already has can never be nearest first, so it is left out of the candidates
  // (which the decoder requires to be distinct).
  std::vector<int> candidates;
  std::set<std::array<std::uint8_t, 3>> seen;
  for (int id = 0; id < palette.size(); ++id) {
    if (seen.insert(palette.Color(id)).second) candidates.push_back(id);
  }
  cv::Mat colours(1, static_cast<int>(model.size()), CV_8UC3);
  for (std::size_t i = 0; i < model.size(); ++i) {
    colours.at<cv::Vec3b>(0, static_cast<int>(i)) =
        cv::Vec3b(ToByte(model.semantic[3 * i]), ToByte(model.semantic[3 * i + 1]),
                  ToByte(model.semantic[3 * i + 2]));
  }
  std::vector<std::size_t> counts(static_cast<std::size_t>(palette.size()), 0);
  if (!colours.empty()) {
    const SemanticDecoding decoded =
        DecodeSemanticColours(colours, palette, candidates, std::numeric_limits<double>::max());
    for (int i = 0; i < decoded.class_ids.cols; ++i) {
      ++counts[decoded.class_ids.at<std::uint16_t>(0, i)];
    }
  }
  json classes = json::array();
  for (int id = 1; id < palette.size(); ++id) {
    if (counts[static_cast<std::size_t>(id)] <
        std::max<double>(1.0, kLegendMinShare * static_cast<double>(model.size()))) {
      continue;
    }
    const auto rgb = palette.Color(id);
    const std::string& name = palette.at(id).name;
    classes.push_back({{"id", id},
                       {"name", name.empty() ? fmt::format("class {}", id) : name},
                       {"color", {rgb[0], rgb[1], rgb[2]}},
                       {"gaussians", counts[static_cast<std::size_t>(id)]}});
  }
  return classes;
}

// The metrics the page's header shows, from RUN/metrics.json (`metrics`).
json HeadlineMetrics(const json& metrics) {
  json headline = json::object();
  if (!metrics.is_object()) return headline;
  const json trajectory = metrics.value("trajectory", json::object());
  if (trajectory.is_object() && trajectory.contains("ate_cm") &&
      trajectory["ate_cm"].value("rmse", json()).is_number()) {
    headline["ate_rmse_cm"] = trajectory["ate_cm"]["rmse"];
  }
  const json images = metrics.value("images", json::object());
  if (images.is_object() && !images.empty()) {
    // The first protocol (the settings' first Eval.protocols entry).
    const auto first = images.begin();
    headline["protocol"] = first.key();
    for (const char* key : {"psnr_db", "ssim", "lpips"}) {
      if (first->is_object() && first->value(key, json()).is_number()) {
        headline[key] = (*first)[key];
      }
    }
    if (first->is_object() && first->value("semantic", json()).is_object() &&
        first->at("semantic").value("miou", json()).is_number()) {
      headline["miou"] = first->at("semantic")["miou"];
    }
  }
  return headline;
}

}  // namespace

std::string EncodeSplat(const GaussianModel& model) {
  std::string bytes;
  bytes.reserve(model.size() * kSplatRecordBytes);
  for (std::size_t i = 0; i < model.size(); ++i) {
    AppendFloat(&bytes, model.position_x[i]);
    AppendFloat(&bytes, model.position_y[i]);
    AppendFloat(&bytes, model.position_z[i]);
    const auto sigma = static_cast<float>(std::exp(static_cast<double>(model.log_radius[i])));
    for (int axis = 0; axis < 3; ++axis) AppendFloat(&bytes, sigma);
    const double opacity = 1.0 / (1.0 + std::exp(-static_cast<double>(model.opacity_logit[i])));
    const char rgba_rotation[8] = {
        static_cast<char>(ToByte(0.5 + kShC0 * model.sh_dc[3 * i])),
        static_cast<char>(ToByte(0.5 + kShC0 * model.sh_dc[3 * i + 1])),
        static_cast<char>(ToByte(0.5 + kShC0 * model.sh_dc[3 * i + 2])),
        static_cast<char>(ToByte(opacity)),
        // The identity rotation: w = 1 -> 255 (128 + 128 clamped), x = y = z = 0 -> 128.
        static_cast<char>(255), static_cast<char>(128), static_cast<char>(128),
        static_cast<char>(128)};
    bytes.append(rgba_rotation, sizeof(rgba_rotation));
  }
  return bytes;
}

std::string EncodeSemanticRgba(const GaussianModel& model) {
  std::string bytes;
  bytes.reserve(model.size() * 4);
  for (std::size_t i = 0; i < model.size(); ++i) {
    for (int c = 0; c < 3; ++c)
      bytes.push_back(static_cast<char>(ToByte(model.semantic[3 * i + c])));
    bytes.push_back(static_cast<char>(255));
  }
  return bytes;
}

struct ViewerSite::State {
  // A file is either made at build time (bytes set) or on first request (make set).
  struct Entry {
    std::shared_ptr<const std::string> bytes;
    std::function<std::string()> make;
  };
  std::map<std::string, Entry> files;
  json scene;
  std::vector<std::string> warnings;
  std::shared_ptr<const Dataset> dataset;
  mutable std::mutex mutex;  // guards Entry::bytes of the lazily made files
};

ViewerSite ViewerSite::Build(const fs::path& run_dir, const ViewerSiteOptions& options) {
  std::error_code error;
  RGBDS_CHECK(fs::is_directory(run_dir, error), "run folder {} does not exist or is not a folder",
              run_dir.string());
  const fs::path ply_path = run_dir / "gaussians.ply";
  RGBDS_CHECK(fs::is_regular_file(ply_path, error),
              "{}: no Gaussian map in this run folder (`rgbds_slam view` shows the output of "
              "`run` or `map`; `track` makes no Gaussian map)",
              ply_path.string());

  auto state = std::make_shared<State>();
  const auto add = [&state](const std::string& path, std::string bytes) {
    state->files[path].bytes = std::make_shared<const std::string>(std::move(bytes));
  };
  for (const EmbeddedFile& file : EmbeddedFiles()) add(file.path, std::string(file.bytes));

  const RunFolder run = RunFolder::Read(run_dir);
  GaussianPlyInfo ply_info;
  const GaussianModel model = ReadGaussianPly(ply_path, {}, &ply_info);
  add("gaussians.splat", EncodeSplat(model));
  if (ply_info.has_semantic) add("semantic.rgba", EncodeSemanticRgba(model));

  // The dataset, for keyframe images, ground truth and the palette.
  const json metrics = ReadJsonFile(run_dir / "metrics.json").value_or(json::object());
  auto [recorded_dir, recorded_layout] = RecordedDataset(run_dir, metrics);
  const fs::path dataset_dir = options.dataset_dir.empty() ? recorded_dir : options.dataset_dir;
  if (dataset_dir.empty()) {
    state->warnings.push_back(
        "the run records no dataset and none was given (--dataset): no keyframe images, no "
        "ground truth");
  } else if (!fs::is_directory(dataset_dir, error)) {
    state->warnings.push_back(fmt::format(
        "the run's dataset {} does not exist here (--dataset gives another): no keyframe "
        "images, no ground truth",
        dataset_dir.string()));
  } else {
    DatasetOpenOptions open;
    open.settings = options.settings;
    open.layout = options.layout;
    try {
      if (open.layout == DatasetLayout::kAuto && options.dataset_dir.empty() &&
          !recorded_layout.empty() && options.settings == nullptr) {
        open.layout = ParseLayout(recorded_layout);
      }
      state->dataset = OpenDataset(dataset_dir, open);
    } catch (const Error& open_error) {
      state->warnings.push_back(fmt::format(
          "cannot open the dataset ({}): no keyframe images, no ground truth", open_error.what()));
    }
  }

  // The camera the keyframes were mapped with: the map database's, else the dataset's.
  std::optional<PinholeCamera> camera;
  if (fs::exists(run_dir / "map" / slam::kMapManifestFile, error)) {
    camera = slam::ReadMapManifest(run_dir / "map").camera;
  }
  if (!camera && state->dataset) camera = state->dataset->camera();
  json camera_json = nullptr;
  if (camera) {
    camera_json = {{"width", camera->width()}, {"height", camera->height()}, {"fx", camera->fx()},
                   {"fy", camera->fy()},       {"cx", camera->cx()},         {"cy", camera->cy()}};
  } else {
    state->warnings.push_back(
        "no camera in the run's map/manifest.json nor a dataset: "
        "\"go to keyframe\" uses the viewer's own field of view");
  }

  json trajectory = {{"estimated", TrajectoryJson(run.trajectory())}, {"ground_truth", nullptr}};
  if (state->dataset) {
    const Trajectory ground_truth = AlignedGroundTruth(*state->dataset, run.trajectory());
    if (!ground_truth.empty()) trajectory["ground_truth"] = TrajectoryJson(ground_truth);
  }

  std::vector<double> frame_times;
  if (state->dataset) {
    for (std::size_t i = 0; i < state->dataset->size(); ++i) {
      frame_times.push_back(state->dataset->timestamp(i));
    }
  }
  json keyframes = json::array();
  const Trajectory keyframe_poses = run.keyframes().value_or(Trajectory{});
  for (std::size_t k = 0; k < keyframe_poses.size(); ++k) {
    const StampedPose& keyframe = keyframe_poses[k];
    json entry = {{"timestamp", keyframe.timestamp},
                  {"frame", nullptr},
                  {"pose", PoseJson(keyframe.T_world_cam)},
                  {"image", nullptr}};
    const auto frame = NearestTimestamp(frame_times, keyframe.timestamp, kKeyframeTimeTolerance);
    if (frame) {
      const std::string path = fmt::format("keyframes/{}.png", k);
      entry["frame"] = *frame;
      entry["image"] = path;
      state->files[path].make = [dataset = state->dataset, index = *frame, camera]() {
        cv::Mat rgb = dataset->Load(index).rgb;
        // The map's camera may be a resized one (Camera.resize): show the image at its size.
        if (camera && (rgb.cols != camera->width() || rgb.rows != camera->height())) {
          cv::resize(rgb, rgb, cv::Size(camera->width(), camera->height()), 0, 0, cv::INTER_AREA);
        }
        cv::Mat bgr;
        cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
        // PNG, not JPEG: the page compares the map's render with it, and JPEG's own error
        // (27 dB on the synthetic textures at quality 92) would be counted against the map.
        std::vector<unsigned char> png;
        RGBDS_CHECK(cv::imencode(".png", bgr, png, {cv::IMWRITE_PNG_COMPRESSION, 3}),
                    "cannot encode the image of frame {} as PNG", index);
        return std::string(png.begin(), png.end());
      };
    }
    keyframes.push_back(std::move(entry));
  }
  if (state->dataset && !keyframe_poses.empty() && !state->files.count("keyframes/0.png")) {
    state->warnings.push_back(fmt::format(
        "no frame of the dataset {} has the first keyframe's timestamp {:.6f}: is it the run's "
        "dataset?",
        dataset_dir.string(), keyframe_poses.front().timestamp));
  }

  json points = nullptr;
  if (fs::is_regular_file(run_dir / "points.ply", error)) {
    std::string positions = ReadPointPositions(run_dir / "points.ply");
    points = {{"count", positions.size() / (3 * sizeof(float))}, {"file", "points.bin"}};
    add("points.bin", std::move(positions));
  }

  const SemanticPalette palette =
      state->dataset ? state->dataset->palette() : SemanticPalette::Default();
  const json run_info = metrics.is_object() ? metrics.value("run", json::object()) : json::object();
  state->scene = {
      {"format", "rgbds-viewer"},
      {"version", 1},
      {"title", fs::absolute(run_dir).lexically_normal().filename().string()},
      {"run",
       {{"dataset", dataset_dir.string()},
        {"layout", state->dataset ? LayoutName(state->dataset->layout()) : recorded_layout},
        {"frames", run.trajectory().size()},
        {"device", run_info.is_object() ? run_info.value("device", json()) : json()}}},
      {"camera", camera_json},
      {"gaussians",
       {{"count", model.size()},
        {"splat", "gaussians.splat"},
        {"semantic", ply_info.has_semantic ? json("semantic.rgba") : json()},
        {"sh_degree", model.sh_degree()},
        {"background", {0, 0, 0}}}},
      {"classes", ply_info.has_semantic ? LegendClasses(model, palette) : json::array()},
      {"trajectory", trajectory},
      {"keyframes", keyframes},
      {"points", points},
      {"metrics", HeadlineMetrics(metrics)},
      {"warnings", state->warnings}};
  add("scene.json", state->scene.dump(1));

  ViewerSite site;
  site.state_ = std::move(state);
  return site;
}

std::optional<SiteFile> ViewerSite::Find(const std::string& path) const {
  const auto found = state_->files.find(path);
  if (found == state_->files.end()) return std::nullopt;
  State::Entry& entry = found->second;
  std::unique_lock<std::mutex> lock(state_->mutex);
  if (!entry.bytes) {
    // Made outside the lock would let two requests encode the same image; a keyframe image
    // takes milliseconds, so the lock is simply held.
    entry.bytes = std::make_shared<const std::string>(entry.make());
  }
  return SiteFile{ContentType(path), entry.bytes};
}

std::vector<std::string> ViewerSite::Paths() const {
  std::vector<std::string> paths;
  for (const auto& [path, entry] : state_->files) paths.push_back(path);
  return paths;
}

const json& ViewerSite::scene() const { return state_->scene; }

const std::vector<std::string>& ViewerSite::warnings() const { return state_->warnings; }

void ViewerSite::Export(const fs::path& folder) const {
  std::error_code error;
  if (fs::exists(folder, error)) {
    RGBDS_CHECK(fs::is_directory(folder, error),
                "export folder {} is an existing file, expected a new folder", folder.string());
    bool earlier_export = fs::is_empty(folder, error);
    if (!earlier_export) {
      try {
        const auto scene = ReadJsonFile(folder / "scene.json");
        earlier_export =
            scene && scene->is_object() && scene->value("format", "") == "rgbds-viewer";
      } catch (const Error&) {
        earlier_export = false;
      }
    }
    RGBDS_CHECK(earlier_export,
                "export folder {} exists and is not an earlier viewer export (no scene.json of "
                "format rgbds-viewer): refusing to replace it, pick a new folder",
                folder.string());
  }
  const fs::path parent = fs::absolute(folder).parent_path();
  fs::create_directories(parent, error);
  RGBDS_CHECK(!error, "cannot create the folder {} for the export ({})", parent.string(),
              error.message());
  const std::string suffix = fmt::format(".tmp-{}", ::getpid());
  const fs::path staging = fs::absolute(folder).string() + suffix;
  fs::remove_all(staging, error);
  try {
    for (const std::string& path : Paths()) {
      const std::optional<SiteFile> file = Find(path);
      const fs::path target = staging / path;
      fs::create_directories(target.parent_path(), error);
      RGBDS_CHECK(!error, "cannot create {} ({})", target.parent_path().string(), error.message());
      std::ofstream out(target, std::ios::binary);
      out.write(file->bytes->data(), static_cast<std::streamsize>(file->bytes->size()));
      out.close();
      RGBDS_CHECK(static_cast<bool>(out), "cannot write {} (disk full?)", target.string());
    }
    // The earlier export goes aside, the new one takes its name, then the earlier one is removed:
    // a failure in between leaves one of the two complete.
    const fs::path aside = fs::absolute(folder).string() + fmt::format(".old-{}", ::getpid());
    const bool replace = fs::exists(folder, error);
    if (replace) {
      fs::rename(folder, aside, error);
      RGBDS_CHECK(!error, "cannot move the earlier export {} aside ({})", folder.string(),
                  error.message());
    }
    fs::rename(staging, folder, error);
    if (error) {
      if (replace) fs::rename(aside, folder);
      ThrowError("cannot move the export into {} ({})", folder.string(), error.message());
    }
    if (replace) fs::remove_all(aside, error);
  } catch (...) {
    fs::remove_all(staging, error);
    throw;
  }
}

}  // namespace rgbds::viewer
