// The default bag-of-words vocabulary (k = 10, L = 4) on keyframes of the synthetic sequence
// (seed 1, the one the vocabulary was not trained on): Transform of a keyframe's 1000 ORB
// descriptors, the L1 score of two keyframes' vectors, and parsing the embedded vocabulary.
//
//   build/bench/rgbds_vocabulary_benchmark --benchmark_repetitions=3

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"
#include "rgbds/io/dataset.h"
#include "rgbds/synth/synthetic_sequence.h"

namespace rgbds {
namespace {

using features::BagOfWords;
using features::DefaultVocabulary;
using features::Vocabulary;

// ORB-SLAM's direct-index level with its L = 6 vocabulary is 2 (levelsup 4); L = 4 here.
constexpr int kLevelsUp = 2;

// ORB descriptors (1000 features) of frames 0 and 1 of a 12-frame synthetic sequence at 640x480:
// two keyframes 30 degrees apart on the loop.
const std::vector<cv::Mat>& KeyframeDescriptors() {
  static const std::vector<cv::Mat> descriptors = [] {
    const std::filesystem::path folder =
        std::filesystem::temp_directory_path() /
        ("rgbds_vocabulary_benchmark_" + std::to_string(static_cast<long>(::getpid())));
    SyntheticOptions synth;
    synth.frames = 12;
    GenerateSyntheticSequence(folder, synth);
    const auto dataset = OpenDataset(folder);
    features::OrbExtractor extractor(features::OrbExtractorOptions{});
    std::vector<cv::Mat> result;
    for (std::size_t frame = 0; frame < 2; ++frame) {
      cv::Mat gray;
      cv::cvtColor(dataset->Load(frame).rgb, gray, cv::COLOR_RGB2GRAY);
      std::vector<cv::KeyPoint> keypoints;
      cv::Mat frame_descriptors;
      extractor.Extract(gray, &keypoints, &frame_descriptors);
      result.push_back(frame_descriptors);
    }
    std::filesystem::remove_all(folder);
    return result;
  }();
  return descriptors;
}

void BM_Transform(benchmark::State& state) {
  const Vocabulary& vocabulary = DefaultVocabulary();
  const cv::Mat& descriptors = KeyframeDescriptors()[0];
  BagOfWords bag;
  for (auto _ : state) {
    bag = vocabulary.Transform(descriptors, kLevelsUp);
    benchmark::DoNotOptimize(bag.words.size());
  }
  state.counters["descriptors"] = descriptors.rows;
  state.counters["bow_words"] = static_cast<double>(bag.words.size());
  state.counters["index_nodes"] = static_cast<double>(bag.nodes.size());
  state.counters["vocabulary_words"] = static_cast<double>(vocabulary.WordCount());
  state.counters["vocabulary_nodes"] = static_cast<double>(vocabulary.NodeCount());
}
BENCHMARK(BM_Transform)->Unit(benchmark::kMicrosecond);

void BM_Score(benchmark::State& state) {
  const Vocabulary& vocabulary = DefaultVocabulary();
  const features::BowVector a = vocabulary.Transform(KeyframeDescriptors()[0], kLevelsUp).words;
  const features::BowVector b = vocabulary.Transform(KeyframeDescriptors()[1], kLevelsUp).words;
  double score = 0.0;
  for (auto _ : state) {
    score = Vocabulary::Score(a, b);
    benchmark::DoNotOptimize(score);
  }
  state.counters["score"] = score;
  state.counters["words_a"] = static_cast<double>(a.size());
  state.counters["words_b"] = static_cast<double>(b.size());
}
BENCHMARK(BM_Score)->Unit(benchmark::kMicrosecond);

// What DefaultVocabulary() costs on first use: checksum, checks and child lists of the embedded
// file.
void BM_ParseDefaultVocabulary(benchmark::State& state) {
  const std::vector<std::uint8_t> bytes = DefaultVocabulary().ToBinary();
  for (auto _ : state) {
    const Vocabulary vocabulary = Vocabulary::FromBinary(bytes.data(), bytes.size(), "default");
    benchmark::DoNotOptimize(vocabulary.WordCount());
  }
  state.counters["bytes"] = static_cast<double>(bytes.size());
}
BENCHMARK(BM_ParseDefaultVocabulary)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rgbds

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("vocabulary", rgbds::features::DefaultVocabulary().Describe());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
