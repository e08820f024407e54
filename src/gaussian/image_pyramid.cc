#include "rgbds/gaussian/image_pyramid.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "rgbds/core/error.h"

namespace rgbds {
namespace {

// Area weights of one axis resampled from `source` to `destination` pixels. In units of
// 1 / destination, destination pixel i covers [i source, (i + 1) source) and source pixel s
// covers [s destination, (s + 1) destination), so every overlap is an exact integer and the
// overlaps of one destination pixel sum to `source`.
struct AxisFootprints {
  std::vector<int> begin;             // [destination + 1] offsets into index / overlap / weight
  std::vector<int> index;             // source pixel of each term
  std::vector<std::int64_t> overlap;  // its covered length (units of 1 / destination)
  std::vector<float> weight;          // overlap / source: the term's share of the mean
};

AxisFootprints MakeFootprints(int source, int destination) {
  AxisFootprints footprints;
  footprints.begin.reserve(destination + 1);
  for (int i = 0; i < destination; ++i) {
    footprints.begin.push_back(static_cast<int>(footprints.index.size()));
    const std::int64_t start = static_cast<std::int64_t>(i) * source;
    const std::int64_t end = start + source;
    const int first = static_cast<int>(start / destination);
    const int last = static_cast<int>(std::min<std::int64_t>((end - 1) / destination, source - 1));
    for (int s = first; s <= last; ++s) {
      const std::int64_t covered =
          std::min<std::int64_t>(end, (s + 1LL) * destination) -
          std::max<std::int64_t>(start, static_cast<std::int64_t>(s) * destination);
      if (covered <= 0) continue;
      footprints.index.push_back(s);
      footprints.overlap.push_back(covered);
      footprints.weight.push_back(static_cast<float>(static_cast<double>(covered) / source));
    }
  }
  footprints.begin.push_back(static_cast<int>(footprints.index.size()));
  return footprints;
}

void CheckImage(const cv::Mat& image, const PinholeCamera& camera, const char* what) {
  RGBDS_CHECK(image.cols == camera.width() && image.rows == camera.height(),
              "image pyramid: {} image is {}x{}, expected {}x{} like the camera", what, image.cols,
              image.rows, camera.width(), camera.height());
}

void CheckColourType(const cv::Mat& image, const char* what) {
  RGBDS_CHECK(image.type() == CV_8UC3 || image.type() == CV_32FC3,
              "image pyramid: {} image has OpenCV type {}, expected CV_8UC3 or CV_32FC3", what,
              image.type());
}

// Colour image (CV_8UC3 / 255 or CV_32FC3; type checked by the caller) to planar [3, H, W].
void ColourToPlanar(const cv::Mat& image, FloatImage* out) {
  out->Reset(image.cols, image.rows, 3);
  for (int y = 0; y < image.rows; ++y) {
    float* planes[3] = {&out->at(0, y, 0), &out->at(1, y, 0), &out->at(2, y, 0)};
    if (image.type() == CV_8UC3) {
      const std::uint8_t* row = image.ptr<std::uint8_t>(y);
      for (int x = 0; x < image.cols; ++x) {
        for (int c = 0; c < 3; ++c) planes[c][x] = row[3 * x + c] * (1.0f / 255.0f);
      }
    } else {
      const float* row = image.ptr<float>(y);
      for (int x = 0; x < image.cols; ++x) {
        for (int c = 0; c < 3; ++c) planes[c][x] = row[3 * x + c];
      }
    }
  }
}

// CV_32FC1 metres (type checked by the caller) to [1, H, W].
void DepthToPlanar(const cv::Mat& image, FloatImage* out) {
  out->Reset(image.cols, image.rows, 1);
  for (int y = 0; y < image.rows; ++y) {
    const float* row = image.ptr<float>(y);
    float* plane = &out->at(0, y, 0);
    for (int x = 0; x < image.cols; ++x) {
      // One encoding of "no measurement" below level 0: 0, what the depth loss masks out.
      plane[x] = std::isfinite(row[x]) && row[x] > 0.0f ? row[x] : 0.0f;
    }
  }
}

// The area mean is separable: the rows of each output row's footprint are first combined with
// their vertical weights (unit-stride, vectorised), then each output pixel sums its columns of
// that combined row with the horizontal weights.
void CombineRows(const float* plane, int source_width, const AxisFootprints& y_footprints, int j,
                 float* __restrict combined) {
  std::fill(combined, combined + source_width, 0.0f);
  for (int a = y_footprints.begin[j]; a < y_footprints.begin[j + 1]; ++a) {
    const float weight = y_footprints.weight[a];
    const float* __restrict row =
        plane + static_cast<std::size_t>(y_footprints.index[a]) * source_width;
    for (int x = 0; x < source_width; ++x) combined[x] += weight * row[x];
  }
}

inline float CombineColumns(const float* combined, const AxisFootprints& x_footprints, int i) {
  float sum = 0.0f;
  for (int b = x_footprints.begin[i]; b < x_footprints.begin[i + 1]; ++b) {
    sum += x_footprints.weight[b] * combined[x_footprints.index[b]];
  }
  return sum;
}

void ResampleMean(const FloatImage& source, const AxisFootprints& x_footprints,
                  const AxisFootprints& y_footprints, int width, int height,
                  std::vector<float>* row_buffer, FloatImage* out) {
  out->Reset(width, height, source.channels);
  row_buffer->resize(source.width);
  float* combined = row_buffer->data();
  for (int c = 0; c < source.channels; ++c) {
    for (int j = 0; j < height; ++j) {
      CombineRows(source.plane(c), source.width, y_footprints, j, combined);
      float* out_row = out->plane(c) + static_cast<std::size_t>(j) * width;
      for (int i = 0; i < width; ++i) out_row[i] = CombineColumns(combined, x_footprints, i);
    }
  }
}

// Invalid pixels are 0, so the area-weighted sum of the valid depths is the plain filter of the
// depth image and their covered area the filter of the validity mask: two separable passes.
void ResampleDepth(const FloatImage& source, const AxisFootprints& x_footprints,
                   const AxisFootprints& y_footprints, int width, int height,
                   std::vector<float>* row_buffer, FloatImage* out) {
  out->Reset(width, height, 1);
  const std::size_t source_width = source.width;
  row_buffer->resize(3 * source_width);
  float* combined_depth = row_buffer->data();
  float* combined_valid = combined_depth + source_width;
  float* valid_row = combined_valid + source_width;
  for (int j = 0; j < height; ++j) {
    CombineRows(source.plane(0), source.width, y_footprints, j, combined_depth);
    std::fill(combined_valid, combined_valid + source_width, 0.0f);
    for (int a = y_footprints.begin[j]; a < y_footprints.begin[j + 1]; ++a) {
      const float weight = y_footprints.weight[a];
      const float* row = source.plane(0) + y_footprints.index[a] * source_width;
      for (std::size_t x = 0; x < source_width; ++x) valid_row[x] = row[x] > 0.0f ? 1.0f : 0.0f;
      for (std::size_t x = 0; x < source_width; ++x) combined_valid[x] += weight * valid_row[x];
    }
    float* out_row = out->plane(0) + static_cast<std::size_t>(j) * width;
    for (int i = 0; i < width; ++i) {
      const float valid_area = CombineColumns(combined_valid, x_footprints, i);
      out_row[i] =
          valid_area > 0.0f ? CombineColumns(combined_depth, x_footprints, i) / valid_area : 0.0f;
    }
  }
}

void ResampleMajority(const cv::Mat& source, const AxisFootprints& x_footprints,
                      const AxisFootprints& y_footprints, int width, int height, cv::Mat* out) {
  out->create(height, width, CV_16UC1);
  // (id, covered area in exact integer units, so that ties are exact); reused for every pixel.
  std::vector<std::pair<std::uint16_t, std::int64_t>> votes;
  for (int j = 0; j < height; ++j) {
    std::uint16_t* out_row = out->ptr<std::uint16_t>(j);
    for (int i = 0; i < width; ++i) {
      // Label images are mostly uniform regions: a footprint of one id needs no vote.
      const std::uint16_t first_id = source.ptr<std::uint16_t>(
          y_footprints.index[y_footprints.begin[j]])[x_footprints.index[x_footprints.begin[i]]];
      bool uniform = true;
      for (int a = y_footprints.begin[j]; a < y_footprints.begin[j + 1] && uniform; ++a) {
        const std::uint16_t* row = source.ptr<std::uint16_t>(y_footprints.index[a]);
        for (int b = x_footprints.begin[i]; b < x_footprints.begin[i + 1]; ++b) {
          uniform = uniform && row[x_footprints.index[b]] == first_id;
        }
      }
      if (uniform) {
        out_row[i] = first_id;
        continue;
      }
      votes.clear();
      for (int a = y_footprints.begin[j]; a < y_footprints.begin[j + 1]; ++a) {
        const std::uint16_t* row = source.ptr<std::uint16_t>(y_footprints.index[a]);
        for (int b = x_footprints.begin[i]; b < x_footprints.begin[i + 1]; ++b) {
          const std::uint16_t id = row[x_footprints.index[b]];
          const std::int64_t area = y_footprints.overlap[a] * x_footprints.overlap[b];
          auto vote = std::find_if(votes.begin(), votes.end(),
                                   [id](const auto& entry) { return entry.first == id; });
          if (vote == votes.end()) {
            votes.emplace_back(id, area);
          } else {
            vote->second += area;
          }
        }
      }
      std::pair<std::uint16_t, std::int64_t> best = votes.front();
      for (const auto& vote : votes) {
        if (vote.second > best.second || (vote.second == best.second && vote.first < best.first)) {
          best = vote;
        }
      }
      out_row[i] = best.first;
    }
  }
}

}  // namespace

void ImagePyramidOptions::Check() const {
  RGBDS_CHECK(levels >= 1 && levels <= 16,
              "ImagePyramidOptions.levels is {}, expected 1 (full resolution only) to 16", levels);
}

ImagePyramid ImagePyramid::Build(const PinholeCamera& camera, const ImagePyramidInput& input,
                                 const ImagePyramidOptions& options) {
  ImagePyramid pyramid;
  pyramid.Rebuild(camera, input, options);
  return pyramid;
}

void ImagePyramid::Rebuild(const PinholeCamera& camera, const ImagePyramidInput& input,
                           const ImagePyramidOptions& options) {
  options.Check();
  camera.Check("image pyramid camera");
  RGBDS_CHECK(!input.rgb.empty(), "image pyramid: the rgb image is empty");
  CheckImage(input.rgb, camera, "rgb");
  CheckColourType(input.rgb, "rgb");
  if (!input.depth.empty()) {
    CheckImage(input.depth, camera, "depth");
    RGBDS_CHECK(input.depth.type() == CV_32FC1,
                "image pyramid: depth image has OpenCV type {}, expected CV_32FC1 (metres)",
                input.depth.type());
  }
  if (!input.semantic_rgb.empty()) {
    CheckImage(input.semantic_rgb, camera, "semantic colour");
    CheckColourType(input.semantic_rgb, "semantic colour");
  }
  if (!input.semantic_ids.empty()) {
    CheckImage(input.semantic_ids, camera, "semantic id");
    RGBDS_CHECK(input.semantic_ids.type() == CV_16UC1,
                "image pyramid: semantic id image has OpenCV type {}, expected CV_16UC1",
                input.semantic_ids.type());
  }

  if (!input.mask.empty()) {
    CheckImage(input.mask, camera, "mask");
    RGBDS_CHECK(input.mask.type() == CV_8UC1,
                "image pyramid: mask image has OpenCV type {}, expected CV_8UC1",
                input.mask.type());
  }

  levels_.resize(options.levels);
  ImagePyramidLevel& base = levels_[0];
  base.camera = camera.PyramidLevel(0);
  ColourToPlanar(input.rgb, &base.rgb);
  // Absent inputs give empty images; Reset(0, 0, 0) keeps the allocation for the next rebuild.
  if (!input.depth.empty()) {
    DepthToPlanar(input.depth, &base.depth);
  } else {
    base.depth.Reset(0, 0, 0);
  }
  if (!input.semantic_rgb.empty()) {
    ColourToPlanar(input.semantic_rgb, &base.semantic);
  } else {
    base.semantic.Reset(0, 0, 0);
  }
  if (!input.semantic_ids.empty()) {
    input.semantic_ids.copyTo(base.semantic_ids);
  } else {
    base.semantic_ids.release();
  }
  if (!input.mask.empty()) {
    base.mask.Reset(camera.width(), camera.height(), 1);
    float* plane = base.mask.plane(0);
    for (int v = 0; v < camera.height(); ++v) {
      const std::uint8_t* row = input.mask.ptr<std::uint8_t>(v);
      for (int u = 0; u < camera.width(); ++u) {
        plane[static_cast<std::size_t>(v) * camera.width() + u] = row[u] != 0 ? 1.0f : 0.0f;
      }
    }
  } else {
    base.mask.Reset(0, 0, 0);
  }

  std::vector<float> row_buffer;  // one level-0 row (three for depth) of combined rows
  for (int l = 1; l < options.levels; ++l) {
    ImagePyramidLevel& level = levels_[l];
    level.camera = camera.PyramidLevel(l);
    const int width = level.camera.width();
    const int height = level.camera.height();
    const AxisFootprints x_footprints = MakeFootprints(camera.width(), width);
    const AxisFootprints y_footprints = MakeFootprints(camera.height(), height);
    ResampleMean(base.rgb, x_footprints, y_footprints, width, height, &row_buffer, &level.rgb);
    if (!base.depth.empty()) {
      ResampleDepth(base.depth, x_footprints, y_footprints, width, height, &row_buffer,
                    &level.depth);
    } else {
      level.depth.Reset(0, 0, 0);
    }
    if (!base.semantic.empty()) {
      ResampleMean(base.semantic, x_footprints, y_footprints, width, height, &row_buffer,
                   &level.semantic);
    } else {
      level.semantic.Reset(0, 0, 0);
    }
    if (!base.semantic_ids.empty()) {
      ResampleMajority(base.semantic_ids, x_footprints, y_footprints, width, height,
                       &level.semantic_ids);
    } else {
      level.semantic_ids.release();
    }
    if (!base.mask.empty()) {
      // The area mean is 1 exactly when every weighted pixel is 1 (the weights sum to 1 up to
      // float rounding, hence the tolerance); any invalid pixel takes at least one level-0
      // pixel's share away.
      ResampleMean(base.mask, x_footprints, y_footprints, width, height, &row_buffer, &level.mask);
      for (float& value : level.mask.data) value = value >= 1.0f - 1e-4f ? 1.0f : 0.0f;
    } else {
      level.mask.Reset(0, 0, 0);
    }
  }
}

const ImagePyramidLevel& ImagePyramid::level(int index) const {
  RGBDS_CHECK(index >= 0 && index < levels(), "image pyramid level {} requested, it has {} levels",
              index, levels());
  return levels_[index];
}

}  // namespace rgbds
