#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

// Frame files named `<prefix><number><suffix>` (rgb_12.png, frame000012.jpg,
// frame-000012.color.png, 12.txt) in one folder per stream, matched across streams by number.
namespace rgbds::io_internal {

struct NumberedStream {
  std::string role;  // for messages: "rgb image", "depth image", "pose file"
  std::filesystem::path folder;
  std::string prefix;                 // "rgb_", "frame", "frame-", "" (ScanNet)
  std::vector<std::string> suffixes;  // accepted endings, e.g. {".png", ".jpg"}
};

struct NumberedFrames {
  std::vector<std::int64_t> numbers;                      // sorted ascending
  std::vector<std::vector<std::filesystem::path>> paths;  // [stream][frame]
};

// How the frame numbers of a sequence must follow each other.
enum class Numbering {
  kContiguous,  // no gaps (streams written frame by frame)
  kAny,         // gaps allowed (ScanNet exports every n-th frame under its original number)
};

// Lists the files of every stream and matches them by number. A number present in any stream
// must be present in all of them, and with kContiguous every number between the first and the
// last must exist. Throws rgbds::Error naming the missing file (formatted like its neighbours,
// zero padding included) or two files with the same number. Returns no frames when no stream has
// any file; callers report that with their layout's wording.
NumberedFrames MatchNumberedFiles(const std::vector<NumberedStream>& streams, Numbering numbering);

// Whether `folder` holds at least one file of `stream`'s naming.
bool HasNumberedFiles(const NumberedStream& stream);

}  // namespace rgbds::io_internal
