#include "ply_header.h"

#include <charconv>
#include <sstream>
#include <utility>

#include "rgbds/core/error.h"

namespace rgbds::ply {
namespace {

// Binary garbage has no line breaks: bounding the line and header length turns "not a PLY" into
// an error instead of reading a whole large file into one string.
constexpr std::size_t kMaxHeaderLineLength = 4096;
constexpr std::size_t kMaxHeaderLines = 10000;

// Reads one header line (without its '\n' or a trailing '\r'); false at end of file.
bool ReadHeaderLine(std::istream& stream, const std::filesystem::path& path, std::string* line,
                    std::size_t* bytes_read) {
  line->clear();
  char c = 0;
  bool any = false;
  while (stream.get(c)) {
    any = true;
    ++*bytes_read;
    if (c == '\n') break;
    RGBDS_CHECK(line->size() < kMaxHeaderLineLength,
                "{}: not a PLY file (header line longer than {} characters)", path.string(),
                kMaxHeaderLineLength);
    line->push_back(c);
  }
  if (!line->empty() && line->back() == '\r') line->pop_back();
  return any;
}

std::vector<std::string> SplitWords(const std::string& line) {
  std::istringstream words(line);
  std::vector<std::string> result;
  std::string word;
  while (words >> word) result.push_back(word);
  return result;
}

std::optional<ScalarType> ParseScalarType(const std::string& name) {
  static const std::pair<const char*, ScalarType> kNames[] = {
      {"char", ScalarType::kInt8},      {"int8", ScalarType::kInt8},
      {"uchar", ScalarType::kUint8},    {"uint8", ScalarType::kUint8},
      {"short", ScalarType::kInt16},    {"int16", ScalarType::kInt16},
      {"ushort", ScalarType::kUint16},  {"uint16", ScalarType::kUint16},
      {"int", ScalarType::kInt32},      {"int32", ScalarType::kInt32},
      {"uint", ScalarType::kUint32},    {"uint32", ScalarType::kUint32},
      {"float", ScalarType::kFloat32},  {"float32", ScalarType::kFloat32},
      {"double", ScalarType::kFloat64}, {"float64", ScalarType::kFloat64}};
  for (const auto& [spelling, type] : kNames) {
    if (name == spelling) return type;
  }
  return std::nullopt;
}

ScalarType RequireScalarType(const std::string& name, const std::filesystem::path& path,
                             std::size_t line_number) {
  const std::optional<ScalarType> type = ParseScalarType(name);
  RGBDS_CHECK(type.has_value(), "{}: header line {}: unknown property type '{}'", path.string(),
              line_number, name);
  return *type;
}

}  // namespace

std::size_t ScalarSize(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8:
    case ScalarType::kUint8:
      return 1;
    case ScalarType::kInt16:
    case ScalarType::kUint16:
      return 2;
    case ScalarType::kInt32:
    case ScalarType::kUint32:
    case ScalarType::kFloat32:
      return 4;
    case ScalarType::kFloat64:
      return 8;
  }
  return 0;
}

const char* ScalarName(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8:
      return "int8";
    case ScalarType::kUint8:
      return "uint8";
    case ScalarType::kInt16:
      return "int16";
    case ScalarType::kUint16:
      return "uint16";
    case ScalarType::kInt32:
      return "int32";
    case ScalarType::kUint32:
      return "uint32";
    case ScalarType::kFloat32:
      return "float32";
    case ScalarType::kFloat64:
      return "float64";
  }
  return "?";
}

std::optional<std::size_t> Element::Find(const std::string& property_name) const {
  for (std::size_t i = 0; i < properties.size(); ++i) {
    if (properties[i].name == property_name) return i;
  }
  return std::nullopt;
}

Header ReadHeader(std::istream& stream, const std::filesystem::path& path) {
  const std::string file = path.string();
  Header header;
  std::string line;
  std::size_t bytes_read = 0;
  RGBDS_CHECK(ReadHeaderLine(stream, path, &line, &bytes_read), "{}: empty file, expected a PLY",
              file);
  RGBDS_CHECK(line == "ply", "{}: not a PLY file (first line is not \"ply\")", file);

  bool has_format = false;
  for (std::size_t line_number = 2;; ++line_number) {
    RGBDS_CHECK(line_number <= kMaxHeaderLines, "{}: PLY header has no end_header in {} lines",
                file, kMaxHeaderLines);
    RGBDS_CHECK(ReadHeaderLine(stream, path, &line, &bytes_read),
                "{}: PLY header ends without end_header", file);
    const std::vector<std::string> words = SplitWords(line);
    if (words.empty()) continue;
    const std::string& keyword = words[0];
    if (keyword == "end_header") break;
    if (keyword == "comment") {
      // The comment is the text after the keyword and one separator, whatever whitespace
      // (tabs, stray carriage returns) precedes the keyword.
      const std::size_t text = line.find("comment") + 7;
      header.comments.push_back(text < line.size() ? line.substr(text + 1) : "");
    } else if (keyword == "obj_info") {
      continue;
    } else if (keyword == "format") {
      RGBDS_CHECK(words.size() == 3, "{}: header line {}: malformed format line '{}'", file,
                  line_number, line);
      if (words[1] == "ascii") {
        header.format = Format::kAscii;
      } else if (words[1] == "binary_little_endian") {
        header.format = Format::kBinaryLittleEndian;
      } else if (words[1] == "binary_big_endian") {
        ThrowError(
            "{}: binary_big_endian PLY is not supported (expected binary_little_endian or ascii; "
            "convert the file, e.g. with plyfile or CloudCompare)",
            file);
      } else {
        ThrowError("{}: header line {}: unknown PLY format '{}'", file, line_number, words[1]);
      }
      has_format = true;
    } else if (keyword == "element") {
      RGBDS_CHECK(words.size() == 3, "{}: header line {}: malformed element line '{}'", file,
                  line_number, line);
      Element element;
      element.name = words[1];
      const std::string& count = words[2];
      const auto [end, error] =
          std::from_chars(count.data(), count.data() + count.size(), element.count);
      RGBDS_CHECK(error == std::errc() && end == count.data() + count.size(),
                  "{}: header line {}: element count '{}' is not a non-negative integer", file,
                  line_number, count);
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      RGBDS_CHECK(!header.elements.empty(), "{}: header line {}: property before any element", file,
                  line_number);
      Element& element = header.elements.back();
      Property property;
      if (words.size() == 5 && words[1] == "list") {
        property.is_list = true;
        property.list_count_type = RequireScalarType(words[2], path, line_number);
        property.type = RequireScalarType(words[3], path, line_number);
        property.name = words[4];
        element.has_list = true;
      } else {
        RGBDS_CHECK(words.size() == 3, "{}: header line {}: malformed property line '{}'", file,
                    line_number, line);
        property.type = RequireScalarType(words[1], path, line_number);
        property.name = words[2];
        property.offset = element.record_size;
        element.record_size += ScalarSize(property.type);
      }
      element.properties.push_back(std::move(property));
    } else {
      ThrowError("{}: header line {}: unknown PLY keyword '{}'", file, line_number, keyword);
    }
  }
  RGBDS_CHECK(has_format, "{}: PLY header has no format line", file);
  header.body_offset = bytes_read;
  return header;
}

}  // namespace rgbds::ply
