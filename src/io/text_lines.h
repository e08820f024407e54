#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

// Plain-text list and pose files of the dataset layouts, read with line numbers so that every
// error can name the file and the line.
namespace rgbds::io_internal {

struct TextLine {
  int number = 0;                   // 1-based line number in the file
  std::vector<std::string> fields;  // the line split at whitespace (or tabs, see below)
};

enum class FieldSeparator {
  kWhitespace,  // runs of spaces/tabs separate fields (TUM lists, pose files)
  kTab,         // each tab separates a field, empty fields kept (ScanNet's label tsv)
};

// Reads `path` (`what` says what the file should be, e.g. "TUM rgb list") and splits its lines.
// Blank lines and lines whose first non-blank character is '#' are skipped; CRLF line ends are
// accepted. Throws rgbds::Error for a missing or unreadable file.
std::vector<TextLine> ReadTextLines(const std::filesystem::path& path, const std::string& what,
                                    FieldSeparator separator = FieldSeparator::kWhitespace);

// Parses one number (locale-independent; "inf", "-inf" and "nan" are accepted so that callers can
// give their own message for non-finite values). Throws rgbds::Error naming the file, the line
// and `what` the field should be.
double ParseNumber(const std::string& field, const std::filesystem::path& path, int line,
                   const std::string& what);

// A row-major 4x4 matrix from 16 fields.
Eigen::Matrix4d ParseMatrix4(const std::vector<std::string>& fields,
                             const std::filesystem::path& path, int line);

// A file holding one 4x4 matrix as 16 numbers over any number of lines (ScanNet and 7-Scenes write
// 4 lines of 4). Non-finite entries are returned as read. Throws rgbds::Error naming the file
// (and line) for a wrong count or a non-number.
Eigen::Matrix4d ReadMatrix4File(const std::filesystem::path& path, const std::string& what);

}  // namespace rgbds::io_internal
