// `rgbds_slam vocab train`: a bag-of-words vocabulary from the ORB descriptors of a set of images.
// `rgbds_slam vocab info`: what a vocabulary file holds.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "commands.h"
#include "rgbds/core/clock.h"
#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"

namespace rgbds::app {
namespace {

namespace fs = std::filesystem;
using Clock = SteadyClock;

struct TrainArguments {
  std::string images;
  std::string out;
  features::VocabularyTrainingOptions training;
  std::size_t max_images = 0;
  int n_features = 1000;
  bool n_features_given = false;
  std::string config_path;
};

bool IsImageFile(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".png" || extension == ".jpg" || extension == ".jpeg";
}

// Every image under a folder (recursively, sorted), or the images a list file names (one path a
// line, relative to the list's folder; blank lines and '#' comments skipped).
std::vector<fs::path> ListImages(const fs::path& source) {
  std::error_code error;
  std::vector<fs::path> images;
  if (fs::is_directory(source, error)) {
    for (fs::recursive_directory_iterator it(source, error), end; !error && it != end;
         it.increment(error)) {
      if (it->is_regular_file(error) && IsImageFile(it->path())) images.push_back(it->path());
    }
    RGBDS_CHECK(!error, "{}: cannot list the folder ({})", source.string(), error.message());
    std::sort(images.begin(), images.end());
    RGBDS_CHECK(!images.empty(), "{}: no .png, .jpg or .jpeg image in this folder or below",
                source.string());
    return images;
  }
  RGBDS_CHECK(fs::is_regular_file(source, error), "{}: no such folder or image list",
              source.string());
  std::ifstream list(source);
  RGBDS_CHECK(static_cast<bool>(list), "{}: cannot read the image list", source.string());
  std::string line;
  while (std::getline(list, line)) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::size_t last = line.find_last_not_of(" \t\r");
    const fs::path image = line.substr(first, last - first + 1);
    images.push_back(image.is_absolute() ? image : source.parent_path() / image);
  }
  RGBDS_CHECK(!images.empty(), "{}: the image list names no image", source.string());
  return images;
}

// `count` images spread evenly over `images` (all of them when count is 0 or not smaller).
std::vector<fs::path> Subsample(const std::vector<fs::path>& images, std::size_t count) {
  if (count == 0 || images.size() <= count) return images;
  std::vector<fs::path> chosen;
  for (std::size_t i = 0; i < count; ++i) chosen.push_back(images[i * images.size() / count]);
  return chosen;
}

features::OrbExtractorOptions ExtractorOptions(const TrainArguments& arguments) {
  features::OrbExtractorOptions options;
  if (!arguments.config_path.empty()) {
    options = features::OrbExtractorOptions::FromSettings(LoadSettings(arguments.config_path).orb);
  }
  if (arguments.n_features_given || arguments.config_path.empty()) {
    options.n_features = arguments.n_features;
  }
  options.Check();
  return options;
}

int RunTrain(const TrainArguments& arguments) {
  arguments.training.Check();
  const features::OrbExtractorOptions orb = ExtractorOptions(arguments);
  const fs::path out = arguments.out;
  // Checked before hours of work, not after.
  const fs::path out_folder = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  std::error_code error;
  RGBDS_CHECK(fs::is_directory(out_folder, error), "{}: the folder {} does not exist", out.string(),
              out_folder.string());
  RGBDS_CHECK(!fs::is_directory(out, error), "{}: is a folder, expected a file name", out.string());

  const std::vector<fs::path> images =
      Subsample(ListImages(arguments.images), arguments.max_images);
  const Clock::time_point extraction_start = Clock::now();
  features::OrbExtractor extractor(orb);
  std::vector<cv::Mat> descriptors(images.size());
  std::vector<cv::KeyPoint> keypoints;
  std::size_t descriptor_count = 0;
  ProgressMeter progress("vocab train", images.size(), "image");
  for (std::size_t i = 0; i < images.size(); ++i) {
    const cv::Mat gray = cv::imread(images[i].string(), cv::IMREAD_GRAYSCALE);
    RGBDS_CHECK(!gray.empty(), "{}: cannot read the image (missing, or not a PNG/JPEG)",
                images[i].string());
    extractor.Extract(gray, &keypoints, &descriptors[i]);
    descriptor_count += static_cast<std::size_t>(descriptors[i].rows);
    progress.Update(i + 1, fmt::format("descriptors {}", descriptor_count));
  }
  const double extraction_seconds = SecondsSince(extraction_start);

  const Clock::time_point training_start = Clock::now();
  const features::Vocabulary vocabulary =
      features::Vocabulary::Train(descriptors, arguments.training);
  const double training_seconds = SecondsSince(training_start);
  vocabulary.Save(out);

  fmt::print(
      "vocab train: {} images, {} descriptors (ORB, {} per image at most), extracted in "
      "{:.1f} s\n",
      images.size(), descriptor_count, orb.n_features, extraction_seconds);
  fmt::print("vocab train: {}, trained in {:.1f} s\n", vocabulary.Describe(), training_seconds);
  fmt::print("vocab train: wrote {} ({} bytes)\n", out.string(), fs::file_size(out));
  return 0;
}

int RunInfo(const std::string& path) {
  const features::VocabularyFileFormat format = features::Vocabulary::FileFormat(path);
  const Clock::time_point start = Clock::now();
  const features::Vocabulary vocabulary = features::Vocabulary::Load(path);
  const double seconds = SecondsSince(start);
  fmt::print("file        {}\n", path);
  fmt::print("format      {}\n",
             format == features::VocabularyFileFormat::kBinary
                 ? fmt::format("binary (RGBDSVOC version {})", features::Vocabulary::kFormatVersion)
                 : std::string("ORB-SLAM text (DBoW2)"));
  fmt::print("size        {} bytes\n", fs::file_size(path));
  fmt::print("vocabulary  {}\n", vocabulary.Describe());
  fmt::print("loaded in   {:.3f} s\n", seconds);
  return 0;
}

}  // namespace

