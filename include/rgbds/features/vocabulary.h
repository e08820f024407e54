#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace rgbds::features {

// Bag-of-words representation of one image: word id -> TF-IDF weight, L1-normalised (the
// weights sum to 1; empty when the image has no descriptor).
using BowVector = std::map<std::uint32_t, double>;
// Direct index: vocabulary node (at a fixed level above the words) -> indices of the image's
// descriptors under it. Restricts descriptor matching to descriptors in the same node.
using FeatureVector = std::map<std::uint32_t, std::vector<std::uint32_t>>;

// One image's bag of words with its direct index.
struct BagOfWords {
  BowVector words;
  FeatureVector nodes;
};

struct VocabularyTrainingOptions {
  int branching = 10;  // k: children per node
  int depth = 4;       // L: levels below the root (words = up to k^L leaves)
  int max_iterations = 25;  // k-medians iterations per node
  std::uint64_t seed = 1;   // k-means++ seeding
  int threads = 0;          // OpenMP threads (0 = OpenMP's default)

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// A hierarchical vocabulary of 256-bit binary descriptors (DBoW2's model): a k-ary tree built
// by k-medians (bitwise majority centres, Hamming distance, k-means++ seeding), TF-IDF word
// weights and the L1 score.
//
// Thread safety: immutable after construction; every const member may be called concurrently.
class Vocabulary {
 public:
  Vocabulary() = default;

  // Trains a vocabulary on the descriptors of a set of images (each cv::Mat: N x 32 CV_8U, one
  // image; the IDF of a word is log(images / images containing it)). Throws rgbds::Error for bad
  // options, descriptors of the wrong type, or no descriptor at all.
  static Vocabulary Train(const std::vector<cv::Mat>& image_descriptors,
                          const VocabularyTrainingOptions& options);

  // Loads the project's binary format or ORB-SLAM's text format (ORBvoc.txt: a header line
  // "k L scoring weighting", then one line per node "parent is_leaf d0 ... d31 weight"), told
  // apart by the binary format's magic bytes. Throws rgbds::Error naming the file and what is
  // wrong (missing, truncated, bad checksum, unsupported version, scoring or weighting other than
  // L1 / TF-IDF, malformed line with its number).
  static Vocabulary Load(const std::filesystem::path& path);
  // Loads from memory (the binary format only; `name` is used in error messages).
  static Vocabulary FromBinary(const std::uint8_t* data, std::size_t size, const std::string& name);
  // Writes the binary format (versioned, with a checksum) atomically.
  void Save(const std::filesystem::path& path) const;

  bool empty() const { return words_.empty(); }
  int branching() const { return branching_; }
  int depth() const { return depth_; }
  std::size_t WordCount() const { return words_.size(); }
  std::size_t NodeCount() const { return nodes_.size(); }
  double WordWeight(std::uint32_t word) const;

  // The word of one descriptor (1 x 32 CV_8U row pointer), descending to the closest child at
  // each level.
  std::uint32_t WordOf(const std::uint8_t* descriptor) const;
  // Bag of words of an image's descriptors (N x 32 CV_8U). `levels_up` picks the direct-index
  // level: the node `levels_up` levels above each word (clamped to the first level below the
  // root), as ORB-SLAM's levelsup.
  BagOfWords Transform(const cv::Mat& descriptors, int levels_up) const;

  // L1 score of two L1-normalised vectors: 1 - |a - b|_1 / 2, in [0, 1]; 1 for identical ones.
  static double Score(const BowVector& a, const BowVector& b);

  // One line for `vocab info`: branching, depth, words, nodes, weighting, scoring.
  std::string Describe() const;

 private:
  struct Node {
    std::uint32_t parent = 0;
    std::vector<std::uint32_t> children;
    std::uint8_t descriptor[32] = {};
    double weight = 0.0;
    std::int32_t word = -1;  // word id of a leaf, -1 for inner nodes
  };

  int branching_ = 0;
  int depth_ = 0;
  std::vector<Node> nodes_;           // nodes_[0] is the root
  std::vector<std::uint32_t> words_;  // word id -> node id
};

}  // namespace rgbds::features
