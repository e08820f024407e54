#include <cstddef>
#include <cstdint>

#include "rgbds/core/error.h"
#include "rgbds/features/vocabulary.h"

namespace rgbds::embedded {
// The bytes of data/vocabulary/synthetic_k10_l4.rgbvoc (cmake/RgbdsEmbed.cmake).
extern const std::uint8_t default_vocabulary[];
extern const std::size_t default_vocabulary_size;
}  // namespace rgbds::embedded

namespace rgbds::features {

const Vocabulary& DefaultVocabulary() {
  static const Vocabulary vocabulary = [] {
    RGBDS_CHECK(embedded::default_vocabulary_size > 0,
                "DefaultVocabulary: data/vocabulary/synthetic_k10_l4.rgbvoc was missing when the "
                "project was configured, so no default vocabulary is embedded");
    return Vocabulary::FromBinary(embedded::default_vocabulary, embedded::default_vocabulary_size,
                                  "the embedded default vocabulary (synthetic_k10_l4.rgbvoc)");
  }();
  return vocabulary;
}

}  // namespace rgbds::features
