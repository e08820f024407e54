#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace rgbds {

// Writes `path` through a temporary file beside it (`path.tmp`) and a rename, so that an
// interrupted or failed write never leaves a truncated file and never destroys an earlier one.
// `write` streams the contents (binary mode). Throws rgbds::Error naming the file when it cannot
// be created, when writing fails (disk full) or when the rename fails; the temporary file is
// removed on every failure, including an exception thrown by `write`.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);

// For the message of a failed write of `path`: "; disk full (N KiB free on its file system)" when
// less than 1 MiB is left there, else empty. Libraries such as OpenEXR report a full disk only as
// "failed to write", without the cause.
std::string DiskFullNote(const std::filesystem::path& path);

}  // namespace rgbds
