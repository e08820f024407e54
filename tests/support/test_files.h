#pragma once

// Included by relative path ("../support/test_files.h"). Scratch folders, raw file bytes and
// error-message checks shared by the tests that write and damage files (map folders, map databases,
// Gaussian maps).

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds::test {

// This process's scratch folder under the temporary directory, `prefix`_PID, removed when the
// test program ends (register it once per program: RegisterScratchRoot).
class ScratchRoot : public ::testing::Environment {
 public:
  explicit ScratchRoot(const std::string& prefix)
      : root_(std::filesystem::temp_directory_path() /
              (prefix + "_" + std::to_string(::getpid()))) {}
  void TearDown() override { std::filesystem::remove_all(root_); }

  const std::filesystem::path& root() const { return root_; }
  // An empty folder `name` under the root (emptied when it exists).
  std::filesystem::path Folder(const std::string& name) const {
    const std::filesystem::path folder = root_ / name;
    std::filesystem::remove_all(folder);
    std::filesystem::create_directories(folder);
    return folder;
  }

 private:
  std::filesystem::path root_;
};

// Registers a ScratchRoot for `prefix` as a global test environment and returns it; for a
// namespace-scope reference in a test file, e.g.
//   const test::ScratchRoot& kScratch = test::RegisterScratchRoot("rgbds_map_folder");
inline const ScratchRoot& RegisterScratchRoot(const std::string& prefix) {
  return *static_cast<const ScratchRoot*>(
      ::testing::AddGlobalTestEnvironment(new ScratchRoot(prefix)));
}

inline std::vector<std::uint8_t> ReadBytes(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
}

inline void WriteBytes(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file.write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}

// The rgbds::Error message of `function` ("" when it does not throw).
template <typename Function>
std::string ErrorOf(Function&& function) {
  try {
    function();
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

inline void ExpectContains(const std::string& message, const std::string& part) {
  EXPECT_NE(message.find(part), std::string::npos)
      << "message: \"" << message << "\"\nexpected to contain: " << part;
}

}  // namespace rgbds::test
