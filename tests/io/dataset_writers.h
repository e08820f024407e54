#pragma once

// Tiny datasets of every layout, written with the known pixels and poses of io_test_support.h:
// kWidth x kHeight images, frame i has TestColour / TestDepthValue / TestLabel / TestPose(i).

#include <string>

#include <fmt/format.h>

#include "io_test_support.h"

namespace rgbds::test {

inline constexpr int kWidth = 32;
inline constexpr int kHeight = 24;

inline void WriteSemanticNerf(const std::filesystem::path& root, int frames,
                              bool semantics = true) {
  std::string trajectory;
  for (int i = 0; i < frames; ++i) {
    WriteRgbPattern(root / "rgb" / fmt::format("rgb_{}.png", i), kWidth, kHeight, i);
    WriteDepthPattern(root / "depth" / fmt::format("depth_{}.png", i), kWidth, kHeight, i);
    if (semantics) {
      WriteLabelPattern(root / "semantic_class" / fmt::format("semantic_class_{}.png", i), kWidth,
                        kHeight, i);
    }
    trajectory += MatrixLine(TestPose(i));
  }
  WriteText(root / "traj_w_c.txt", trajectory);
}

// NICE-SLAM layout; cam_params.json goes into `cam_params_folder` (the scene or its parent).
inline void WriteReplicaNice(const std::filesystem::path& scene, int frames, int poses,
                             const std::filesystem::path& cam_params_folder) {
  for (int i = 0; i < frames; ++i) {
    WriteRgbPattern(scene / "results" / fmt::format("frame{:06d}.png", i), kWidth, kHeight, i);
    WriteDepthPattern(scene / "results" / fmt::format("depth{:06d}.png", i), kWidth, kHeight, i);
  }
  std::string trajectory;
  for (int i = 0; i < poses; ++i) trajectory += MatrixLine(TestPose(i));
  WriteText(scene / "traj.txt", trajectory);
  WriteText(cam_params_folder / "cam_params.json",
            R"({"camera": {"w": 32, "h": 24, "fx": 16.0, "fy": 17.0, "cx": 15.5, "cy": 11.5,
               "scale": 6553.5}})");
}

inline void WriteSgs(const std::filesystem::path& root, int frames) {
  std::string trajectory;
  for (int i = 0; i < frames; ++i) {
    WriteRgbPattern(root / "frames" / fmt::format("frame{:06d}.png", i), kWidth, kHeight, i);
    WriteDepthPattern(root / "depths" / fmt::format("depth{:06d}.png", i), kWidth, kHeight, i);
    WriteLabelPattern(root / "semantics_id" / fmt::format("semantic{:06d}.png", i), kWidth, kHeight,
                      i);
    WriteRgbPattern(root / "semantics_color" / fmt::format("semantic{:06d}.png", i), kWidth,
                    kHeight, i);
    trajectory += MatrixLine(TestPose(i));
  }
  WriteText(root / "traj.txt", trajectory);
}

// ScanNet with colour at twice the depth resolution; frame numbers 0, 10, 20, ... (an export of
// every 10th frame); the pose of the second frame is all -inf.
inline void WriteScanNet(const std::filesystem::path& root, int frames, bool labels = true) {
  for (int i = 0; i < frames; ++i) {
    const int number = 10 * i;
    WriteRgbPattern(root / "color" / fmt::format("{}.png", number), 2 * kWidth, 2 * kHeight, i);
    WriteDepthPattern(root / "depth" / fmt::format("{}.png", number), kWidth, kHeight, i);
    if (labels) {
      // ScanNet ids 1..8 (TestLabel + 1), at the colour resolution like the release.
      cv::Mat ids(2 * kHeight, 2 * kWidth, CV_16UC1);
      for (int y = 0; y < ids.rows; ++y) {
        for (int x = 0; x < ids.cols; ++x) {
          ids.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(TestLabel(x / 2, y / 2, i) + 1);
        }
      }
      std::filesystem::create_directories(root / "label-filt");
      cv::imwrite((root / "label-filt" / fmt::format("{}.png", number)).string(), ids);
    }
    std::string pose = MatrixBlock(TestPose(i));
    if (i == 1)
      pose =
          "-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n"
          "-inf -inf -inf -inf\n";
    WriteText(root / "pose" / fmt::format("{}.txt", number), pose);
  }
  WriteText(root / "intrinsic" / "intrinsic_depth.txt",
            "28.5 0 15.25 0\n0 29.5 11.75 0\n0 0 1 0\n0 0 0 1\n");
  WriteText(root / "intrinsic" / "intrinsic_color.txt", "57 0 31 0\n0 59 23 0\n0 0 1 0\n0 0 0 1\n");
}

inline void WriteSevenScenes(const std::filesystem::path& root, int frames) {
  for (int i = 0; i < frames; ++i) {
    WriteRgbPattern(root / fmt::format("frame-{:06d}.color.png", i), 640, 480, i);
    cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(1000 + i));
    depth.at<std::uint16_t>(1, 2) = 65535;
    depth.at<std::uint16_t>(1, 3) = 0;
    std::filesystem::create_directories(root);
    cv::imwrite((root / fmt::format("frame-{:06d}.depth.png", i)).string(), depth);
    WriteText(root / fmt::format("frame-{:06d}.pose.txt", i), MatrixBlock(TestPose(i)));
  }
}

// TUM timestamps: rgb at 100 + i/30, depth 5 ms later; ground truth every 10 ms from 99.9 s.
inline double TumRgbTime(int i) { return 100.0 + i / 30.0; }
inline double TumDepthTime(int i) { return TumRgbTime(i) + 0.005; }

inline std::string TumQuaternionLine(double timestamp, const Pose& pose) {
  const Eigen::Quaterniond q(pose.rotation());
  const Eigen::Vector3d t = pose.translation();
  return fmt::format("{:.6f} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n", timestamp,
                     t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
}

inline void WriteTum(const std::filesystem::path& root, int frames) {
  std::string rgb_list = "# color images\n# timestamp filename\n";
  std::string depth_list = "# depth maps\n# timestamp filename\n";
  for (int i = 0; i < frames; ++i) {
    const std::string rgb_name = fmt::format("rgb/{:.6f}.png", TumRgbTime(i));
    const std::string depth_name = fmt::format("depth/{:.6f}.png", TumDepthTime(i));
    WriteRgbPattern(root / rgb_name, kWidth, kHeight, i);
    WriteDepthPattern(root / depth_name, kWidth, kHeight, i);
    rgb_list += fmt::format("{:.6f} {}\n", TumRgbTime(i), rgb_name);
    depth_list += fmt::format("{:.6f} {}\n", TumDepthTime(i), depth_name);
  }
  WriteText(root / "rgb.txt", rgb_list);
  WriteText(root / "depth.txt", depth_list);
  // Ground truth poses at the frame times + 2 ms (nearest), and some in between.
  std::string ground_truth = "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
  for (int i = 0; i < frames; ++i) {
    ground_truth += TumQuaternionLine(TumRgbTime(i) + 0.002, TestPose(i));
    ground_truth += TumQuaternionLine(TumRgbTime(i) + 0.015, TestPose(i + 100));
  }
  WriteText(root / "groundtruth.txt", ground_truth);
}

}  // namespace rgbds::test
