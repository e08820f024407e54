#pragma once

#include <vector>

#include <opencv2/core/types.hpp>

namespace rgbds::features {

// Picks about `budget` keypoints spread over the region [0, width) x [0, height) (ORB-SLAM's
// DistributeOctTree idea): the region is split into quadrants recursively, most populated nodes
// first once the next full round would overshoot the budget, until there are `budget` nodes or
// every node holds a single keypoint; each node then keeps its strongest keypoint. The result can
// exceed the budget by up to 3 (the last split adds up to 3 nodes) and holds every keypoint when
// there are fewer than the budget. Deterministic: ties keep the earlier keypoint of the input.
std::vector<cv::KeyPoint> DistributeByQuadTree(const std::vector<cv::KeyPoint>& keypoints,
                                               float width, float height, int budget);

}  // namespace rgbds::features