Action RegisterVocabCommand(CLI::App& app) {
  CLI::App* command =
      app.add_subcommand("vocab", "Train or inspect a bag-of-words vocabulary (DBoW2's model)");
  command->require_subcommand(1);

  CLI::App* train = command->add_subcommand(
      "train", "Train a vocabulary on the ORB descriptors of a set of images");
  auto arguments = std::make_shared<TrainArguments>();
  train
      ->add_option("--images", arguments->images,
                   "A folder (every .png/.jpg/.jpeg in it, recursively) or a text file listing "
                   "image paths, one a line, relative to its folder")
      ->required();
  train->add_option("--out", arguments->out, "Vocabulary file to write (binary format)")
      ->required();
  train->add_option("--branching", arguments->training.branching, "k: children per node")
      ->capture_default_str();
  train->add_option("--depth", arguments->training.depth, "L: levels below the root")
      ->capture_default_str();
  train
      ->add_option("--max-images", arguments->max_images,
                   "Use at most this many images, spread evenly (0 = all)")
      ->capture_default_str();
  CLI::Option* n_features =
      train->add_option("--features", arguments->n_features,
                        "ORB features per image (default 1000, or the settings' "
                        "ORBextractor.nFeatures)");
  train->add_option("--seed", arguments->training.seed, "k-means++ seed")->capture_default_str();
  train
      ->add_option("--threads", arguments->training.threads,
                   "Training threads (0 = all cores; the vocabulary does not depend on it)")
      ->capture_default_str();
  train->add_option("--config", arguments->config_path,
                    "Settings file whose ORBextractor.* keys configure the extractor");

  CLI::App* info = command->add_subcommand("info", "Describe a vocabulary file");
  auto info_path = std::make_shared<std::string>();
  info->add_option("file", *info_path, "Vocabulary (binary or ORB-SLAM text)")->required();

  return [train, arguments, n_features, info_path]() {
    if (train->parsed()) {
      arguments->n_features_given = n_features->count() > 0;
      return RunTrain(*arguments);
    }
    return RunInfo(*info_path);
  };
}

}  // namespace rgbds::app
