#pragma once

// A general PLY header parser (private to rgbds_gaussian): the Gaussian reader needs to know every
// element and property of a file, including the ones it ignores, to find its vertex records.

#include <cstddef>
#include <filesystem>
#include <istream>
#include <optional>
#include <string>
#include <vector>

namespace rgbds::ply {

enum class Format { kAscii, kBinaryLittleEndian };

enum class ScalarType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

// Size in bytes of one value of `type` in a binary body.
std::size_t ScalarSize(ScalarType type);
// The PLY spelling used in messages ("float32" style names: int8 ... float64).
const char* ScalarName(ScalarType type);

struct Property {
  std::string name;
  ScalarType type = ScalarType::kFloat32;  // the value type (the item type of a list)
  bool is_list = false;
  ScalarType list_count_type = ScalarType::kUint8;
  std::size_t offset = 0;  // byte offset within a binary record (meaningful before any list)
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> properties;
  bool has_list = false;
  std::size_t record_size = 0;  // bytes per binary record when !has_list

  // Index of the property called `name`, if any.
  std::optional<std::size_t> Find(const std::string& name) const;
};

struct Header {
  Format format = Format::kAscii;
  std::vector<Element> elements;
  std::vector<std::string> comments;  // text after "comment ", in file order
  std::size_t body_offset = 0;        // bytes from the start of the file to the body
};

// Parses the header from the start of `stream`, leaving the stream at the first body byte.
// `path` names the file in messages. Throws rgbds::Error for an empty file, a file that is not
// PLY, a big-endian body (unsupported), an unknown format or type, a malformed line and a header
// without end_header.
Header ReadHeader(std::istream& stream, const std::filesystem::path& path);

}  // namespace rgbds::ply
