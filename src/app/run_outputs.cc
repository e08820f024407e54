// Outputs shared by `track` and `run`: per-frame tracking statistics, the sparse map as a point
// cloud, the loop-closing section of timing.json, and the report of a Gaussian map snapshot.
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/eval/image_metrics.h"
#include "rgbds/gaussian/render_images.h"

namespace rgbds::app {
namespace {

// The tracking time of the frames that started during [begin, end], against the run's median.
struct StallFigures {
  std::size_t frames = 0;
  double median_ms = 0.0;
  double max_ms = 0.0;
};

StallFigures FramesDuring(const std::vector<slam::FrameTrackingStats>& frames,
                          slam::SteadyTime begin, slam::SteadyTime end) {
  std::vector<double> during;
  for (const slam::FrameTrackingStats& stats : frames) {
    if (stats.started >= begin && stats.started <= end) {
      during.push_back(stats.extraction_ms + stats.tracking_ms);
    }
  }
  StallFigures figures;
  figures.frames = during.size();
  if (during.empty()) return figures;
  std::sort(during.begin(), during.end());
  figures.median_ms = during[during.size() / 2];
  figures.max_ms = during.back();
  return figures;
}

}  // namespace

nlohmann::json LoopReport(const slam::LoopClosingStats& stats,
                          const std::vector<slam::FrameTrackingStats>& frames,
                          double median_frame_ms) {
  nlohmann::json loops = nlohmann::json::array();
  for (const slam::LoopClosure& loop : stats.loops) {
    const StallFigures correction =
        FramesDuring(frames, loop.correction_start, loop.correction_end);
    nlohmann::json entry = {{"query_keyframe", loop.query_keyframe},
                            {"loop_keyframe", loop.loop_keyframe},
                            {"matches", loop.matches},
                            {"correction_m", loop.correction_metres},
                            {"correction_deg", loop.correction_degrees},
                            {"essential_graph_keyframes", loop.essential_graph_keyframes},
                            {"essential_graph_edges", loop.essential_graph_edges},
                            {"essential_graph_ms", loop.essential_graph_ms},
                            {"write_locked_ms", loop.write_locked_ms},
                            {"correction_ms", std::chrono::duration<double, std::milli>(
                                                  loop.correction_end - loop.correction_start)
                                                  .count()},
                            {"frames_during_correction", correction.frames},
                            {"tracking_ms_during_correction_max", correction.max_ms},
                            {"global_ba_applied", loop.global_bundle_applied},
                            {"global_ba_aborted", loop.global_bundle_aborted}};
    if (loop.global_bundle_applied || loop.global_bundle_aborted) {
      const StallFigures gba =
          FramesDuring(frames, loop.global_bundle_start, loop.global_bundle_end);
      entry["global_ba_ms"] = std::chrono::duration<double, std::milli>(loop.global_bundle_end -
                                                                        loop.global_bundle_start)
                                  .count();
      entry["frames_during_global_ba"] = gba.frames;
      entry["tracking_ms_during_global_ba_median"] = gba.median_ms;
      entry["tracking_ms_during_global_ba_max"] = gba.max_ms;
    }
    loops.push_back(entry);
  }
  return {{"keyframes", stats.keyframes},
          {"queries", stats.queries},
          {"query_ms_mean", stats.queries > 0 ? stats.query_ms / stats.queries : 0.0},
          {"candidates", stats.candidates},
          {"consistent_candidates", stats.consistent_candidates},
          {"rejected_by_geometry", stats.rejected_geometry},
          {"tracking_ms_median", median_frame_ms},
          {"loops", loops}};
}

void WriteFrameStatistics(const std::filesystem::path& path,
                          const std::vector<slam::FrameTrackingStats>& frames) {
  WriteFileAtomically(path, [&frames](std::ostream& file) {
    file << "frame,timestamp,state,features,features_with_depth,matches,keyframe,relocalised,"
            "new_map,extraction_ms,tracking_ms,total_ms,dense_points\n";
    for (const slam::FrameTrackingStats& stats : frames) {
      file << fmt::format("{},{:.6f},{},{},{},{},{},{},{},{:.3f},{:.3f},{:.3f},{}\n",
                          stats.frame_index, stats.timestamp, slam::TrackingStateName(stats.state),
                          stats.features, stats.features_with_depth, stats.matches,
                          stats.keyframe ? 1 : 0, stats.relocalised ? 1 : 0, stats.new_map ? 1 : 0,
                          stats.extraction_ms, stats.tracking_ms,
                          stats.extraction_ms + stats.tracking_ms, stats.dense_points);
    }
  });
}

std::uintmax_t FolderBytes(const std::filesystem::path& folder) {
  std::error_code error;
  std::uintmax_t bytes = 0;
  for (auto it = std::filesystem::recursive_directory_iterator(folder, error);
       !error && it != std::filesystem::recursive_directory_iterator(); it.increment(error)) {
    std::error_code size_error;
    if (it->is_regular_file(size_error)) {
      const std::uintmax_t size = it->file_size(size_error);
      if (!size_error) bytes += size;
    }
  }
  return bytes;
}

// The sparse map as a PLY point cloud (x y z and the number of observing keyframes).
void WritePointCloud(const std::filesystem::path& path,
                     const std::vector<std::shared_ptr<slam::MapPoint>>& points) {
  WriteFileAtomically(path, [&points](std::ostream& file) {
    file << "ply\nformat binary_little_endian 1.0\ncomment RGBDS-SLAM sparse map\n"
         << "element vertex " << points.size() << "\n"
         << "property float x\nproperty float y\nproperty float z\n"
         << "property uchar observations\nend_header\n";
    for (const auto& point : points) {
      const float xyz[3] = {static_cast<float>(point->p_world.x()),
                            static_cast<float>(point->p_world.y()),
                            static_cast<float>(point->p_world.z())};
      const auto observations =
          static_cast<unsigned char>(std::min<std::size_t>(point->observations.size(), 255));
      file.write(reinterpret_cast<const char*>(xyz), sizeof(xyz));
      file.write(reinterpret_cast<const char*>(&observations), 1);
    }
  });
}

void AddDeviceOption(CLI::App& command, std::string* device) {
  command
      .add_option("--device", *device,
                  "Where Gaussian mapping and rendering run: auto (CUDA when this build has it "
                  "and a GPU is present, else the CPU), cpu or cuda")
      ->capture_default_str();
}

void AddOptionalOutputFlags(CLI::App& command, bool* semantic_ply, bool* depth_exr) {
  command.add_flag("--semantic-ply", *semantic_ply,
                   "Also write gaussians_semantic.ply (the semantic colours as a 3DGS map, as "
                   "large as gaussians.ply; the semantics are in map/ and gaussians.ply anyway)");
  command.add_flag("--depth-exr", *depth_exr,
                   "Also write each rendered depth as float32 metres (depth_N.exr, 1.1 MB a frame "
                   "at 640x480); the 16-bit depth_N.png is always written");
}

ComputeDevice ResolveDeviceArgument(const std::string& device) {
  RGBDS_CHECK(device == "auto" || device == "cpu" || device == "cuda",
              "--device is '{}', expected auto, cpu or cuda", device);
  const ComputeDevice resolved = ResolveComputeDevice(ParseComputeDevice(device));
  spdlog::info("Gaussian mapping on {}", DeviceDescription(resolved));
  if (resolved == ComputeDevice::kCuda) {
    // Until tools/gpu_check.sh has passed on a GPU (docs/design.md, "The CUDA back-end").
    spdlog::warn(
        "the CUDA back-end is experimental: it has not yet been validated on a GPU; use "
        "--device cpu for the tested path");
  }
  return resolved;
}

std::string DeviceDescription(ComputeDevice device) {
  if (device != ComputeDevice::kCuda) return "cpu";
  return fmt::format("cuda ({})", CudaDeviceDescription());
}

nlohmann::json SnapshotReport(const GaussianMapSnapshot& snapshot,
                              const GaussianMapperOptions& options, const PinholeCamera& camera,
                              const Dataset& dataset,
                              const std::vector<std::pair<std::size_t, Pose>>& poses,
                              std::size_t every) {
  nlohmann::json report = {{"seconds", snapshot.seconds},
                           {"gaussians", snapshot.model.size()},
                           {"keyframes", snapshot.stats.keyframes},
                           {"iterations", snapshot.stats.iterations}};
  if (!camera.distortion().IsZero() || options.exposure.mode != ExposureMode::kOff) {
    report["psnr_note"] =
        "not computed: the snapshot keeps no undistortion mask or keyframe exposures";
    return report;
  }
  GaussianMapper probe(camera, options);
  probe.RestoreModel(snapshot.model);
  RenderOutput render;
  double psnr_sum = 0.0;
  std::size_t frames = 0;
  for (const auto& [index, T_world_cam] : poses) {
    if (index % every != 0) continue;
    const FrameData frame = dataset.Load(index);
    probe.Render(camera, T_world_cam, &render);
    psnr_sum += ComputePsnr(ToRgb8(render.rgb), frame.rgb).psnr_db;
    ++frames;
  }
  if (frames > 0) report["psnr_db"] = psnr_sum / static_cast<double>(frames);
  report["psnr_frames"] = frames;
  report["psnr_note"] = fmt::format(
      "the map as it stood then, rendered at the final tracked poses of the every-{} frames",
      every);
  return report;
}

}  // namespace rgbds::app
