#include "headless_chromium.h"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rgbds::testing {
namespace {

using ::testing::AllOf;
using ::testing::Contains;
using ::testing::Field;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::SizeIs;

// `html` as a data: URL, every byte but letters and digits percent-encoded.
std::string DataUrl(const std::string& html) {
  std::string url = "data:text/html;charset=utf-8,";
  for (const unsigned char c : html) {
    if (std::isalnum(c)) {
      url += static_cast<char>(c);
    } else {
      char escaped[4];
      std::snprintf(escaped, sizeof(escaped), "%%%02X", c);
      url += escaped;
    }
  }
  return url;
}

// A folder for the pages of one test, removed after it.
class TempFolder {
 public:
  TempFolder() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "rgbds-cdp-test-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempFolder() {
    std::error_code error;
    std::filesystem::remove_all(path_, error);
  }
  // Writes `text` to `name` in the folder and returns its path.
  std::filesystem::path Write(const std::string& name, const std::string& text,
                              bool executable = false) const {
    const std::filesystem::path path = path_ / name;
    std::ofstream(path) << text;
    if (executable) std::filesystem::permissions(path, std::filesystem::perms::owner_all);
    return path;
  }

 private:
  std::filesystem::path path_;
};

// The processes of process group `group` that have not ended; zombies are left out, since where
// the init process does not reap orphans they stay in the group after they die.
std::vector<std::string> LiveProcessesInGroup(pid_t group) {
  std::vector<std::string> live;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    std::ifstream stat_file(entry.path() / "stat");
    std::string stat;
    if (!std::getline(stat_file, stat)) continue;
    // pid (command) state ppid pgrp ...: the command may hold spaces and parentheses.
    std::istringstream fields(stat.substr(stat.rfind(')') + 1));
    std::string state;
    pid_t parent = 0;
    pid_t process_group = 0;
    fields >> state >> parent >> process_group;
    if (process_group == group && state != "Z") live.push_back(stat);
  }
  return live;
}

auto Message(const std::string& level, const std::string& text_part) {
  return AllOf(Field(&ConsoleMessage::level, level),
               Field(&ConsoleMessage::text, HasSubstr(text_part)));
}

class HeadlessChromiumTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.width = 320;
    options_.height = 240;
    std::string why;
    if (!HeadlessChromium::Available(options_, &why)) GTEST_SKIP() << why;
  }

  ChromiumOptions options_;
};

TEST_F(HeadlessChromiumTest, EvaluatesExpressionsAndAwaitsPromises) {
  HeadlessChromium chromium(options_);
  EXPECT_EQ(chromium.Evaluate("6 * 7"), 42);
  EXPECT_EQ(chromium.Evaluate("new Promise(resolve => setTimeout(() => resolve('done'), 20))"),
            "done");
  EXPECT_EQ(chromium.Evaluate("({name: 'map', sizes: [1, 2.5]})"),
            nlohmann::json({{"name", "map"}, {"sizes", {1, 2.5}}}));
  EXPECT_TRUE(chromium.Evaluate("undefined").is_null());
  EXPECT_EQ(chromium.Evaluate("NaN"), "NaN");
}

TEST_F(HeadlessChromiumTest, CleanPageReportsNoErrors) {
  HeadlessChromium chromium(options_);
  chromium.Navigate(
      DataUrl("<!DOCTYPE html><title>clean</title><p>hello</p><script>console.log('loaded', "
              "3);</script>"));
  EXPECT_EQ(chromium.Evaluate("document.title"), "clean");
  EXPECT_THAT(chromium.Errors(), IsEmpty());
  EXPECT_THAT(chromium.Messages(), Contains(Message("log", "loaded 3")));
}

TEST_F(HeadlessChromiumTest, ReportsUncaughtExceptionsAndConsoleErrors) {
  HeadlessChromium chromium(options_);
  chromium.Navigate(DataUrl(
      "<!DOCTYPE html><script>console.warn('careful'); console.error('bad thing', 7);</script>"
      "<script>undefined_function();</script>"
      "<script>Promise.reject(new Error('nobody catches this'));</script>"));
  const std::vector<ConsoleMessage> errors = chromium.Errors();
  EXPECT_THAT(errors, Contains(Message("error", "bad thing 7")));
  EXPECT_THAT(errors, Contains(Message("exception", "undefined_function is not defined")));
  EXPECT_THAT(errors, Contains(Message("exception", "nobody catches this")));
  EXPECT_THAT(errors, SizeIs(3));
  EXPECT_THAT(chromium.Warnings(), Contains(Message("warning", "careful")));

  chromium.ClearMessages();
  chromium.Evaluate("setTimeout(() => { throw new Error('later'); }, 0); 0");
  EXPECT_THAT(chromium.Evaluate("new Promise(resolve => setTimeout(() => resolve(1), 50))"), 1);
  EXPECT_THAT(chromium.Errors(), Contains(Message("exception", "later")));
}

