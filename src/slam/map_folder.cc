#include "rgbds/slam/map_folder.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>
#include <set>
#include <system_error>
#include <type_traits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "rgbds/core/atomic_file.h"
#include "rgbds/core/binary_file.h"
#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"

namespace rgbds::slam {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

std::string Hex(std::uint64_t value) { return fmt::format("{:016x}", value); }

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

void CheckFileName(const std::string& name, const fs::path& folder) {
  RGBDS_CHECK(!name.empty() && name != "." && name != ".." && name.find('/') == std::string::npos &&
                  name != kMapManifestFile,
              "{}: \"{}\" is not a valid map file name (a plain name other than {})",
              folder.string(), name, kMapManifestFile);
}

// `folder` without a trailing separator ("run/map/" -> "run/map"), so that siblings can be named.
fs::path Normalised(const fs::path& folder) {
  fs::path path = folder.lexically_normal();
  if (path.filename().empty()) path = path.parent_path();
  RGBDS_CHECK(!path.empty() && path.filename() != "." && path.filename() != "..",
              "\"{}\" cannot be a map folder (name it, e.g. run/map)", folder.string());
  return path;
}

fs::path Sibling(const fs::path& folder, const char* suffix) {
  return folder.parent_path() /
         fmt::format("{}.{}-{}", folder.filename().string(), suffix, static_cast<long>(::getpid()));
}

void RemoveQuietly(const fs::path& path) {
  std::error_code ignored;
  fs::remove_all(path, ignored);
}

Json CameraJson(const PinholeCamera& camera) {
  const Distortion& d = camera.distortion();
  return {{"width", camera.width()},
          {"height", camera.height()},
          {"fx", camera.fx()},
          {"fy", camera.fy()},
          {"cx", camera.cx()},
          {"cy", camera.cy()},
          {"k1", d.k1},
          {"k2", d.k2},
          {"p1", d.p1},
          {"p2", d.p2},
          {"k3", d.k3}};
}

Json ManifestJson(const MapManifest& manifest) {
  Json files = Json::array();
  for (const MapFileRecord& file : manifest.files) {
    files.push_back({{"name", file.name}, {"size", file.size}, {"fnv1a64", Hex(file.fnv1a64)}});
  }
  Json json = {{"format", MapManifest::kFormat},
               {"version", manifest.version},
               {"created", manifest.created},
               {"files", files},
               {"counts", manifest.counts},
               {"vocabulary",
                {{"fingerprint", Hex(manifest.vocabulary_fingerprint)},
                 {"words", manifest.vocabulary_words}}}};
  if (manifest.camera) json["camera"] = CameraJson(*manifest.camera);
  return json;
}

// An integer of type T: a JSON float (1e300), a value out of T's range or a negative count is an
// error naming the field, never a conversion (nlohmann's get<int>() of 1e300 is undefined
// behaviour, found by the map-database fuzzer).
template <typename T>
T IntegerValue(const Json& value, const std::string& what, const fs::path& path) {
  static_assert(std::is_integral_v<T>);
  RGBDS_CHECK(value.is_number_integer(), "{}: field \"{}\" is {}, expected an integer",
              path.string(), what, value.dump());
  bool in_range = false;
  if (value.is_number_unsigned()) {
    in_range =
        value.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<T>::max());
  } else {
    const std::int64_t signed_value = value.get<std::int64_t>();
    in_range = signed_value < 0
                   ? std::is_signed_v<T> &&
                         signed_value >= static_cast<std::int64_t>(std::numeric_limits<T>::min())
                   : static_cast<std::uint64_t>(signed_value) <=
                         static_cast<std::uint64_t>(std::numeric_limits<T>::max());
  }
  RGBDS_CHECK(in_range, "{}: field \"{}\" is {}, expected an integer in [{}, {}]", path.string(),
              what, value.dump(), std::numeric_limits<T>::min(), std::numeric_limits<T>::max());
  return value.get<T>();
}

// Reads a field of the manifest, naming the file and the key when it is missing or of the wrong
// type (integers through IntegerValue).
template <typename T>
T Field(const Json& object, const char* key, const fs::path& path) {
  const auto found = object.find(key);
  RGBDS_CHECK(found != object.end(), "{}: no \"{}\" field", path.string(), key);
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    return IntegerValue<T>(*found, key, path);
  }
  try {
    return found->get<T>();
  } catch (const Json::exception& error) {
    ThrowError("{}: field \"{}\" is {}, of the wrong type ({})", path.string(), key, found->dump(),
               error.what());
  }
}

