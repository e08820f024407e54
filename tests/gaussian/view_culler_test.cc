// ViewCuller: rendering only its candidates gives the whole model's images and gradients, bit for
// bit, from views inside and around a scene; the candidates follow what is in view; refits after
// moving rows keep that true.
#include "rgbds/gaussian/view_culler.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "rgbds/core/error.h"
#include "rgbds/gaussian/rasterizer.h"

namespace rgbds {
namespace {

// Gaussians over a 6 x 4 x 3 m room's walls and inside it, in spatially coherent runs (as the
// mapper appends them), radii 1 mm to 20 cm, a few huge or transparent ones.
GaussianModel RoomModel(std::size_t count, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  GaussianModel model;
  model.Append(count);
  Eigen::Vector3f centre(0, 0, 0);
  for (std::size_t i = 0; i < count; ++i) {
    if (i % 300 == 0)
      centre = Eigen::Vector3f(6 * unit(random) - 3, 4 * unit(random) - 2, 3 * unit(random) - 1.5f);
    const Eigen::Vector3f offset(unit(random) - 0.5f, unit(random) - 0.5f, unit(random) - 0.5f);
    const Eigen::Vector3f p = centre + 0.6f * offset;
    model.position_x[i] = p.x();
    model.position_y[i] = p.y();
    model.position_z[i] = p.z();
    model.log_radius[i] = std::log(0.001f + 0.2f * unit(random) * unit(random));
    if (i % 997 == 0) model.log_radius[i] = std::log(2.0f);  // huge
    model.opacity_logit[i] = 6.0f * unit(random) - 3.0f;
    for (int c = 0; c < 3; ++c) {
      model.sh_dc[3 * i + c] = 3.0f * unit(random) - 1.5f;
      model.semantic[3 * i + c] = unit(random);
    }
  }
  return model;
}

// Cameras inside the room looking around, and one outside looking away from it.
std::vector<RenderView> Views() {
  std::vector<RenderView> views;
  const PinholeCamera camera(96, 64, 60.0, 55.0, 47.0, 30.0);
  for (int k = 0; k < 8; ++k) {
    const double yaw = 0.8 * k;
    const Eigen::Vector3d position(0.7 * std::cos(yaw), 0.4 * std::sin(1.7 * yaw), 0.2);
    const Eigen::Matrix3d rotation =
        (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(0.3 * std::sin(yaw), Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    views.push_back(RenderView{camera, MakePose(rotation, position).inverse()});
  }
  // Outside the room at z = -20, looking along -z: nothing in view.
  const Eigen::Matrix3d away = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  views.push_back(RenderView{camera, MakePose(away, Eigen::Vector3d(0, 0, -20)).inverse()});
  return views;
}

void ExpectSameImages(const RenderOutput& a, const RenderOutput& b, int view) {
  EXPECT_EQ(a.rgb.data, b.rgb.data) << "view " << view;
  EXPECT_EQ(a.depth.data, b.depth.data) << "view " << view;
  EXPECT_EQ(a.alpha.data, b.alpha.data) << "view " << view;
  EXPECT_EQ(a.semantic.data, b.semantic.data) << "view " << view;
  EXPECT_EQ(a.contributors, b.contributors) << "view " << view;
}

TEST(ViewCuller, CandidatesRenderExactlyTheWholeModel) {
  const GaussianModel model = RoomModel(30000, 3);
  RasterizerOptions options;
  options.threads = 2;
  ViewCuller culler(128, 2);
  culler.Rebuild(model);
  EXPECT_EQ(culler.chunks(), (30000u + 127) / 128);
  auto rasterizer = MakeCpuRasterizer(options);
  std::vector<std::uint32_t> candidates;
  const std::vector<RenderView> views = Views();
  for (std::size_t v = 0; v < views.size(); ++v) {
    const RenderView& view = views[v];
    culler.Candidates(view, options, &candidates);
    EXPECT_TRUE(std::is_sorted(candidates.begin(), candidates.end()));
    EXPECT_TRUE(std::adjacent_find(candidates.begin(), candidates.end()) == candidates.end());

    RenderOutput whole, culled;
    rasterizer->Forward(model, view, &whole);
    const std::size_t visible = rasterizer->stats().visible_gaussians;
    RenderOutputGradients output_gradients;
    output_gradients.rgb = whole.rgb;  // any non-trivial image gradient
    output_gradients.depth = whole.depth;
    GaussianGradients whole_gradients;
    whole_gradients.ResetFor(model);
    rasterizer->Backward(model, view, whole, output_gradients, &whole_gradients);

    rasterizer->ForwardCandidates(model, view, candidates, &culled);
    EXPECT_EQ(rasterizer->stats().visible_gaussians, visible) << "view " << v;
    ExpectSameImages(whole, culled, static_cast<int>(v));
    GaussianGradients culled_gradients;
    culled_gradients.ResetFor(model);
    rasterizer->Backward(model, view, culled, output_gradients, &culled_gradients);
    EXPECT_EQ(whole_gradients.position_x, culled_gradients.position_x) << "view " << v;
    EXPECT_EQ(whole_gradients.log_radius, culled_gradients.log_radius) << "view " << v;
    EXPECT_EQ(whole_gradients.opacity_logit, culled_gradients.opacity_logit) << "view " << v;
    EXPECT_EQ(whole_gradients.sh_dc, culled_gradients.sh_dc) << "view " << v;
    EXPECT_EQ(whole_gradients.rows, culled_gradients.rows) << "view " << v;
    EXPECT_EQ(culled_gradients.rows.size(), visible);
    // The listed rows are the candidates the rasterizer kept: a subset of them.
    EXPECT_TRUE(std::includes(candidates.begin(), candidates.end(), culled_gradients.rows.begin(),
                              culled_gradients.rows.end()));

    if (v + 1 == views.size()) {
      EXPECT_EQ(visible, 0u);
      EXPECT_TRUE(candidates.empty()) << candidates.size() << " candidates looking away";
    } else {
      // A 90-degree view inside the room sees part of it: the cull must drop a good share.
      EXPECT_GT(visible, 0u) << "view " << v;
      // (How close the candidates come to the visible set depends on how compact the chunks
      // are; rgbds_mapper_benchmark measures it on a mapped room.)
      EXPECT_LT(candidates.size(), model.size() * 3 / 4) << "view " << v;
    }
  }
}

TEST(ViewCuller, RefitFollowsMovedRows) {
  GaussianModel model = RoomModel(5000, 5);
  RasterizerOptions options;
  options.threads = 1;
  ViewCuller culler(64, 1);
  culler.Rebuild(model);
  const RenderView view = Views()[0];
  std::vector<std::uint32_t> before;
  culler.Candidates(view, options, &before);
  // Move every row that is not a candidate right in front of the camera.
  const Pose T_world_cam = view.T_cam_world.inverse();
  std::vector<std::uint32_t> moved;
  for (std::uint32_t row = 0; row < model.size(); ++row) {
    if (std::binary_search(before.begin(), before.end(), row)) continue;
    if (row % 7 != 0) continue;
    const Eigen::Vector3d p = T_world_cam * Eigen::Vector3d(0.01 * (row % 11), 0.0, 1.0);
    model.position_x[row] = static_cast<float>(p.x());
    model.position_y[row] = static_cast<float>(p.y());
    model.position_z[row] = static_cast<float>(p.z());
    moved.push_back(row);
  }
  ASSERT_FALSE(moved.empty());
  culler.Refit(model, moved);
  std::vector<std::uint32_t> after;
  culler.Candidates(view, options, &after);
  EXPECT_TRUE(std::includes(after.begin(), after.end(), moved.begin(), moved.end()));

  auto rasterizer = MakeCpuRasterizer(options);
  RenderOutput whole, culled;
  rasterizer->Forward(model, view, &whole);
  rasterizer->ForwardCandidates(model, view, after, &culled);
  ExpectSameImages(whole, culled, 0);

  // RefitChunks marks chunks directly; a model of another size needs Rebuild().
  std::vector<std::uint8_t> changed(culler.chunks(), 1);
  culler.RefitChunks(model, changed);
  model.Append(1);
  EXPECT_THROW(culler.Refit(model, moved), Error);
  culler.Rebuild(model);
  EXPECT_EQ(culler.rows(), model.size());
}

TEST(ViewCuller, NonFiniteRowsAreKeptOrCulledAsTheRasterizerDoes) {
  GaussianModel model = RoomModel(2000, 7);
  model.position_x[10] = std::nanf("");
  model.log_radius[20] = std::numeric_limits<float>::infinity();  // covers every view
  model.position_y[30] = std::numeric_limits<float>::infinity();
  RasterizerOptions options;
  options.threads = 1;
  ViewCuller culler(32, 1);
  culler.Rebuild(model);
  auto rasterizer = MakeCpuRasterizer(options);
  std::vector<std::uint32_t> candidates;
  for (const RenderView& view : Views()) {
    culler.Candidates(view, options, &candidates);
    RenderOutput whole, culled;
    rasterizer->Forward(model, view, &whole);
    rasterizer->ForwardCandidates(model, view, candidates, &culled);
    ExpectSameImages(whole, culled, 0);
  }
}

TEST(ViewCuller, EmptyModelAndBadArguments) {
  ViewCuller culler;
  GaussianModel model;
  culler.Rebuild(model);
  std::vector<std::uint32_t> candidates{1, 2, 3};
  culler.Candidates(Views()[0], RasterizerOptions{}, &candidates);
  EXPECT_TRUE(candidates.empty());
  EXPECT_THROW(ViewCuller(0), Error);
  EXPECT_THROW(ViewCuller(16, -1), Error);
  auto rasterizer = MakeCpuRasterizer();
  model.Append(2);
  RenderOutput output;
  EXPECT_THROW(rasterizer->ForwardCandidates(model, Views()[0], {0, 5}, &output), Error);
}

}  // namespace
}  // namespace rgbds
