// Save -> load -> continue of the full system's map database (a run's map/): the loaded map has
// the same keyframes, points and Gaussians and renders the same images to 1e-6; training the
// loaded Gaussian map goes on exactly as training the original; tracking continues in the loaded
// map (relocalising first) and maps new keyframes; a damaged folder is refused.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <vector>

#include "../support/test_files.h"
#include "rgbds/app/map_store.h"
#include "rgbds/app/system.h"
#include "rgbds/core/error.h"
#include "rgbds/features/vocabulary.h"
#include "system_test_support.h"

namespace rgbds::app {
namespace {

namespace fs = std::filesystem;

using test_support::Sequence;

// Sequential, with densification and pruning in every phase.
SystemOptions TestOptions() {
  SystemOptions options = test_support::TestOptions(/*sequential=*/true);
  options.gaussian.densify.interval = 7;
  return options;
}

const test::ScratchRoot& kMapStoreScratch = test::RegisterScratchRoot("rgbds_map_store");

fs::path TestFolder(const char* name) { return kMapStoreScratch.Folder(name); }

MapSource SequenceSource() {
  return {fs::absolute(Sequence().settings().source.parent_path()), "replica-semantic-nerf"};
}

FrameData LoadSourceFrame(const MapSource& source, std::size_t index) {
  EXPECT_EQ(source.dataset, SequenceSource().dataset);
  return Sequence().Frame(index);
}

struct Counts {
  std::size_t keyframes = 0;
  std::size_t culled = 0;
  std::size_t points = 0;
};

Counts CountsOf(const slam::Map& map) {
  const slam::Map::ReadLock lock = map.LockForReading();
  return {map.KeyFrameCount(), map.CulledKeyFrames().size(), map.MapPointCount()};
}

// Renders of a Gaussian map at the given poses.
std::vector<RenderOutput> Renders(GaussianMapper& map, const std::vector<Pose>& poses) {
  std::vector<RenderOutput> renders(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    map.Render(Sequence().camera(), poses[i], &renders[i]);
  }
  return renders;
}

void ExpectSameImages(const std::vector<RenderOutput>& expected,
                      const std::vector<RenderOutput>& actual) {
  ASSERT_EQ(expected.size(), actual.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    for (const auto& [a, b] : {std::pair{&expected[i].rgb, &actual[i].rgb},
                               std::pair{&expected[i].depth, &actual[i].depth},
                               std::pair{&expected[i].semantic, &actual[i].semantic},
                               std::pair{&expected[i].alpha, &actual[i].alpha}}) {
      ASSERT_EQ(a->data.size(), b->data.size());
      float worst = 0.0f;
      for (std::size_t k = 0; k < a->data.size(); ++k) {
        worst = std::max(worst, std::abs(a->data[k] - b->data[k]));
      }
      EXPECT_LE(worst, 1e-6f) << "view " << i;
    }
  }
}

TEST(MapStoreTest, SaveLoadContinueGivesTheSameMap) {
  const fs::path folder = TestFolder("round_trip") / "map";
  const features::Vocabulary& vocabulary = features::DefaultVocabulary();
  SystemOptions options = TestOptions();
  System original(options, Sequence().camera(), &vocabulary);
  for (std::size_t index = 0; index < 30; ++index) original.AddFrame(Sequence().Frame(index));
  original.Finish();
  const slam::MapManifest manifest =
      SaveSystemMap(folder, &original, &vocabulary, SequenceSource());
  EXPECT_NE(manifest.Find("sparse.bin"), nullptr);
  EXPECT_NE(manifest.Find("gaussians.bin"), nullptr);
  EXPECT_NE(manifest.Find(kMapSourceFile), nullptr);

  LoadedSystemMap loaded =
      LoadSystemMap(folder, &vocabulary, Sequence().camera(), &options.gaussian, LoadSourceFrame);
  ASSERT_NE(loaded.gaussian, nullptr);
  ASSERT_TRUE(loaded.source.has_value());
  const Counts before = CountsOf(original.map());
  const Counts after = CountsOf(*loaded.map);
  EXPECT_EQ(after.keyframes, before.keyframes);
  EXPECT_EQ(after.culled, before.culled);
  EXPECT_EQ(after.points, before.points);

  // Renders at the keyframes and at frames between them.
  std::vector<Pose> views;
  for (std::size_t index : {0u, 7u, 15u, 29u})
    views.push_back(Sequence().reference()[index].T_world_cam);
  std::vector<RenderOutput> expected;
  original.WithGaussianMap([&](GaussianMapper& map) {
    EXPECT_EQ(loaded.gaussian->model().size(), map.model().size());
    EXPECT_EQ(loaded.gaussian->stats().keyframes, map.stats().keyframes);
    expected = Renders(map, views);
  });
  ExpectSameImages(expected, Renders(*loaded.gaussian, views));

  // Training goes on exactly as the original's would (optimiser moments, densification
  // statistics and sampler restored).
  original.WithGaussianMap([&](GaussianMapper& map) {
    map.Train(20);
    expected = Renders(map, views);
  });
  loaded.gaussian->Train(20);
  ExpectSameImages(expected, Renders(*loaded.gaussian, views));

  // Tracking continues in the loaded map: the first frame relocalises, every frame is tracked,
  // new keyframes are mapped and the Gaussian map follows them.
  const std::size_t gaussian_keyframes = loaded.gaussian->stats().keyframes;
  System continued(options, Sequence().camera(), &vocabulary, std::move(loaded.map),
                   std::move(loaded.gaussian));
  for (std::size_t index = 30; index < 60; ++index) continued.AddFrame(Sequence().Frame(index));
  const SystemResult result = continued.Finish();
  ASSERT_EQ(result.frames.size(), 30u);
  EXPECT_TRUE(result.frames.front().relocalised);
  for (const slam::FrameTrackingStats& stats : result.frames) {
    EXPECT_EQ(stats.state, slam::TrackingState::kOk) << "frame " << stats.frame_index;
    EXPECT_FALSE(stats.new_map) << "frame " << stats.frame_index;
  }
  EXPECT_GT(CountsOf(continued.map()).keyframes, before.keyframes);
  continued.WithGaussianMap(
      [&](GaussianMapper& map) { EXPECT_GT(map.stats().keyframes, gaussian_keyframes); });
  // Its trajectory is in the first run's world frame (the first camera's): close to the ground
  // truth expressed in that frame.
  const Pose T_first_world = Sequence().reference().front().T_world_cam.inverse();
  const Trajectory trajectory = continued.EstimatedTrajectory();
  EXPECT_EQ(trajectory.size(), 30u);
  for (const StampedPose& pose : trajectory) {
    const auto index = static_cast<std::size_t>(std::lround(pose.timestamp * 30.0));
    const Pose expected_pose = T_first_world * Sequence().reference().at(index).T_world_cam;
    EXPECT_LT((pose.T_world_cam.translation() - expected_pose.translation()).norm(), 0.03)
        << "frame " << index;
  }

  // Saving the continued map replaces the first one whole.
  SaveSystemMap(folder, &continued, &vocabulary, SequenceSource());
  LoadedSystemMap again =
      LoadSystemMap(folder, &vocabulary, Sequence().camera(), nullptr, LoadSourceFrame);
  EXPECT_EQ(CountsOf(*again.map).keyframes, CountsOf(continued.map()).keyframes);
  EXPECT_EQ(again.gaussian, nullptr);
}

TEST(MapStoreTest, DamagedOrForeignFoldersAreRefused) {
  const fs::path root = TestFolder("damaged");
  const fs::path folder = root / "map";
  const features::Vocabulary& vocabulary = features::DefaultVocabulary();
  SystemOptions options = TestOptions();
  {
    System system(options, Sequence().camera(), &vocabulary);
    for (std::size_t index = 0; index < 12; ++index) system.AddFrame(Sequence().Frame(index));
    system.Finish();
    SaveSystemMap(folder, &system, &vocabulary, SequenceSource());
  }
  // Another camera.
  const PinholeCamera other = Sequence().camera().Resized(160, 120);
  try {
    LoadSystemMap(folder, &vocabulary, other, nullptr, LoadSourceFrame);
    ADD_FAILURE() << "a map of another camera was accepted";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("camera"), std::string::npos) << error.what();
  }
  // A flipped byte in gaussians.bin.
  {
    std::fstream file(folder / "gaussians.bin", std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(100);
    file.put('\x5a');
  }
  try {
    LoadSystemMap(folder, &vocabulary, Sequence().camera(), &options.gaussian, LoadSourceFrame);
    ADD_FAILURE() << "a corrupted map was accepted";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what()).find("gaussians.bin"), std::string::npos) << error.what();
  }
  // An empty folder.
  fs::create_directories(root / "empty");
  EXPECT_THROW(
      LoadSystemMap(root / "empty", &vocabulary, Sequence().camera(), nullptr, LoadSourceFrame),
      Error);
}

}  // namespace
}  // namespace rgbds::app