TEST_F(HeadlessChromiumTest, ReportsFailedResourceLoads) {
  const TempFolder folder;
  const std::filesystem::path page =
      folder.Write("page.html",
                   "<!DOCTYPE html><script src=\"missing.js\"></script>"
                   "<img src=\"http://example.invalid/outside.png\">");
  HeadlessChromium chromium(options_);
  chromium.Navigate("file://" + page.string());
  const std::vector<ConsoleMessage> errors = chromium.Errors();
  EXPECT_THAT(errors, Contains(Field(&ConsoleMessage::url, HasSubstr("missing.js"))));
  EXPECT_THAT(errors, Contains(Field(&ConsoleMessage::url, HasSubstr("outside.png"))));
}

TEST_F(HeadlessChromiumTest, ReportsContentSecurityPolicyViolations) {
  HeadlessChromium chromium(options_);
  chromium.Navigate(DataUrl(
      "<!DOCTYPE html><meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
      "script-src 'unsafe-inline'\"><img src=\"data:image/png;base64,AAAA\">"
      "<script>console.assert(1 + 1 === 3, 'arithmetic');</script>"));
  const std::vector<ConsoleMessage> errors = chromium.Errors();
  EXPECT_THAT(errors, Contains(Message("error", "Content Security Policy")));
  EXPECT_THAT(errors, Contains(Message("assert", "arithmetic")));
}

TEST_F(HeadlessChromiumTest, NavigateThrowsWhenThePageIsMissing) {
  HeadlessChromium chromium(options_);
  try {
    chromium.Navigate("file:///nonexistent/rgbds/page.html");
    FAIL() << "navigating to a missing file did not throw";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("ERR_FILE_NOT_FOUND"));
  }
}

TEST_F(HeadlessChromiumTest, ClickFiresTheClickHandler) {
  HeadlessChromium chromium(options_);
  chromium.Navigate(DataUrl(R"html(<!DOCTYPE html>
<button id="near" onclick="clicks.push(['near', event.isTrusted])">near</button>
<div style="height: 3000px"></div>
<button id="far" onclick="clicks.push(['far', event.isTrusted])">far</button>
<button id="hidden" style="display: none">hidden</button>
<div style="position: relative"><button id="covered">covered</button>
<div style="position: absolute; inset: 0; background: white"></div></div>
<script>window.clicks = [];</script>)html"));
  chromium.Click("#near");
  chromium.Click("#far");
  const nlohmann::json expected_clicks = nlohmann::json::array(
      {nlohmann::json::array({"near", true}), nlohmann::json::array({"far", true})});
  EXPECT_EQ(chromium.Evaluate("clicks"), expected_clicks);
  EXPECT_THROW(chromium.Click("#absent"), std::runtime_error);
  EXPECT_THROW(chromium.Click("#hidden"), std::runtime_error);
  EXPECT_THROW(chromium.Click("#covered"), std::runtime_error);
  EXPECT_EQ(chromium.Evaluate("clicks.length"), 2);
  EXPECT_THAT(chromium.Errors(), IsEmpty());
}

TEST_F(HeadlessChromiumTest, WebGl2CanvasShowsInTheScreenshot) {
  HeadlessChromium chromium(options_);
  // Clears to blue and draws a red triangle over the middle of the viewport.
  chromium.Navigate(DataUrl(R"html(<!DOCTYPE html>
<style>body { margin: 0 } canvas { display: block; width: 100vw; height: 100vh }</style>
<canvas></canvas>
<script>
const canvas = document.querySelector('canvas');
canvas.width = innerWidth;
canvas.height = innerHeight;
const gl = canvas.getContext('webgl2');
window.hasWebGl2 = gl !== null;
function compile(type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) console.error(gl.getShaderInfoLog(shader));
  return shader;
}
const program = gl.createProgram();
gl.attachShader(program, compile(gl.VERTEX_SHADER, `#version 300 es
in vec2 position;
void main() { gl_Position = vec4(position, 0.0, 1.0); }`));
gl.attachShader(program, compile(gl.FRAGMENT_SHADER, `#version 300 es
precision mediump float;
out vec4 colour;
void main() { colour = vec4(1.0, 0.0, 0.0, 1.0); }`));
gl.linkProgram(program);
gl.useProgram(program);
gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-0.5, -0.5, 0.5, -0.5, 0.0, 0.5]),
              gl.STATIC_DRAW);
