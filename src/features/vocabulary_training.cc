// Vocabulary training: hierarchical k-medians over binary descriptors (DBoW2's HKmeansStep), then
// IDF weights from the training images.
//
// Determinism: every node draws its k-means++ seeds from its own random stream, keyed by the seed
// and the node's path from the root, so that the tree does not depend on the order in which
// subtrees are built. Threads build the root's subtrees side by side, and split the loops over the
// root's descriptors, whose results are per-descriptor or integer sums.

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "rgbds/core/error.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"
#include "vocabulary_descriptor.h"

namespace rgbds::features {
namespace {

// The root's loops over fewer descriptors than this stay on one thread.
constexpr std::int64_t kParallelMinimum = 32768;

// kByteSpread[b] holds bit j of b in byte j: adding it to a 64-bit lane counts 8 bits at once.
constexpr std::array<std::uint64_t, 256> MakeByteSpread() {
  std::array<std::uint64_t, 256> spread{};
  for (unsigned byte = 0; byte < 256; ++byte) {
    for (unsigned bit = 0; bit < 8; ++bit) {
      spread[byte] |= static_cast<std::uint64_t>((byte >> bit) & 1u) << (8 * bit);
    }
  }
  return spread;
}
constexpr std::array<std::uint64_t, 256> kByteSpread = MakeByteSpread();

// Per-bit counts of a set of descriptors, for the bitwise-majority centre.
class BitCounter {
 public:
  void Add(const PackedDescriptor& descriptor) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(descriptor.data());
    for (int byte = 0; byte < kOrbDescriptorBytes; ++byte) lanes_[byte] += kByteSpread[bytes[byte]];
    ++total_;
    // A byte lane holds at most 255.
    if (++pending_ == 255) Flush();
  }

  // Bit set where more than half of the descriptors have it (ties give 0).
  PackedDescriptor Majority() {
    Flush();
    std::uint8_t bytes[kOrbDescriptorBytes] = {};
    for (int bit = 0; bit < 8 * kOrbDescriptorBytes; ++bit) {
      if (2 * static_cast<std::uint64_t>(counts_[bit]) > total_) {
        bytes[bit / 8] = static_cast<std::uint8_t>(bytes[bit / 8] | (1u << (bit % 8)));
      }
    }
    return Pack(bytes);
  }

  std::uint32_t total() const { return total_; }

 private:
  void Flush() {
    for (int byte = 0; byte < kOrbDescriptorBytes; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        counts_[8 * byte + bit] += static_cast<std::uint32_t>((lanes_[byte] >> (8 * bit)) & 0xffu);
      }
      lanes_[byte] = 0;
    }
    pending_ = 0;
  }

  std::array<std::uint64_t, kOrbDescriptorBytes> lanes_{};
  std::array<std::uint32_t, 8 * kOrbDescriptorBytes> counts_{};
  std::uint32_t pending_ = 0;
  std::uint32_t total_ = 0;
};

struct TrainingNode {
  std::uint32_t parent = 0;
  PackedDescriptor centre{};
  bool leaf = true;
};

// SplitMix64 (Steele, Lea and Flood): a small generator whose output is fixed by its definition.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t state) : state_(state) {}
  std::uint64_t operator()() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, bound); the modulo bias is below bound / 2^64.
  std::uint64_t Uniform(std::uint64_t bound) { return (*this)() % bound; }

 private:
  std::uint64_t state_;
};

// The random-stream key of child `index` of the node keyed `parent_key`.
std::uint64_t ChildKey(std::uint64_t parent_key, std::size_t index) {
  return SplitMix64(parent_key ^ (0x2545f4914f6cdd1dull * (index + 1)))();
}

class HierarchicalKMedians {
 public:
  HierarchicalKMedians(const std::vector<PackedDescriptor>& descriptors,
                       const VocabularyTrainingOptions& options)
      : descriptors_(descriptors),
        options_(options),
        threads_(options.threads > 0 ? options.threads : omp_get_max_threads()) {}

