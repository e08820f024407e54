#include "rgbds/slam/optim/pose_graph_optimization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "synthetic_scene.h"

namespace rgbds::slam {
namespace {

using testing::LookAtOrigin;

constexpr int kNumPoses = 100;

Pose Relative(const Pose& T_from_world, const Pose& T_to_world) {
  return T_from_world * T_to_world.inverse();
}

PoseGraphEdge MakeEdge(int from, int to, const Pose& T_from_to) {
  PoseGraphEdge edge;
  edge.from = from;
  edge.to = to;
  edge.T_from_to = T_from_to;
  return edge;
}

// A loop of keyframes around a room, as ORB-SLAM's essential graph sees it when the loop closes:
// the poses drifted along the odometry, the loop edge (last -> first) measured by the loop
// registration.
struct SyntheticLoop {
  std::vector<Pose> truth;    // T_cam_world
  std::vector<Pose> drifted;  // the initial estimate
  std::vector<PoseGraphEdge> edges;
  std::vector<bool> fixed;
};

// kNumPoses cameras on a 3 m circle (with some height variation) looking at its centre. Edges:
// odometry k -> k+1, covisibility k -> k+2 and, every 10th keyframe, k -> k+5, all from the
// truth except that odometry gets `odometry_noise_m` / `odometry_noise_rad` of noise; one loop
// edge last -> first from the truth. The initial estimate chains the odometry measurements with
// a constant bias per step (0.03 degrees and 1 mm), so that the loop's end is off by about 15 cm
// and 3 degrees. Vertex 0 is fixed at the truth.
SyntheticLoop MakeSyntheticLoop(double odometry_noise_m, double odometry_noise_rad, unsigned seed) {
  std::mt19937 random(seed);
  SyntheticLoop loop;
  for (int k = 0; k < kNumPoses; ++k) {
    const double angle = 2.0 * kPi * k / kNumPoses;
    loop.truth.push_back(LookAtOrigin(Eigen::Vector3d(
        3.0 * std::cos(angle), 0.3 * std::sin(3.0 * angle), 3.0 * std::sin(angle))));
  }
  for (int k = 0; k + 1 < kNumPoses; ++k) {
    Pose measured = Relative(loop.truth[k], loop.truth[k + 1]);
    if (odometry_noise_m > 0.0 || odometry_noise_rad > 0.0) {
      measured = testing::Perturb(measured, odometry_noise_m, odometry_noise_rad, random);
    }
    loop.edges.push_back(MakeEdge(k, k + 1, measured));
  }
  for (int k = 0; k + 2 < kNumPoses; ++k) {
    loop.edges.push_back(MakeEdge(k, k + 2, Relative(loop.truth[k], loop.truth[k + 2])));
  }
  for (int k = 0; k + 5 < kNumPoses; k += 10) {
    loop.edges.push_back(MakeEdge(k, k + 5, Relative(loop.truth[k], loop.truth[k + 5])));
  }
  loop.edges.push_back(
      MakeEdge(kNumPoses - 1, 0, Relative(loop.truth[kNumPoses - 1], loop.truth[0])));

  const Pose bias =
      MakePose(Eigen::AngleAxisd(0.03 * kPi / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized())
                   .toRotationMatrix(),
               Eigen::Vector3d(0.6, 0.5, -0.6) * 1e-3);
  loop.drifted.push_back(loop.truth[0]);
  for (int k = 0; k + 1 < kNumPoses; ++k) {
    // T_{k+1} = T_k_{k+1}^-1 T_k, with the biased odometry.
    const Pose& odometry = loop.edges[k].T_from_to;
    loop.drifted.push_back((odometry * bias).inverse() * loop.drifted[k]);
  }
  loop.fixed.assign(kNumPoses, false);
  loop.fixed[0] = true;
  return loop;
}

struct TrajectoryError {
  double max_position_m = 0.0;
  double max_rotation_deg = 0.0;
};

TrajectoryError CompareToTruth(const std::vector<Pose>& estimate, const std::vector<Pose>& truth) {
  TrajectoryError error;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    error.max_position_m =
        std::max(error.max_position_m, testing::CentreError(estimate[k], truth[k]));
    error.max_rotation_deg =
        std::max(error.max_rotation_deg, testing::RotationErrorDeg(estimate[k], truth[k]));
  }
  return error;
}

TEST(OptimizePoseGraph, ClosesADriftedLoopWithExactEdges) {
  const SyntheticLoop loop = MakeSyntheticLoop(0.0, 0.0, 1);
  const TrajectoryError before = CompareToTruth(loop.drifted, loop.truth);
  // The drift the test is meant to have: the loop's end 15 cm and 2.8 degrees off.
  EXPECT_GT(before.max_position_m, 0.1);
  EXPECT_LT(before.max_position_m, 0.25);
  EXPECT_GT(before.max_rotation_deg, 2.0);
  EXPECT_LT(before.max_rotation_deg, 4.0);

  std::vector<Pose> estimate = loop.drifted;
  const PoseGraphResult result = OptimizePoseGraph(loop.edges, loop.fixed, &estimate);
  const TrajectoryError after = CompareToTruth(estimate, loop.truth);
  // Measured: 4e-10 m and 4e-9 degrees, in 7 iterations.
  EXPECT_LT(after.max_position_m, 1e-6);
  EXPECT_LT(after.max_rotation_deg, 1e-5);
  EXPECT_GT(result.iterations, 0);
  EXPECT_LT(result.final_cost, 1e-6 * result.initial_cost);
  EXPECT_EQ(estimate[0].matrix(), loop.truth[0].matrix());
}

TEST(OptimizePoseGraph, ReducesTheDriftWithNoisyOdometry) {
  // 1 mm and 0.05 degrees of noise per odometry edge.
  const SyntheticLoop loop = MakeSyntheticLoop(1e-3, 0.05 * kPi / 180.0, 2);
  const TrajectoryError before = CompareToTruth(loop.drifted, loop.truth);
  std::vector<Pose> estimate = loop.drifted;
  const PoseGraphResult result = OptimizePoseGraph(loop.edges, loop.fixed, &estimate);
  const TrajectoryError after = CompareToTruth(estimate, loop.truth);
  // Measured: from 15 cm and 3.0 degrees to 3.1 mm and 0.077 degrees (49x and 39x smaller).
  EXPECT_LT(after.max_position_m, 0.2 * before.max_position_m);
  EXPECT_LT(after.max_rotation_deg, 0.2 * before.max_rotation_deg);
  EXPECT_LT(result.final_cost, result.initial_cost);
}

TEST(OptimizePoseGraph, TranslationWeightAndThreadsGiveTheSameSolutionWithExactEdges) {
  const SyntheticLoop loop = MakeSyntheticLoop(0.0, 0.0, 3);
  PoseGraphOptions options;
  options.translation_weight = 10.0;
  options.threads = 2;
  std::vector<Pose> estimate = loop.drifted;
  OptimizePoseGraph(loop.edges, loop.fixed, &estimate, options);
  const TrajectoryError after = CompareToTruth(estimate, loop.truth);
  EXPECT_LT(after.max_position_m, 1e-5);
  EXPECT_LT(after.max_rotation_deg, 1e-4);
}

TEST(OptimizePoseGraph, AllFixedLeavesThePosesUnchanged) {
  const SyntheticLoop loop = MakeSyntheticLoop(0.0, 0.0, 4);
  std::vector<Pose> estimate = loop.drifted;
  const std::vector<bool> all_fixed(kNumPoses, true);
  const PoseGraphResult result = OptimizePoseGraph(loop.edges, all_fixed, &estimate);
  for (int k = 0; k < kNumPoses; ++k) {
    EXPECT_EQ(estimate[k].matrix(), loop.drifted[k].matrix()) << "vertex " << k;
  }
  EXPECT_EQ(result.iterations, 0);
  EXPECT_GT(result.initial_cost, 0.0);
  EXPECT_EQ(result.final_cost, result.initial_cost);
}

TEST(OptimizePoseGraph, LeavesVerticesWithoutEdgesAndFixedOnesUntouched) {
  SyntheticLoop loop = MakeSyntheticLoop(0.0, 0.0, 5);
  // Vertex kNumPoses: named by no edge.
  const Pose lone = MakePose(Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5), Eigen::Vector3d(1, 2, 3));
  loop.drifted.push_back(lone);
  loop.fixed.push_back(false);
  loop.fixed[50] = true;
  std::vector<Pose> estimate = loop.drifted;
  OptimizePoseGraph(loop.edges, loop.fixed, &estimate);
  EXPECT_EQ(estimate[kNumPoses].matrix(), lone.matrix());
  EXPECT_EQ(estimate[50].matrix(), loop.drifted[50].matrix());
  EXPECT_EQ(estimate[0].matrix(), loop.drifted[0].matrix());
}

