#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace rgbds::features::testing {

// A 640x480 grey image with corners everywhere: a smooth random background, a few hundred filled
// circles, rectangles and triangles of random grey levels, mild noise. `contrast` scales the
// shapes' and noise's amplitude around mid-grey. Fixed seed: the same image on every run.
inline cv::Mat TexturedImage(unsigned seed = 7, double contrast = 1.0, int width = 640,
                             int height = 480) {
  cv::RNG rng(seed);
  cv::Mat coarse(height / 40 + 2, width / 40 + 2, CV_32F);
  rng.fill(coarse, cv::RNG::UNIFORM, 96.0, 160.0);
  cv::Mat image;
  cv::resize(coarse, image, cv::Size(width, height), 0.0, 0.0, cv::INTER_CUBIC);
  const int shapes = width * height / 1000;
  for (int i = 0; i < shapes; ++i) {
    const cv::Point centre(rng.uniform(0, width), rng.uniform(0, height));
    const double grey = 128.0 + contrast * rng.uniform(-110.0, 110.0);
    const int extent = rng.uniform(4, 28);
    switch (rng.uniform(0, 3)) {
      case 0:
        cv::circle(image, centre, extent, cv::Scalar(grey), cv::FILLED, cv::LINE_AA);
        break;
      case 1:
        cv::rectangle(image, cv::Rect(centre.x, centre.y, extent, rng.uniform(4, 28)),
                      cv::Scalar(grey), cv::FILLED);
        break;
      default: {
        const cv::Point triangle[3] = {centre,
                                       centre + cv::Point(rng.uniform(-extent, extent), extent),
                                       centre + cv::Point(extent, rng.uniform(-extent, extent))};
        cv::fillConvexPoly(image, triangle, 3, cv::Scalar(grey), cv::LINE_AA);
      }
    }
  }
  cv::Mat noise(height, width, CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 3.0 * contrast);
  image += noise;
  cv::Mat gray;
  image.convertTo(gray, CV_8U);
  return gray;
}

// Strong corners in the left quarter only, faint texture elsewhere: a detector that keeps the
// strongest responses (cv::ORB) crowds into the left quarter, one that spreads by cells does not.
inline cv::Mat UnevenContrastImage() {
  cv::Mat image = TexturedImage(11, 0.12);
  const cv::Mat strong = TexturedImage(12, 1.0);
  const cv::Rect left(0, 0, image.cols / 4, image.rows);
  strong(left).copyTo(image(left));
  return image;
}

}  // namespace rgbds::features::testing
