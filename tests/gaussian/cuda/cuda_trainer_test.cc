// GaussianMapper with the model resident on the GPU (GaussianMapperOptions::device = kCuda)
// against the same mapper on the CPU: the same loss at the first iteration, the same quality after
// training on keyframes rendered from a synthetic room (within 0.2 dB PSNR), and the host and
// device copies kept consistent across the operations that move the model between them (seeding,
// densification, pose updates, export, restore).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "../../support/rendered_room.h"
#include "cuda_test_support.h"
#include "rgbds/gaussian/gaussian_mapper.h"

namespace rgbds {
namespace {

struct Sequence {
  PinholeCamera camera;
  std::vector<test::RenderedFrame> keyframes;
};

// Ten keyframes (every 4th frame of the room's path) rendered from a room of 60k Gaussians.
Sequence MakeSequence(int width, int height) {
  const PinholeCamera camera(width, height, 0.8 * width, 0.8 * width, 0.5 * width - 0.5,
                             0.5 * height - 0.5);
  const GaussianModel room = test::MakeRoomModel(60000, 7);
  std::unique_ptr<Rasterizer> rasterizer = MakeCpuRasterizer();
  Sequence sequence{camera, {}};
  for (int k = 0; k < 40; k += 4) {
    sequence.keyframes.push_back(test::RenderRoom(room, camera, test::RoomPose(k), *rasterizer));
  }
  return sequence;
}

GaussianMapperOptions Options(ComputeDevice device) {
  GaussianMapperOptions options;
  options.threads = 2;
  options.seeding.stride = 2;
  options.densify.interval = 50;
  options.device = device;
  return options;
}

// Mean PSNR of the renders at the keyframes' poses against their images.
double MeanPsnr(GaussianMapper& mapper, const Sequence& sequence) {
  double sum = 0.0;
  RenderOutput render;
  for (const test::RenderedFrame& frame : sequence.keyframes) {
    mapper.Render(sequence.camera, frame.T_world_cam, &render);
    sum += test::RoomPsnr(render.rgb, frame.images.rgb);
  }
  return sum / static_cast<double>(sequence.keyframes.size());
}

void MapSequence(GaussianMapper& mapper, const Sequence& sequence, int iterations_per_keyframe) {
  for (std::size_t k = 0; k < sequence.keyframes.size(); ++k) {
    const test::RenderedFrame& frame = sequence.keyframes[k];
    mapper.AddKeyframe(static_cast<std::uint32_t>(k), frame.T_world_cam, frame.images);
    mapper.Train(iterations_per_keyframe);
  }
}

TEST(CudaTrainer, TrainsToTheQualityOfTheCpuMapper) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  const Sequence sequence = MakeSequence(160, 120);
  GaussianMapper cpu(sequence.camera, Options(ComputeDevice::kCpu));
  GaussianMapper cuda(sequence.camera, Options(ComputeDevice::kCuda));
  EXPECT_EQ(cpu.device(), ComputeDevice::kCpu);
  EXPECT_EQ(cuda.device(), ComputeDevice::kCuda);

  // The first iteration: the same seeds, the same render, the same loss.
  const test::RenderedFrame& first = sequence.keyframes.front();
  EXPECT_EQ(cpu.AddKeyframe(100, first.T_world_cam, first.images),
            cuda.AddKeyframe(100, first.T_world_cam, first.images));
  for (int level = 2; level >= 0; --level) {
    const TrainingLossTerms cpu_terms = cpu.StepOn(100, level);
    const TrainingLossTerms cuda_terms = cuda.StepOn(100, level);
    EXPECT_NEAR(cuda_terms.total, cpu_terms.total, 1e-4 * cpu_terms.total) << "level " << level;
    EXPECT_NEAR(cuda_terms.rgb_ssim, cpu_terms.rgb_ssim, 1e-4) << "level " << level;
    EXPECT_NEAR(cuda_terms.depth, cpu_terms.depth, 1e-4 * cpu_terms.depth + 1e-7);
    EXPECT_NEAR(cuda_terms.semantic, cpu_terms.semantic, 1e-4 * cpu_terms.semantic + 1e-7);
  }

