// The map folder: manifest, sizes and checksums, and replacing a folder only once the new one
// is complete.
#include "rgbds/slam/map_folder.h"
#include "../support/test_files.h"

#include <unistd.h>

#include <fstream>
#include <functional>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rgbds/core/binary_file.h"
#include "rgbds/core/error.h"

namespace rgbds::slam {
namespace {

namespace fs = std::filesystem;

const test::ScratchRoot& kMapFolderScratch = test::RegisterScratchRoot("rgbds_map_folder");

fs::path TestFolder(const std::string& name) { return kMapFolderScratch.Folder(name); }

std::string ReadText(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>()};
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

using test::ErrorOf;
using test::ExpectContains;

// A folder file holding `text`, reporting `count` as "things".
MapFolderFile TextFile(const std::string& name, const std::string& text, int count = 1) {
  return {name, [text, count](std::ostream& out, MapManifest* manifest) {
            out << text;
            manifest->counts["things"] = count;
          }};
}

// No temporary or old sibling left beside `folder`.
void ExpectNoSiblings(const fs::path& folder) {
  for (const auto& entry : fs::directory_iterator(folder.parent_path())) {
    const std::string name = entry.path().filename().string();
    EXPECT_TRUE(name == folder.filename().string()) << "left behind: " << entry.path();
  }
}

TEST(MapFolder, WritesTheFilesAndAManifestThatDescribesThem) {
  const fs::path folder = TestFolder("write") / "map";
  MapFolderFile camera_file{"b.bin", [](std::ostream& out, MapManifest* manifest) {
                              out << "bbbb";
                              manifest->camera = PinholeCamera(320, 240, 250.0, 251.0, 159.5, 119.5,
                                                               Distortion{0.1, 0, 0, 0, 0});
                              manifest->vocabulary_fingerprint = 0xfedcba9876543210ull;
                              manifest->vocabulary_words = 9876;
                            }};
  const MapManifest written = SaveMapFolder(folder, {TextFile("a.bin", "hello", 7), camera_file});
  EXPECT_EQ(ReadText(folder / "a.bin"), "hello");
  EXPECT_EQ(ReadText(folder / "b.bin"), "bbbb");
  ASSERT_EQ(written.files.size(), 2u);
  EXPECT_EQ(written.files[0].name, "a.bin");
  EXPECT_EQ(written.files[0].size, 5u);
  EXPECT_EQ(written.files[0].fnv1a64, Fnv1a64::Of("hello", 5));
  EXPECT_EQ(written.created.size(), 20u);  // 2026-05-01T12:34:56Z

  // The JSON a person (or another tool) reads.
  const nlohmann::json json = nlohmann::json::parse(ReadText(folder / kMapManifestFile));
  EXPECT_EQ(json["format"], "rgbds-map");
  EXPECT_EQ(json["version"], 1);
  EXPECT_EQ(json["files"][1]["name"], "b.bin");
  EXPECT_EQ(json["files"][0]["fnv1a64"], fmt::format("{:016x}", Fnv1a64::Of("hello", 5)));
  EXPECT_EQ(json["counts"]["things"], 7);
  EXPECT_EQ(json["camera"]["fy"], 251.0);
  EXPECT_EQ(json["vocabulary"]["fingerprint"], "fedcba9876543210");

  const MapManifest read = ReadMapFolder(folder);
  EXPECT_EQ(read.version, 1);
  EXPECT_EQ(read.created, written.created);
  ASSERT_EQ(read.files.size(), 2u);
  ASSERT_NE(read.Find("b.bin"), nullptr);
  EXPECT_EQ(read.Find("b.bin")->size, 4u);
  EXPECT_EQ(read.Find("b.bin")->fnv1a64, Fnv1a64::Of("bbbb", 4));
  EXPECT_EQ(read.Find("c.bin"), nullptr);
  EXPECT_EQ(read.counts.at("things"), 7);
  ASSERT_TRUE(read.camera.has_value());
  EXPECT_EQ(read.camera->width(), 320);
  EXPECT_EQ(read.camera->cy(), 119.5);
  EXPECT_EQ(read.camera->distortion().k1, 0.1);
  EXPECT_EQ(read.vocabulary_fingerprint, 0xfedcba9876543210ull);
  EXPECT_EQ(read.vocabulary_words, 9876u);
  ExpectNoSiblings(folder);
}

TEST(MapFolder, ReplacesThePreviousFolderWhole) {
  const fs::path folder = TestFolder("replace") / "map";
  SaveMapFolder(folder, {TextFile("a.bin", "first"), TextFile("old_only.bin", "x")});
  SaveMapFolder(folder / "", {TextFile("a.bin", "second")});  // a trailing slash is fine
  EXPECT_EQ(ReadText(folder / "a.bin"), "second");
  EXPECT_FALSE(fs::exists(folder / "old_only.bin"));
  EXPECT_EQ(ReadMapFolder(folder).files.size(), 1u);
  ExpectNoSiblings(folder);
}

TEST(MapFolder, AnInterruptedSaveLeavesThePreviousMapIntact) {
  const fs::path folder = TestFolder("interrupted") / "map";
  SaveMapFolder(folder, {TextFile("a.bin", "first"), TextFile("b.bin", "kept")});
  const std::string manifest = ReadText(folder / kMapManifestFile);
  const MapFolderFile failing{"b.bin", [](std::ostream& out, MapManifest*) {
                                out << "half of it";
                                throw std::runtime_error("the process is being killed");
                              }};
  EXPECT_THROW(SaveMapFolder(folder, {TextFile("a.bin", "second"), failing}), std::runtime_error);
  EXPECT_EQ(ReadText(folder / "a.bin"), "first");
  EXPECT_EQ(ReadText(folder / "b.bin"), "kept");
  EXPECT_EQ(ReadText(folder / kMapManifestFile), manifest);
  EXPECT_NO_THROW(ReadMapFolder(folder));
  ExpectNoSiblings(folder);

  // Also where there was no map yet: nothing is left behind.
  const fs::path fresh = TestFolder("interrupted_fresh") / "map";
  fs::remove_all(fresh);
  EXPECT_THROW(SaveMapFolder(fresh, {failing}), std::runtime_error);
  EXPECT_FALSE(fs::exists(fresh));
  EXPECT_TRUE(fs::is_empty(fresh.parent_path()));
}

TEST(MapFolder, RefusesBadNamesAndAFileInTheFolderPlace) {
  const fs::path parent = TestFolder("names");
  for (const char* name : {"", "a/b", "..", kMapManifestFile}) {
    ExpectContains(ErrorOf([&] { SaveMapFolder(parent / "map", {TextFile(name, "x")}); }),
                   "not a valid map file name");
  }
  ExpectContains(ErrorOf([&] {
                   SaveMapFolder(parent / "map", {TextFile("a", "x"), TextFile("a", "y")});
                 }),
                 "given twice");
  WriteText(parent / "plain", "a file");
  ExpectContains(ErrorOf([&] { SaveMapFolder(parent / "plain", {TextFile("a", "x")}); }),
                 "exists and is not a folder");
  EXPECT_EQ(ReadText(parent / "plain"), "a file");
}

TEST(MapFolder, ReadingRefusesMissingTruncatedCorruptAndNewerFolders) {
  const fs::path parent = TestFolder("refuse");
  const fs::path folder = parent / "map";
  SaveMapFolder(folder, {TextFile("a.bin", "0123456789")});

  ExpectContains(ErrorOf([&] { ReadMapFolder(parent / "nothing"); }), "no such map folder");

  WriteText(folder / "a.bin", "01234");
  std::string message = ErrorOf([&] { ReadMapFolder(folder); });
  ExpectContains(message, (folder / "a.bin").string());
  ExpectContains(message, "5 bytes, the manifest lists 10");

  WriteText(folder / "a.bin", "0123456780");
  message = ErrorOf([&] { ReadMapFolder(folder); });
  ExpectContains(message, (folder / "a.bin").string());
  ExpectContains(message, "checksum");
  ExpectContains(message, "corrupt");

  fs::remove(folder / "a.bin");
  ExpectContains(ErrorOf([&] { ReadMapFolder(folder); }), "missing, the manifest lists it");

  const fs::path manifest = folder / kMapManifestFile;
  nlohmann::json json = nlohmann::json::parse(ReadText(manifest));
  json["version"] = 2;
  WriteText(manifest, json.dump());
  message = ErrorOf([&] { ReadMapManifest(folder); });
  ExpectContains(message, manifest.string());
  ExpectContains(message, "version 2 is newer than this build reads (up to 1)");

  json["version"] = 1;
  json["format"] = "something-else";
  WriteText(manifest, json.dump());
  ExpectContains(ErrorOf([&] { ReadMapManifest(folder); }), "expected \"rgbds-map\"");

  WriteText(manifest, "{ not json");
  ExpectContains(ErrorOf([&] { ReadMapManifest(folder); }), "not valid JSON");

  json["format"] = "rgbds-map";
  json.erase("files");
  WriteText(manifest, json.dump());
  ExpectContains(ErrorOf([&] { ReadMapManifest(folder); }), "no \"files\" field");

  fs::remove(manifest);
  ExpectContains(ErrorOf([&] { ReadMapManifest(folder); }), "expected the manifest");
}

// The manifest's integers are checked, not converted: a float such as 1e300 in an integer field
// was undefined behaviour in the JSON library's conversion (found by the map-database fuzzer; its
// input is in tests/fuzz/regressions/map_database/).
TEST(MapFolder, ReadingRefusesIntegerFieldsThatAreFloatsOrOutOfRange) {
  const fs::path folder = TestFolder("integers") / "map";
  SaveMapFolder(folder, {TextFile("a.bin", "0123456789")});
  const fs::path manifest = folder / kMapManifestFile;
  const nlohmann::json good = nlohmann::json::parse(ReadText(manifest));
  ASSERT_NO_THROW(ReadMapManifest(folder));

  const auto message_with = [&](const std::function<void(nlohmann::json*)>& edit) {
    nlohmann::json json = good;
    edit(&json);
    WriteText(manifest, json.dump());
    return ErrorOf([&] { ReadMapManifest(folder); });
  };
  std::string message = message_with([](nlohmann::json* json) { (*json)["version"] = 1e30; });
  ExpectContains(message, manifest.string());
  ExpectContains(message, "field \"version\" is 1e+30, expected an integer");
  ExpectContains(message_with([](nlohmann::json* json) { (*json)["version"] = 1.5; }),
                 "expected an integer");
  ExpectContains(message_with([](nlohmann::json* json) { (*json)["version"] = 4294967296LL; }),
                 "expected an integer in [-2147483648, 2147483647]");
  ExpectContains(message_with([](nlohmann::json* json) { (*json)["counts"]["things"] = 1e300; }),
                 "field \"counts.things\" is 1e+300, expected an integer");
  ExpectContains(message_with([](nlohmann::json* json) { (*json)["counts"] = 3; }),
                 "field \"counts\" is 3, expected an object");
  ExpectContains(message_with([](nlohmann::json* json) { (*json)["files"][0]["size"] = -10; }),
                 "field \"size\" is -10, expected an integer in [0, 18446744073709551615]");
  ExpectContains(
      message_with([](nlohmann::json* json) { (*json)["vocabulary"]["words"] = "many"; }),
      "field \"words\" is \"many\", expected an integer");
}

}  // namespace
}  // namespace rgbds::slam
