#include "rgbds/slam/keyframe_database.h"

#include <algorithm>
#include <map>
#include <set>
#include <utility>

#include "rgbds/slam/keyframe.h"

namespace rgbds::slam {

void KeyFrameDatabase::Add(KeyFrame* keyframe) {
  if (keyframe->bow == nullptr) return;
  for (const auto& [word, weight] : keyframe->bow->words) inverted_[word].push_back(keyframe);
  ++keyframes_;
}

void KeyFrameDatabase::Erase(KeyFrame* keyframe) {
  if (keyframe->bow == nullptr) return;
  bool found = false;
  for (const auto& [word, weight] : keyframe->bow->words) {
    const auto list = inverted_.find(word);
    if (list == inverted_.end()) continue;
    auto& keyframes = list->second;
    const auto it = std::find(keyframes.begin(), keyframes.end(), keyframe);
    if (it == keyframes.end()) continue;
    keyframes.erase(it);
    found = true;
    if (keyframes.empty()) inverted_.erase(list);
  }
  if (found) --keyframes_;
}

void KeyFrameDatabase::Clear() {
  inverted_.clear();
  keyframes_ = 0;
}

std::vector<KeyFrame*> KeyFrameDatabase::LoopCandidates(const KeyFrame& query,
                                                        double min_score) const {
  if (query.bow == nullptr) return {};
  return Candidates(query.bow->words, &query, min_score);
}

std::vector<KeyFrame*> KeyFrameDatabase::RelocalisationCandidates(
    const features::BowVector& query) const {
  return Candidates(query, nullptr, 0.0);
}

std::vector<KeyFrame*> KeyFrameDatabase::Candidates(const features::BowVector& query,
                                                    const KeyFrame* exclude,
                                                    double min_score) const {
  std::set<const KeyFrame*> excluded;
  if (exclude != nullptr) {
    excluded.insert(exclude);
    for (const auto& [other, weight] : exclude->connection_weights) excluded.insert(other);
  }
  // Keyframes sharing words with the query, with the number of words shared (then ordered by
  // id, so that ties resolve the same way in every run).
  std::unordered_map<KeyFrame*, int> counts;
  for (const auto& [word, weight] : query) {
    const auto list = inverted_.find(word);
    if (list == inverted_.end()) continue;
    for (KeyFrame* keyframe : list->second) ++counts[keyframe];
  }
  std::vector<std::pair<KeyFrame*, int>> common_words;
  common_words.reserve(counts.size());
  for (const auto& [keyframe, count] : counts) {
    if (!keyframe->bad && excluded.count(keyframe) == 0) common_words.emplace_back(keyframe, count);
  }
  if (common_words.empty()) return {};
  std::sort(common_words.begin(), common_words.end(),
            [](const auto& a, const auto& b) { return a.first->id < b.first->id; });
  int max_common = 0;
  for (const auto& [keyframe, count] : common_words) max_common = std::max(max_common, count);
  const int min_common = static_cast<int>(0.8 * max_common);

  std::map<KeyFrame*, double, KeyFrameIdLess> scores;
  for (const auto& [keyframe, count] : common_words) {
    if (count < min_common) continue;
    const double score = features::Vocabulary::Score(query, keyframe->bow->words);
    if (score >= min_score) scores.emplace(keyframe, score);
  }
  if (scores.empty()) return {};

  // Covisibility groups: a candidate's score plus its neighbours' that are candidates too; the
  // group is represented by its best-scoring member.
  std::vector<std::pair<double, KeyFrame*>> groups;
  double best_group = 0.0;
  for (const auto& [keyframe, score] : scores) {
    double accumulated = score;
    double best_score = score;
    KeyFrame* best = keyframe;
    for (KeyFrame* neighbour : keyframe->BestCovisibles(10)) {
      const auto found = scores.find(neighbour);
      if (found == scores.end()) continue;
      accumulated += found->second;
      if (found->second > best_score) {
        best_score = found->second;
        best = neighbour;
      }
    }
    groups.emplace_back(accumulated, best);
    best_group = std::max(best_group, accumulated);
  }
  std::sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second->id < b.second->id;
  });
  std::vector<KeyFrame*> candidates;
  std::set<KeyFrame*> seen;
  for (const auto& [accumulated, keyframe] : groups) {
    if (accumulated < 0.75 * best_group) break;
    if (seen.insert(keyframe).second) candidates.push_back(keyframe);
  }
  return candidates;
}

}  // namespace rgbds::slam