TEST(OptimizePoseGraph, NoEdgesReturnsAtOnce) {
  std::vector<Pose> poses(3, Pose::Identity());
  const PoseGraphResult result = OptimizePoseGraph({}, {false, false, false}, &poses);
  EXPECT_EQ(result.iterations, 0);
  EXPECT_EQ(result.initial_cost, 0.0);
  EXPECT_EQ(result.final_cost, 0.0);
}

// The message names what is wrong.
void ExpectErrorMentioning(const std::vector<PoseGraphEdge>& edges, const std::vector<bool>& fixed,
                           std::vector<Pose> poses, const std::string& expected,
                           const PoseGraphOptions& options = {}) {
  try {
    OptimizePoseGraph(edges, fixed, &poses, options);
    ADD_FAILURE() << "no rgbds::Error, expected one mentioning '" << expected << "'";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
  }
}

TEST(OptimizePoseGraph, RejectsBadInput) {
  const SyntheticLoop loop = MakeSyntheticLoop(0.0, 0.0, 6);
  std::vector<PoseGraphEdge> edges = loop.edges;
  edges[7].to = kNumPoses;
  ExpectErrorMentioning(edges, loop.fixed, loop.drifted, "edge 7 ends at vertex 100");
  edges = loop.edges;
  edges[3].from = -1;
  ExpectErrorMentioning(edges, loop.fixed, loop.drifted, "edge 3 starts at vertex -1");
  edges = loop.edges;
  edges[4].to = edges[4].from;
  ExpectErrorMentioning(edges, loop.fixed, loop.drifted, "edge 4 connects vertex 4 to itself");
  edges = loop.edges;
  edges[5].weight = 0.0;
  ExpectErrorMentioning(edges, loop.fixed, loop.drifted, "edge 5 (5 -> 6) has weight 0");
  edges = loop.edges;
  edges[6].T_from_to.translation().x() = std::numeric_limits<double>::quiet_NaN();
  ExpectErrorMentioning(edges, loop.fixed, loop.drifted, "edge 6 (6 -> 7) has a non-finite");

  std::vector<Pose> poses = loop.drifted;
  poses[9].translation().y() = std::numeric_limits<double>::infinity();
  ExpectErrorMentioning(loop.edges, loop.fixed, poses, "vertex 9 has a non-finite");
  poses = loop.drifted;
  poses[10].linear() *= 1.1;
  ExpectErrorMentioning(loop.edges, loop.fixed, poses, "vertex 10 has a non-finite or non-rigid");
  ExpectErrorMentioning(loop.edges, std::vector<bool>(kNumPoses - 1, false), loop.drifted,
                        "99 fixed flags for 100 poses");

  PoseGraphOptions options;
  options.max_iterations = 0;
  ExpectErrorMentioning(loop.edges, loop.fixed, loop.drifted, "max_iterations is 0", options);
  options = PoseGraphOptions();
  options.translation_weight = -1.0;
  ExpectErrorMentioning(loop.edges, loop.fixed, loop.drifted, "translation_weight is -1", options);
  options = PoseGraphOptions();
  options.threads = 0;
  ExpectErrorMentioning(loop.edges, loop.fixed, loop.drifted, "threads is 0", options);
  EXPECT_THROW(OptimizePoseGraph(loop.edges, loop.fixed, nullptr), Error);
  EXPECT_NO_THROW(PoseGraphOptions().Check());
}

}  // namespace
}  // namespace rgbds::slam
