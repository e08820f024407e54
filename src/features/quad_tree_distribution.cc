#include "quad_tree_distribution.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace rgbds::features {
namespace {

// A node covers [min_x, max_x) x [min_y, max_y) and owns the keypoint indices
// order[begin, end): splitting partitions that range in place, so no node allocates.
struct QuadNode {
  float min_x;
  float min_y;
  float max_x;
  float max_y;
  int begin;
  int end;

  int count() const { return end - begin; }
  // Keypoints have distinct whole-pixel positions, so a node below a pixel in both directions
  // holds one at most; the check only guards against duplicated input.
  bool CanSplit() const { return count() > 1 && (max_x - min_x >= 1.0f || max_y - min_y >= 1.0f); }
};

class QuadTree {
 public:
  QuadTree(const std::vector<cv::KeyPoint>& keypoints, float width, float height)
      : keypoints_(keypoints), order_(keypoints.size()) {
    for (std::size_t i = 0; i < order_.size(); ++i) {
      order_[i] = static_cast<int>(i);
    }
    // Square-ish root nodes (one for 4:3 images, two for wide ones), as a square node splits
    // into square children.
    const int roots = std::max(1, static_cast<int>(std::lround(width / height)));
    const float root_width = width / static_cast<float>(roots);
    auto root_of = [&](int index) {
      return std::clamp(static_cast<int>(keypoints_[index].pt.x / root_width), 0, roots - 1);
    };
    std::stable_sort(order_.begin(), order_.end(),
                     [&](int a, int b) { return root_of(a) < root_of(b); });
    int begin = 0;
    for (int root = 0; root < roots; ++root) {
      int end = begin;
      while (end < static_cast<int>(order_.size()) && root_of(order_[end]) == root) {
        ++end;
      }
      if (end > begin) {
        leaves_.push_back({root_width * static_cast<float>(root), 0.0f,
                           root_width * static_cast<float>(root + 1), height, begin, end});
      }
      begin = end;
    }
  }

  void Refine(std::size_t budget) {
    std::vector<std::size_t> splittable;
    while (leaves_.size() < budget) {
      splittable.clear();
      for (std::size_t i = 0; i < leaves_.size(); ++i) {
        if (leaves_[i].CanSplit()) {
          splittable.push_back(i);
        }
      }
      if (splittable.empty()) {
        return;
      }
      const bool round_may_overshoot = leaves_.size() + 3 * splittable.size() > budget;
      if (round_may_overshoot) {
        // The budget's last nodes go to the densest areas: split the most populated first.
        std::stable_sort(splittable.begin(), splittable.end(), [&](std::size_t a, std::size_t b) {
          return leaves_[a].count() > leaves_[b].count();
        });
      }
      for (const std::size_t leaf : splittable) {
        Split(leaf);
        if (round_may_overshoot && leaves_.size() >= budget) {
          return;
        }
      }
    }
  }

  std::vector<cv::KeyPoint> Strongest() const {
    std::vector<cv::KeyPoint> result;
    result.reserve(leaves_.size());
    for (const QuadNode& leaf : leaves_) {
      int best = order_[leaf.begin];
      for (int i = leaf.begin + 1; i < leaf.end; ++i) {
        const int candidate = order_[i];
        if (keypoints_[candidate].response > keypoints_[best].response ||
            (keypoints_[candidate].response == keypoints_[best].response && candidate < best)) {
          best = candidate;
        }
      }
      result.push_back(keypoints_[best]);
    }
    return result;
  }

 private:
  // Replaces leaves_[leaf] by its non-empty quadrants (the first in place, the others appended).
  void Split(std::size_t leaf) {
    const QuadNode parent = leaves_[leaf];
    const float mid_x = 0.5f * (parent.min_x + parent.max_x);
    const float mid_y = 0.5f * (parent.min_y + parent.max_y);
    auto* first = order_.data() + parent.begin;
    auto* last = order_.data() + parent.end;
    auto* mid_row = std::partition(first, last, [&](int i) { return keypoints_[i].pt.y < mid_y; });
    auto* top_mid =
        std::partition(first, mid_row, [&](int i) { return keypoints_[i].pt.x < mid_x; });
    auto* bottom_mid =
        std::partition(mid_row, last, [&](int i) { return keypoints_[i].pt.x < mid_x; });
    auto offset = [&](const int* p) { return static_cast<int>(p - order_.data()); };
    const QuadNode children[4] = {
        {parent.min_x, parent.min_y, mid_x, mid_y, parent.begin, offset(top_mid)},
        {mid_x, parent.min_y, parent.max_x, mid_y, offset(top_mid), offset(mid_row)},
        {parent.min_x, mid_y, mid_x, parent.max_y, offset(mid_row), offset(bottom_mid)},
        {mid_x, mid_y, parent.max_x, parent.max_y, offset(bottom_mid), parent.end}};
    bool replaced = false;
    for (const QuadNode& child : children) {
      if (child.count() == 0) {
        continue;
      }
      if (!replaced) {
        leaves_[leaf] = child;
        replaced = true;
      } else {
        leaves_.push_back(child);
      }
    }
  }

  const std::vector<cv::KeyPoint>& keypoints_;
  std::vector<int> order_;
  std::vector<QuadNode> leaves_;
};

}  // namespace

std::vector<cv::KeyPoint> DistributeByQuadTree(const std::vector<cv::KeyPoint>& keypoints,
                                               float width, float height, int budget) {
  if (keypoints.empty() || budget <= 0 || width <= 0.0f || height <= 0.0f) {
    return {};
  }
  QuadTree tree(keypoints, width, height);
  tree.Refine(static_cast<std::size_t>(budget));
  return tree.Strongest();
}

}  // namespace rgbds::features
