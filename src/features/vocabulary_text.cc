// ORB-SLAM's text vocabulary (DBoW2's saveToTextFile / loadFromTextFile, ORBvoc.txt):
//   k L scoring weighting
//   parent is_leaf d0 d1 ... d31 weight        one line per node but the root (node 0)
// Nodes are numbered from 1 in order of appearance and words in order of the leaves' appearance.
// ORBvoc.txt holds a million lines: the buffer is parsed in place with std::from_chars.

#include <charconv>
#include <cstring>
#include <iterator>
#include <ostream>
#include <string_view>
#include <system_error>

#include <fmt/format.h>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/features/orb_extractor.h"
#include "rgbds/features/vocabulary.h"

namespace rgbds::features {
namespace {

constexpr int kNodeFields = 2 + kOrbDescriptorBytes + 1;

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// The lines of a buffer, numbered from 1, blank ones skipped.
class LineCursor {
 public:
  LineCursor(const char* text, std::size_t size) : next_(text), end_(text + size) {}

  bool Next(std::string_view* line) {
    while (next_ < end_) {
      const char* begin = next_;
      const auto* newline = static_cast<const char*>(std::memchr(begin, '\n', end_ - begin));
      const char* end = newline != nullptr ? newline : end_;
      next_ = newline != nullptr ? newline + 1 : end_;
      ++number_;
      const char* first = begin;
      while (first < end && IsBlank(*first)) ++first;
      if (first < end) {
        *line = std::string_view(first, static_cast<std::size_t>(end - first));
        return true;
      }
    }
    return false;
  }
  std::size_t number() const { return number_; }

 private:
  const char* next_;
  const char* end_;
  std::size_t number_ = 0;
};

// The whitespace-separated fields of one line.
class FieldCursor {
 public:
  explicit FieldCursor(std::string_view line)
      : position_(line.data()), end_(line.data() + line.size()) {}

  // The next field; empty at the end of the line.
  std::string_view Next() {
    while (position_ < end_ && IsBlank(*position_)) ++position_;
    const char* begin = position_;
    while (position_ < end_ && !IsBlank(*position_)) ++position_;
    return std::string_view(begin, static_cast<std::size_t>(position_ - begin));
  }

