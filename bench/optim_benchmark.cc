// Figures of the SLAM optimisation problems on synthetic RGB-D data: the pose-only problem that
// tracking solves twice per frame, a local bundle adjustment of ORB-SLAM's usual window, the
// essential-graph optimisation of a loop closure and the 3D-3D RANSAC that verifies the loop.
//
//   build/bench/rgbds_optim_benchmark --benchmark_repetitions=3
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>
#include <Eigen/Geometry>

#include "rgbds/slam/optim/local_bundle_adjustment.h"
#include "rgbds/slam/optim/pose_graph_optimization.h"
#include "rgbds/slam/optim/pose_optimization.h"
#include "rgbds/slam/optim/rigid_registration.h"

namespace rgbds::slam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kWidth = 640.0;
constexpr double kHeight = 480.0;

RgbdIntrinsics Intrinsics() {
  RgbdIntrinsics intrinsics;
  intrinsics.fx = 525.0;
  intrinsics.fy = 525.0;
  intrinsics.cx = 319.5;
  intrinsics.cy = 239.5;
  intrinsics.bf = 40.0;
  return intrinsics;
}

Eigen::Vector3d Project(const Eigen::Vector3d& p_cam) {
  const RgbdIntrinsics intrinsics = Intrinsics();
  const double u = intrinsics.fx * p_cam.x() / p_cam.z() + intrinsics.cx;
  const double v = intrinsics.fy * p_cam.y() / p_cam.z() + intrinsics.cy;
  return {u, v, u - intrinsics.bf / p_cam.z()};
}

Pose SmallMotion(double distance, double angle_rad, std::mt19937& random) {
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d axis =
      Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  const Eigen::Vector3d direction =
      Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  return MakePose(Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix(), distance * direction);
}

// A tracked frame: points 1 to 6 m away, 1-pixel noise, 80 % with depth, 10 % wrong matches;
// the start is the motion model's guess, 3 cm and 1 degree off.
struct TrackedFrame {
  std::vector<PoseObservation> observations;
  Pose T_cam_world_guess;
};