std::uint64_t HexField(const Json& object, const char* key, const fs::path& path) {
  const std::string text = Field<std::string>(object, key, path);
  std::size_t used = 0;
  std::uint64_t value = 0;
  try {
    value = std::stoull(text, &used, 16);
  } catch (const std::exception&) {
    used = 0;
  }
  RGBDS_CHECK(!text.empty() && used == text.size(),
              "{}: field \"{}\" is \"{}\", expected hex digits", path.string(), key, text);
  return value;
}

MapManifest ParseManifest(const Json& json, const fs::path& path) {
  RGBDS_CHECK(json.is_object(), "{}: expected a JSON object", path.string());
  const std::string format = Field<std::string>(json, "format", path);
  RGBDS_CHECK(format == MapManifest::kFormat, "{}: format is \"{}\", expected \"{}\"",
              path.string(), format, MapManifest::kFormat);
  MapManifest manifest;
  manifest.version = Field<int>(json, "version", path);
  RGBDS_CHECK(manifest.version >= 1, "{}: version {} does not exist", path.string(),
              manifest.version);
  RGBDS_CHECK(manifest.version <= MapManifest::kVersion,
              "{}: map format version {} is newer than this build reads (up to {}): update "
              "RGBDS-SLAM",
              path.string(), manifest.version, MapManifest::kVersion);
  manifest.created = Field<std::string>(json, "created", path);
  const Json files = Field<Json>(json, "files", path);
  RGBDS_CHECK(files.is_array(), "{}: field \"files\" is {}, expected an array", path.string(),
              files.dump());
  for (const Json& file : files) {
    MapFileRecord record;
    record.name = Field<std::string>(file, "name", path);
    CheckFileName(record.name, path.parent_path());
    record.size = Field<std::uint64_t>(file, "size", path);
    record.fnv1a64 = HexField(file, "fnv1a64", path);
    manifest.files.push_back(record);
  }
  const Json counts = Field<Json>(json, "counts", path);
  RGBDS_CHECK(counts.is_object(), "{}: field \"counts\" is {}, expected an object", path.string(),
              counts.dump());
  for (const auto& [name, count] : counts.items()) {
    manifest.counts[name] = IntegerValue<std::int64_t>(count, "counts." + name, path);
  }
  if (json.contains("camera")) {
    const Json& camera = json["camera"];
    const Distortion distortion{
        Field<double>(camera, "k1", path), Field<double>(camera, "k2", path),
        Field<double>(camera, "p1", path), Field<double>(camera, "p2", path),
        Field<double>(camera, "k3", path)};
    manifest.camera = PinholeCamera(
        Field<int>(camera, "width", path), Field<int>(camera, "height", path),
        Field<double>(camera, "fx", path), Field<double>(camera, "fy", path),
        Field<double>(camera, "cx", path), Field<double>(camera, "cy", path), distortion);
    manifest.camera->Check(path.string() + " camera");
  }
  const Json vocabulary = Field<Json>(json, "vocabulary", path);
  manifest.vocabulary_fingerprint = HexField(vocabulary, "fingerprint", path);
  manifest.vocabulary_words = Field<std::uint64_t>(vocabulary, "words", path);
  return manifest;
}

// Puts the complete folder `temporary` in the place of `folder` (which exists).
void ReplaceFolder(const fs::path& temporary, const fs::path& folder) {
  if (::renameat2(AT_FDCWD, temporary.c_str(), AT_FDCWD, folder.c_str(), RENAME_EXCHANGE) == 0) {
    // `temporary` now holds the previous map.
    RemoveQuietly(temporary);
    return;
  }
  const int exchange_error = errno;
  RGBDS_CHECK(exchange_error == EINVAL || exchange_error == ENOSYS || exchange_error == ENOTSUP,
              "{}: cannot replace it with {} ({})", folder.string(), temporary.string(),
              std::strerror(exchange_error));
  // No exchange on this file system: two renames, the previous map kept until the new one is in.
  const fs::path old = Sibling(folder, "old");
  RemoveQuietly(old);
  std::error_code error;
  fs::rename(folder, old, error);
  RGBDS_CHECK(!error, "{}: cannot move the previous map aside to {} ({})", folder.string(),
              old.string(), error.message());
  fs::rename(temporary, folder, error);
  if (error) {
    std::error_code ignored;
    fs::rename(old, folder, ignored);
    ThrowError("{}: cannot move the new map {} into place ({}); the previous map is kept",
               folder.string(), temporary.string(), error.message());
  }
  RemoveQuietly(old);
}

}  // namespace

