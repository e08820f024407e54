#include "numbered_files.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>

#include <fmt/format.h>

#include "rgbds/core/error.h"

namespace rgbds::io_internal {
namespace {

struct NumberedFile {
  std::filesystem::path path;
  int padded_width = 0;  // digits when the number is written with leading zeros, else 0
};

struct StreamListing {
  std::map<std::int64_t, NumberedFile> files;
  int padded_width = 0;
  std::string suffix;  // the ending its files use, for naming a missing one
};

bool ParseNumberedName(const std::string& name, const NumberedStream& stream, std::int64_t* number,
                       int* padded_width, std::string* suffix) {
  if (name.size() <= stream.prefix.size() || name.compare(0, stream.prefix.size(), stream.prefix)) {
    return false;
  }
  for (const std::string& candidate : stream.suffixes) {
    if (name.size() <= stream.prefix.size() + candidate.size() ||
        name.compare(name.size() - candidate.size(), candidate.size(), candidate) != 0) {
      continue;
    }
    const std::string digits =
        name.substr(stream.prefix.size(), name.size() - stream.prefix.size() - candidate.size());
    if (digits.empty() || digits.size() > 15 ||
        !std::all_of(digits.begin(), digits.end(),
                     [](unsigned char c) { return std::isdigit(c) != 0; })) {
      continue;
    }
    *number = std::stoll(digits);
    *padded_width = digits.size() > 1 && digits[0] == '0' ? static_cast<int>(digits.size()) : 0;
    *suffix = candidate;
    return true;
  }
  return false;
}

StreamListing ListStream(const NumberedStream& stream) {
  StreamListing listing;
  std::error_code error;
  if (!std::filesystem::is_directory(stream.folder, error)) return listing;
  for (const auto& entry : std::filesystem::directory_iterator(stream.folder, error)) {
    if (!entry.is_regular_file(error)) continue;
    const std::string name = entry.path().filename().string();
    std::int64_t number = 0;
    int padded_width = 0;
    std::string suffix;
    if (!ParseNumberedName(name, stream, &number, &padded_width, &suffix)) continue;
    const auto [existing, inserted] = listing.files.emplace(number, NumberedFile{entry.path(), 0});
    RGBDS_CHECK(inserted, "two {}s have frame number {}: {} and {}, expected one", stream.role,
                number, existing->second.path.string(), entry.path().string());
    existing->second.padded_width = padded_width;
    listing.padded_width = std::max(listing.padded_width, padded_width);
    if (listing.suffix.empty()) listing.suffix = suffix;
  }
  RGBDS_CHECK(!error, "cannot list folder {} ({})", stream.folder.string(), error.message());
  if (listing.suffix.empty() && !stream.suffixes.empty()) listing.suffix = stream.suffixes.front();
  return listing;
}

std::filesystem::path ExpectedPath(const NumberedStream& stream, const StreamListing& listing,
                                   int fallback_width, std::int64_t number) {
  const int width = listing.files.empty() ? fallback_width : listing.padded_width;
  return stream.folder /
         fmt::format("{}{:0{}}{}", stream.prefix, number, std::max(width, 1), listing.suffix);
}

}  // namespace

bool HasNumberedFiles(const NumberedStream& stream) { return !ListStream(stream).files.empty(); }

NumberedFrames MatchNumberedFiles(const std::vector<NumberedStream>& streams, Numbering numbering) {
  std::vector<StreamListing> listings;
  std::set<std::int64_t> all_numbers;
  int widest_padding = 0;
  for (const NumberedStream& stream : streams) {
    listings.push_back(ListStream(stream));
    for (const auto& [number, file] : listings.back().files) all_numbers.insert(number);
    widest_padding = std::max(widest_padding, listings.back().padded_width);
  }
  NumberedFrames frames;
  if (all_numbers.empty()) return frames;
  if (numbering == Numbering::kContiguous) {
    const std::int64_t first = *all_numbers.begin();
    const std::int64_t last = *all_numbers.rbegin();
    for (std::int64_t number = first; number <= last; ++number) frames.numbers.push_back(number);
  } else {
    frames.numbers.assign(all_numbers.begin(), all_numbers.end());
  }
  frames.paths.resize(streams.size());
  for (std::size_t s = 0; s < streams.size(); ++s) {
    const StreamListing& listing = listings[s];
    frames.paths[s].reserve(frames.numbers.size());
    for (const std::int64_t number : frames.numbers) {
      const auto found = listing.files.find(number);
      if (found == listing.files.end()) {
        ThrowError("missing {} of frame {}: {} does not exist (the sequence has frames {}..{})",
                   streams[s].role, number,
                   ExpectedPath(streams[s], listing, widest_padding, number).string(),
                   frames.numbers.front(), frames.numbers.back());
      }
      frames.paths[s].push_back(found->second.path);
    }
  }
  return frames;
}

}  // namespace rgbds::io_internal