TrackedFrame MakeTrackedFrame(int count) {
  std::mt19937 random(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  TrackedFrame frame;
  const Pose T_cam_world = MakePose(Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized(),
                                    Eigen::Vector3d(0.4, -0.2, 1.0));
  const RgbdIntrinsics intrinsics = Intrinsics();
  for (int i = 0; i < count; ++i) {
    const double depth = 1.0 + 5.0 * unit(random);
    const double u = kWidth * unit(random);
    const double v = kHeight * unit(random);
    const Eigen::Vector3d p_cam((u - intrinsics.cx) / intrinsics.fx * depth,
                                (v - intrinsics.cy) / intrinsics.fy * depth, depth);
    Eigen::Vector3d measured =
        Project(p_cam) + Eigen::Vector3d(noise(random), noise(random), noise(random));
    if (unit(random) < 0.1) measured += Eigen::Vector3d(40.0, -30.0, 40.0);
    PoseObservation observation;
    observation.p_world = T_cam_world.inverse() * p_cam;
    observation.pixel = measured.head<2>();
    observation.u_right = unit(random) < 0.8 ? std::optional<double>(measured.z()) : std::nullopt;
    frame.observations.push_back(observation);
  }
  frame.T_cam_world_guess = SmallMotion(0.03, kPi / 180.0, random) * T_cam_world;
  return frame;
}

// Args: {observations}.
void BM_OptimizePose(benchmark::State& state) {
  const TrackedFrame frame = MakeTrackedFrame(static_cast<int>(state.range(0)));
  int inliers = 0;
  for (auto _ : state) {
    std::vector<PoseObservation> observations = frame.observations;
    Pose T_cam_world = frame.T_cam_world_guess;
    inliers = OptimizePose(Intrinsics(), &observations, &T_cam_world).inliers;
    benchmark::DoNotOptimize(T_cam_world);
  }
  state.counters["inliers"] = inliers;
}
BENCHMARK(BM_OptimizePose)
    ->ArgNames({"observations"})
    ->Arg(200)
    ->Arg(500)
    ->Arg(1000)
    ->Unit(benchmark::kMicrosecond);

// A local window: keyframes along a 1.5 m arc looking at a wall of points 2 to 5 m away, every
// point seen by the keyframes that image it (1-pixel noise, 80 % with depth, 2 % wrong
// matches); free keyframes 2 cm / 1 degree and points 3 cm off.
BundleProblem MakeWindow(int free_keyframes, int fixed_keyframes, int num_points) {
  std::mt19937 random(9);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  BundleProblem problem;
  const int num_keyframes = free_keyframes + fixed_keyframes;
  for (int k = 0; k < num_keyframes; ++k) {
    BundleKeyFrame keyframe;
    keyframe.id = k;
    const double yaw = 0.4 * (static_cast<double>(k) / num_keyframes - 0.5);
    const Eigen::Vector3d centre(1.5 * (static_cast<double>(k) / num_keyframes - 0.5), 0.0, 0.0);
    keyframe.T_cam_world =
        MakePose(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix(), centre)
            .inverse();
    // ORB-SLAM fixes the keyframes that see the window's points from outside it: the oldest.
    keyframe.fixed = k < fixed_keyframes;
    problem.keyframes.push_back(keyframe);
  }
  for (int i = 0; i < num_points; ++i) {
    BundlePoint point;
    point.id = i;
    const double depth = 2.0 + 3.0 * unit(random);
    point.p_world = Eigen::Vector3d((unit(random) - 0.5) * 2.0 * depth * 0.6,
                                    (unit(random) - 0.5) * 2.0 * depth * 0.45, depth);
    problem.points.push_back(point);
  }
  for (int k = 0; k < num_keyframes; ++k) {
    for (int i = 0; i < num_points; ++i) {
      const Eigen::Vector3d p_cam = problem.keyframes[k].T_cam_world * problem.points[i].p_world;
      const Eigen::Vector3d projection = Project(p_cam);
      if (p_cam.z() < 0.3 || projection.x() < 0 || projection.x() >= kWidth || projection.y() < 0 ||
          projection.y() >= kHeight) {
        continue;
      }
      // About a third of the visible points are matched in a given keyframe.
      if (unit(random) > 0.3) continue;
      Eigen::Vector3d measured =
          projection + Eigen::Vector3d(noise(random), noise(random), noise(random));
      if (unit(random) < 0.02) measured += Eigen::Vector3d(-35.0, 25.0, -35.0);
      BundleObservation observation;
      observation.keyframe = k;
      observation.point = i;
      observation.pixel = measured.head<2>();
      observation.u_right = unit(random) < 0.8 ? std::optional<double>(measured.z()) : std::nullopt;
      problem.observations.push_back(observation);
    }
  }
  for (BundleKeyFrame& keyframe : problem.keyframes) {
    if (!keyframe.fixed) {
      keyframe.T_cam_world = SmallMotion(0.02, kPi / 180.0, random) * keyframe.T_cam_world;
    }
  }
  for (BundlePoint& point : problem.points) {
    point.p_world += 0.03 * Eigen::Vector3d(noise(random), noise(random), noise(random));
  }
  return problem;
}

// Args: {free keyframes, fixed keyframes, points, threads}.
void BM_LocalBundleAdjustment(benchmark::State& state) {
  const BundleProblem window =
      MakeWindow(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
                 static_cast<int>(state.range(2)));
  BundleAdjustmentOptions options;
  options.threads = static_cast<int>(state.range(3));
  BundleAdjustmentResult result;
  for (auto _ : state) {
    BundleProblem problem = window;
    result = LocalBundleAdjustment(Intrinsics(), &problem, options);
    benchmark::DoNotOptimize(problem.points.data());
  }
  state.counters["observations"] = static_cast<double>(window.observations.size());
  state.counters["outliers"] = result.outliers;
  state.counters["cost_ratio"] = result.final_cost / result.initial_cost;
}
BENCHMARK(BM_LocalBundleAdjustment)
    ->ArgNames({"free", "fixed", "points", "threads"})
    ->Args({10, 5, 2000, 1})
    ->Args({10, 5, 2000, 2})
    ->Args({20, 10, 4000, 1})
    ->Unit(benchmark::kMillisecond);

// An essential graph at loop closure: `num_vertices` keyframes around a circle of 0.05 m per
// keyframe of circumference, looking at its centre; edges k -> k+1 ... k+5 (each keyframe in
// about 10: spanning tree and strong covisibility) with 1 mm / 0.05 degrees of noise, and 5 loop
// edges between the last keyframes and the first ones, exact. The initial poses chain the true
// odometry with a bias of 1 mm and 0.03 degrees per keyframe. Keyframe 0 is fixed.
struct EssentialGraph {
  std::vector<PoseGraphEdge> edges;
  std::vector<bool> fixed;
  std::vector<Pose> T_cam_world;
};

EssentialGraph MakeEssentialGraph(int num_vertices) {
  constexpr int kSpan = 5;
  std::mt19937 random(13);
  const double radius = 0.05 * num_vertices / (2.0 * kPi);
  std::vector<Pose> truth;
  for (int k = 0; k < num_vertices; ++k) {
    const double angle = 2.0 * kPi * k / num_vertices;
    const Eigen::Vector3d centre(radius * std::cos(angle), 0.2 * std::sin(5.0 * angle),
                                 radius * std::sin(angle));
    const Eigen::Vector3d z_axis = -centre.normalized();
    const Eigen::Vector3d x_axis = z_axis.cross(Eigen::Vector3d::UnitY()).normalized();
    Eigen::Matrix3d R_world_cam;
    R_world_cam << x_axis, z_axis.cross(x_axis), z_axis;
    truth.push_back(MakePose(R_world_cam, centre).inverse());
  }
  EssentialGraph graph;
  const auto add_edge = [&](int from, int to, double noise) {
    PoseGraphEdge edge;
    edge.from = from;
    edge.to = to;
    edge.T_from_to = truth[from] * truth[to].inverse();
    if (noise > 0.0)
      edge.T_from_to = SmallMotion(1e-3, 0.05 * kPi / 180.0, random) * edge.T_from_to;
    graph.edges.push_back(edge);
  };
  for (int k = 0; k < num_vertices; ++k) {
    for (int span = 1; span <= kSpan && k + span < num_vertices; ++span) add_edge(k, k + span, 1.0);
  }
  for (int k = 0; k < 5; ++k) add_edge(num_vertices - 1 - k, k, 0.0);
  const Pose bias =
      MakePose(Eigen::AngleAxisd(0.03 * kPi / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized())
                   .toRotationMatrix(),
               Eigen::Vector3d(0.6, 0.5, -0.6) * 1e-3);
  graph.T_cam_world.push_back(truth[0]);
  for (int k = 0; k + 1 < num_vertices; ++k) {
    const Pose odometry = truth[k] * truth[k + 1].inverse();
    graph.T_cam_world.push_back((odometry * bias).inverse() * graph.T_cam_world[k]);
  }
  graph.fixed.assign(num_vertices, false);
  graph.fixed[0] = true;
  return graph;
}

// Args: {vertices}.
void BM_OptimizePoseGraph(benchmark::State& state) {
  const EssentialGraph graph = MakeEssentialGraph(static_cast<int>(state.range(0)));
  PoseGraphResult result;
  for (auto _ : state) {
    std::vector<Pose> T_cam_world = graph.T_cam_world;
    result = OptimizePoseGraph(graph.edges, graph.fixed, &T_cam_world);
    benchmark::DoNotOptimize(T_cam_world.data());
  }
  state.counters["edges"] = static_cast<double>(graph.edges.size());
  state.counters["iterations"] = result.iterations;
  state.counters["cost_ratio"] = result.final_cost / result.initial_cost;
}
// Process CPU time: a sparse Cholesky library may run threads of its own (CHOLMOD's supernodal
// factorisation does, with OpenMP).
BENCHMARK(BM_OptimizePoseGraph)
    ->ArgNames({"vertices"})
    ->MeasureProcessCPUTime()
    ->Arg(100)
    ->Arg(400)
    ->Unit(benchmark::kMillisecond);

// Loop verification: `count` matched points 1 to 5 m deep in the current keyframe (b) and the
// loop candidate (a), 3 mm of noise per axis per metre of depth, bounds of 3.5 sigma, a fraction
// `outliers` of wrong matches.
struct PointMatches {
  std::vector<Eigen::Vector3d> a;
  std::vector<Eigen::Vector3d> b;
  std::vector<double> max_error;
};

PointMatches MakePointMatches(int count, double outlier_ratio) {
  std::mt19937 random(17);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Pose T_a_b = SmallMotion(0.4, 25.0 * kPi / 180.0, random);
  const auto random_point = [&]() {
    const double depth = 1.0 + 4.0 * unit(random);
    return Eigen::Vector3d(0.58 * depth * (2.0 * unit(random) - 1.0),
                           0.41 * depth * (2.0 * unit(random) - 1.0), depth);
  };
  PointMatches matches;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d b = random_point();
    const double sigma = 3e-3 * b.z();
    const Eigen::Vector3d a = T_a_b * (unit(random) < outlier_ratio ? random_point() : b);
    matches.b.push_back(b);
    matches.a.push_back(a + sigma * Eigen::Vector3d(noise(random), noise(random), noise(random)));
    matches.max_error.push_back(3.5 * sigma);
  }
  return matches;
}

// Args: {pairs, outlier percentage}.
void BM_RegisterRigidRansac(benchmark::State& state) {
  const PointMatches matches = MakePointMatches(static_cast<int>(state.range(0)),
                                                0.01 * static_cast<double>(state.range(1)));
  RigidRegistration registration;
  for (auto _ : state) {
    registration = RegisterRigidRansac(matches.a, matches.b, matches.max_error);
    benchmark::DoNotOptimize(registration.T_a_b);
  }
  state.counters["inliers"] = registration.inlier_count;
  state.counters["iterations"] = registration.iterations;
}
BENCHMARK(BM_RegisterRigidRansac)
    ->ArgNames({"pairs", "outlier_pct"})
    ->Args({200, 50})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rgbds::slam

BENCHMARK_MAIN();
