#pragma once

// Versioned binary files with a checksum: the container of the map database's files (sparse.bin,
// gaussians.bin). Header-only, so that every module can use it without a new link dependency.
//
// Layout (little-endian, values as the host's IEEE floats and two's complement integers):
//   magic                                   8 bytes, names the kind of file
//   format version                          uint32 (the first is 1)
//   reserved                                uint32, 0
//   payload                                 the kind's own layout
//   payload size in bytes                   uint64
//   FNV-1a 64 of every byte before it       uint64
// The trailer (not a header field) carries the size, so that a writer can stream a payload of any
// size without seeking back.

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "rgbds/core/error.h"

namespace rgbds {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "binary_file.h writes host values as little-endian bytes");

// FNV-1a 64 (incremental), the project's file checksum.
class Fnv1a64 {
 public:
  void Update(const void* data, std::size_t size) {
    const auto* bytes = static_cast<const std::uint8_t*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      hash_ ^= bytes[i];
      hash_ *= 1099511628211ull;
    }
  }
  std::uint64_t value() const { return hash_; }

  static std::uint64_t Of(const void* data, std::size_t size) {
    Fnv1a64 hash;
    hash.Update(data, size);
    return hash.value();
  }

 private:
  std::uint64_t hash_ = 14695981039346656037ull;
};

// FNV-1a 64 of a whole file. Throws rgbds::Error naming the file when it cannot be read.
inline std::uint64_t Fnv1a64OfFile(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  RGBDS_CHECK(static_cast<bool>(file), "{}: cannot open for reading", path.string());
  Fnv1a64 hash;
  std::vector<char> buffer(1 << 16);
  while (file) {
    file.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    hash.Update(buffer.data(), static_cast<std::size_t>(file.gcount()));
  }
  RGBDS_CHECK(file.eof(), "{}: read error", path.string());
  return hash.value();
}

// What distinguishes one kind of binary file from another.
struct BinaryFileKind {
  std::array<char, 8> magic;  // e.g. {'R','G','B','D','S','S','P','M'}
  const char* description;    // for messages, e.g. "sparse map"
  std::uint32_t version;      // the version this build writes and the newest it reads
};

// Streams one binary file: the header at construction, then the caller's values, then Finish()
// for the trailer. Not thread-safe.
class BinaryFileWriter {
 public:
  // `name` (usually the path) appears in error messages.
  BinaryFileWriter(std::ostream* out, const BinaryFileKind& kind, std::string name)
      : out_(out), name_(std::move(name)) {
    Write(kind.magic.data(), kind.magic.size());
    const std::uint32_t header[2] = {kind.version, 0};
    Write(header, sizeof(header));
    header_bytes_ = written_;
  }

  void U8(std::uint8_t value) { Write(&value, sizeof(value)); }
  void U32(std::uint32_t value) { Write(&value, sizeof(value)); }
  void I32(std::int32_t value) { Write(&value, sizeof(value)); }
  void U64(std::uint64_t value) { Write(&value, sizeof(value)); }
  void I64(std::int64_t value) { Write(&value, sizeof(value)); }
  void F32(float value) { Write(&value, sizeof(value)); }
  void F64(double value) { Write(&value, sizeof(value)); }
  void Bool(bool value) { U8(value ? 1 : 0); }
  void Bytes(const void* data, std::size_t size) { Write(data, size); }
  // A count (uint64) and the values.
  template <typename T>
  void Array(const std::vector<T>& values) {
    static_assert(std::is_arithmetic_v<T>, "Array writes plain numbers");
    U64(values.size());
    Write(values.data(), values.size() * sizeof(T));
  }
  void String(const std::string& text) {
    U64(text.size());
    Write(text.data(), text.size());
  }

  // Writes the trailer. Throws rgbds::Error naming the file when the stream failed.
  void Finish() {
    U64(written_ - header_bytes_);
    const std::uint64_t checksum = hash_.value();
    out_->write(reinterpret_cast<const char*>(&checksum), sizeof(checksum));
    RGBDS_CHECK(static_cast<bool>(*out_), "{}: write failed (disk full?)", name_);
  }

 private:
  void Write(const void* data, std::size_t size) {
    if (size == 0) return;
    hash_.Update(data, size);
    out_->write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    written_ += size;
    RGBDS_CHECK(static_cast<bool>(*out_), "{}: write failed (disk full?)", name_);
  }

  std::ostream* out_;
  std::string name_;
  Fnv1a64 hash_;
  std::uint64_t written_ = 0;
  std::uint64_t header_bytes_ = 0;
};

// Reads one binary file: the constructor checks magic, version and checksum; the accessors read
// the payload in order with bounds checks. Every error is an rgbds::Error starting with the file's
// name. Not thread-safe.
class BinaryFileReader {
 public:
  static constexpr std::size_t kHeaderBytes = 16;
  static constexpr std::size_t kTrailerBytes = 16;

