// Our ORB extractor (rgbds::features::OrbExtractor) against cv::ORB with the same feature count,
// scale factor and levels, on the same frames in the same run: time per frame (median over the
// frames, best of --repeats runs each), keypoints found, and spatial spread (fraction of an 8x8
// grid of cells holding a keypoint, coefficient of variation of the cell counts).
//
//   build/bench/rgbds_orb_benchmark [--frames DIR] [--max-frames N] [--features N] [--threads T]
//
// Frames: the TUM sequence at --frames (default: the shared data's tum_fr1_rpy_250) when it is
// there, and always frame 0 of the project's synthetic sequence.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbds/features/orb_extractor.h"
#include "synthetic_frame.h"

namespace rgbds {
namespace {

struct Figures {
  std::vector<double> milliseconds;
  std::vector<double> keypoints;
  std::vector<double> occupied_fraction;
  std::vector<double> count_variation;
};

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

double Mean(const std::vector<double>& values) {
  double sum = 0.0;
  for (const double value : values) sum += value;
  return values.empty() ? 0.0 : sum / values.size();
}

void AddSpread(const std::vector<cv::KeyPoint>& keypoints, cv::Size size, Figures* figures) {
  constexpr int kGrid = 8;
  std::vector<int> counts(kGrid * kGrid, 0);
  for (const cv::KeyPoint& keypoint : keypoints) {
    const int column =
        std::clamp(static_cast<int>(keypoint.pt.x * kGrid / size.width), 0, kGrid - 1);
    const int row = std::clamp(static_cast<int>(keypoint.pt.y * kGrid / size.height), 0, kGrid - 1);
    ++counts[row * kGrid + column];
  }
  double occupied = 0.0;
  double mean = 0.0;
  for (const int count : counts) {
    occupied += count > 0 ? 1.0 : 0.0;
    mean += count;
  }
  mean /= counts.size();
  double variance = 0.0;
  for (const int count : counts) variance += (count - mean) * (count - mean);
  figures->keypoints.push_back(static_cast<double>(keypoints.size()));
  figures->occupied_fraction.push_back(occupied / counts.size());
  figures->count_variation.push_back(mean > 0.0 ? std::sqrt(variance / counts.size()) / mean : 0.0);
}

using Detector = std::function<void(const cv::Mat&, std::vector<cv::KeyPoint>*, cv::Mat*)>;

// Best of `repeats` timed runs after one warm-up run, so that a busy shared machine inflates
// the figure as little as possible.
void Measure(const Detector& detect, const cv::Mat& gray, int repeats, Figures* figures) {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  detect(gray, &keypoints, &descriptors);
  double best = 1e30;
  for (int repeat = 0; repeat < repeats; ++repeat) {
    const auto start = std::chrono::steady_clock::now();
    detect(gray, &keypoints, &descriptors);
    const auto stop = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double, std::milli>(stop - start).count());
  }
  figures->milliseconds.push_back(best);
  AddSpread(keypoints, gray.size(), figures);
}

std::vector<cv::Mat> ReadTumFrames(const std::filesystem::path& folder, int max_frames) {
  std::vector<cv::Mat> frames;
  std::ifstream list(folder / "rgb.txt");
  std::string line;
  while (std::getline(list, line) && static_cast<int>(frames.size()) < max_frames) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string timestamp;
    std::string file;
    fields >> timestamp >> file;
    cv::Mat gray = cv::imread((folder / file).string(), cv::IMREAD_GRAYSCALE);
    if (!gray.empty()) frames.push_back(gray);
  }
  return frames;
}

void PrintTable(const std::string& title, int frame_count, const Figures& ours,
                const Figures& opencv) {
  std::printf("\n%s (%d frame%s)\n", title.c_str(), frame_count, frame_count == 1 ? "" : "s");
  std::printf("  %-28s %12s %12s %14s %12s\n", "extractor", "ms/frame", "keypoints", "8x8 occupied",
              "cell CV");
  for (const auto& [name, figures] :
       {std::pair<const char*, const Figures*>{"rgbds OrbExtractor", &ours},
        std::pair<const char*, const Figures*>{"cv::ORB (1.2, 8 levels)", &opencv}}) {
    std::printf("  %-28s %12.2f %12.0f %13.1f%% %12.2f\n", name, Median(figures->milliseconds),
                Mean(figures->keypoints), 100.0 * Mean(figures->occupied_fraction),
                Mean(figures->count_variation));
  }
  std::printf("  ratio ours / cv::ORB time: %.2f\n",
              Median(ours.milliseconds) / Median(opencv.milliseconds));
}

int Run(int argc, char** argv) {
  CLI::App app("ORB extraction: rgbds OrbExtractor vs cv::ORB");
  std::string frames_folder = std::string(RGBDS_SHARED_DATA) + "/tum_fr1_rpy_250";
  int max_frames = 100;
  int features = 1000;
  int threads = 1;
  int repeats = 3;
  app.add_option("--frames", frames_folder, "TUM sequence folder (rgb.txt, rgb/)");
  app.add_option("--max-frames", max_frames, "TUM frames to use");
  app.add_option("--features", features, "keypoints asked of both extractors");
  app.add_option("--threads", threads,
                 "OpenCV's worker threads (cv::setNumThreads; 1 = the tracker's single thread)");
  app.add_option("--repeats", repeats, "timed runs per frame (the best is kept)");
  CLI11_PARSE(app, argc, argv);
  cv::setNumThreads(threads);

  features::OrbExtractorOptions options;
  options.n_features = features;
  features::OrbExtractor extractor(options);
  const Detector ours = [&](const cv::Mat& gray, std::vector<cv::KeyPoint>* keypoints,
                            cv::Mat* descriptors) {
    extractor.Extract(gray, keypoints, descriptors);
  };
  const cv::Ptr<cv::ORB> orb = cv::ORB::create(features, 1.2f, 8);
  const Detector opencv = [&](const cv::Mat& gray, std::vector<cv::KeyPoint>* keypoints,
                              cv::Mat* descriptors) {
    orb->detectAndCompute(gray, cv::noArray(), *keypoints, *descriptors);
  };

  std::printf("features %d, OpenCV threads %d, best of %d runs per frame\n", features,
              cv::getNumThreads(), repeats);
  const std::vector<cv::Mat> tum = ReadTumFrames(frames_folder, max_frames);
  if (tum.empty()) {
    std::printf("\nno TUM frames at %s: skipped\n", frames_folder.c_str());
  } else {
    Figures ours_figures;
    Figures opencv_figures;
    for (const cv::Mat& gray : tum) {
      Measure(ours, gray, repeats, &ours_figures);
      Measure(opencv, gray, repeats, &opencv_figures);
    }
    PrintTable("TUM " + frames_folder, static_cast<int>(tum.size()), ours_figures, opencv_figures);
  }

  const bench::SyntheticFrame synthetic = bench::LoadSyntheticFrame0("orb_benchmark");
  cv::Mat synthetic_gray;
  cv::cvtColor(synthetic.frame.rgb, synthetic_gray, cv::COLOR_RGB2GRAY);
  Figures ours_figures;
  Figures opencv_figures;
  Measure(ours, synthetic_gray, 10 * repeats, &ours_figures);
  Measure(opencv, synthetic_gray, 10 * repeats, &opencv_figures);
  PrintTable("synthetic sequence, frame 0", 1, ours_figures, opencv_figures);
  return 0;
}

}  // namespace
}  // namespace rgbds

int main(int argc, char** argv) { return rgbds::Run(argc, argv); }