  // The tree in DBoW2's order: a node's children are numbered together, then each child's
  // subtree follows in turn.
  std::vector<TrainingNode> Build() const {
    std::vector<std::uint32_t> all(descriptors_.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint32_t>(i);
    const std::uint64_t root_key = SplitMix64(options_.seed)();
    std::vector<PackedDescriptor> centres;
    std::vector<std::vector<std::uint32_t>> groups;
    Children(all, root_key, /*parallel=*/true, &centres, &groups);
    all = std::vector<std::uint32_t>();

    // Each child's subtree on its own (local ids, the child itself at 0), then spliced in order.
    const auto children = static_cast<std::int64_t>(centres.size());
    std::vector<std::vector<TrainingNode>> subtrees(centres.size());
    const int threads = threads_;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
    for (std::int64_t child = 0; child < children; ++child) {
      std::vector<TrainingNode>& subtree = subtrees[child];
      subtree.push_back({0, centres[child], true});
      if (options_.depth > 1 && groups[child].size() > 1) {
        Split(&subtree, 0, groups[child], 1, ChildKey(root_key, static_cast<std::size_t>(child)));
      }
      groups[child] = std::vector<std::uint32_t>();
    }

    std::vector<TrainingNode> nodes(1 + centres.size());
    nodes[0].leaf = false;
    for (std::size_t child = 0; child < centres.size(); ++child) {
      nodes[1 + child] = {0, centres[child], subtrees[child][0].leaf};
    }
    for (std::size_t child = 0; child < centres.size(); ++child) {
      // Local id j > 0 becomes offset + j; local 0 is child's own id.
      const auto offset = static_cast<std::uint32_t>(nodes.size() - 1);
      const auto child_id = static_cast<std::uint32_t>(1 + child);
      for (std::size_t local = 1; local < subtrees[child].size(); ++local) {
        TrainingNode node = subtrees[child][local];
        node.parent = node.parent == 0 ? child_id : offset + node.parent;
        nodes.push_back(node);
      }
    }
    return nodes;
  }

 private:
  // Gives `node` of `nodes` (at `level`, holding `members`) its children and recurses into them.
  void Split(std::vector<TrainingNode>* nodes, std::uint32_t node,
             const std::vector<std::uint32_t>& members, int level, std::uint64_t key) const {
    std::vector<PackedDescriptor> centres;
    std::vector<std::vector<std::uint32_t>> groups;
    Children(members, key, /*parallel=*/false, &centres, &groups);
    const auto first_child = static_cast<std::uint32_t>(nodes->size());
    (*nodes)[node].leaf = false;
    for (const PackedDescriptor& centre : centres) nodes->push_back({node, centre, true});
    // One group: the members are all equal, and splitting them again would give the same group.
    if (level + 1 >= options_.depth || groups.size() < 2) return;
    for (std::size_t child = 0; child < groups.size(); ++child) {
      if (groups[child].size() > 1) {
        Split(nodes, first_child + static_cast<std::uint32_t>(child), groups[child], level + 1,
              ChildKey(key, child));
      }
    }
  }

  // The children of a node holding `members`: one per member when there are at most k of them
  // (DBoW2's rule), else k-medians clusters.
  void Children(const std::vector<std::uint32_t>& members, std::uint64_t key, bool parallel,
                std::vector<PackedDescriptor>* centres,
                std::vector<std::vector<std::uint32_t>>* groups) const {
    if (members.size() <= static_cast<std::size_t>(options_.branching)) {
      for (const std::uint32_t member : members) {
        centres->push_back(descriptors_[member]);
        groups->push_back({member});
      }
      return;
    }
    Cluster(members, key, parallel, centres, groups);
  }

  // k-medians of `members` (more than k of them): k-means++ seeding, then alternate assignment to
  // the closest centre and bitwise-majority centres until the assignment settles. Empty clusters
  // are dropped; `groups` lists each centre's members in ascending order.
  void Cluster(const std::vector<std::uint32_t>& members, std::uint64_t key, bool parallel,
               std::vector<PackedDescriptor>* centres,
               std::vector<std::vector<std::uint32_t>>* groups) const {
    const auto count = static_cast<std::int64_t>(members.size());
    const int threads = parallel && count >= kParallelMinimum ? threads_ : 1;
    Seed(members, key, threads, centres);

    std::vector<std::uint32_t> assignment(members.size(),
                                          std::numeric_limits<std::uint32_t>::max());
    for (int iteration = 0; iteration < options_.max_iterations; ++iteration) {
      std::int64_t changed = 0;
#pragma omp parallel for num_threads(threads) if (threads > 1) schedule(static) \
    reduction(+ : changed)
      for (std::int64_t i = 0; i < count; ++i) {
        const PackedDescriptor& descriptor = descriptors_[members[i]];
        std::uint32_t best = 0;
        int best_distance = std::numeric_limits<int>::max();
        for (std::size_t centre = 0; centre < centres->size(); ++centre) {
          const int distance = Distance(descriptor, (*centres)[centre]);
          if (distance < best_distance) {
            best_distance = distance;
            best = static_cast<std::uint32_t>(centre);
          }
        }
        if (assignment[i] != best) ++changed;
        assignment[i] = best;
      }
      if (changed == 0) break;
      std::vector<BitCounter> counters(centres->size());
      for (std::int64_t i = 0; i < count; ++i) {
        counters[assignment[i]].Add(descriptors_[members[i]]);
      }
      for (std::size_t centre = 0; centre < centres->size(); ++centre) {
        // An emptied cluster keeps its centre; it may win members back.
        if (counters[centre].total() > 0) (*centres)[centre] = counters[centre].Majority();
      }
    }

    std::vector<std::vector<std::uint32_t>> all_groups(centres->size());
    for (std::int64_t i = 0; i < count; ++i) all_groups[assignment[i]].push_back(members[i]);
    std::vector<PackedDescriptor> kept;
    for (std::size_t centre = 0; centre < centres->size(); ++centre) {
      if (all_groups[centre].empty()) continue;
      kept.push_back((*centres)[centre]);
      groups->push_back(std::move(all_groups[centre]));
    }
    *centres = std::move(kept);
  }

  // k-means++ with the squared Hamming distance; fewer than k centres when the members hold fewer
  // than k distinct descriptors.
  void Seed(const std::vector<std::uint32_t>& members, std::uint64_t key, int threads,
            std::vector<PackedDescriptor>* centres) const {
    SplitMix64 random(key);
    const auto count = static_cast<std::int64_t>(members.size());
    centres->push_back(descriptors_[members[random.Uniform(members.size())]]);
    std::vector<std::uint64_t> closest(members.size(), std::numeric_limits<std::uint64_t>::max());
    while (true) {
      const PackedDescriptor newest = centres->back();
      std::uint64_t total = 0;
#pragma omp parallel for num_threads(threads) if (threads > 1) schedule(static) reduction(+ : total)
      for (std::int64_t i = 0; i < count; ++i) {
        const auto distance =
            static_cast<std::uint64_t>(Distance(descriptors_[members[i]], newest));
        closest[i] = std::min(closest[i], distance * distance);
        total += closest[i];
      }
      if (total == 0 || centres->size() >= static_cast<std::size_t>(options_.branching)) return;
      std::uint64_t target = random.Uniform(total);
      std::size_t pick = 0;
      while (target >= closest[pick]) target -= closest[pick++];
      centres->push_back(descriptors_[members[pick]]);
    }
  }

  const std::vector<PackedDescriptor>& descriptors_;
  const VocabularyTrainingOptions& options_;
  const int threads_;
};

}  // namespace