  // Then the whole sequence. One run's PSNR moves by up to ~0.15 dB with float rounding alone (on
  // the CPU: FMA contraction on or off; CUDA: the order of the gradient atomics, measured in a CPU
  // emulation of the kernels) and by ~0.4 dB with the sampler's seed, so the 0.2 dB comparison is
  // made on the mean over three seeds, each mapped on both back-ends.
  double cpu_psnr = 0.0, cuda_psnr = 0.0, cpu_count = 0.0, cuda_count = 0.0;
  constexpr int kSeeds = 3;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    GaussianMapperOptions cpu_options = Options(ComputeDevice::kCpu);
    GaussianMapperOptions cuda_options = Options(ComputeDevice::kCuda);
    cpu_options.seed = cuda_options.seed = static_cast<std::uint64_t>(seed);
    GaussianMapper cpu_run(sequence.camera, cpu_options);
    GaussianMapper cuda_run(sequence.camera, cuda_options);
    MapSequence(cpu_run, sequence, 40);
    MapSequence(cuda_run, sequence, 40);
    cpu_run.Train(300);
    cuda_run.Train(300);
    const double cpu_seed_psnr = MeanPsnr(cpu_run, sequence);
    const double cuda_seed_psnr = MeanPsnr(cuda_run, sequence);
    std::printf(
        "CUDA trainer, seed %d: keyframe PSNR %.3f dB (CPU %.3f dB), %zu Gaussians (CPU "
        "%zu)\n",
        seed, cuda_seed_psnr, cpu_seed_psnr, cuda_run.stats().gaussians, cpu_run.stats().gaussians);
    cpu_psnr += cpu_seed_psnr / kSeeds;
    cuda_psnr += cuda_seed_psnr / kSeeds;
    cpu_count += static_cast<double>(cpu_run.stats().gaussians) / kSeeds;
    cuda_count += static_cast<double>(cuda_run.stats().gaussians) / kSeeds;
  }
  std::printf("CUDA trainer: mean keyframe PSNR %.3f dB (CPU %.3f dB)\n", cuda_psnr, cpu_psnr);
  RecordProperty("cuda_psnr", std::to_string(cuda_psnr));
  RecordProperty("cpu_psnr", std::to_string(cpu_psnr));
  EXPECT_NEAR(cuda_psnr, cpu_psnr, 0.2);
  EXPECT_GT(cuda_psnr, 28.0);  // and it learnt the scene (the CPU mapper: 33.35 dB, seed 1)
  const double count_ratio = cuda_count / cpu_count;
  EXPECT_NEAR(count_ratio, 1.0, 0.05);
}

// The host copy (model(), Export, TrainingState) always shows what the device trains, and host
// changes (seeding, a restore) reach the device before it trains again.
TEST(CudaTrainer, KeepsTheHostAndDeviceCopiesConsistent) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  const Sequence sequence = MakeSequence(80, 60);
  GaussianMapper cuda(sequence.camera, Options(ComputeDevice::kCuda));
  MapSequence(cuda, sequence, 30);  // with densification every 50 iterations

  // The downloaded model renders (on the CPU) what the device renders.
  const GaussianModel downloaded = cuda.model();
  ASSERT_EQ(downloaded.size(), cuda.stats().gaussians);
  std::unique_ptr<Rasterizer> cpu_rasterizer = MakeCpuRasterizer(cuda.options().rasterizer);
  const test::RenderedFrame& frame = sequence.keyframes[3];
  const RenderView view{sequence.camera, frame.T_world_cam.inverse()};
  RenderOutput on_device, on_host;
  cuda.Render(view.camera, frame.T_world_cam, &on_device);
  cpu_rasterizer->Forward(downloaded, view, &on_host);
  double largest = 0.0;
  for (std::size_t k = 0; k < on_host.rgb.data.size(); ++k) {
    largest = std::max(largest, std::abs(double{on_device.rgb.data[k]} - on_host.rgb.data[k]));
  }
  EXPECT_LE(largest, 1e-4);

  // A pose update on the device moves exactly the anchored Gaussians, as the CPU rule does.
  const Pose old_pose = cuda.KeyframePose(2);
  const Pose new_pose =
      MakePose(Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY())),
               Eigen::Vector3d(0.03, -0.02, 0.01)) *
      old_pose;
  cuda.UpdateKeyframePose(2, new_pose);
  const GaussianModel moved = cuda.model();
  const Pose correction = new_pose * old_pose.inverse();
  std::size_t anchored = 0;
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const Eigen::Vector3d before(downloaded.position_x[i], downloaded.position_y[i],
                                 downloaded.position_z[i]);
    const Eigen::Vector3d expected =
        downloaded.anchor_keyframe[i] == 2 ? Eigen::Vector3d(correction * before) : before;
    anchored += downloaded.anchor_keyframe[i] == 2 ? 1 : 0;
    ASSERT_NEAR(moved.position_x[i], expected.x(), 1e-6) << i;
    ASSERT_NEAR(moved.position_y[i], expected.y(), 1e-6) << i;
    ASSERT_NEAR(moved.position_z[i], expected.z(), 1e-6) << i;
  }
  EXPECT_GT(anchored, 0u);

  // Training after the host changed the model (a restore) starts from the restored model.
  const GaussianTrainingState state = cuda.TrainingState();
  EXPECT_EQ(state.gradient_sum.size(), moved.size());
  EXPECT_EQ(state.first_moment[0].size(), moved.size());
  GaussianMapper restored(sequence.camera, Options(ComputeDevice::kCuda));
  for (const GaussianKeyframeState& keyframe : cuda.KeyframeStates()) {
    restored.RestoreKeyframe(keyframe, sequence.keyframes[keyframe.id].images);
  }
  restored.RestoreModel(moved, &state);
  RenderOutput restored_render;
  restored.Render(view.camera, frame.T_world_cam, &restored_render);
  cuda.Render(view.camera, frame.T_world_cam, &on_device);
  EXPECT_EQ(restored_render.rgb.data, on_device.rgb.data);
  // And it trains there: twenty steps on one keyframe lower that keyframe's loss (no densify
  // pass falls among them: the restored count is 300, the interval 50).
  const double before = restored.StepOn(3, 0).total;
  for (int step = 0; step < 18; ++step) restored.StepOn(3, 0);
  EXPECT_LT(restored.StepOn(3, 0).total, before);
}

