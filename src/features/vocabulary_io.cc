// The binary vocabulary format and Load's choice between it and ORB-SLAM's text format.
//
// Layout (little-endian):
//   "RGBDSVOC"                                   8 bytes
//   format version, branching, depth, nodes      4 x uint32
//   per node: parent (uint32, 0xffffffff for the root), word (int32, -1 for inner nodes),
//             weight (IEEE double), descriptor (32 bytes)
//   FNV-1a 64 of every byte before it            uint64

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <ostream>
#include <system_error>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/features/vocabulary.h"

namespace rgbds::features {
namespace {

constexpr char kMagic[8] = {'R', 'G', 'B', 'D', 'S', 'V', 'O', 'C'};
constexpr std::size_t kHeaderBytes = sizeof(kMagic) + 4 * 4;
constexpr std::size_t kNodeBytes = 4 + 4 + 8 + 32;
constexpr std::size_t kChecksumBytes = 8;

// `hash`: the running value when the bytes continue earlier ones.
std::uint64_t Fnv1a64(const std::uint8_t* data, std::size_t size,
                      std::uint64_t hash = 14695981039346656037ull) {
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= data[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

void AppendU32(std::uint32_t value, std::vector<std::uint8_t>* out) {
  for (int shift = 0; shift < 32; shift += 8)
    out->push_back(static_cast<std::uint8_t>(value >> shift));
}

void AppendU64(std::uint64_t value, std::vector<std::uint8_t>* out) {
  for (int shift = 0; shift < 64; shift += 8)
    out->push_back(static_cast<std::uint8_t>(value >> shift));
}

std::uint32_t ReadU32(const std::uint8_t* data) {
  std::uint32_t value = 0;
  for (int byte = 3; byte >= 0; --byte) value = (value << 8) | data[byte];
  return value;
}

std::uint64_t ReadU64(const std::uint8_t* data) {
  std::uint64_t value = 0;
  for (int byte = 7; byte >= 0; --byte) value = (value << 8) | data[byte];
  return value;
}

bool HasMagic(const std::uint8_t* data, std::size_t size) {
  return size >= sizeof(kMagic) && std::memcmp(data, kMagic, sizeof(kMagic)) == 0;
}

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

File OpenForReading(const std::filesystem::path& path) {
  File file(std::fopen(path.c_str(), "rb"));
  RGBDS_CHECK(file != nullptr, "{}: cannot open vocabulary file ({})", path.string(),
              std::strerror(errno));
  return file;
}

std::vector<char> ReadWholeFile(const std::filesystem::path& path) {
  const File file = OpenForReading(path);
  std::vector<char> contents;
  std::error_code size_error;
  const std::uintmax_t size = std::filesystem::file_size(path, size_error);
  if (!size_error) contents.reserve(static_cast<std::size_t>(size));
  char buffer[1 << 16];
  std::size_t read = 0;
  while ((read = std::fread(buffer, 1, sizeof(buffer), file.get())) > 0) {
    contents.insert(contents.end(), buffer, buffer + read);
  }
  RGBDS_CHECK(std::ferror(file.get()) == 0, "{}: read error ({})", path.string(),
              std::strerror(errno));
  return contents;
}

}  // namespace

std::vector<std::uint8_t> Vocabulary::ToBinary() const {
  std::vector<std::uint8_t> out;
  out.reserve(kHeaderBytes + nodes_.size() * kNodeBytes + kChecksumBytes);
  out.insert(out.end(), kMagic, kMagic + sizeof(kMagic));
  AppendU32(kFormatVersion, &out);
  AppendU32(static_cast<std::uint32_t>(branching_), &out);
  AppendU32(static_cast<std::uint32_t>(depth_), &out);
  AppendU32(static_cast<std::uint32_t>(nodes_.size()), &out);
  for (const Node& node : nodes_) {
    AppendU32(node.parent, &out);
    AppendU32(static_cast<std::uint32_t>(node.word), &out);
    std::uint64_t weight_bits = 0;
    std::memcpy(&weight_bits, &node.weight, sizeof(weight_bits));
    AppendU64(weight_bits, &out);
    out.insert(out.end(), node.descriptor.begin(), node.descriptor.end());
  }
  AppendU64(Fnv1a64(out.data(), out.size()), &out);
  return out;
}

std::uint64_t Vocabulary::Fingerprint() const {
  if (empty()) return 0;
  // The bytes ToBinary writes between the version and the checksum, hashed without building them.
  std::vector<std::uint8_t> record;
  record.reserve(kNodeBytes);
  AppendU32(static_cast<std::uint32_t>(branching_), &record);
  AppendU32(static_cast<std::uint32_t>(depth_), &record);
  AppendU32(static_cast<std::uint32_t>(nodes_.size()), &record);
  std::uint64_t hash = Fnv1a64(record.data(), record.size());
  for (const Node& node : nodes_) {
    record.clear();
    AppendU32(node.parent, &record);
    AppendU32(static_cast<std::uint32_t>(node.word), &record);
    std::uint64_t weight_bits = 0;
    std::memcpy(&weight_bits, &node.weight, sizeof(weight_bits));
    AppendU64(weight_bits, &record);
    record.insert(record.end(), node.descriptor.begin(), node.descriptor.end());
    hash = Fnv1a64(record.data(), record.size(), hash);
  }
  return hash;
}

void Vocabulary::Save(const std::filesystem::path& path) const {
  RGBDS_CHECK(!empty(), "{}: cannot save an empty vocabulary", path.string());
  const std::vector<std::uint8_t> bytes = ToBinary();
  WriteFileAtomically(path, [&bytes](std::ostream& file) {
    file.write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  });
}

Vocabulary Vocabulary::FromBinary(const std::uint8_t* data, std::size_t size,
                                  const std::string& name) {
  RGBDS_CHECK(HasMagic(data, size), "{}: not an RGBDS vocabulary (no RGBDSVOC magic)", name);
  RGBDS_CHECK(size >= sizeof(kMagic) + 4, "{}: truncated: {} bytes, the header alone is {}", name,
              size, kHeaderBytes);
  const std::uint32_t version = ReadU32(data + sizeof(kMagic));
  RGBDS_CHECK(version <= kFormatVersion,
              "{}: vocabulary format version {} is newer than this build supports ({})", name,
              version, kFormatVersion);
  RGBDS_CHECK(version >= 1, "{}: vocabulary format version 0 does not exist", name);
  RGBDS_CHECK(size >= kHeaderBytes, "{}: truncated: {} bytes, the header alone is {}", name, size,
              kHeaderBytes);
  const std::uint32_t branching = ReadU32(data + 12);
  const std::uint32_t depth = ReadU32(data + 16);
  const std::uint32_t node_count = ReadU32(data + 20);
  const std::size_t expected = kHeaderBytes + node_count * kNodeBytes + kChecksumBytes;
  RGBDS_CHECK(size >= expected, "{}: truncated: {} bytes, expected {} for {} nodes", name, size,
              expected, node_count);
  RGBDS_CHECK(size == expected, "{}: {} bytes, expected {} for {} nodes (trailing data)", name,
              size, expected, node_count);
  const std::uint64_t stored = ReadU64(data + size - kChecksumBytes);
  const std::uint64_t computed = Fnv1a64(data, size - kChecksumBytes);
  RGBDS_CHECK(stored == computed,
              "{}: checksum mismatch (stored {:016x}, computed {:016x}): the file is corrupt", name,
              stored, computed);
  RGBDS_CHECK(branching <= 1u << 30 && depth <= 1u << 30,
              "{}: branching {} and depth {} are out of range", name, branching, depth);

  std::vector<Node> nodes(node_count);
  const std::uint8_t* record = data + kHeaderBytes;
  for (Node& node : nodes) {
    node.parent = ReadU32(record);
    node.word = static_cast<std::int32_t>(ReadU32(record + 4));
    const std::uint64_t weight_bits = ReadU64(record + 8);
    std::memcpy(&node.weight, &weight_bits, sizeof(node.weight));
    std::memcpy(node.descriptor.data(), record + 16, node.descriptor.size());
    record += kNodeBytes;
  }
  return Assemble(static_cast<int>(branching), static_cast<int>(depth), std::move(nodes), name);
}

VocabularyFileFormat Vocabulary::FileFormat(const std::filesystem::path& path) {
  const File file = OpenForReading(path);
  std::uint8_t head[sizeof(kMagic)] = {};
  const std::size_t read = std::fread(head, 1, sizeof(head), file.get());
  return HasMagic(head, read) ? VocabularyFileFormat::kBinary : VocabularyFileFormat::kOrbSlamText;
}

Vocabulary Vocabulary::Load(const std::filesystem::path& path) {
  const std::vector<char> contents = ReadWholeFile(path);
  RGBDS_CHECK(!contents.empty(), "{}: empty file, expected a vocabulary", path.string());
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(contents.data());
  if (HasMagic(bytes, contents.size())) return FromBinary(bytes, contents.size(), path.string());
  return ParseText(contents.data(), contents.size(), path.string());
}

}  // namespace rgbds::features
