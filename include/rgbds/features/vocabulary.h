#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace rgbds::features {

// Bag-of-words representation of one image: word id -> TF-IDF weight, L1-normalised (the
// weights sum to 1; empty when the image has no descriptor, or only descriptors whose word has
// weight 0).
using BowVector = std::map<std::uint32_t, double>;
// Direct index: vocabulary node (at a fixed level above the words) -> indices (ascending) of the
// image's descriptors under it. Restricts descriptor matching to descriptors in the same node.
using FeatureVector = std::map<std::uint32_t, std::vector<std::uint32_t>>;

// One image's bag of words with its direct index.
struct BagOfWords {
  BowVector words;
  FeatureVector nodes;
};

struct VocabularyTrainingOptions {
  int branching = 10;       // k: children per node, 2 to 1000
  int depth = 4;            // L: levels below the root (words = up to k^L leaves), 1 to 16
  int max_iterations = 25;  // k-medians iterations per node (fewer when assignments settle)
  std::uint64_t seed = 1;   // k-means++ seeding; the tree depends on it, not on `threads`
  int threads = 0;          // OpenMP threads (0 = OpenMP's default)

  void Check() const;  // throws rgbds::Error naming the field out of range
};

// The two file formats Load reads.
enum class VocabularyFileFormat {
  kBinary,       // this project's: magic "RGBDSVOC", versioned, FNV-1a checksum
  kOrbSlamText,  // ORB-SLAM's ORBvoc.txt (DBoW2's text format)
};

// A hierarchical vocabulary of 256-bit binary descriptors (DBoW2's model): a k-ary tree built
// by k-medians (bitwise majority centres, Hamming distance, k-means++ seeding), TF-IDF word
// weights and the L1 score.
//
// Thread safety: immutable after construction; every const member may be called concurrently.
class Vocabulary {
 public:
  // The binary format's version this build writes and the newest it reads.
  static constexpr std::uint32_t kFormatVersion = 1;

  Vocabulary() = default;

  // Trains a vocabulary on the descriptors of a set of images (each cv::Mat: N x 32 CV_8U, one
  // image, possibly empty). Like DBoW2: a node with at most k descriptors gets one leaf per
  // descriptor; the IDF of a word is log(images / training images containing it), so a word in
  // every image (or in none) weighs 0. Deterministic for a seed, whatever the thread count.
  // Throws rgbds::Error for bad options, descriptors of the wrong type, or no descriptor at all.
  static Vocabulary Train(const std::vector<cv::Mat>& image_descriptors,
                          const VocabularyTrainingOptions& options);

  // Loads the project's binary format or ORB-SLAM's text format (ORBvoc.txt: a header line
  // "k L scoring weighting", then one line per node but the root "parent is_leaf d0 ... d31
  // weight", nodes numbered from 1 in order of appearance, words in order of the leaves'
  // appearance), told apart by the binary format's magic bytes. Throws rgbds::Error naming the
  // file and what is wrong (missing, truncated, bad checksum, unsupported version, scoring or
  // weighting other than L1 / TF-IDF, malformed line with its number, a tree that is not k-ary
  // of depth L with a word at every leaf).
  static Vocabulary Load(const std::filesystem::path& path);
  // Loads from memory (the binary format only; `name` is used in error messages).
  static Vocabulary FromBinary(const std::uint8_t* data, std::size_t size, const std::string& name);
  // The format Load reads `path` as (by its first bytes). Throws rgbds::Error when it cannot be
  // opened.
  static VocabularyFileFormat FileFormat(const std::filesystem::path& path);

  // Writes the binary format (versioned, with a checksum) atomically.
  void Save(const std::filesystem::path& path) const;
  // The binary format in memory (what Save writes).
  std::vector<std::uint8_t> ToBinary() const;
  // Writes ORB-SLAM's text format atomically (header "k L 0 0"), for ORB-SLAM's tools; weights
  // are written exactly, so Load gives the same vocabulary back.
  void SaveText(const std::filesystem::path& path) const;