struct Fit {
  double psnr_before = 0.0, psnr_after = 0.0, loss_first = 0.0, loss_last = 0.0;
};

// 300 iterations on one keyframe (densification off), from its seeds.
Fit FitKeyframe(ComputeDevice device, const Sequence& sequence) {
  GaussianMapperOptions options = Options(device);
  options.densify.interval = 0;
  GaussianMapper mapper(sequence.camera, options);
  const test::RenderedFrame& frame = sequence.keyframes.front();
  mapper.AddKeyframe(0, frame.T_world_cam, frame.images);
  Fit fit;
  RenderOutput render;
  mapper.Render(sequence.camera, frame.T_world_cam, &render);
  fit.psnr_before = test::RoomPsnr(render.rgb, frame.images.rgb);
  fit.loss_first = mapper.StepOn(0, 0).total;
  mapper.Train(300);
  fit.loss_last = mapper.StepOn(0, 0).total;
  mapper.Render(sequence.camera, frame.T_world_cam, &render);
  fit.psnr_after = test::RoomPsnr(render.rgb, frame.images.rgb);
  return fit;
}

// The fitting check on the device, against the same fit on the CPU. (The room's texture is finer
// than a pixel at 80x60, so without densification the PSNR gain is small: measured on the CPU,
// 17.80 -> 18.87 dB while the loss falls from 0.90 to 0.23; a CPU emulation of the CUDA kernels
// gave 17.80 -> 18.84 dB, loss 0.90 -> 0.23.)
TEST(CudaTrainer, FitsAKeyframeAsTheCpuMapperDoes) {
  RGBDS_REQUIRE_CUDA_DEVICE();
  const Sequence sequence = MakeSequence(80, 60);
  const Fit cpu = FitKeyframe(ComputeDevice::kCpu, sequence);
  const Fit cuda = FitKeyframe(ComputeDevice::kCuda, sequence);
  std::printf(
      "CUDA fit: PSNR %.2f -> %.2f dB, loss %.4f -> %.4f (CPU: %.2f -> %.2f dB, %.4f -> "
      "%.4f)\n",
      cuda.psnr_before, cuda.psnr_after, cuda.loss_first, cuda.loss_last, cpu.psnr_before,
      cpu.psnr_after, cpu.loss_first, cpu.loss_last);
  EXPECT_NEAR(cuda.psnr_before, cpu.psnr_before, 1e-3);  // the same seeds render alike
  EXPECT_LT(cuda.loss_last, 0.3 * cuda.loss_first);
  EXPECT_GT(cuda.psnr_after, cuda.psnr_before + 0.8);
  EXPECT_NEAR(cuda.loss_last, cpu.loss_last, 0.02 * cpu.loss_last);
  EXPECT_NEAR(cuda.psnr_after, cpu.psnr_after, 0.2);
}

}  // namespace
}  // namespace rgbds
