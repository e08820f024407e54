#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "rgbds/core/camera.h"

namespace rgbds::slam {

// The reloadable map database of a run (RUN/map/): a folder holding
//   manifest.json   what the folder holds (MapManifest, below)
//   sparse.bin      the sparse map (map_database.h)
//   gaussians.bin   the Gaussian map (rgbds/gaussian/gaussian_map_io.h), when the run mapped
// This file handles the folder only: the manifest, the files' sizes and checksums, and replacing
// a folder as a whole. What goes into each file is the business of the functions that write it,
// passed in as callbacks, so that the folder depends on neither payload (and the slam module not
// on the gaussian one).
//
// manifest.json (JSON object):
//   "format": "rgbds-map", "version": 1, "created": "2026-05-01T12:34:56Z" (UTC)
//   "files": [{"name": "sparse.bin", "size": 123456, "fnv1a64": "0123456789abcdef"}, ...]
//            (FNV-1a 64 of the file's bytes, 16 hex digits)
//   "counts": {"keyframes": 20, "map_points": 1540, ...} (whatever the writers report)
//   "camera": {"width", "height", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"}
//             (absent when no writer reported one)
//   "vocabulary": {"fingerprint": "0123456789abcdef", "words": 10000} (all zeros: none)

inline constexpr const char* kMapManifestFile = "manifest.json";

struct MapFileRecord {
  std::string name;
  std::uint64_t size = 0;     // bytes
  std::uint64_t fnv1a64 = 0;  // of the file's bytes
};

struct MapManifest {
  static constexpr const char* kFormat = "rgbds-map";
  // The version this build writes and the newest it reads.
  static constexpr int kVersion = 1;

  int version = kVersion;
  std::string created;               // UTC, ISO 8601 ("2026-05-01T12:34:56Z")
  std::vector<MapFileRecord> files;  // in the order written
  std::map<std::string, std::int64_t> counts;
  std::optional<PinholeCamera> camera;       // of the keyframes' images
  std::uint64_t vocabulary_fingerprint = 0;  // features::Vocabulary::Fingerprint(); 0: none
  std::uint64_t vocabulary_words = 0;

  // The record of a file, null when the manifest does not list it.
  const MapFileRecord* Find(const std::string& name) const;
};

// One file of the folder and the function that writes it.
struct MapFolderFile {
  // A plain file name ("sparse.bin"): not empty, no '/', not "." or "..", not manifest.json, and
  // each name once.
  std::string name;
  // Streams the file's contents (a binary std::ofstream) and may fill in the manifest's summary
  // (counts, camera, vocabulary; `files` is the folder's business). An exception abandons the
  // save: it reaches the caller of SaveMapFolder and the previous folder stays as it was.
  std::function<void(std::ostream& out, MapManifest* manifest)> write;
};

// Writes `folder` anew with `files` and manifest.json, as a whole: everything goes into a sibling
// folder FOLDER.tmp-PID, and only once it is complete does it take the place of `folder`, in one
// atomic exchange of the two names (renameat2 RENAME_EXCHANGE) after which the previous folder
// is removed. Where the file system cannot exchange names, the previous folder is first renamed
// to FOLDER.old-PID and removed only after the new one is in place (a crash between the two
// renames leaves both beside each other, never neither). A writer that throws, a full disk or an
// unwritable parent leaves the previous folder untouched and no temporary folder behind.
// Parent folders are created. Returns the manifest as written. Throws rgbds::Error naming the
// path for a bad file name, a `folder` that exists but is not a folder, or a failed write or
// rename (a writer's failed write, e.g. a full disk, is reported with the file's path); other
// exceptions of the writers pass through unchanged.
// Thread safety: the writers run on the calling thread, one after the other; saving the same
// folder from two threads or processes at once is not supported.
MapManifest SaveMapFolder(const std::filesystem::path& folder,
                          const std::vector<MapFolderFile>& files);

// Reads folder/manifest.json. Throws rgbds::Error naming the file for a missing folder or
// manifest, invalid JSON, another format, a newer version, or a missing or malformed field.
MapManifest ReadMapManifest(const std::filesystem::path& folder);

// ReadMapManifest, and checks that every file it lists is there with the listed size and
// checksum. Throws rgbds::Error naming the file and the expectation ("... is 1200 bytes, the
// manifest lists 4096: truncated or replaced", "checksum ... differs").
MapManifest ReadMapFolder(const std::filesystem::path& folder);

}  // namespace rgbds::slam