  bool empty() const { return words_.empty(); }
  int branching() const { return branching_; }
  int depth() const { return depth_; }
  std::size_t WordCount() const { return words_.size(); }
  std::size_t NodeCount() const { return nodes_.size(); }
  // The IDF weight of a word; throws rgbds::Error for an id >= WordCount().
  double WordWeight(std::uint32_t word) const;
  // Identifies the vocabulary's contents (saved maps record it, so that loading one with another
  // vocabulary is noticed): FNV-1a 64 of the binary format's bytes after its magic and version
  // and before its checksum (branching, depth, node count, every node), so it does not change
  // with the file's format version. 0 for an empty vocabulary. Computed on each call, in time
  // linear in the node count.
  std::uint64_t Fingerprint() const;

  // The word of one descriptor (kOrbDescriptorBytes bytes), descending from the root to the
  // closest child (Hamming distance; the first one on ties) at each level. Throws rgbds::Error
  // for an empty vocabulary.
  std::uint32_t WordOf(const std::uint8_t* descriptor) const;
  // Bag of words of an image's descriptors (N x 32 CV_8U; empty gives an empty result).
  // Descriptors whose word weighs 0 are left out of both parts, as in DBoW2. The direct index
  // keys each descriptor by the node at level max(1, depth - levels_up) on its path from the root
  // (the word itself where the path ends above that level), which is `levels_up` levels above the
  // deepest words: ORB-SLAM's levelsup (4 with its L = 6 vocabulary). Throws rgbds::Error for
  // descriptors of another type or width, or an empty vocabulary.
  BagOfWords Transform(const cv::Mat& descriptors, int levels_up) const;

  // L1 score of two L1-normalised vectors: 1 - |a - b|_1 / 2, in [0, 1]; exactly 1 for identical
  // non-empty vectors, exactly 0 for vectors without a common word (or an empty one).
  static double Score(const BowVector& a, const BowVector& b);

  // One line for `vocab info`, e.g. "k=10 L=4, 9876 words, 10987 nodes, TF-IDF weighting, L1
  // scoring".
  std::string Describe() const;

 private:
  struct Node {
    std::uint32_t parent = 0;       // the root's is kNoParent
    std::int32_t word = -1;         // word id of a leaf, -1 for inner nodes
    std::uint32_t first_child = 0;  // children: children_[first_child, first_child + child_count)
    std::uint32_t child_count = 0;
    double weight = 0.0;  // IDF of a word, 0 for inner nodes
    std::array<std::uint8_t, 32> descriptor{};
  };
  static constexpr std::uint32_t kNoParent = 0xffffffffu;

  // Checks the tree (parents earlier than their children, at most k children and L levels, a
  // word at every leaf and only there, words numbered in order of appearance, finite weights)
  // and builds the child lists. `nodes` need parent, word, weight and descriptor. Throws
  // rgbds::Error starting with `name`, and with the node's line where `node_lines` (node id ->
  // line of a text file) is given.
  static Vocabulary Assemble(int branching, int depth, std::vector<Node> nodes,
                             const std::string& name,
                             const std::vector<std::size_t>& node_lines = {});
  static Vocabulary ParseText(const char* text, std::size_t size, const std::string& name);
  // The child of `node` closest to `descriptor`.
  std::uint32_t ClosestChild(std::uint32_t node,
                             const std::array<std::uint64_t, 4>& descriptor) const;

  int branching_ = 0;
  int depth_ = 0;
  std::vector<Node> nodes_;              // nodes_[0] is the root
  std::vector<std::uint32_t> children_;  // child node ids, grouped by parent
  // The children's descriptors as 64-bit words, parallel to children_: the descent reads them
  // contiguously.
  std::vector<std::array<std::uint64_t, 4>> child_descriptors_;
  std::vector<std::uint32_t> words_;  // word id -> node id
};

// The vocabulary shipped with the project (data/vocabulary/synthetic_k10_l4.rgbvoc: k = 10,
// L = 4, trained on synthetic sequences other than the test one; see data/vocabulary/README.md),
// embedded in the library at build time and parsed on first use (under a millisecond).
// Thread-safe. Throws rgbds::Error when the file was missing when the project was configured.
const Vocabulary& DefaultVocabulary();

}  // namespace rgbds::features
