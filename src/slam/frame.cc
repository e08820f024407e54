#include "rgbds/slam/frame.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/slam/map_point.h"

namespace rgbds::slam {

std::shared_ptr<const FrameCalibration> FrameCalibration::Make(
    const PinholeCamera& camera, double baseline, double th_depth_baselines,
    const features::OrbExtractor& extractor, bool depth_weights,
    const DepthNoiseModel& depth_noise) {
  auto calibration = std::make_shared<FrameCalibration>();
  calibration->camera = camera;
  calibration->intrinsics = {camera.fx(), camera.fy(), camera.cx(), camera.cy(),
                             baseline * camera.fx()};
  calibration->bounds = features::UndistortedBounds(camera);
  calibration->th_depth = baseline * th_depth_baselines;
  calibration->levels = extractor.levels();
  calibration->scale_factor = extractor.options().scale_factor;
  calibration->log_scale_factor = std::log(extractor.options().scale_factor);
  calibration->scale_factors = extractor.scale_factors();
  calibration->level_sigma2 = extractor.level_sigma2();
  calibration->inverse_level_sigma2 = extractor.inverse_level_sigma2();
  calibration->depth_weights = depth_weights;
  calibration->depth_noise = depth_noise;
  return calibration;
}

double FrameCalibration::DisparityInformation(float depth) const {
  if (!depth_weights || !(depth > 0.0f)) return 0.0;
  const double z = depth;
  const double sigma = intrinsics.bf * depth_noise.Sigma(z) / (z * z);
  return 1.0 / (sigma * sigma);
}

Eigen::Vector3d FrameFeatures::PointInCamera(std::size_t i, const PinholeCamera& camera) const {
  return camera.BackProject(undistorted[i].cast<double>(), depth[i]);
}

std::shared_ptr<const FrameFeatures> ExtractFrameFeatures(const FrameCalibration& calibration,
                                                          features::OrbExtractor* extractor,
                                                          const cv::Mat& image,
                                                          const cv::Mat& depth) {
  RGBDS_CHECK(!image.empty(), "frame image is empty, expected a {}x{} image",
              calibration.camera.width(), calibration.camera.height());
  RGBDS_CHECK(depth.empty() || (depth.type() == CV_32FC1 && depth.size() == image.size()),
              "depth image is {}x{} (type {}), expected {}x{} CV_32FC1 metres", depth.cols,
              depth.rows, depth.type(), image.cols, image.rows);
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_RGB2GRAY);
  } else {
    RGBDS_CHECK(image.type() == CV_8UC1, "frame image has type {}, expected CV_8UC1 or CV_8UC3",
                image.type());
    gray = image;
  }
  auto result = std::make_shared<FrameFeatures>();
  extractor->Extract(gray, &result->keypoints, &result->descriptors);
  result->undistorted = features::UndistortKeypoints(calibration.camera, result->keypoints);
  const std::size_t n = result->keypoints.size();
  result->depth.assign(n, -1.0f);
  result->u_right.assign(n, -1.0f);
  std::vector<int> levels(n);
  for (std::size_t i = 0; i < n; ++i) {
    const cv::KeyPoint& keypoint = result->keypoints[i];
    levels[i] = keypoint.octave;
    if (depth.empty()) continue;
    const int u = static_cast<int>(std::lround(keypoint.pt.x));
    const int v = static_cast<int>(std::lround(keypoint.pt.y));
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
    const float z = depth.at<float>(v, u);
    if (!std::isfinite(z) || z <= 0.0f) continue;
    result->depth[i] = z;
    result->u_right[i] =
        result->undistorted[i].x() - static_cast<float>(calibration.intrinsics.bf) / z;
  }
  result->grid = features::FeatureGrid(result->undistorted, levels, calibration.bounds);
  cv::Mat small;
  cv::resize(gray, small, cv::Size(32, 24), 0, 0, cv::INTER_AREA);
  small.convertTo(result->thumbnail, CV_32F);
  cv::GaussianBlur(result->thumbnail, result->thumbnail, cv::Size(3, 3), 0.0);
  result->thumbnail -= cv::mean(result->thumbnail)[0];
  const double norm = cv::norm(result->thumbnail);
  if (norm > 0.0) result->thumbnail /= norm;
  return result;
}

void Frame::ClearMatches() {
  std::fill(map_points.begin(), map_points.end(), nullptr);
  std::fill(outlier.begin(), outlier.end(), false);
}

int Frame::DiscardOutliers() {
  int remaining = 0;
  for (std::size_t i = 0; i < map_points.size(); ++i) {
    if (map_points[i] == nullptr) continue;
    if (outlier[i]) {
      map_points[i] = nullptr;
      outlier[i] = false;
    } else {
      ++remaining;
    }
  }
  return remaining;
}

features::BagOfWords ComputeBagOfWords(const features::Vocabulary& vocabulary,
                                       const FrameFeatures& features) {
  constexpr int kDirectIndexDepth = 1;
  return vocabulary.Transform(features.descriptors,
                              std::max(0, vocabulary.depth() - kDirectIndexDepth));
}

}  // namespace rgbds::slam
