#include "rgbds/features/vocabulary.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "rgbds/core/error.h"
#include "rgbds/features/orb_extractor.h"
#include "test_images.h"

namespace rgbds::features {
namespace {

namespace fs = std::filesystem;
using testing::TexturedImage;

cv::Mat RandomDescriptors(int rows, std::mt19937* random) {
  cv::Mat descriptors(rows, kOrbDescriptorBytes, CV_8U);
  for (int row = 0; row < rows; ++row) {
    for (int byte = 0; byte < kOrbDescriptorBytes; ++byte) {
      descriptors.at<std::uint8_t>(row, byte) = static_cast<std::uint8_t>((*random)() & 0xffu);
    }
  }
  return descriptors;
}

// `images` images of `per_image` descriptors, each a random one of `prototypes` fixed descriptors
// with about 8 of its 256 bits flipped: clusters a vocabulary can find.
std::vector<cv::Mat> ClusteredImages(int images, int per_image, int prototypes, unsigned seed) {
  std::mt19937 random(seed);
  const cv::Mat centres = RandomDescriptors(prototypes, &random);
  std::vector<cv::Mat> result;
  for (int image = 0; image < images; ++image) {
    cv::Mat descriptors(per_image, kOrbDescriptorBytes, CV_8U);
    for (int row = 0; row < per_image; ++row) {
      centres.row(static_cast<int>(random() % static_cast<unsigned>(prototypes)))
          .copyTo(descriptors.row(row));
      for (int flip = 0; flip < 8; ++flip) {
        const unsigned bit = random() % 256u;
        descriptors.at<std::uint8_t>(row, static_cast<int>(bit / 8)) ^=
            static_cast<std::uint8_t>(1u << (bit % 8));
      }
    }
    result.push_back(descriptors);
  }
  return result;
}

cv::Mat OrbDescriptors(const cv::Mat& gray) {
  OrbExtractor extractor(OrbExtractorOptions{});
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  extractor.Extract(gray, &keypoints, &descriptors);
  return descriptors;
}

// A vocabulary of ORB descriptors of 20 textured images (seeds 100..119; the tests score images of
// other seeds), k = 10, L = 4 (8294 words), trained once for the suite.
const Vocabulary& TexturedVocabulary() {
  static const Vocabulary vocabulary = [] {
    std::vector<cv::Mat> descriptors;
    for (unsigned seed = 100; seed < 120; ++seed) {
      descriptors.push_back(OrbDescriptors(TexturedImage(seed)));
    }
    return Vocabulary::Train(descriptors, VocabularyTrainingOptions{});
  }();
  return vocabulary;
}

// Image 7 shifted by `shift` px right and down, with Gaussian noise of `sigma` grey levels.
cv::Mat PerturbedImage(double shift, double sigma) {
  const cv::Mat image = TexturedImage(7);
  const cv::Mat translation = (cv::Mat_<double>(2, 3) << 1, 0, shift, 0, 1, shift);
  cv::Mat shifted;
  cv::warpAffine(image, shifted, translation, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  cv::Mat noise(image.size(), CV_16S);
  cv::RNG(5).fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  cv::Mat noisy;
  shifted.convertTo(noisy, CV_16S);
  noisy += noise;
  noisy.convertTo(shifted, CV_8U);
  return shifted;
}

// k = 4, L = 2 on clustered random descriptors: a vocabulary to corrupt, quick to train.
const Vocabulary& SmallVocabulary() {
  static const Vocabulary vocabulary = [] {
    VocabularyTrainingOptions options;
    options.branching = 4;
    options.depth = 2;
    return Vocabulary::Train(ClusteredImages(4, 100, 50, 5), options);
  }();
  return vocabulary;
}

fs::path TemporaryPath(const std::string& name) {
  // The process id: ctest runs the tests of this file in parallel processes.
  return fs::temp_directory_path() /
         ("rgbds_vocabulary_test_" + std::to_string(static_cast<long>(::getpid())) + "_" + name);
}

void WriteFile(const fs::path& path, const std::string& contents) {
  std::ofstream file(path, std::ios::binary);
  file << contents;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
}

// The error message of `action`, or "" when it does not throw rgbds::Error.
template <typename Action>
std::string ErrorOf(Action action) {
  try {
    action();
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

std::uint64_t Fnv1a64(const std::uint8_t* data, std::size_t size) {
  std::uint64_t hash = 14695981039346656037ull;
  for (std::size_t i = 0; i < size; ++i) hash = (hash ^ data[i]) * 1099511628211ull;
  return hash;
}

// Rewrites the trailing checksum after a deliberate edit, so that the check after it is reached.
void FixChecksum(std::vector<std::uint8_t>* bytes) {
  const std::uint64_t hash = Fnv1a64(bytes->data(), bytes->size() - 8);
  for (int byte = 0; byte < 8; ++byte) {
    (*bytes)[bytes->size() - 8 + byte] = static_cast<std::uint8_t>(hash >> (8 * byte));
  }
}

// The tree as the ORB-SLAM text export lists it: parent of every node (root: -1) and whether it
// is a leaf, so that tests can check the shape through the public interface.
struct TreeShape {
  std::vector<long> parents{-1};
  std::vector<bool> leaves{false};
  std::vector<int> levels{0};
  std::vector<std::uint32_t> word_nodes;  // word id -> node id
};

TreeShape ShapeOf(const Vocabulary& vocabulary) {
  const fs::path path = TemporaryPath("shape.txt");
  vocabulary.SaveText(path);
  std::istringstream text(ReadFile(path));
  fs::remove(path);
  TreeShape shape;
  std::string line;
  std::getline(text, line);  // header
  while (std::getline(text, line)) {
    std::istringstream fields(line);
    long parent = 0;
    int leaf = 0;
    fields >> parent >> leaf;
    shape.parents.push_back(parent);
    shape.leaves.push_back(leaf == 1);
    shape.levels.push_back(shape.levels[static_cast<std::size_t>(parent)] + 1);
    if (leaf == 1) shape.word_nodes.push_back(static_cast<std::uint32_t>(shape.parents.size() - 1));
  }
  return shape;
}

void ExpectSameBagOfWords(const BagOfWords& a, const BagOfWords& b) {
  EXPECT_EQ(a.words, b.words);
  EXPECT_EQ(a.nodes, b.nodes);
}

TEST(VocabularyTrainingTest, TreeHasTheRequestedShape) {
  VocabularyTrainingOptions options;
  options.branching = 5;
  options.depth = 3;
  const Vocabulary vocabulary = Vocabulary::Train(ClusteredImages(20, 200, 300, 1), options);
  EXPECT_EQ(vocabulary.branching(), 5);
  EXPECT_EQ(vocabulary.depth(), 3);
  EXPECT_LE(vocabulary.WordCount(), 125u);
  // 300 clusters under 125 possible leaves: nearly every leaf of the full tree is used.
  EXPECT_GT(vocabulary.WordCount(), 100u);
  EXPECT_LE(vocabulary.NodeCount(), 1u + 5u + 25u + 125u);

  const TreeShape shape = ShapeOf(vocabulary);
  ASSERT_EQ(shape.parents.size(), vocabulary.NodeCount());
  std::vector<int> children(shape.parents.size(), 0);
  for (std::size_t node = 1; node < shape.parents.size(); ++node) {
    ++children[static_cast<std::size_t>(shape.parents[node])];
    EXPECT_LE(shape.levels[node], 3);
  }
  for (std::size_t node = 0; node < shape.parents.size(); ++node) {
    EXPECT_LE(children[node], 5);
    EXPECT_EQ(children[node] == 0, shape.leaves[node]) << "node " << node;
  }
  EXPECT_EQ(shape.word_nodes.size(), vocabulary.WordCount());
}

TEST(VocabularyTrainingTest, NodeWithAtMostKDescriptorsGetsOneLeafEach) {
  std::mt19937 random(3);
  const cv::Mat descriptors = RandomDescriptors(8, &random);
  // Image 0: descriptors 0-2 and 7, image 1: 3-7, image 2: none; 9 descriptors, at most k = 10.
  cv::Mat first;
  cv::vconcat(descriptors.rowRange(0, 3), descriptors.row(7), first);
  const std::vector<cv::Mat> images = {first, descriptors.rowRange(3, 8).clone(), cv::Mat()};
  const Vocabulary vocabulary = Vocabulary::Train(images, VocabularyTrainingOptions{});
  // One leaf per descriptor, the repeated one included (DBoW2's rule).
  EXPECT_EQ(vocabulary.WordCount(), 9u);
  EXPECT_EQ(vocabulary.NodeCount(), 10u);
  std::set<std::uint32_t> words;
  for (int row = 0; row < 8; ++row) words.insert(vocabulary.WordOf(descriptors.ptr(row)));
  EXPECT_EQ(words.size(), 8u);
  // IDF over 3 images (the empty one counts, as in DBoW2).
  EXPECT_DOUBLE_EQ(vocabulary.WordWeight(vocabulary.WordOf(descriptors.ptr(1))), std::log(3.0));
  EXPECT_DOUBLE_EQ(vocabulary.WordWeight(vocabulary.WordOf(descriptors.ptr(5))), std::log(3.0));
  EXPECT_DOUBLE_EQ(vocabulary.WordWeight(vocabulary.WordOf(descriptors.ptr(7))),
                   std::log(3.0 / 2.0));
}

TEST(VocabularyTrainingTest, WordInEveryImageWeighsZeroAndIsLeftOut) {
  std::mt19937 random(4);
  const cv::Mat descriptors = RandomDescriptors(3, &random);
  const std::vector<cv::Mat> images = {descriptors, descriptors};
  const Vocabulary vocabulary = Vocabulary::Train(images, VocabularyTrainingOptions{});
  for (std::uint32_t word = 0; word < vocabulary.WordCount(); ++word) {
    EXPECT_EQ(vocabulary.WordWeight(word), 0.0);
  }
  const BagOfWords bag = vocabulary.Transform(descriptors, 2);
  EXPECT_TRUE(bag.words.empty());
  EXPECT_TRUE(bag.nodes.empty());
}

TEST(VocabularyTrainingTest, SameSeedSameTreeWhateverTheThreadCount) {
  // Enough descriptors (20000) that the parallel loops run on several threads.
  const std::vector<cv::Mat> images = ClusteredImages(40, 500, 2000, 2);
  VocabularyTrainingOptions options;
  options.branching = 6;
  options.depth = 3;
  options.threads = 1;
  const std::vector<std::uint8_t> one_thread = Vocabulary::Train(images, options).ToBinary();
  EXPECT_EQ(Vocabulary::Train(images, options).ToBinary(), one_thread);
  for (const int threads : {2, 3, 4}) {
    options.threads = threads;
    EXPECT_EQ(Vocabulary::Train(images, options).ToBinary(), one_thread) << threads << " threads";
  }
  options.seed = 2;
  EXPECT_NE(Vocabulary::Train(images, options).ToBinary(), one_thread);
}

TEST(VocabularyTrainingTest, RejectsBadInput) {
  VocabularyTrainingOptions options;
  options.branching = 1;
  EXPECT_NE(ErrorOf([&] { options.Check(); }).find("branching is 1"), std::string::npos);
  options = VocabularyTrainingOptions{};
  options.depth = 0;
  EXPECT_NE(ErrorOf([&] { options.Check(); }).find("depth is 0"), std::string::npos);

  const std::vector<cv::Mat> floats = {cv::Mat(4, 32, CV_32F, cv::Scalar(0))};
  EXPECT_NE(ErrorOf([&] {
              Vocabulary::Train(floats, VocabularyTrainingOptions{});
            }).find("expected N x 32 CV_8U"),
            std::string::npos);
  const std::vector<cv::Mat> empty_images(3);
  EXPECT_NE(ErrorOf([&] {
              Vocabulary::Train(empty_images, VocabularyTrainingOptions{});
            }).find("no descriptor in 3 images"),
            std::string::npos);
}

TEST(VocabularyTest, IdenticalImagesScoreExactlyOne) {
  const Vocabulary& vocabulary = TexturedVocabulary();
  const cv::Mat descriptors = OrbDescriptors(TexturedImage(7));
  const BagOfWords a = vocabulary.Transform(descriptors, 1);
  const BagOfWords b = vocabulary.Transform(descriptors.clone(), 1);
  ASSERT_FALSE(a.words.empty());
  EXPECT_EQ(Vocabulary::Score(a.words, b.words), 1.0);
}

TEST(VocabularyTest, PerturbedImageScoresFarAboveUnrelatedOnes) {
  const Vocabulary& vocabulary = TexturedVocabulary();
  const auto bag = [&vocabulary](const cv::Mat& image) {
    return vocabulary.Transform(OrbDescriptors(image), 1).words;
  };
  const BowVector original = bag(TexturedImage(7));
  // Measured: noise of sigma 3 scores 0.55; a 2 px shift as well 0.32 (the extractor's cells then
  // keep other corners); images of other seeds 0.15-0.18 (they share the generator's statistics,
  // so their histograms overlap more than different scenes would).
  const double noisy = Vocabulary::Score(original, bag(PerturbedImage(0.0, 3.0)));
  const double shifted = Vocabulary::Score(original, bag(PerturbedImage(2.0, 3.0)));
  EXPECT_GT(noisy, 0.45);
  EXPECT_GT(shifted, 0.27);
  for (const unsigned other : {8u, 9u, 31u, 37u}) {
    const double unrelated = Vocabulary::Score(original, bag(TexturedImage(other)));
    EXPECT_LT(unrelated, 0.22) << "seed " << other;
    EXPECT_GT(noisy, 2.5 * unrelated) << "seed " << other;
    EXPECT_GT(shifted, 1.5 * unrelated) << "seed " << other;
  }
}

TEST(VocabularyTest, ScoreIsSymmetricAndInTheUnitInterval) {
  const BowVector a = {{1, 0.5}, {2, 0.5}};
  const BowVector b = {{1, 0.5}, {3, 0.5}};
  const BowVector disjoint = {{4, 0.25}, {5, 0.75}};
  EXPECT_DOUBLE_EQ(Vocabulary::Score(a, b), 0.5);
  EXPECT_EQ(Vocabulary::Score(a, disjoint), 0.0);
  EXPECT_EQ(Vocabulary::Score(a, BowVector{}), 0.0);
  EXPECT_EQ(Vocabulary::Score(BowVector{}, BowVector{}), 0.0);

  const Vocabulary& vocabulary = TexturedVocabulary();
  std::vector<BowVector> vectors;
  for (const unsigned seed : {7u, 8u, 9u}) {
    vectors.push_back(vocabulary.Transform(OrbDescriptors(TexturedImage(seed)), 1).words);
  }
  vectors.push_back(vocabulary.Transform(OrbDescriptors(PerturbedImage(2.0, 3.0)), 1).words);
  for (const BowVector& first : vectors) {
    for (const BowVector& second : vectors) {
      const double score = Vocabulary::Score(first, second);
      EXPECT_EQ(score, Vocabulary::Score(second, first));
      EXPECT_GE(score, 0.0);
      EXPECT_LE(score, 1.0);
    }
  }
}

TEST(VocabularyTest, TransformAgreesWithWordOfAndTheDirectIndexLevel) {
  const Vocabulary& vocabulary = TexturedVocabulary();
  const TreeShape shape = ShapeOf(vocabulary);
  const cv::Mat descriptors = OrbDescriptors(TexturedImage(8));
  for (const int levels_up : {0, 1, 2, 5}) {
    const BagOfWords bag = vocabulary.Transform(descriptors, levels_up);
    std::set<std::uint32_t> expected_words;
    std::set<std::uint32_t> expected_indices;
    for (int row = 0; row < descriptors.rows; ++row) {
      const std::uint32_t word = vocabulary.WordOf(descriptors.ptr(row));
      if (vocabulary.WordWeight(word) > 0.0) {
        expected_words.insert(word);
        expected_indices.insert(static_cast<std::uint32_t>(row));
      }
    }
    std::set<std::uint32_t> words;
    double sum = 0.0;
    for (const auto& [word, value] : bag.words) {
      words.insert(word);
      sum += value;
      EXPECT_GT(value, 0.0);
    }
    EXPECT_EQ(words, expected_words);
    EXPECT_NEAR(sum, 1.0, 1e-12);

    // Every kept descriptor under exactly one node, at level max(1, L - levels_up) (or the word
    // itself where the tree ends above that level).
    const int level = std::max(1, vocabulary.depth() - levels_up);
    std::set<std::uint32_t> indices;
    for (const auto& [node, node_indices] : bag.nodes) {
      ASSERT_LT(node, shape.levels.size());
      EXPECT_TRUE(shape.levels[node] == level || (shape.leaves[node] && shape.levels[node] < level))
          << "node " << node << " at level " << shape.levels[node];
      EXPECT_TRUE(std::is_sorted(node_indices.begin(), node_indices.end()));
      for (const std::uint32_t index : node_indices) {
        EXPECT_TRUE(indices.insert(index).second) << "descriptor " << index << " twice";
        if (levels_up == 0) {
          EXPECT_EQ(node, shape.word_nodes[vocabulary.WordOf(descriptors.ptr(index))]);
        }
      }
    }
    EXPECT_EQ(indices, expected_indices);
  }
  EXPECT_TRUE(vocabulary.Transform(cv::Mat(), 1).words.empty());
  EXPECT_NE(ErrorOf([&] { vocabulary.Transform(cv::Mat(3, 16, CV_8U), 1); }).find("3x16"),
            std::string::npos);
}

TEST(VocabularyFileTest, BinaryRoundTripGivesTheSameVocabulary) {
  const Vocabulary& vocabulary = TexturedVocabulary();
  const fs::path path = TemporaryPath("round_trip.rgbvoc");
  vocabulary.Save(path);
  EXPECT_EQ(Vocabulary::FileFormat(path), VocabularyFileFormat::kBinary);
  const Vocabulary loaded = Vocabulary::Load(path);
  fs::remove(path);
  EXPECT_EQ(loaded.ToBinary(), vocabulary.ToBinary());
  EXPECT_EQ(loaded.Describe(), vocabulary.Describe());
  ASSERT_EQ(loaded.WordCount(), vocabulary.WordCount());
  for (std::uint32_t word = 0; word < vocabulary.WordCount(); ++word) {
    EXPECT_EQ(loaded.WordWeight(word), vocabulary.WordWeight(word));
  }
  const cv::Mat descriptors = OrbDescriptors(TexturedImage(9));
  ExpectSameBagOfWords(loaded.Transform(descriptors, 1), vocabulary.Transform(descriptors, 1));
}

TEST(VocabularyFileTest, OrbSlamTextRoundTripGivesTheSameVocabulary) {
  const Vocabulary& vocabulary = TexturedVocabulary();
  const fs::path path = TemporaryPath("round_trip.txt");
  vocabulary.SaveText(path);
  const std::string text = ReadFile(path);
  EXPECT_EQ(text.substr(0, text.find('\n')), "10 4 0 0");
  EXPECT_EQ(Vocabulary::FileFormat(path), VocabularyFileFormat::kOrbSlamText);
  const Vocabulary loaded = Vocabulary::Load(path);
  fs::remove(path);
  // Weights are written exactly, so the whole vocabulary comes back.
  EXPECT_EQ(loaded.ToBinary(), vocabulary.ToBinary());
  const cv::Mat descriptors = OrbDescriptors(TexturedImage(9));
  ExpectSameBagOfWords(loaded.Transform(descriptors, 1), vocabulary.Transform(descriptors, 1));
}

// A descriptor with bytes 0..k-1 set to `value` and the rest 0.
std::string TextDescriptor(int value, int first_bytes) {
  std::string text;
  for (int byte = 0; byte < kOrbDescriptorBytes; ++byte) {
    text += " " + std::to_string(byte < first_bytes ? value : 0);
  }
  return text;
}

TEST(VocabularyFileTest, ReadsAHandWrittenOrbSlamFile) {
  // ORB-SLAM's layout: a header with two spaces, nodes 1 and 2 under the root, 3 and 4 under 1,
  // CRLF line ends and a trailing blank line. Words in order of the leaves' lines: node 2 -> 0,
  // node 3 -> 1, node 4 -> 2.
  const std::string text =
      "2 2  0 0\r\n"
      "0 0" +
      TextDescriptor(0, 0) + " 0\r\n" + "0 1" + TextDescriptor(255, 32) + " 0.75\r\n" + "1 1" +
      TextDescriptor(0, 0) + " 0.5\r\n" + "1 1" + TextDescriptor(255, 8) + " 1.25\r\n\r\n";
  const fs::path path = TemporaryPath("hand_written.txt");
  WriteFile(path, text);
  const Vocabulary vocabulary = Vocabulary::Load(path);
  fs::remove(path);
  EXPECT_EQ(vocabulary.Describe(), "k=2 L=2, 3 words, 5 nodes, TF-IDF weighting, L1 scoring");
  EXPECT_EQ(vocabulary.WordWeight(0), 0.75);
  EXPECT_EQ(vocabulary.WordWeight(1), 0.5);
  EXPECT_EQ(vocabulary.WordWeight(2), 1.25);
  std::uint8_t descriptor[kOrbDescriptorBytes] = {};
  EXPECT_EQ(vocabulary.WordOf(descriptor), 1u);
  std::memset(descriptor, 255, 10);
  EXPECT_EQ(vocabulary.WordOf(descriptor), 2u);
  std::memset(descriptor, 255, kOrbDescriptorBytes);
  EXPECT_EQ(vocabulary.WordOf(descriptor), 0u);
}

class VocabularyErrorTest : public ::testing::Test {
 protected:
  // The message Load gives for a file with these contents; the file's name must be in it.
  std::string LoadError(const std::string& contents) {
    WriteFile(path_, contents);
    const std::string message = ErrorOf([this] { Vocabulary::Load(path_); });
    EXPECT_NE(message.find(path_.string()), std::string::npos) << message;
    return message;
  }
  std::string LoadError(const std::vector<std::uint8_t>& bytes) {
    return LoadError(std::string(bytes.begin(), bytes.end()));
  }
  void TearDown() override { fs::remove(path_); }

  fs::path path_ = TemporaryPath("bad_vocabulary");
  std::vector<std::uint8_t> bytes_ = SmallVocabulary().ToBinary();
};

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST_F(VocabularyErrorTest, TruncatedBinary) {
  for (const std::size_t size :
       {std::size_t{10}, std::size_t{30}, bytes_.size() / 2, bytes_.size() - 1}) {
    const std::string message =
        LoadError(std::vector<std::uint8_t>(bytes_.begin(), bytes_.begin() + size));
    EXPECT_TRUE(Contains(message, "truncated")) << message;
  }
  std::vector<std::uint8_t> longer = bytes_;
  longer.push_back(0);
  EXPECT_TRUE(Contains(LoadError(longer), "trailing data"));
}

TEST_F(VocabularyErrorTest, FlippedByteFailsTheChecksum) {
  bytes_[100] ^= 0x10;
  EXPECT_TRUE(Contains(LoadError(bytes_), "checksum mismatch"));
}

TEST_F(VocabularyErrorTest, NewerFormatVersion) {
  bytes_[8] = 2;
  EXPECT_EQ(LoadError(bytes_),
            path_.string() + ": vocabulary format version 2 is newer than this build supports (1)");
}

TEST_F(VocabularyErrorTest, WrongMagicOrGarbage) {
  EXPECT_TRUE(
      Contains(ErrorOf([this] { Vocabulary::FromBinary(bytes_.data() + 1, 100, "memory"); }),
               "memory: not an RGBDS vocabulary"));
  std::mt19937 random(1);
  std::string garbage(4000, '\0');
  for (char& c : garbage) c = static_cast<char>(random() & 0xffu);
  garbage[0] = '\x01';  // so that the first line is not blank
  const std::string message = LoadError(garbage);
  EXPECT_TRUE(Contains(message, "line 1")) << message;
  EXPECT_TRUE(Contains(message, "RGBDSVOC magic")) << message;
  EXPECT_TRUE(Contains(LoadError(""), "empty file"));
  const fs::path missing = TemporaryPath("missing.rgbvoc");
  EXPECT_TRUE(Contains(ErrorOf([&] { Vocabulary::Load(missing); }), missing.string()));
}

TEST_F(VocabularyErrorTest, InconsistentTreeWithAValidChecksum) {
  // Node 3's parent (the first field of its record) pointed at itself.
  const std::size_t record = 24 + 3 * 48;
  bytes_[record] = 3;
  bytes_[record + 1] = bytes_[record + 2] = bytes_[record + 3] = 0;
  FixChecksum(&bytes_);
  EXPECT_TRUE(Contains(LoadError(bytes_), "node 3 has parent 3, expected an earlier node"));
}

TEST_F(VocabularyErrorTest, TextWithABadLine) {
  const std::string good = "0 1" + TextDescriptor(1, 4) + " 0.5\n";
  const std::string header = "3 2 0 0\n";
  EXPECT_TRUE(Contains(LoadError(header + good + good + "0 1" + TextDescriptor(300, 1) + " 0.5\n"),
                       "line 4: descriptor byte 0 is '300', expected 0 to 255"));
  EXPECT_TRUE(Contains(LoadError(header + good + "0 1 2 3 4\n"), "line 3: 5 fields, expected 35"));
  EXPECT_TRUE(Contains(LoadError(header + good + "0 1" + TextDescriptor(1, 1) + " x\n"),
                       "line 3: weight 'x' is not a number"));
  EXPECT_TRUE(Contains(LoadError(header + good + "0 2" + TextDescriptor(1, 1) + " 1\n"),
                       "line 3: is_leaf '2' is not 0 or 1"));
  // Tree shape: a child of a word, an inner node without children, too many children, too deep.
  EXPECT_TRUE(Contains(LoadError(header + good + "1 1" + TextDescriptor(1, 1) + " 1\n"),
                       "line 3: node 2 has parent 1, which is a word"));
  EXPECT_TRUE(Contains(LoadError(header + good + "0 0" + TextDescriptor(1, 1) + " 0\n"),
                       "line 3: node 2 is a leaf without a word"));
  EXPECT_TRUE(Contains(LoadError(header + good + good + good + good), "line 5: node 4 is child 4"));
  const std::string inner = "0 0" + TextDescriptor(1, 1) + " 0\n";
  EXPECT_TRUE(Contains(LoadError(header + inner + "1 0" + TextDescriptor(1, 1) + " 0\n" + "2 1" +
                                 TextDescriptor(1, 1) + " 1\n"),
                       "line 4: node 3 is at level 3, deeper than L = 2"));
}

TEST_F(VocabularyErrorTest, TextWithUnsupportedScoringOrWeighting) {
  const std::string node = "0 1" + TextDescriptor(1, 4) + " 0.5\n";
  EXPECT_TRUE(Contains(LoadError("10 6 1 0\n" + node),
                       "line 1: scoring 1 (L2-norm) is not supported, only 0 (L1-norm)"));
  EXPECT_TRUE(Contains(LoadError("10 6 0 3\n" + node),
                       "line 1: weighting 3 (binary) is not supported, only 0 (TF-IDF)"));
  EXPECT_TRUE(Contains(LoadError("10 6 0\n" + node), "line 1: expected the header"));
}

TEST(DefaultVocabularyTest, LoadsTheEmbeddedK10L4Vocabulary) {
  const Vocabulary& vocabulary = DefaultVocabulary();
  EXPECT_EQ(&vocabulary, &DefaultVocabulary());
  EXPECT_EQ(vocabulary.branching(), 10);
  EXPECT_EQ(vocabulary.depth(), 4);
  EXPECT_GT(vocabulary.WordCount(), 9000u);
  EXPECT_LE(vocabulary.WordCount(), 10000u);
  EXPECT_LE(vocabulary.NodeCount(), 11111u);
  // The embedded bytes are the shipped file's.
  const std::string shipped =
      ReadFile(fs::path(RGBDS_SOURCE_DIR) / "data/vocabulary/synthetic_k10_l4.rgbvoc");
  const std::vector<std::uint8_t> bytes = vocabulary.ToBinary();
  EXPECT_EQ(std::string(bytes.begin(), bytes.end()), shipped);

  const BagOfWords bag = vocabulary.Transform(OrbDescriptors(TexturedImage(7)), 2);
  EXPECT_GT(bag.words.size(), 100u);
  EXPECT_FALSE(bag.nodes.empty());
}

}  // namespace
}  // namespace rgbds::features