 private:
  const char* position_;
  const char* end_;
};

template <typename T>
bool ParseNumber(std::string_view field, T* value) {
  const char* end = field.data() + field.size();
  const auto [parsed_end, error] = std::from_chars(field.data(), end, *value);
  return !field.empty() && error == std::errc() && parsed_end == end;
}

// A field quoted for a message: at most 40 characters, non-printable ones as '?' (so that a
// binary file taken for text does not garble the terminal).
std::string Quoted(std::string_view text) {
  std::string quoted = "'";
  for (std::size_t i = 0; i < text.size() && i < 40; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    quoted += c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?';
  }
  if (text.size() > 40) quoted += "...";
  return quoted + "'";
}

const char* ScoringName(int scoring) {
  static const char* const kNames[] = {"L1-norm",       "L2-norm",       "chi-square",
                                       "KL-divergence", "Bhattacharyya", "dot product"};
  return scoring >= 0 && scoring < 6 ? kNames[scoring] : "unknown";
}

const char* WeightingName(int weighting) {
  static const char* const kNames[] = {"TF-IDF", "TF", "IDF", "binary"};
  return weighting >= 0 && weighting < 4 ? kNames[weighting] : "unknown";
}

}  // namespace

Vocabulary Vocabulary::ParseText(const char* text, std::size_t size, const std::string& name) {
  LineCursor lines(text, size);
  std::string_view line;
  RGBDS_CHECK(lines.Next(&line), "{}: no header line, expected an ORB-SLAM text vocabulary", name);
  int header[4] = {};
  {
    FieldCursor fields(line);
    bool parsed = true;
    for (int& value : header) parsed = parsed && ParseNumber(fields.Next(), &value);
    RGBDS_CHECK(parsed && fields.Next().empty(),
                "{} line {}: expected the header 'k L scoring weighting' of an ORB-SLAM text "
                "vocabulary, found {} (and the file does not start with the binary format's "
                "RGBDSVOC magic)",
                name, lines.number(), Quoted(line));
  }
  const auto [branching, depth, scoring, weighting] = header;
  RGBDS_CHECK(scoring == 0, "{} line {}: scoring {} ({}) is not supported, only 0 (L1-norm)", name,
              lines.number(), scoring, ScoringName(scoring));
  RGBDS_CHECK(weighting == 0, "{} line {}: weighting {} ({}) is not supported, only 0 (TF-IDF)",
              name, lines.number(), weighting, WeightingName(weighting));

  std::vector<Node> nodes(1);
  nodes[0].parent = kNoParent;
  std::vector<std::size_t> node_lines(1, lines.number());
  // ORBvoc.txt's lines are about 140 bytes.
  nodes.reserve(size / 100 + 1);
  node_lines.reserve(size / 100 + 1);
  std::int32_t next_word = 0;
  while (lines.Next(&line)) {
    const std::size_t number = lines.number();
    FieldCursor fields(line);
    Node node;
    std::string_view field = fields.Next();
    RGBDS_CHECK(ParseNumber(field, &node.parent), "{} line {}: parent {} is not a node id", name,
                number, Quoted(field));
    int is_leaf = 0;
    field = fields.Next();
    RGBDS_CHECK(ParseNumber(field, &is_leaf) && (is_leaf == 0 || is_leaf == 1),
                "{} line {}: is_leaf {} is not 0 or 1", name, number, Quoted(field));
    for (int byte = 0; byte < kOrbDescriptorBytes; ++byte) {
      field = fields.Next();
      RGBDS_CHECK(!field.empty(),
                  "{} line {}: {} fields, expected {} (parent is_leaf d0 ... d31 weight)", name,
                  number, 2 + byte, kNodeFields);
      unsigned value = 0;
      RGBDS_CHECK(ParseNumber(field, &value) && value <= 255,
                  "{} line {}: descriptor byte {} is {}, expected 0 to 255", name, number, byte,
                  Quoted(field));
      node.descriptor[byte] = static_cast<std::uint8_t>(value);
    }
    field = fields.Next();
    RGBDS_CHECK(!field.empty(),
                "{} line {}: {} fields, expected {} (parent is_leaf d0 ... d31 weight)", name,
                number, kNodeFields - 1, kNodeFields);
    RGBDS_CHECK(ParseNumber(field, &node.weight), "{} line {}: weight {} is not a number", name,
                number, Quoted(field));
    RGBDS_CHECK(fields.Next().empty(),
                "{} line {}: more than {} fields (parent is_leaf d0 ... d31 weight)", name, number,
                kNodeFields);
    node.word = is_leaf == 1 ? next_word++ : -1;
    nodes.push_back(node);
    node_lines.push_back(number);
  }
  return Assemble(branching, depth, std::move(nodes), name, node_lines);
}

void Vocabulary::SaveText(const std::filesystem::path& path) const {
  RGBDS_CHECK(!empty(), "{}: cannot save an empty vocabulary", path.string());
  WriteFileAtomically(path, [this](std::ostream& file) {
    fmt::memory_buffer buffer;
    const auto flush = [&buffer, &file]() {
      file.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      buffer.clear();
    };
    fmt::format_to(std::back_inserter(buffer), "{} {} 0 0\n", branching_, depth_);
    for (std::size_t id = 1; id < nodes_.size(); ++id) {
      const Node& node = nodes_[id];
      fmt::format_to(std::back_inserter(buffer), "{} {}", node.parent, node.word >= 0 ? 1 : 0);
      for (const std::uint8_t byte : node.descriptor) {
        fmt::format_to(std::back_inserter(buffer), " {}", byte);
      }
      // fmt's shortest representation that reads back to the same double.
      fmt::format_to(std::back_inserter(buffer), " {}\n", node.weight);
      if (buffer.size() > (1u << 20)) flush();
    }
    flush();
  });
}

}  // namespace rgbds::features
