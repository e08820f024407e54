// Usage: rgbds_screenshot_check SCREENSHOT.png MIN_COLOURS MIN_NON_WHITE_PERCENT
//
// Exits 0 when the screenshot decodes, holds at least MIN_COLOURS distinct colours and at least
// MIN_NON_WHITE_PERCENT % of pixels that are not (near) white: a page that rendered its plots and
// images, not a blank or error page. Prints what it measured either way.
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>
#include <unordered_set>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: " << argv[0] << " SCREENSHOT.png MIN_COLOURS MIN_NON_WHITE_PERCENT\n";
    return 2;
  }
  const std::string path = argv[1];
  std::size_t min_colours = 0;
  double min_non_white_percent = 0.0;
  try {
    min_colours = std::stoul(argv[2]);
    min_non_white_percent = std::stod(argv[3]);
  } catch (const std::exception&) {
    std::cerr << "screenshot check: MIN_COLOURS '" << argv[2] << "' and MIN_NON_WHITE_PERCENT '"
              << argv[3] << "' must be numbers\n";
    return 2;
  }
  const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) {
    std::cerr << "screenshot check: " << path << " is missing or not an image\n";
    return 1;
  }
  std::unordered_set<std::uint32_t> colours;
  std::size_t non_white = 0;
  for (int v = 0; v < image.rows; ++v) {
    const cv::Vec3b* row = image.ptr<cv::Vec3b>(v);
    for (int u = 0; u < image.cols; ++u) {
      const cv::Vec3b& pixel = row[u];
      colours.insert(std::uint32_t{pixel[0]} | std::uint32_t{pixel[1]} << 8 |
                     std::uint32_t{pixel[2]} << 16);
      if (pixel[0] < 240 || pixel[1] < 240 || pixel[2] < 240) ++non_white;
    }
  }
  const double non_white_percent = 100.0 * non_white / (double(image.rows) * image.cols);
  std::cout << "screenshot " << path << ": " << image.cols << "x" << image.rows << ", "
            << colours.size() << " distinct colours, " << non_white_percent
            << " % non-white pixels\n";
  if (colours.size() < min_colours || non_white_percent < min_non_white_percent) {
    std::cerr << "screenshot check: expected at least " << min_colours << " colours and "
              << min_non_white_percent << " % non-white pixels (a blank page?)\n";
    return 1;
  }
  return 0;
}
