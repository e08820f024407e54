#pragma once

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "rgbds/features/vocabulary.h"

namespace rgbds::slam {

class KeyFrame;

// Place recognition over the map's keyframes: an inverted file (word -> keyframes containing
// it) over their bags of words (ORB-SLAM's KeyFrameDatabase).
//
// Owned by the Map and guarded by its mutex: Add/Erase/Clear are called by the map under its
// write lock, queries under a read lock (they read the keyframes' covisibility).
class KeyFrameDatabase {
 public:
  // Keyframes without a bag of words (no vocabulary) are ignored.
  void Add(KeyFrame* keyframe);
  void Erase(KeyFrame* keyframe);
  void Clear();
  std::size_t size() const { return keyframes_; }

  // Keyframes that may show the same place as `query` (a keyframe of the map), excluding it and
  // its covisible keyframes: those sharing at least 80 % of the best candidate's common words
  // and scoring at least `min_score`, then grouped with their 10 best covisibles; the best
  // keyframe of each group whose summed score reaches 75 % of the best group's. Best first.
  std::vector<KeyFrame*> LoopCandidates(const KeyFrame& query, double min_score) const;
  // The same for a frame that is not in the map (relocalisation): no exclusion, no minimum.
  std::vector<KeyFrame*> RelocalisationCandidates(const features::BowVector& query) const;

 private:
  std::vector<KeyFrame*> Candidates(const features::BowVector& query, const KeyFrame* exclude,
                                    double min_score) const;

  std::unordered_map<std::uint32_t, std::vector<KeyFrame*>> inverted_;
  std::size_t keyframes_ = 0;
};

}  // namespace rgbds::slam
