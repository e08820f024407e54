#include "text_lines.h"

#include <charconv>
#include <fstream>

#include "rgbds/core/error.h"

namespace rgbds::io_internal {
namespace {

std::vector<std::string> SplitWhitespace(const std::string& text) {
  std::vector<std::string> fields;
  std::size_t position = 0;
  while (position < text.size()) {
    const std::size_t begin = text.find_first_not_of(" \t", position);
    if (begin == std::string::npos) break;
    const std::size_t end = text.find_first_of(" \t", begin);
    fields.push_back(
        text.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    position = end == std::string::npos ? text.size() : end;
  }
  return fields;
}

std::vector<std::string> SplitTabs(const std::string& text) {
  std::vector<std::string> fields;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = text.find('\t', begin);
    fields.push_back(
        text.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return fields;
}

}  // namespace

std::vector<TextLine> ReadTextLines(const std::filesystem::path& path, const std::string& what,
                                    FieldSeparator separator) {
  std::error_code error;
  RGBDS_CHECK(std::filesystem::is_regular_file(path, error), "missing {}: {} does not exist", what,
              path.string());
  std::ifstream stream(path);
  RGBDS_CHECK(stream.good(), "cannot read {} {}", what, path.string());
  std::vector<TextLine> lines;
  std::string text;
  int number = 0;
  while (std::getline(stream, text)) {
    ++number;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    const std::size_t first = text.find_first_not_of(" \t");
    if (first == std::string::npos || text[first] == '#') continue;
    lines.push_back(
        {number, separator == FieldSeparator::kTab ? SplitTabs(text) : SplitWhitespace(text)});
  }
  RGBDS_CHECK(!stream.bad(), "cannot read {} {} (I/O error after line {})", what, path.string(),
              number);
  return lines;
}

double ParseNumber(const std::string& field, const std::filesystem::path& path, int line,
                   const std::string& what) {
  // std::from_chars rejects a leading '+', which some writers emit.
  const char* begin = field.data();
  const char* end = field.data() + field.size();
  if (begin != end && *begin == '+') ++begin;
  double value = 0.0;
  const auto [parsed_end, status] = std::from_chars(begin, end, value);
  RGBDS_CHECK(status == std::errc() && parsed_end == end && begin != end,
              "{}:{}: '{}' is not a number, expected {}", path.string(), line, field, what);
  return value;
}

Eigen::Matrix4d ParseMatrix4(const std::vector<std::string>& fields,
                             const std::filesystem::path& path, int line) {
  RGBDS_CHECK(fields.size() == 16, "{}:{}: found {} numbers, expected 16 (a row-major 4x4 matrix)",
              path.string(), line, fields.size());
  Eigen::Matrix4d matrix;
  for (int i = 0; i < 16; ++i) {
    matrix(i / 4, i % 4) = ParseNumber(fields[i], path, line, "a matrix entry");
  }
  return matrix;
}

Eigen::Matrix4d ReadMatrix4File(const std::filesystem::path& path, const std::string& what) {
  Eigen::Matrix4d matrix;
  int count = 0;
  for (const TextLine& line : ReadTextLines(path, what)) {
    for (const std::string& field : line.fields) {
      RGBDS_CHECK(count < 16, "{}:{}: more than 16 numbers, expected one 4x4 matrix", path.string(),
                  line.number);
      matrix(count / 4, count % 4) = ParseNumber(field, path, line.number, "a matrix entry");
      ++count;
    }
  }
  RGBDS_CHECK(count == 16, "{}: found {} numbers, expected 16 (a 4x4 matrix)", path.string(),
              count);
  return matrix;
}

}  // namespace rgbds::io_internal
