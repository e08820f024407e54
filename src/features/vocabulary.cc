#include "rgbds/features/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "rgbds/core/error.h"
#include "rgbds/features/orb_extractor.h"
#include "vocabulary_descriptor.h"

namespace rgbds::features {
namespace {

constexpr int kMaxBranching = 1000;
constexpr int kMaxDepth = 16;

}  // namespace

Vocabulary Vocabulary::Assemble(int branching, int depth, std::vector<Node> nodes,
                                const std::string& name,
                                const std::vector<std::size_t>& node_lines) {
  // "FILE line 12: node 11" for text files, "FILE: node 11" otherwise.
  const auto where = [&name, &node_lines](std::size_t node) {
    return node < node_lines.size()
               ? fmt::format("{} line {}: node {}", name, node_lines[node], node)
               : fmt::format("{}: node {}", name, node);
  };
  RGBDS_CHECK(branching >= 2 && branching <= kMaxBranching,
              "{}: branching factor k = {}, expected 2 to {}", name, branching, kMaxBranching);
  RGBDS_CHECK(depth >= 1 && depth <= kMaxDepth, "{}: depth L = {}, expected 1 to {}", name, depth,
              kMaxDepth);
  RGBDS_CHECK(!nodes.empty() && nodes.size() < kNoParent, "{}: {} nodes, expected 1 to {}", name,
              nodes.size(), kNoParent - 1);
  RGBDS_CHECK(nodes[0].parent == kNoParent && nodes[0].word < 0,
              "{}: node 0 (the root) has a parent or a word", name);

  std::vector<int> levels(nodes.size(), 0);
  std::vector<std::uint32_t> child_counts(nodes.size(), 0);
  std::uint32_t next_word = 0;
  for (std::size_t id = 1; id < nodes.size(); ++id) {
    const Node& node = nodes[id];
    RGBDS_CHECK(node.parent < id, "{} has parent {}, expected an earlier node", where(id),
                node.parent);
    RGBDS_CHECK(nodes[node.parent].word < 0, "{} has parent {}, which is a word (a leaf)",
                where(id), node.parent);
    levels[id] = levels[node.parent] + 1;
    RGBDS_CHECK(levels[id] <= depth, "{} is at level {}, deeper than L = {}", where(id), levels[id],
                depth);
    RGBDS_CHECK(++child_counts[node.parent] <= static_cast<std::uint32_t>(branching),
                "{} is child {} of node {}, more than k = {}", where(id), child_counts[node.parent],
                node.parent, branching);
    if (node.word >= 0) {
      RGBDS_CHECK(static_cast<std::uint32_t>(node.word) == next_word,
                  "{} has word id {}, expected {} (words are numbered in order of appearance)",
                  where(id), node.word, next_word);
      RGBDS_CHECK(std::isfinite(node.weight) && node.weight >= 0.0,
                  "{} has weight {}, expected a finite value >= 0", where(id), node.weight);
      ++next_word;
    }
  }
  RGBDS_CHECK(child_counts[0] > 0, "{}: the vocabulary has no words (only a root)", name);
  for (std::size_t id = 1; id < nodes.size(); ++id) {
    RGBDS_CHECK(child_counts[id] > 0 || nodes[id].word >= 0,
                "{} is a leaf without a word (an inner node without children)", where(id));
  }

  Vocabulary vocabulary;
  vocabulary.branching_ = branching;
  vocabulary.depth_ = depth;
  vocabulary.nodes_ = std::move(nodes);
  std::vector<Node>& assembled = vocabulary.nodes_;
  std::uint32_t first_child = 0;
  for (std::size_t id = 0; id < assembled.size(); ++id) {
    assembled[id].first_child = first_child;
    assembled[id].child_count = 0;
    first_child += child_counts[id];
  }
  vocabulary.children_.resize(assembled.size() - 1);
  vocabulary.child_descriptors_.resize(assembled.size() - 1);
  vocabulary.words_.reserve(next_word);
  for (std::size_t id = 1; id < assembled.size(); ++id) {
    Node& parent = assembled[assembled[id].parent];
    const std::uint32_t slot = parent.first_child + parent.child_count++;
    vocabulary.children_[slot] = static_cast<std::uint32_t>(id);
    vocabulary.child_descriptors_[slot] = Pack(assembled[id].descriptor.data());
    if (assembled[id].word >= 0) vocabulary.words_.push_back(static_cast<std::uint32_t>(id));
  }
  return vocabulary;
}

double Vocabulary::WordWeight(std::uint32_t word) const {
  RGBDS_CHECK(word < words_.size(), "Vocabulary::WordWeight: word {} of a vocabulary of {} words",
              word, words_.size());
  return nodes_[words_[word]].weight;
}

std::uint32_t Vocabulary::ClosestChild(std::uint32_t node,
                                       const std::array<std::uint64_t, 4>& descriptor) const {
  const Node& parent = nodes_[node];
  const std::uint32_t end = parent.first_child + parent.child_count;
  std::uint32_t best_slot = parent.first_child;
  int best_distance = std::numeric_limits<int>::max();
  for (std::uint32_t slot = parent.first_child; slot < end; ++slot) {
    const int distance = Distance(child_descriptors_[slot], descriptor);
    if (distance < best_distance) {
      best_distance = distance;
      best_slot = slot;
    }
  }
  return children_[best_slot];
}

std::uint32_t Vocabulary::WordOf(const std::uint8_t* descriptor) const {
  RGBDS_CHECK(!empty(), "Vocabulary::WordOf: the vocabulary is empty");
  const PackedDescriptor packed = Pack(descriptor);
  std::uint32_t node = 0;
  while (nodes_[node].word < 0) node = ClosestChild(node, packed);
  return static_cast<std::uint32_t>(nodes_[node].word);
}

BagOfWords Vocabulary::Transform(const cv::Mat& descriptors, int levels_up) const {
  RGBDS_CHECK(!empty(), "Vocabulary::Transform: the vocabulary is empty");
  BagOfWords result;
  if (descriptors.empty()) return result;
  RGBDS_CHECK(descriptors.type() == CV_8U && descriptors.cols == kOrbDescriptorBytes,
              "Vocabulary::Transform: descriptors are {}x{} of type {}, expected N x {} CV_8U",
              descriptors.rows, descriptors.cols, descriptors.type(), kOrbDescriptorBytes);
  const int index_level = std::max(1, depth_ - std::max(0, levels_up));

  // (word, descriptor) and (direct-index node, descriptor) pairs, sorted, so that both maps are
  // built in key order (constant-time hinted insertion).
  std::vector<std::pair<std::uint32_t, std::uint32_t>> words;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> index_nodes;
  words.reserve(static_cast<std::size_t>(descriptors.rows));
  index_nodes.reserve(static_cast<std::size_t>(descriptors.rows));
  for (int row = 0; row < descriptors.rows; ++row) {
    const PackedDescriptor packed = Pack(descriptors.ptr<std::uint8_t>(row));
    std::uint32_t node = 0;
    std::uint32_t index_node = 0;
    for (int level = 1; nodes_[node].word < 0; ++level) {
      node = ClosestChild(node, packed);
      if (level <= index_level) index_node = node;
    }
    if (nodes_[node].weight <= 0.0) continue;
    const auto descriptor_index = static_cast<std::uint32_t>(row);
    words.emplace_back(static_cast<std::uint32_t>(nodes_[node].word), descriptor_index);
    index_nodes.emplace_back(index_node, descriptor_index);
  }
  if (words.empty()) return result;

  std::sort(words.begin(), words.end());
  double total = 0.0;
  for (std::size_t begin = 0; begin < words.size();) {
    std::size_t end = begin + 1;
    while (end < words.size() && words[end].first == words[begin].first) ++end;
    // DBoW2 adds the IDF once per occurrence: count * idf, the TF's division by the number of
    // descriptors cancelling in the L1 normalisation below.
    const double value =
        static_cast<double>(end - begin) * nodes_[words_[words[begin].first]].weight;
    result.words.emplace_hint(result.words.end(), words[begin].first, value);
    total += value;
    begin = end;
  }
  for (auto& [word, value] : result.words) value /= total;

  std::sort(index_nodes.begin(), index_nodes.end());
  for (const auto& [node, descriptor_index] : index_nodes) {
    auto slot =
        result.nodes.empty() || result.nodes.rbegin()->first != node
            ? result.nodes.emplace_hint(result.nodes.end(), node, std::vector<std::uint32_t>())
            : std::prev(result.nodes.end());
    slot->second.push_back(descriptor_index);
  }
  return result;
}

double Vocabulary::Score(const BowVector& a, const BowVector& b) {
  // One merge over both vectors, summing |a_i - b_i| over the union. DBoW2's shortcut (sum over
  // the common words only, assuming sum |a| = sum |b| = 1) is off by the rounding of those sums,
  // so identical vectors would score a few ulps below 1; this form gives exactly 1.
  double difference = 0.0;
  bool common = false;
  auto in_a = a.begin();
  auto in_b = b.begin();
  while (in_a != a.end() && in_b != b.end()) {
    if (in_a->first < in_b->first) {
      difference += std::abs(in_a->second);
      ++in_a;
    } else if (in_b->first < in_a->first) {
      difference += std::abs(in_b->second);
      ++in_b;
    } else {
      difference += std::abs(in_a->second - in_b->second);
      common = true;
      ++in_a;
      ++in_b;
    }
  }
  // Without a common word the score is 0 by definition, not 1 - (sum |a| + sum |b|) / 2 with its
  // rounding.
  if (!common) return 0.0;
  for (; in_a != a.end(); ++in_a) difference += std::abs(in_a->second);
  for (; in_b != b.end(); ++in_b) difference += std::abs(in_b->second);
  return std::clamp(1.0 - 0.5 * difference, 0.0, 1.0);
}

std::string Vocabulary::Describe() const {
  if (empty()) return "empty vocabulary";
  return fmt::format("k={} L={}, {} words, {} nodes, TF-IDF weighting, L1 scoring", branching_,
                     depth_, WordCount(), NodeCount());
}

}  // namespace rgbds::features
