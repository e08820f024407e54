#include "quad_tree_distribution.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <utility>

namespace rgbds::features {
namespace {

std::vector<cv::KeyPoint> RandomKeypoints(int count, float width, float height, unsigned seed) {
  std::mt19937 engine(seed);
  std::set<std::pair<int, int>> used;
  std::vector<cv::KeyPoint> keypoints;
  while (static_cast<int>(keypoints.size()) < count) {
    const int x = static_cast<int>(engine() % static_cast<unsigned>(width));
    const int y = static_cast<int>(engine() % static_cast<unsigned>(height));
    if (used.insert({x, y}).second) {
      keypoints.emplace_back(static_cast<float>(x), static_cast<float>(y), 7.0f, -1.0f,
                             static_cast<float>(engine() % 100));
    }
  }
  return keypoints;
}

TEST(DistributeByQuadTree, KeepsEverythingBelowTheBudget) {
  const auto keypoints = RandomKeypoints(50, 600, 440, 1);
  EXPECT_EQ(DistributeByQuadTree(keypoints, 600, 440, 100).size(), 50u);
  EXPECT_TRUE(DistributeByQuadTree({}, 600, 440, 100).empty());
  EXPECT_TRUE(DistributeByQuadTree(keypoints, 600, 440, 0).empty());
}

TEST(DistributeByQuadTree, MeetsTheBudgetWithinOneSplit) {
  const auto keypoints = RandomKeypoints(5000, 600, 440, 2);
  for (const int budget : {1, 10, 97, 300, 1000}) {
    const auto kept = DistributeByQuadTree(keypoints, 600, 440, budget);
    EXPECT_GE(static_cast<int>(kept.size()), budget);
    EXPECT_LE(static_cast<int>(kept.size()), budget + 3);
  }
}

TEST(DistributeByQuadTree, SpreadsOverClustersAndKeepsTheStrongest) {
  // A dense, strong cluster in one corner and sparse weak points elsewhere: strongest-first
  // selection would take only the cluster.
  std::vector<cv::KeyPoint> keypoints;
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 40; ++x) {
      keypoints.emplace_back(static_cast<float>(x), static_cast<float>(y), 7.0f, -1.0f,
                             100.0f + static_cast<float>(x + y));
    }
  }
  for (int i = 0; i < 60; ++i) {
    keypoints.emplace_back(100.0f + 8.0f * static_cast<float>(i), 300.0f, 7.0f, -1.0f, 10.0f);
  }
  const auto kept = DistributeByQuadTree(keypoints, 600, 440, 100);
  const auto weak = std::count_if(kept.begin(), kept.end(),
                                  [](const cv::KeyPoint& k) { return k.response == 10.0f; });
  EXPECT_GE(weak, 30);
  // Within the cluster the node's strongest wins, and the cluster's strongest corner is its
  // bottom-right one.
  bool has_cluster_maximum = false;
  for (const cv::KeyPoint& keypoint : kept) {
    has_cluster_maximum |= keypoint.pt == cv::Point2f(39.0f, 39.0f);
  }
  EXPECT_TRUE(has_cluster_maximum);
}

TEST(DistributeByQuadTree, IsDeterministic) {
  const auto keypoints = RandomKeypoints(3000, 600, 440, 3);
  const auto first = DistributeByQuadTree(keypoints, 600, 440, 500);
  const auto second = DistributeByQuadTree(keypoints, 600, 440, 500);
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].pt, second[i].pt);
  }
}

}  // namespace
}  // namespace rgbds::features
