// GaussianMappingThread: the queue, its order and back-pressure, errors and shutdown, and that the
// thread is a pure wrapper (the same calls give the same map as a GaussianMapper driven directly).
#include "rgbds/gaussian/gaussian_mapping_thread.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <future>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "../support/same_bits.h"
#include "rgbds/core/error.h"

namespace rgbds {
namespace {

const PinholeCamera kThreadCamera(32, 24, 30.0, 30.0, 15.5, 11.5);

GaussianMapperOptions ThreadTestOptions() {
  GaussianMapperOptions options;
  options.threads = 1;
  options.seed = 7;
  // Often enough that the short runs below densify (and draw split positions from the seed).
  options.densify.interval = 4;
  return options;
}

// A textured wall 2 m ahead; `shift` varies the texture per keyframe.
ImagePyramidInput MakeImages(int shift) {
  ImagePyramidInput images;
  images.rgb.create(kThreadCamera.height(), kThreadCamera.width(), CV_8UC3);
  images.depth.create(kThreadCamera.height(), kThreadCamera.width(), CV_32FC1);
  images.semantic_rgb.create(kThreadCamera.height(), kThreadCamera.width(), CV_8UC3);
  for (int v = 0; v < kThreadCamera.height(); ++v) {
    for (int u = 0; u < kThreadCamera.width(); ++u) {
      images.rgb.at<cv::Vec3b>(v, u) =
          cv::Vec3b(static_cast<unsigned char>((8 * (u + shift)) % 256),
                    static_cast<unsigned char>((10 * v) % 256),
                    static_cast<unsigned char>(((u + v) % 4) * 60));
      images.depth.at<float>(v, u) = 2.0f;
      images.semantic_rgb.at<cv::Vec3b>(v, u) =
          u + shift < kThreadCamera.width() / 2 ? cv::Vec3b(200, 30, 30) : cv::Vec3b(30, 30, 200);
    }
  }
  return images;
}

Pose KeyframePose(int index) {
  return MakePose(Eigen::Matrix3d(Eigen::AngleAxisd(0.02 * index, Eigen::Vector3d::UnitY())),
                  Eigen::Vector3d(0.05 * index, 0.0, 0.0));
}

std::unique_ptr<GaussianMapper> MakeMapper() {
  return std::make_unique<GaussianMapper>(kThreadCamera, ThreadTestOptions());
}

using test::SameBits;

void ExpectBitIdenticalModel(const GaussianModel& a, const GaussianModel& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(SameBits(a.position_x, b.position_x));
  EXPECT_TRUE(SameBits(a.position_y, b.position_y));
  EXPECT_TRUE(SameBits(a.position_z, b.position_z));
  EXPECT_TRUE(SameBits(a.log_radius, b.log_radius));
  EXPECT_TRUE(SameBits(a.opacity_logit, b.opacity_logit));
  EXPECT_TRUE(SameBits(a.sh_dc, b.sh_dc));
  EXPECT_TRUE(SameBits(a.sh_rest, b.sh_rest));
  EXPECT_TRUE(SameBits(a.semantic, b.semantic));
  EXPECT_EQ(a.anchor_keyframe, b.anchor_keyframe);
}

// Polls `condition` (the test cannot hook into the worker's condition variable); never a timing
// assertion: it only waits for something that must eventually happen.
template <typename Condition>
void WaitUntil(Condition condition) {
  while (!condition()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

// Pauses the worker from a helper thread through WithMapper() until Resume().
class WorkerPause {
 public:
  explicit WorkerPause(GaussianMappingThread& thread) {
    std::future<void> paused = paused_.get_future();
    std::shared_future<void> resume = resume_.get_future().share();
    holder_ = std::thread([this, &thread, resume] {
      try {
        thread.WithMapper([this, &resume](GaussianMapper&) {
          paused_.set_value();
          resume.wait();
        });
      } catch (const Error&) {
        // A worker error before the pause: the test's own checks report it.
        paused_.set_value();
      }
    });
    paused.wait();
  }
  ~WorkerPause() { Resume(); }

  void Resume() {
    if (!holder_.joinable()) return;
    resume_.set_value();
    holder_.join();
  }

 private:
  std::promise<void> paused_;
  std::promise<void> resume_;
  std::thread holder_;
};

TEST(GaussianMappingThread, AppliesMessagesInOrderWithTheirIterationBudget) {
  GaussianMappingThreadOptions options;
  options.iterations_per_keyframe = 3;
  GaussianMappingThread thread(MakeMapper(), options);
  for (int k = 0; k < 3; ++k) thread.AddKeyframe(k, KeyframePose(k), MakeImages(k));
  // Sent after keyframe 2: it must find it (a reordering would throw "unknown keyframe").
  thread.UpdateKeyframePose(2, KeyframePose(4));
  thread.Finish(5);

  const GaussianMapperStats stats = thread.stats();
  EXPECT_EQ(stats.keyframes, 3u);
  EXPECT_EQ(stats.iterations, 3 * 3 + 5);
  EXPECT_GT(stats.gaussians, 0u);
  EXPECT_EQ(thread.queued(), 0u);
  thread.WithMapper([&stats](GaussianMapper& mapper) {
    EXPECT_EQ(mapper.stats().iterations, stats.iterations);
    EXPECT_EQ(mapper.stats().gaussians, stats.gaussians);
    EXPECT_TRUE(mapper.KeyframePose(2).isApprox(KeyframePose(4)));
  });
}

TEST(GaussianMappingThread, GivesTheSameMapAsTheMapperDrivenDirectly) {
  const int iterations_per_keyframe = 5;
  const int final_iterations = 7;
  GaussianMappingThreadOptions options;
  options.iterations_per_keyframe = iterations_per_keyframe;
  options.queue_capacity = 2;
  GaussianMappingThread thread(MakeMapper(), options);
  GaussianMapper direct(kThreadCamera, ThreadTestOptions());
  for (int k = 0; k < 4; ++k) {
    const ImagePyramidInput images = MakeImages(k);
    thread.AddKeyframe(k, KeyframePose(k), images);
    direct.AddKeyframe(k, KeyframePose(k), images);
    direct.Train(iterations_per_keyframe);
    if (k == 2) {
      thread.UpdateKeyframePose(1, KeyframePose(1) * MakePose(Eigen::Matrix3d::Identity(),
                                                              Eigen::Vector3d(0.0, 0.01, 0.0)));
      direct.UpdateKeyframePose(1, KeyframePose(1) * MakePose(Eigen::Matrix3d::Identity(),
                                                              Eigen::Vector3d(0.0, 0.01, 0.0)));
    }
  }
  thread.Finish(final_iterations);
  direct.Train(final_iterations);

  EXPECT_GT(direct.stats().cloned + direct.stats().split + direct.stats().pruned, 0u)
      << "the runs should densify, so that the random draws are compared too";
  thread.WithMapper([&direct](GaussianMapper& mapper) {
    EXPECT_EQ(mapper.stats().iterations, direct.stats().iterations);
    ExpectBitIdenticalModel(mapper.model(), direct.model());
  });
}

TEST(GaussianMappingThread, PoseUpdateMovesTheKeyframesGaussians) {
  GaussianMappingThreadOptions options;
  options.iterations_per_keyframe = 0;
  GaussianMappingThread thread(MakeMapper(), options);
  thread.AddKeyframe(0, KeyframePose(0), MakeImages(0));
  thread.AddKeyframe(1, KeyframePose(3), MakeImages(3));
  std::vector<float> before_x, before_z;
  std::vector<std::uint32_t> anchors;
  WaitUntil([&thread] { return thread.stats().keyframes == 2; });
  thread.WithMapper([&](GaussianMapper& mapper) {
    before_x = mapper.model().position_x;
    before_z = mapper.model().position_z;
    anchors = mapper.model().anchor_keyframe;
  });
  const Eigen::Vector3d shift(0.1, 0.0, -0.2);
  thread.UpdateKeyframePose(0, MakePose(Eigen::Matrix3d::Identity(), shift) * KeyframePose(0));
  thread.Finish(0);

  GaussianMapper direct(kThreadCamera, ThreadTestOptions());
  direct.AddKeyframe(0, KeyframePose(0), MakeImages(0));
  direct.AddKeyframe(1, KeyframePose(3), MakeImages(3));
  direct.UpdateKeyframePose(0, MakePose(Eigen::Matrix3d::Identity(), shift) * KeyframePose(0));

  thread.WithMapper([&](GaussianMapper& mapper) {
    const GaussianModel& model = mapper.model();
    ASSERT_EQ(model.size(), before_x.size());
    std::size_t moved = 0;
    for (std::size_t i = 0; i < model.size(); ++i) {
      const float expected_dx = anchors[i] == 0 ? 0.1f : 0.0f;
      const float expected_dz = anchors[i] == 0 ? -0.2f : 0.0f;
      EXPECT_NEAR(model.position_x[i] - before_x[i], expected_dx, 1e-5f) << "Gaussian " << i;
      EXPECT_NEAR(model.position_z[i] - before_z[i], expected_dz, 1e-5f) << "Gaussian " << i;
      if (anchors[i] == 0) ++moved;
    }
    EXPECT_GT(moved, 0u);
    EXPECT_LT(moved, model.size()) << "keyframe 1 should have seeded Gaussians of its own";
    ExpectBitIdenticalModel(model, direct.model());
  });
}

TEST(GaussianMappingThread, BlocksAProducerOnAFullQueueAndLosesNoKeyframe) {
  GaussianMappingThreadOptions options;
  options.queue_capacity = 1;
  options.iterations_per_keyframe = 2;
  GaussianMappingThread thread(MakeMapper(), options);
  const ImagePyramidInput images = MakeImages(0);
  const int keyframes = 5;
  std::atomic<int> sent{0};
  std::thread producer;
  {
    // A paused worker is the slowest mapper: while it is paused the producer gets at most one
    // keyframe into the worker's hands and `queue_capacity` into the queue.
    WorkerPause pause(thread);
    producer = std::thread([&] {
      for (int k = 0; k < keyframes; ++k) {
        thread.AddKeyframe(k, KeyframePose(k), images);
        ++sent;
      }
    });
    WaitUntil([&] { return sent == 2 && thread.queued() == 1; });
    // Give a producer that ignored the capacity the chance to show it; a correct one stays at 2.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(sent, 2);
    EXPECT_EQ(thread.queued(), 1u);
  }
  producer.join();
  EXPECT_EQ(sent, keyframes);
  thread.Finish(0);
  EXPECT_EQ(thread.stats().keyframes, static_cast<std::size_t>(keyframes));
  EXPECT_EQ(thread.stats().iterations, keyframes * options.iterations_per_keyframe);
}

TEST(GaussianMappingThread, CountsTheKeyframeInItsBudgetAsBehind) {
  GaussianMappingThreadOptions options;
  options.iterations_per_keyframe = 1'000'000;  // longer than the test: the budget never ends
  GaussianMappingThread thread(MakeMapper(), options);
  EXPECT_EQ(thread.keyframes_behind(), 0u);
  {
    WorkerPause pause(thread);
    thread.AddKeyframe(0, KeyframePose(0), MakeImages(0));
    EXPECT_EQ(thread.keyframes_behind(), 1u) << "queued";
  }
  WaitUntil([&] { return thread.queued() == 0 && thread.seeding_times().size() == 1; });
  EXPECT_EQ(thread.keyframes_behind(), 1u) << "seeded, its iterations running";
  thread.AddKeyframe(1, KeyframePose(1), MakeImages(1));
  EXPECT_EQ(thread.keyframes_behind(), 2u) << "without live pacing keyframe 1 waits";
  // The destructor ends the budget (discarding keyframe 1).
}

TEST(GaussianMappingThread, LivePacingSeedsANewKeyframeAtOnce) {
  GaussianMappingThreadOptions options;
  options.iterations_per_keyframe = 1'000'000;  // would hold keyframe 1 back for hours
  options.new_keyframe_ends_budget = true;
  GaussianMappingThread thread(MakeMapper(), options);
  thread.AddKeyframe(0, KeyframePose(0), MakeImages(0));
  WaitUntil([&] { return thread.seeding_times().size() == 1; });
  thread.AddKeyframe(1, KeyframePose(1), MakeImages(1));
  WaitUntil([&] { return thread.seeding_times().size() == 2; });
  const std::vector<GaussianMappingThread::SeedingTime> seeded = thread.seeding_times();
  EXPECT_EQ(seeded[0].first, 0u);
  EXPECT_EQ(seeded[1].first, 1u);
  EXPECT_LE(seeded[0].second, seeded[1].second);
  EXPECT_EQ(thread.keyframes_behind(), 1u) << "keyframe 1's iterations are running";
  thread.Finish(0);
  EXPECT_EQ(thread.stats().keyframes, 2u);
  EXPECT_EQ(thread.keyframes_behind(), 0u);
}

std::string DuplicateKeyframeMessage() {
  GaussianMapper mapper(kThreadCamera, ThreadTestOptions());
  mapper.AddKeyframe(0, KeyframePose(0), MakeImages(0));
  try {
    mapper.AddKeyframe(0, KeyframePose(0), MakeImages(0));
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

TEST(GaussianMappingThread, RethrowsAWorkerErrorToTheNextCalls) {
  const std::string expected = DuplicateKeyframeMessage();
  ASSERT_FALSE(expected.empty()) << "the mapper should reject a duplicate keyframe id";

  GaussianMappingThreadOptions options;
  options.iterations_per_keyframe = 1;
  GaussianMappingThread thread(MakeMapper(), options);
  thread.AddKeyframe(0, KeyframePose(0), MakeImages(0));
  thread.AddKeyframe(0, KeyframePose(1), MakeImages(1));  // fails on the worker
  try {
    thread.Finish(3);
    ADD_FAILURE() << "Finish() should rethrow the worker's error";
  } catch (const Error& error) {
    EXPECT_EQ(error.what(), expected);
  }
  // Every later call reports it too; none blocks.
  try {
    thread.AddKeyframe(1, KeyframePose(1), MakeImages(1));
    ADD_FAILURE() << "AddKeyframe() after a worker error should throw";
  } catch (const Error& error) {
    EXPECT_EQ(error.what(), expected);
  }
  EXPECT_THROW(thread.UpdateKeyframePose(0, KeyframePose(2)), Error);
  EXPECT_THROW(thread.WithMapper([](GaussianMapper&) {}), Error);
}

TEST(GaussianMappingThread, WakesABlockedProducerWithTheWorkerError) {
  const std::string expected = DuplicateKeyframeMessage();
  GaussianMappingThreadOptions options;
  options.queue_capacity = 1;
  options.iterations_per_keyframe = 1;
  GaussianMappingThread thread(MakeMapper(), options);
  const ImagePyramidInput images = MakeImages(0);
  std::promise<std::string> producer_error;
  std::future<std::string> producer_result = producer_error.get_future();
  std::thread producer;
  {
    WorkerPause pause(thread);
    producer = std::thread([&] {
      try {
        // Keyframe 0 twice, then more than the queue holds: the producer is blocked on a full
        // queue (or finds the error on entry) when the duplicate fails on the worker.
        for (int k : {0, 0, 1, 2, 3, 4, 5, 6}) thread.AddKeyframe(k, KeyframePose(k), images);
        producer_error.set_value("");
      } catch (const Error& error) {
        producer_error.set_value(error.what());
      }
    });
    WaitUntil([&thread] { return thread.queued() == 1; });
  }
  EXPECT_EQ(producer_result.get(), expected);
  producer.join();
  EXPECT_THROW(thread.Finish(0), Error);
}

TEST(GaussianMappingThread, WithMapperRunsBetweenIterationsWhileTrainingWhenIdle) {
  GaussianMappingThreadOptions options;
  options.iterations_per_keyframe = 0;
  options.train_when_idle = true;
  GaussianMappingThread thread(MakeMapper(), options);
  thread.AddKeyframe(0, KeyframePose(0), MakeImages(0));
  // Idle training goes on by itself.
  WaitUntil([&thread] { return thread.stats().iterations >= 10; });
  for (int call = 0; call < 3; ++call) {
    thread.WithMapper([](GaussianMapper& mapper) {
      const long long iterations = mapper.stats().iterations;
      const std::vector<float> x = mapper.model().position_x;
      RenderOutput output;
      mapper.Render(mapper.camera(), mapper.KeyframePose(0), &output);
      EXPECT_EQ(mapper.stats().iterations, iterations) << "the worker must be paused";
      EXPECT_TRUE(SameBits(mapper.model().position_x, x));
    });
  }
  const long long before_finish = thread.stats().iterations;
  thread.Finish(4);
  EXPECT_GE(thread.stats().iterations, before_finish + 4);
}

TEST(GaussianMappingThread, IdleTrainingWaitsForTheFirstKeyframe) {
  GaussianMappingThreadOptions options;
  options.train_when_idle = true;
  GaussianMappingThread thread(MakeMapper(), options);
  thread.Finish(3);  // no keyframe: nothing to train
  EXPECT_EQ(thread.stats().iterations, 0);
  EXPECT_EQ(thread.stats().keyframes, 0u);
}

TEST(GaussianMappingThread, DestructorWithoutFinishDiscardsQueuedWork) {
  GaussianMappingThreadOptions options;
  options.queue_capacity = 8;
  // Far more work than the test would wait for if the destructor drained the queue.
  options.iterations_per_keyframe = 100000;
  const ImagePyramidInput images = MakeImages(0);
  {
    GaussianMappingThread thread(MakeMapper(), options);
    for (int k = 0; k < 6; ++k) thread.AddKeyframe(k, KeyframePose(k), images);
  }
  {
    // Also while a WithMapper() call of another thread has just ended and the worker is mid-run.
    GaussianMappingThread thread(MakeMapper(), options);
    thread.AddKeyframe(0, KeyframePose(0), images);
    WaitUntil([&thread] { return thread.stats().iterations > 0; });
    thread.WithMapper([](GaussianMapper&) {});
  }
}

TEST(GaussianMappingThread, RejectsMessagesAfterFinish) {
  GaussianMappingThread thread(MakeMapper(), GaussianMappingThreadOptions{});
  thread.Finish(0);
  EXPECT_THROW(thread.AddKeyframe(0, KeyframePose(0), MakeImages(0)), Error);
  EXPECT_THROW(thread.UpdateKeyframePose(0, KeyframePose(0)), Error);
  EXPECT_THROW(thread.Finish(0), Error);
  EXPECT_NO_THROW(thread.WithMapper([](GaussianMapper&) {}));
}

TEST(GaussianMappingThread, RejectsInvalidOptions) {
  GaussianMappingThreadOptions options;
  options.queue_capacity = 0;
  EXPECT_THROW(GaussianMappingThread(MakeMapper(), options), Error);
  EXPECT_THROW(GaussianMappingThread(nullptr, GaussianMappingThreadOptions{}), Error);
}

}  // namespace
}  // namespace rgbds