  // Checks `bytes` as a file of `kind`: refuses a wrong magic, a version newer than kind.version
  // (or 0), a file too short to hold header and trailer, and a checksum mismatch (a truncated or
  // corrupt file).
  BinaryFileReader(std::vector<std::uint8_t> bytes, const BinaryFileKind& kind, std::string name)
      : bytes_(std::move(bytes)), name_(std::move(name)) {
    const std::size_t size = bytes_.size();
    RGBDS_CHECK(size >= kind.magic.size() &&
                    std::memcmp(bytes_.data(), kind.magic.data(), kind.magic.size()) == 0,
                "{}: not a {} file (expected the magic bytes \"{}\" at its start)", name_,
                kind.description, std::string(kind.magic.data(), kind.magic.size()));
    RGBDS_CHECK(size >= kHeaderBytes, "{}: truncated: {} bytes, the header alone is {}", name_,
                size, kHeaderBytes);
    std::memcpy(&version_, bytes_.data() + 8, sizeof(version_));
    RGBDS_CHECK(version_ >= 1, "{}: {} format version 0 does not exist (corrupt header)", name_,
                kind.description);
    RGBDS_CHECK(version_ <= kind.version,
                "{}: {} format version {} is newer than this build reads (up to {}): update "
                "RGBDS-SLAM",
                name_, kind.description, version_, kind.version);
    RGBDS_CHECK(size >= kHeaderBytes + kTrailerBytes,
                "{}: truncated: {} bytes, a complete {} file has at least {}", name_, size,
                kind.description, kHeaderBytes + kTrailerBytes);
    std::uint64_t stored = 0;
    std::memcpy(&stored, bytes_.data() + size - 8, sizeof(stored));
    const std::uint64_t computed = Fnv1a64::Of(bytes_.data(), size - 8);
    RGBDS_CHECK(stored == computed,
                "{}: checksum mismatch (stored {:016x}, computed {:016x} over {} bytes): the file "
                "is truncated or corrupt",
                name_, stored, computed, size - 8);
    std::uint64_t payload = 0;
    std::memcpy(&payload, bytes_.data() + size - kTrailerBytes, sizeof(payload));
    RGBDS_CHECK(payload == size - kHeaderBytes - kTrailerBytes,
                "{}: the trailer gives {} payload bytes, the file holds {}", name_, payload,
                size - kHeaderBytes - kTrailerBytes);
    position_ = kHeaderBytes;
    end_ = size - kTrailerBytes;
  }

  // Reads `path` whole and checks it (see the constructor); also refuses a missing or unreadable
  // file.
  static BinaryFileReader Open(const std::filesystem::path& path, const BinaryFileKind& kind) {
    std::ifstream file(path, std::ios::binary | std::ios::ate);
    RGBDS_CHECK(static_cast<bool>(file), "{}: cannot open {} file (missing or unreadable)",
                path.string(), kind.description);
    const std::streamoff size = file.tellg();
    RGBDS_CHECK(size >= 0, "{}: cannot determine the file's size", path.string());
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
    file.seekg(0);
    file.read(reinterpret_cast<char*>(bytes.data()), size);
    RGBDS_CHECK(static_cast<bool>(file), "{}: read error", path.string());
    return BinaryFileReader(std::move(bytes), kind, path.string());
  }

  std::uint32_t version() const { return version_; }
  const std::string& name() const { return name_; }

  std::uint8_t U8() { return Read<std::uint8_t>(); }
  std::uint32_t U32() { return Read<std::uint32_t>(); }
  std::int32_t I32() { return Read<std::int32_t>(); }
  std::uint64_t U64() { return Read<std::uint64_t>(); }
  std::int64_t I64() { return Read<std::int64_t>(); }
  float F32() { return Read<float>(); }
  double F64() { return Read<double>(); }
  bool Bool() {
    const std::uint8_t value = U8();
    if (value > 1) Fail("a flag is {}, expected 0 or 1", value);
    return value == 1;
  }
  void Bytes(void* data, std::size_t size) {
    Need(size);
    // An empty array's data() may be null, and memcpy from or to null is undefined even for 0
    // bytes (UBSan's nonnull-attribute check, found by the map-database fuzzer on a valid map).
    if (size == 0) return;
    std::memcpy(data, bytes_.data() + position_, size);
    position_ += size;
  }
  // A count that `element_bytes`-byte elements following it can fill (refused when the rest of
  // the payload is too short, so that a bad count never allocates gigabytes).
  std::size_t Count(std::size_t element_bytes) {
    const std::uint64_t count = U64();
    const std::size_t left = end_ - position_;
    if (element_bytes > 0 && count > left / element_bytes) {
      Fail("a count of {} elements of {} bytes exceeds the {} bytes left", count, element_bytes,
           left);
    }
    return static_cast<std::size_t>(count);
  }
  template <typename T>
  std::vector<T> Array() {
    static_assert(std::is_arithmetic_v<T>, "Array reads plain numbers");
    std::vector<T> values(Count(sizeof(T)));
    Bytes(values.data(), values.size() * sizeof(T));
    return values;
  }
  std::string String() {
    std::string text(Count(1), '\0');
    Bytes(text.data(), text.size());
    return text;
  }

  // Throws unless the whole payload was read.
  void ExpectEnd() const {
    if (position_ != end_)
      Fail("{} payload bytes left over after the last field", end_ - position_);
  }

  // Throws rgbds::Error "NAME: message (payload byte N)".
  template <typename... Args>
  [[noreturn]] void Fail(fmt::format_string<Args...> format, Args&&... args) const {
    ThrowError("{}: {} (payload byte {})", name_, fmt::format(format, std::forward<Args>(args)...),
               position_ - kHeaderBytes);
  }

 private:
  void Need(std::size_t size) const {
    if (size > end_ - position_) {
      Fail("corrupt payload: {} bytes needed, {} left", size, end_ - position_);
    }
  }
  template <typename T>
  T Read() {
    T value;
    Bytes(&value, sizeof(value));
    return value;
  }

  std::vector<std::uint8_t> bytes_;
  std::string name_;
  std::uint32_t version_ = 0;
  std::size_t position_ = 0;
  std::size_t end_ = 0;
};

}  // namespace rgbds