const MapFileRecord* MapManifest::Find(const std::string& name) const {
  for (const MapFileRecord& file : files) {
    if (file.name == name) return &file;
  }
  return nullptr;
}

MapManifest SaveMapFolder(const fs::path& requested_folder,
                          const std::vector<MapFolderFile>& files) {
  const fs::path folder = Normalised(requested_folder);
  std::set<std::string> names;
  for (const MapFolderFile& file : files) {
    CheckFileName(file.name, folder);
    RGBDS_CHECK(names.insert(file.name).second, "{}: the file {} is given twice", folder.string(),
                file.name);
  }
  std::error_code error;
  const bool exists = fs::exists(folder, error);
  RGBDS_CHECK(!exists || fs::is_directory(folder, error),
              "{}: exists and is not a folder, expected a map folder (or nothing) there",
              folder.string());
  if (!folder.parent_path().empty()) {
    fs::create_directories(folder.parent_path(), error);
    RGBDS_CHECK(!error, "{}: cannot create the parent folder ({})", folder.parent_path().string(),
                error.message());
  }

  const fs::path temporary = Sibling(folder, "tmp");
  RemoveQuietly(temporary);
  MapManifest manifest;
  try {
    fs::create_directory(temporary, error);
    RGBDS_CHECK(!error, "{}: cannot create the temporary map folder ({})", temporary.string(),
                error.message());
    for (const MapFolderFile& file : files) {
      const fs::path path = temporary / file.name;
      {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        RGBDS_CHECK(static_cast<bool>(out), "{}: cannot write (is the folder writable?)",
                    path.string());
        try {
          file.write(out, &manifest);
        } catch (const Error&) {
          // A writer names its file without the folder; a full disk is this function's to report.
          if (out.fail()) ThrowError("{}: write failed (disk full?)", path.string());
          throw;
        }
        out.close();
        RGBDS_CHECK(!out.fail(), "{}: write failed (disk full?)", path.string());
      }
      // Size and checksum of what reached the disk, read back.
      manifest.files.push_back({file.name, fs::file_size(path), Fnv1a64OfFile(path)});
    }
    manifest.version = MapManifest::kVersion;
    manifest.created = UtcNow();
    WriteFileAtomically(temporary / kMapManifestFile, [&manifest](std::ostream& out) {
      out << ManifestJson(manifest).dump(2) << "\n";
    });
    if (exists) {
      ReplaceFolder(temporary, folder);
    } else {
      fs::rename(temporary, folder, error);
      RGBDS_CHECK(!error, "{}: cannot move the new map {} into place ({})", folder.string(),
                  temporary.string(), error.message());
    }
  } catch (...) {
    RemoveQuietly(temporary);
    throw;
  }
  spdlog::info("map database saved to {} ({} files)", folder.string(), manifest.files.size() + 1);
  return manifest;
}

MapManifest ReadMapManifest(const fs::path& folder) {
  const fs::path path = folder / kMapManifestFile;
  std::error_code error;
  RGBDS_CHECK(fs::is_directory(folder, error), "{}: no such map folder", folder.string());
  std::ifstream in(path);
  RGBDS_CHECK(static_cast<bool>(in),
              "{}: missing, expected the manifest of a map folder (a save interrupted by a crash "
              "may have left the previous map beside it as {}.old-PID)",
              path.string(), Normalised(folder).filename().string());
  Json json;
  try {
    json = Json::parse(in);
  } catch (const Json::exception& parse_error) {
    ThrowError("{}: not valid JSON ({})", path.string(), parse_error.what());
  }
  return ParseManifest(json, path);
}

MapManifest ReadMapFolder(const fs::path& folder) {
  MapManifest manifest = ReadMapManifest(folder);
  for (const MapFileRecord& file : manifest.files) {
    const fs::path path = folder / file.name;
    std::error_code error;
    const std::uintmax_t size = fs::file_size(path, error);
    RGBDS_CHECK(!error, "{}: missing, the manifest lists it ({} bytes)", path.string(), file.size);
    RGBDS_CHECK(size == file.size,
                "{}: {} bytes, the manifest lists {}: the file is truncated or was replaced",
                path.string(), size, file.size);
    const std::uint64_t checksum = Fnv1a64OfFile(path);
    RGBDS_CHECK(checksum == file.fnv1a64,
                "{}: FNV-1a 64 checksum {} differs from the manifest's {}: the file is corrupt",
                path.string(), Hex(checksum), Hex(file.fnv1a64));
  }
  return manifest;
}

}  // namespace rgbds::slam
