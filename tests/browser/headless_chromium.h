// A minimal Chrome DevTools Protocol client for browser tests: it starts a headless Chromium
// that speaks the protocol over --remote-debugging-pipe (JSON messages ended by '\0', read from
// the browser's fd 3 and written to its fd 4), opens one page and drives it: navigate, evaluate
// JavaScript, click, take screenshots and collect what the page logs.
//
// Every wait is bounded by ChromiumOptions::timeout_seconds: a browser that stalls or dies makes
// the call throw std::runtime_error naming what it waited for, with the tail of the browser's
// stderr, never hang. The browser runs in its own process group, which is killed whenever the
// HeadlessChromium goes away, an exception included. Not thread-safe: one thread drives it.
#pragma once

#include <sys/types.h>

#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace rgbds::testing {

// The Chromium binary: $RGBDS_CHROMIUM when set, /usr/bin/chromium otherwise.
std::string DefaultChromiumBinary();

// The bytes of base64 text (standard alphabet, '=' padding); throws std::runtime_error for a
// character outside the alphabet. Screenshots and page hooks return binary data this way.
std::vector<unsigned char> DecodeBase64(const std::string& text);

struct ChromiumOptions {
  // The browser to start.
  std::string binary = DefaultChromiumBinary();
  // The page's viewport in CSS pixels, at a device scale factor of 1.
  int width = 1280;
  int height = 800;
  // The longest any one command or wait (start, navigation, evaluation) may take.
  double timeout_seconds = 60.0;
  // Further command-line flags, after the ones HeadlessChromium sets.
  std::vector<std::string> extra_flags;
};

// One thing the page logged: a console call, an uncaught exception or a browser log entry (a
// failed resource load, a blocked resource, a deprecation...).
struct ConsoleMessage {
  // The console call's type ("log", "info", "warning", "error", "assert", ...), "exception" for
  // an uncaught exception or rejected promise, or a log entry's level ("verbose", "info",
  // "warning", "error"); "dialog" for an alert/confirm/prompt, which is accepted.
  std::string level;
  std::string text;
  // Where it came from, when the browser says.
  std::string url;

  bool IsError() const;
  bool IsWarning() const;
};

std::ostream& operator<<(std::ostream& stream, const ConsoleMessage& message);

class HeadlessChromium {
 public:
  // Whether the browser in `options` can be started; when not, `why` says why (for GTEST_SKIP).
  static bool Available(const ChromiumOptions& options, std::string* why);

  // Starts the browser with a new profile, opens a blank page of the options' viewport and
  // enables the Runtime, Log and Page domains on it. The browser is also killed when the thread
  // that made this object ends, or the test program dies without running destructors.
  explicit HeadlessChromium(ChromiumOptions options = {});
  // Closes the browser (Browser.close, then SIGKILL to its process group) and removes its profile.
  ~HeadlessChromium();
  HeadlessChromium(const HeadlessChromium&) = delete;
  HeadlessChromium& operator=(const HeadlessChromium&) = delete;

  // Loads `url` and waits for its load event; throws when the navigation fails (a missing file,
  // an unknown host).
  void Navigate(const std::string& url);
  // Evaluates `expression` in the page, awaits it when it is a promise, and returns its value as
  // JSON (null for undefined; a string such as "NaN" or "12n" for values JSON cannot hold).
  // Throws with the JavaScript exception's description when it throws or the promise rejects.
  nlohmann::json Evaluate(const std::string& expression);
  // Scrolls the first element matching `css_selector` into view and clicks the centre of its box
  // with the left mouse button, as a user would. Throws when no element matches, when it has no
  // box or when another element covers that point.
  void Click(const std::string& css_selector);
  // The viewport as PNG bytes.
  std::vector<unsigned char> ScreenshotPng();
  // The viewport as a CV_8UC3 image, channels in RGB order.
  cv::Mat Screenshot();

  // Everything the page logged so far. These first make a round trip to the page (while the
  // browser runs), so that what the page logged before the call is in.
  std::vector<ConsoleMessage> Messages();
  // The errors among them: console.error and failed console.assert calls, uncaught exceptions,
  // error log entries such as failed resource loads.
  std::vector<ConsoleMessage> Errors();
  // The warnings among them: console.warn calls and warning log entries.
  std::vector<ConsoleMessage> Warnings();
  void ClearMessages();

  // The browser's process id, for tests of what happens when it dies.
  pid_t browser_pid() const;

 private:
  class Impl;  // the browser's process and the protocol over its pipes
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbds::testing