gl.enableVertexAttribArray(0);
gl.bindAttribLocation(program, 0, 'position');
gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
gl.viewport(0, 0, canvas.width, canvas.height);
gl.clearColor(0.2, 0.4, 0.8, 1.0);
gl.clear(gl.COLOR_BUFFER_BIT);
gl.drawArrays(gl.TRIANGLES, 0, 3);
</script>)html"));
  ASSERT_EQ(chromium.Evaluate("hasWebGl2"), true) << "no WebGL2 context";
  EXPECT_EQ(chromium.Evaluate("document.createElement('canvas').getContext('webgl2') !== null"),
            true);
  EXPECT_THAT(chromium.Errors(), IsEmpty());

  const cv::Mat screenshot = chromium.Screenshot();
  ASSERT_EQ(screenshot.type(), CV_8UC3);
  ASSERT_EQ(screenshot.cols, options_.width);
  ASSERT_EQ(screenshot.rows, options_.height);
  const auto expect_near = [](const cv::Vec3b& pixel, int red, int green, int blue,
                              const std::string& where) {
    EXPECT_NEAR(pixel[0], red, 2) << where;
    EXPECT_NEAR(pixel[1], green, 2) << where;
    EXPECT_NEAR(pixel[2], blue, 2) << where;
  };
  expect_near(screenshot.at<cv::Vec3b>(5, 5), 51, 102, 204, "the cleared corner");
  expect_near(screenshot.at<cv::Vec3b>(options_.height / 2, options_.width / 2), 255, 0, 0,
              "the triangle in the middle");

  const std::vector<unsigned char> png = chromium.ScreenshotPng();
  ASSERT_GE(png.size(), 8u);
  EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG");
}

TEST_F(HeadlessChromiumTest, JavaScriptExceptionsFromEvaluateBecomeCppExceptions) {
  HeadlessChromium chromium(options_);
  try {
    chromium.Evaluate("null.property");
    FAIL() << "evaluating null.property did not throw";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("TypeError"));
  }
  try {
    chromium.Evaluate("new Promise((resolve, reject) => reject(new Error('viewer broke')))");
    FAIL() << "a rejected promise did not throw";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("viewer broke"));
  }
  // The page lives on, and what Evaluate threw is not among the page's errors.
  EXPECT_EQ(chromium.Evaluate("1 + 1"), 2);
  EXPECT_THAT(chromium.Errors(), IsEmpty());
}

TEST_F(HeadlessChromiumTest, DialogsAreAcceptedAndRecorded) {
  HeadlessChromium chromium(options_);
  EXPECT_EQ(chromium.Evaluate("alert('hello'); confirm('sure?')"), true);
  EXPECT_THAT(chromium.Messages(), Contains(Message("dialog", "sure?")));
}

TEST_F(HeadlessChromiumTest, DeadBrowserGivesAnExceptionNotAHang) {
  options_.timeout_seconds = 30;
  HeadlessChromium chromium(options_);
  ASSERT_EQ(::kill(chromium.browser_pid(), SIGKILL), 0);
  try {
    chromium.Evaluate("1");
    FAIL() << "evaluating in a killed browser did not throw";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("killed by signal 9"));
  }
  EXPECT_THROW(chromium.Navigate("about:blank"), std::runtime_error);
}

TEST_F(HeadlessChromiumTest, TheBrowsersProcessGroupIsGoneAfterwards) {
  pid_t pid = 0;
  {
    HeadlessChromium chromium(options_);
    pid = chromium.browser_pid();
    chromium.Navigate(DataUrl("<p>a renderer</p>"));
  }
  // The destructor SIGKILLs the group and reaps the browser; its children die when the kernel
  // next schedules them, which on a loaded machine can be a moment later (CI once saw two still
  // running right after). Without the kill they would live on, so a bounded wait still fails.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!LiveProcessesInGroup(pid).empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_THAT(LiveProcessesInGroup(pid), IsEmpty());
}

// These need no browser: they start programs that are not one.
TEST(HeadlessChromiumFailureTest, AMissingBinaryIsNotAvailable) {
  ChromiumOptions options;
  options.binary = "/nonexistent/chromium";
  std::string why;
  EXPECT_FALSE(HeadlessChromium::Available(options, &why));
  EXPECT_THAT(why, HasSubstr("/nonexistent/chromium"));
}

TEST(HeadlessChromiumFailureTest, ABrowserThatExitsAtOnceGivesAnException) {
  const TempFolder folder;
  ChromiumOptions options;
  options.binary =
      folder.Write("exits", "#!/bin/sh\necho 'no browser here' >&2\nexit 3\n", true).string();
  try {
    HeadlessChromium chromium(options);
    FAIL() << "a browser that exits at once started";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("exited with status 3"));
    EXPECT_THAT(error.what(), HasSubstr("no browser here"));
  }
}

TEST(HeadlessChromiumFailureTest, ABrowserThatStallsTimesOut) {
  const TempFolder folder;
  ChromiumOptions options;
  options.binary = folder.Write("stalls", "#!/bin/sh\nexec sleep 600\n", true).string();
  options.timeout_seconds = 0.5;
  try {
    HeadlessChromium chromium(options);
    FAIL() << "a browser that never answers started";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("timed out"));
    EXPECT_THAT(error.what(), HasSubstr("the browser to start"));
  }
}

}  // namespace
}  // namespace rgbds::testing