void VocabularyTrainingOptions::Check() const {
  RGBDS_CHECK(branching >= 2 && branching <= 1000,
              "VocabularyTrainingOptions: branching is {}, expected 2 to 1000", branching);
  RGBDS_CHECK(depth >= 1 && depth <= 16, "VocabularyTrainingOptions: depth is {}, expected 1 to 16",
              depth);
  RGBDS_CHECK(max_iterations >= 1,
              "VocabularyTrainingOptions: max_iterations is {}, expected at least 1",
              max_iterations);
  RGBDS_CHECK(threads >= 0, "VocabularyTrainingOptions: threads is {}, expected >= 0 (0 = all)",
              threads);
}

Vocabulary Vocabulary::Train(const std::vector<cv::Mat>& image_descriptors,
                             const VocabularyTrainingOptions& options) {
  options.Check();
  std::vector<PackedDescriptor> descriptors;
  std::vector<std::size_t> image_ends;  // descriptors of image i: [image_ends[i-1], image_ends[i])
  for (std::size_t image = 0; image < image_descriptors.size(); ++image) {
    const cv::Mat& matrix = image_descriptors[image];
    if (!matrix.empty()) {
      RGBDS_CHECK(matrix.type() == CV_8U && matrix.cols == kOrbDescriptorBytes,
                  "Vocabulary::Train: the descriptors of image {} are {}x{} of type {}, expected "
                  "N x {} CV_8U",
                  image, matrix.rows, matrix.cols, matrix.type(), kOrbDescriptorBytes);
      for (int row = 0; row < matrix.rows; ++row) {
        descriptors.push_back(Pack(matrix.ptr<std::uint8_t>(row)));
      }
    }
    image_ends.push_back(descriptors.size());
  }
  RGBDS_CHECK(!descriptors.empty(), "Vocabulary::Train: no descriptor in {} images",
              image_descriptors.size());
  RGBDS_CHECK(descriptors.size() < (1ull << 31), "Vocabulary::Train: {} descriptors, at most 2^31",
              descriptors.size());

  const std::vector<TrainingNode> tree = HierarchicalKMedians(descriptors, options).Build();
  std::vector<Node> nodes(tree.size());
  std::int32_t next_word = 0;
  for (std::size_t id = 0; id < tree.size(); ++id) {
    nodes[id].parent = id == 0 ? kNoParent : tree[id].parent;
    nodes[id].word = id > 0 && tree[id].leaf ? next_word++ : -1;
    Unpack(tree[id].centre, nodes[id].descriptor.data());
  }
  Vocabulary vocabulary = Assemble(options.branching, options.depth, std::move(nodes), "training");

  // IDF: log(images / images containing the word), counting each image once per word.
  const auto count = static_cast<std::int64_t>(descriptors.size());
  std::vector<std::uint32_t> word_of(descriptors.size());
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
#pragma omp parallel for num_threads(threads) if (count >= kParallelMinimum) schedule(static)
  for (std::int64_t i = 0; i < count; ++i) {
    std::uint32_t node = 0;
    while (vocabulary.nodes_[node].word < 0) node = vocabulary.ClosestChild(node, descriptors[i]);
    word_of[i] = static_cast<std::uint32_t>(vocabulary.nodes_[node].word);
  }
  std::vector<std::uint32_t> images_with_word(vocabulary.WordCount(), 0);
  std::vector<std::size_t> last_image(vocabulary.WordCount(),
                                      std::numeric_limits<std::size_t>::max());
  std::size_t begin = 0;
  for (std::size_t image = 0; image < image_ends.size(); ++image) {
    for (std::size_t i = begin; i < image_ends[image]; ++i) {
      if (last_image[word_of[i]] != image) {
        last_image[word_of[i]] = image;
        ++images_with_word[word_of[i]];
      }
    }
    begin = image_ends[image];
  }
  const auto images = static_cast<double>(image_descriptors.size());
  for (std::size_t word = 0; word < vocabulary.WordCount(); ++word) {
    // A word no training image reaches keeps weight 0, as in DBoW2.
    vocabulary.nodes_[vocabulary.words_[word]].weight =
        images_with_word[word] > 0 ? std::log(images / images_with_word[word]) : 0.0;
  }
  return vocabulary;
}

}  // namespace rgbds::features
