#include "headless_chromium.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <utility>

#include <opencv2/imgcodecs.hpp>

namespace rgbds::testing {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;
using std::chrono::milliseconds;

[[noreturn]] void ThrowErrno(const std::string& what) {
  throw std::runtime_error("headless Chromium: " + what + ": " + std::strerror(errno));
}

// A file descriptor, closed when it goes.
class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() { Reset(); }
  Fd(Fd&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  Fd& operator=(Fd&& other) noexcept {
    if (this != &other) {
      Reset();
      fd_ = std::exchange(other.fd_, -1);
    }
    return *this;
  }
  int get() const { return fd_; }
  void Reset() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

// A folder from mkdtemp, removed with all it holds when it goes.
class TempDir {
 public:
  TempDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "rgbds-chromium-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) ThrowErrno("mkdtemp " + pattern);
    path_ = pattern;
  }
  ~TempDir() {
    // A browser just killed may still be finishing a write into its profile.
    for (int attempt = 0; attempt < 20; ++attempt) {
      std::error_code error;
      std::filesystem::remove_all(path_, error);
      if (!error) return;
      std::this_thread::sleep_for(milliseconds(50));
    }
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Writing to a pipe whose reader has died raises SIGPIPE, which would end the test program:
// blocks it for the life of this object and takes back a SIGPIPE raised meanwhile.
class SigpipeBlock {
 public:
  SigpipeBlock() {
    sigemptyset(&sigpipe_);
    sigaddset(&sigpipe_, SIGPIPE);
    sigset_t pending;
    sigpending(&pending);
    was_pending_ = sigismember(&pending, SIGPIPE) == 1;
    pthread_sigmask(SIG_BLOCK, &sigpipe_, &old_mask_);
  }
  ~SigpipeBlock() {
    sigset_t pending;
    sigpending(&pending);
    if (!was_pending_ && sigismember(&pending, SIGPIPE) == 1) {
      const timespec no_wait{0, 0};
      sigtimedwait(&sigpipe_, nullptr, &no_wait);
    }
    pthread_sigmask(SIG_SETMASK, &old_mask_, nullptr);
  }
  SigpipeBlock(const SigpipeBlock&) = delete;
  SigpipeBlock& operator=(const SigpipeBlock&) = delete;

 private:
  sigset_t sigpipe_;
  sigset_t old_mask_;
  bool was_pending_ = false;
};

// `fd` moved above 4 (closing the original), so that the child's dup2 calls onto 0 to 4 cannot
// overwrite one another's source.
Fd AboveFour(int fd, const std::string& what) {
  if (fd < 0) ThrowErrno(what);
  Fd original(fd);
  const int moved = ::fcntl(fd, F_DUPFD_CLOEXEC, 10);
  if (moved < 0) ThrowErrno(what);
  return Fd(moved);
}

// The browser's process, in a process group of its own that is killed when this goes.
class ChromiumProcess {
 public:
  ChromiumProcess(const std::vector<std::string>& argv, const std::filesystem::path& stderr_path) {
    int to_browser[2];
    if (::pipe2(to_browser, O_CLOEXEC) != 0) ThrowErrno("pipe2");
    const Fd child_fd3 = AboveFour(to_browser[0], "pipe2");
    Fd we_write(to_browser[1]);
    int from_browser[2];
    if (::pipe2(from_browser, O_CLOEXEC) != 0) ThrowErrno("pipe2");
    Fd we_read(from_browser[0]);
    const Fd child_fd4 = AboveFour(from_browser[1], "pipe2");
    const Fd child_stdin = AboveFour(::open("/dev/null", O_RDONLY | O_CLOEXEC), "open /dev/null");
    const Fd child_log =
        AboveFour(::open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600),
                  "open " + stderr_path.string());
    std::vector<char*> args;
    for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
    args.push_back(nullptr);
    static constexpr char kExecFailed[] = "headless Chromium: execv of the browser failed\n";

    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) ThrowErrno("fork");
    if (pid_ == 0) {
      // The child of a possibly threaded program: async-signal-safe calls only, until exec.
      ::setpgid(0, 0);
      // Dies with the test program, even when that is killed without running destructors.
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);
      sigset_t none;
      sigemptyset(&none);
      ::sigprocmask(SIG_SETMASK, &none, nullptr);
      if (::dup2(child_stdin.get(), 0) < 0 || ::dup2(child_log.get(), 1) < 0 ||
          ::dup2(child_log.get(), 2) < 0 || ::dup2(child_fd3.get(), 3) < 0 ||
          ::dup2(child_fd4.get(), 4) < 0) {
        ::_exit(127);
      }
      ::close_range(5, ~0U, 0);
      ::execv(args[0], args.data());
      [[maybe_unused]] const ssize_t written = ::write(2, kExecFailed, sizeof(kExecFailed) - 1);
      ::_exit(127);
    }
    // Also here, so that the group exists before any kill; the child may have exec'd already.
    ::setpgid(pid_, pid_);
    to_browser_ = std::move(we_write);
    from_browser_ = std::move(we_read);
    ::fcntl(to_browser_.get(), F_SETFL, O_NONBLOCK);
    ::fcntl(from_browser_.get(), F_SETFL, O_NONBLOCK);
  }

  ~ChromiumProcess() {
    // The whole group: the renderer, GPU and utility processes too.
    ::kill(-pid_, SIGKILL);
    if (!reaped_) {
      while (::waitpid(pid_, &wait_status_, 0) < 0 && errno == EINTR) {
      }
    }
  }
  ChromiumProcess(const ChromiumProcess&) = delete;
  ChromiumProcess& operator=(const ChromiumProcess&) = delete;

  pid_t pid() const { return pid_; }
  int to_browser() const { return to_browser_.get(); }
  int from_browser() const { return from_browser_.get(); }

  bool Running() {
    if (reaped_) return false;
    const pid_t result = ::waitpid(pid_, &wait_status_, WNOHANG);
    if (result == 0) return true;
    reaped_ = true;
    if (result < 0) wait_status_ = -1;
    return false;
  }

  std::string ExitDescription() const {
    if (!reaped_) return "is running";
    if (wait_status_ == -1) return "has ended";
    if (WIFEXITED(wait_status_))
      return "exited with status " + std::to_string(WEXITSTATUS(wait_status_));
    if (WIFSIGNALED(wait_status_)) {
      return "was killed by signal " + std::to_string(WTERMSIG(wait_status_)) + " (" +
             strsignal(WTERMSIG(wait_status_)) + ")";
    }
    return "has ended";
  }

 private:
  pid_t pid_ = -1;
  Fd to_browser_;
  Fd from_browser_;
  bool reaped_ = false;
  int wait_status_ = 0;
};

std::string Abbreviate(const std::string& text, std::size_t length = 80) {
  std::string line = text.substr(0, text.find('\n'));
  if (line.size() > length || line.size() < text.size()) line = line.substr(0, length) + "...";
  return line;
}

// A RemoteObject of a console call's argument, as console.log would print it.
std::string RemoteObjectText(const json& object) {
  if (object.contains("value")) {
    const json& value = object["value"];
    return value.is_string() ? value.get<std::string>() : value.dump();
  }
  if (object.contains("unserializableValue")) return object["unserializableValue"];
  if (object.contains("description")) return object["description"];
  return object.value("type", "");
}

// An exception's message and stack, from Runtime.ExceptionDetails.
std::string ExceptionText(const json& details) {
  std::string text = details.value("text", "");
  if (details.contains("exception")) {
    const std::string exception = RemoteObjectText(details["exception"]);
    text = text.empty() ? exception : text + " " + exception;
  }
  return text;
}

// Finds the element, brings it into view and checks that a click at its centre reaches it; the
// selector is spliced in as a JSON string, which is a JavaScript string literal.
constexpr char kClickTargetScript[] = R"js(((selector) => {
  const element = document.querySelector(selector);
  if (!element) return {error: 'no element matches'};
  element.scrollIntoView({block: 'center', inline: 'center', behavior: 'instant'});
  const box = element.getBoundingClientRect();
  if (box.width <= 0 || box.height <= 0) {
    return {error: 'the element has an empty box (' + box.width + 'x' + box.height + ')'};
  }
  const x = box.left + box.width / 2;
  const y = box.top + box.height / 2;
  const hit = document.elementFromPoint(x, y);
  if (!hit) return {error: 'the centre of the element is outside the viewport'};
  if (hit !== element && !element.contains(hit)) {
    return {error: 'the element is covered at its centre by ' + hit.outerHTML.slice(0, 100)};
  }
  return {x, y};
})()js";

}  // namespace

std::vector<unsigned char> DecodeBase64(const std::string& text) {
  std::array<int, 256> values;
  values.fill(-1);
  const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  for (std::size_t i = 0; i < alphabet.size(); ++i) {
    values[static_cast<unsigned char>(alphabet[i])] = static_cast<int>(i);
  }
  std::vector<unsigned char> bytes;
  bytes.reserve(text.size() / 4 * 3);
  unsigned int bits = 0;
  int bit_count = 0;
  for (const char c : text) {
    if (c == '=') break;
    const int value = values[static_cast<unsigned char>(c)];
    if (value < 0) {
      throw std::runtime_error(std::string("base64 text holds '") + c + "'");
    }
    bits = (bits << 6) | static_cast<unsigned int>(value);
    bit_count += 6;
    if (bit_count >= 8) {
      bit_count -= 8;
      bytes.push_back(static_cast<unsigned char>((bits >> bit_count) & 0xFF));
    }
  }
  return bytes;
}

std::string DefaultChromiumBinary() {
  const char* binary = std::getenv("RGBDS_CHROMIUM");
  return binary != nullptr && *binary != '\0' ? binary : "/usr/bin/chromium";
}

bool ConsoleMessage::IsError() const {
  return level == "error" || level == "exception" || level == "assert";
}

bool ConsoleMessage::IsWarning() const { return level == "warning"; }

std::ostream& operator<<(std::ostream& stream, const ConsoleMessage& message) {
  stream << "[" << message.level << "] " << message.text;
  if (!message.url.empty()) stream << " (" << message.url << ")";
  return stream;
}

class HeadlessChromium::Impl {
 public:
  explicit Impl(ChromiumOptions options);
  ~Impl();
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  // Sends a command to the page (or, when not `to_page`, to the browser) and waits for its
  // result; throws with the protocol's error message when the command fails.
  json Command(const std::string& method, const json& params = json::object(), bool to_page = true,
               const std::string& what = "");
  // Waits for the page's next event `method`, or takes one that came since it was last cleared.
  json AwaitPageEvent(const std::string& method, const std::string& what);
  void ClearPageEvents(const std::string& method);
  bool Alive() { return !pipe_closed_ && !page_crashed_ && process_->Running(); }
  std::vector<ConsoleMessage>& messages() { return messages_; }
  pid_t browser_pid() const { return process_->pid(); }

 private:
  struct Event {
    std::string method;
    json params;
  };

  int Send(const std::string& method, const json& params, bool to_page);
  // Reads and handles what the browser sends until `done()` holds; throws naming `what` when the
  // timeout passes, the page crashes or the browser goes away first.
  template <typename Done>
  void ReadUntil(const Done& done, const std::string& what, bool needs_page,
                 double timeout_seconds);
  void ReadAvailable(const std::string& what);
  void Handle(const std::string& text);
  void HandlePageEvent(const std::string& method, const json& params);
  [[noreturn]] void Fail(const std::string& what) const;

  const ChromiumOptions options_;
  // The profile and the browser's stderr; declared before the process, so removed after it ends.
  const TempDir temp_dir_;
  const std::filesystem::path stderr_path_;
  std::unique_ptr<ChromiumProcess> process_;
  std::string read_buffer_;
  bool pipe_closed_ = false;
  int next_id_ = 1;
  std::string session_id_;     // of the page, once attached
  bool page_crashed_ = false;  // or detached: it answers no more
  int awaited_id_ = 0;
  bool awaited_reply_in_ = false;
  json awaited_reply_;
  std::deque<Event> page_events_;  // recent ones, for AwaitPageEvent
  std::vector<ConsoleMessage> messages_;
};

HeadlessChromium::Impl::Impl(ChromiumOptions options)
    : options_(std::move(options)), stderr_path_(temp_dir_.path() / "chromium-stderr.log") {
  if (options_.width <= 0 || options_.height <= 0 || !(options_.timeout_seconds > 0)) {
    throw std::invalid_argument("headless Chromium: viewport " + std::to_string(options_.width) +
                                "x" + std::to_string(options_.height) + " and timeout " +
                                std::to_string(options_.timeout_seconds) + " s must be positive");
  }
  const std::string window_size =
      std::to_string(options_.width) + "," + std::to_string(options_.height);
  std::vector<std::string> argv = {
      options_.binary, "--headless=new", "--no-sandbox", "--no-first-run",
      "--no-default-browser-check", "--disable-extensions", "--disable-background-networking",
      "--disable-sync", "--disable-component-update", "--disable-default-apps",
      "--disable-dev-shm-usage", "--mute-audio", "--remote-debugging-pipe",
      "--user-data-dir=" + (temp_dir_.path() / "profile").string(), "--window-size=" + window_size,
      // WebGL without a GPU: ANGLE on SwiftShader, its CPU Vulkan, which Chromium otherwise
      // refuses as a fallback for WebGL.
      "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
      // The page is made below; a first window would only cost a renderer.
      "--no-startup-window"};
  argv.insert(argv.end(), options_.extra_flags.begin(), options_.extra_flags.end());
  process_ = std::make_unique<ChromiumProcess>(argv, stderr_path_);

  const json target =
      Command("Target.createTarget", {{"url", "about:blank"}}, false, "the browser to start");
  const json attached = Command("Target.attachToTarget",
                                {{"targetId", target.at("targetId")}, {"flatten", true}}, false);
  session_id_ = attached.at("sessionId");
  Command("Runtime.enable");
  Command("Log.enable");
  Command("Page.enable");
  Command("Inspector.enable");
  Command("Emulation.setDeviceMetricsOverride", {{"width", options_.width},
                                                 {"height", options_.height},
                                                 {"deviceScaleFactor", 1},
                                                 {"mobile", false}});
}

HeadlessChromium::Impl::~Impl() {
  if (!pipe_closed_ && process_->Running()) {
    try {
      Send("Browser.close", json::object(), false);
      // Reads on, so that the browser never blocks writing to a full pipe while it closes.
      ReadUntil([this] { return !process_->Running(); }, "the browser to close", false,
                std::min(options_.timeout_seconds, 10.0));
    } catch (const std::runtime_error&) {
      // It is killed below all the same.
    }
  }
  process_.reset();
}

int HeadlessChromium::Impl::Send(const std::string& method, const json& params, bool to_page) {
  const int id = next_id_++;
  json message = {{"id", id}, {"method", method}, {"params", params}};
  if (to_page) message["sessionId"] = session_id_;
  std::string text = message.dump();
  text.push_back('\0');

  const SigpipeBlock sigpipe_block;
  const auto deadline = Clock::now() + std::chrono::duration<double>(options_.timeout_seconds);
  std::size_t sent = 0;
  while (sent < text.size()) {
    const ssize_t written = ::write(process_->to_browser(), text.data() + sent, text.size() - sent);
    if (written > 0) {
      sent += static_cast<std::size_t>(written);
    } else if (errno == EAGAIN) {
      if (Clock::now() > deadline) Fail("timed out sending " + method);
      if (!process_->Running()) {
        Fail("sending " + method + ": the browser " + process_->ExitDescription());
      }
      pollfd poll_fd{process_->to_browser(), POLLOUT, 0};
      ::poll(&poll_fd, 1, 100);
    } else if (errno == EPIPE) {
      pipe_closed_ = true;
      Fail("sending " + method + ": the browser closed its end of the pipe");
    } else if (errno != EINTR) {
      ThrowErrno("writing " + method + " to the browser");
    }
  }
  return id;
}

json HeadlessChromium::Impl::Command(const std::string& method, const json& params, bool to_page,
                                     const std::string& what) {
  const std::string awaited = what.empty() ? "the reply to " + method : what;
  awaited_id_ = Send(method, params, to_page);
  awaited_reply_in_ = false;
  ReadUntil([this] { return awaited_reply_in_; }, awaited, to_page, options_.timeout_seconds);
  const json reply = std::move(awaited_reply_);
  if (reply.contains("error")) {
    throw std::runtime_error("headless Chromium: " + method + " failed: " + reply["error"].dump());
  }
  return reply.value("result", json::object());
}

json HeadlessChromium::Impl::AwaitPageEvent(const std::string& method, const std::string& what) {
  json params;
  const auto take = [&] {
    const auto found = std::find_if(page_events_.begin(), page_events_.end(),
                                    [&](const Event& event) { return event.method == method; });
    if (found == page_events_.end()) return false;
    params = std::move(found->params);
    page_events_.erase(found);
    return true;
  };
  ReadUntil(take, what, true, options_.timeout_seconds);
  return params;
}

void HeadlessChromium::Impl::ClearPageEvents(const std::string& method) {
  page_events_.erase(std::remove_if(page_events_.begin(), page_events_.end(),
                                    [&](const Event& event) { return event.method == method; }),
                     page_events_.end());
}

template <typename Done>
void HeadlessChromium::Impl::ReadUntil(const Done& done, const std::string& what, bool needs_page,
                                       double timeout_seconds) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_seconds);
  while (!done()) {
    if (needs_page && page_crashed_) {
      Fail("the page crashed or was closed while waiting for " + what);
    }
    if (pipe_closed_) {
      // The pipe closes as the browser dies: give it a moment to be reaped, to say how it ended.
      for (int attempt = 0; attempt < 20 && process_->Running(); ++attempt) {
        std::this_thread::sleep_for(milliseconds(50));
      }
      Fail("the browser " +
           (process_->Running() ? "closed its pipe" : process_->ExitDescription()) +
           " while waiting for " + what);
    }
    if (!process_->Running()) {
      // What it sent before it went is still in the pipe.
      ReadAvailable(what);
      if (done()) return;
      Fail("the browser " + process_->ExitDescription() + " while waiting for " + what);
    }
    const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      Fail("timed out after " + std::to_string(timeout_seconds) + " s waiting for " + what);
    }
    pollfd poll_fd{process_->from_browser(), POLLIN, 0};
    // Short slices, so that a browser that died without closing the pipe is noticed.
    const int ready = ::poll(&poll_fd, 1, static_cast<int>(std::min<long>(left.count(), 100)));
    if (ready > 0) ReadAvailable(what);
  }
}

void HeadlessChromium::Impl::ReadAvailable(const std::string& what) {
  std::array<char, 65536> chunk;
  while (!pipe_closed_) {
    const ssize_t count = ::read(process_->from_browser(), chunk.data(), chunk.size());
    if (count > 0) {
      read_buffer_.append(chunk.data(), static_cast<std::size_t>(count));
    } else if (count == 0) {
      pipe_closed_ = true;
    } else if (errno == EAGAIN) {
      break;
    } else if (errno != EINTR) {
      ThrowErrno("reading from the browser while waiting for " + what);
    }
  }
  std::size_t start = 0;
  for (std::size_t end; (end = read_buffer_.find('\0', start)) != std::string::npos;
       start = end + 1) {
    Handle(read_buffer_.substr(start, end - start));
  }
  read_buffer_.erase(0, start);
}

void HeadlessChromium::Impl::Handle(const std::string& text) {
  const json message = json::parse(text, nullptr, false);
  if (!message.is_object()) {
    Fail("the browser sent a message that is not JSON: " + Abbreviate(text));
  }
  if (message.contains("id")) {
    // Replies to commands nobody waits for any more (Browser.close, a timed out one) are dropped.
    if (message["id"] == awaited_id_) {
      awaited_reply_ = message;
      awaited_reply_in_ = true;
    }
    return;
  }
  const std::string method = message.value("method", "");
  const json params = message.value("params", json::object());
  const std::string session = message.value("sessionId", "");
  if (session.empty()) {
    if (method == "Target.detachedFromTarget" && params.value("sessionId", "") == session_id_) {
      page_crashed_ = true;
    }
    return;
  }
  if (session == session_id_) HandlePageEvent(method, params);
}

void HeadlessChromium::Impl::HandlePageEvent(const std::string& method, const json& params) {
  if (method == "Runtime.consoleAPICalled") {
    ConsoleMessage message{params.value("type", "log"), "", ""};
    for (const json& argument : params.value("args", json::array())) {
      if (!message.text.empty()) message.text += ' ';
      message.text += RemoteObjectText(argument);
    }
    const json frames =
        params.value("stackTrace", json::object()).value("callFrames", json::array());
    if (!frames.empty()) message.url = frames[0].value("url", "");
    messages_.push_back(std::move(message));
  } else if (method == "Runtime.exceptionThrown") {
    const json& details = params.at("exceptionDetails");
    messages_.push_back({"exception", ExceptionText(details), details.value("url", "")});
  } else if (method == "Log.entryAdded") {
    const json& entry = params.at("entry");
    messages_.push_back(
        {entry.value("level", "info"), entry.value("text", ""), entry.value("url", "")});
  } else if (method == "Page.javascriptDialogOpening") {
    // A dialog would block the page until answered.
    messages_.push_back({"dialog", params.value("message", ""), params.value("url", "")});
    Send("Page.handleJavaScriptDialog", {{"accept", true}}, true);
  } else if (method == "Inspector.targetCrashed" || method == "Inspector.detached") {
    page_crashed_ = true;
  } else {
    page_events_.push_back({method, params});
    constexpr std::size_t kKeptEvents = 256;
    if (page_events_.size() > kKeptEvents) page_events_.pop_front();
  }
}

void HeadlessChromium::Impl::Fail(const std::string& what) const {
  // The last lines of the browser's stderr, less its complaints that a container has no D-Bus.
  std::ifstream log(stderr_path_);
  std::deque<std::string> tail;
  int dbus_lines = 0;
  constexpr std::size_t kTailLines = 20;
  for (std::string line; std::getline(log, line);) {
    if (line.find(":dbus/") != std::string::npos) {
      ++dbus_lines;
      continue;
    }
    tail.push_back(line.substr(0, 300));
    if (tail.size() > kTailLines) tail.pop_front();
  }
  std::string text =
      "headless Chromium: " + what + "\nthe last lines of " + options_.binary + "'s stderr";
  if (dbus_lines > 0) text += " (less " + std::to_string(dbus_lines) + " about D-Bus)";
  text += ":";
  for (const std::string& line : tail) text += "\n  " + line;
  if (tail.empty()) text += " (none)";
  throw std::runtime_error(text);
}

bool HeadlessChromium::Available(const ChromiumOptions& options, std::string* why) {
  struct stat info;
  if (::stat(options.binary.c_str(), &info) != 0 || !S_ISREG(info.st_mode) ||
      ::access(options.binary.c_str(), X_OK) != 0) {
    if (why != nullptr) {
      *why = options.binary +
             " is not an executable file (set RGBDS_CHROMIUM to the browser, or install Debian's "
             "chromium with tools/install_deps.sh --browser)";
    }
    return false;
  }
  return true;
}

HeadlessChromium::HeadlessChromium(ChromiumOptions options)
    : impl_(std::make_unique<Impl>(std::move(options))) {}

HeadlessChromium::~HeadlessChromium() = default;

void HeadlessChromium::Navigate(const std::string& url) {
  impl_->ClearPageEvents("Page.loadEventFired");
  const json result = impl_->Command("Page.navigate", {{"url", url}}, true, "navigating to " + url);
  const std::string error = result.value("errorText", "");
  if (!error.empty()) {
    throw std::runtime_error("headless Chromium: navigating to " + Abbreviate(url) +
                             " failed: " + error);
  }
  // A navigation within the document (a new #fragment) loads nothing.
  if (!result.contains("loaderId")) return;
  impl_->AwaitPageEvent("Page.loadEventFired", "the load event of " + Abbreviate(url));
}

json HeadlessChromium::Evaluate(const std::string& expression) {
  const json result = impl_->Command("Runtime.evaluate",
                                     {{"expression", expression},
                                      {"awaitPromise", true},
                                      {"returnByValue", true},
                                      {"userGesture", true}},
                                     true, "the value of `" + Abbreviate(expression) + "`");
  if (result.contains("exceptionDetails")) {
    throw std::runtime_error("headless Chromium: `" + Abbreviate(expression) +
                             "` threw: " + ExceptionText(result["exceptionDetails"]));
  }
  const json& value = result.at("result");
  if (value.contains("value")) return value["value"];
  if (value.contains("unserializableValue")) return value["unserializableValue"];
  return nullptr;  // undefined, or a function or symbol, which have no JSON form
}

void HeadlessChromium::Click(const std::string& css_selector) {
  const json target = Evaluate(kClickTargetScript + json(css_selector).dump() + ")");
  if (target.contains("error")) {
    throw std::runtime_error("headless Chromium: cannot click '" + css_selector +
                             "': " + target["error"].get<std::string>());
  }
  const json at = {{"x", target.at("x")}, {"y", target.at("y")}};
  json moved = at;
  moved["type"] = "mouseMoved";
  impl_->Command("Input.dispatchMouseEvent", moved);
  for (const char* type : {"mousePressed", "mouseReleased"}) {
    json event = at;
    event["type"] = type;
    event["button"] = "left";
    event["buttons"] = std::string(type) == "mousePressed" ? 1 : 0;
    event["clickCount"] = 1;
    impl_->Command("Input.dispatchMouseEvent", event);
  }
}

std::vector<unsigned char> HeadlessChromium::ScreenshotPng() {
  const json result = impl_->Command("Page.captureScreenshot", {{"format", "png"}});
  return DecodeBase64(result.at("data").get<std::string>());
}

cv::Mat HeadlessChromium::Screenshot() {
  const std::vector<unsigned char> png = ScreenshotPng();
  const cv::Mat bgr = cv::imdecode(png, cv::IMREAD_COLOR);
  if (bgr.empty()) {
    throw std::runtime_error("headless Chromium: the screenshot (" + std::to_string(png.size()) +
                             " bytes) does not decode as PNG");
  }
  cv::Mat rgb(bgr.size(), CV_8UC3);
  const int from_to[] = {0, 2, 1, 1, 2, 0};
  cv::mixChannels(&bgr, 1, &rgb, 1, from_to, 3);
  return rgb;
}

std::vector<ConsoleMessage> HeadlessChromium::Messages() {
  // The page's messages come before the reply to a later command; a dead browser has sent all.
  if (impl_->Alive())
    impl_->Command("Runtime.evaluate", {{"expression", "0"}}, true, "the page's messages");
  return impl_->messages();
}

std::vector<ConsoleMessage> HeadlessChromium::Errors() {
  std::vector<ConsoleMessage> errors;
  for (const ConsoleMessage& message : Messages()) {
    if (message.IsError()) errors.push_back(message);
  }
  return errors;
}

std::vector<ConsoleMessage> HeadlessChromium::Warnings() {
  std::vector<ConsoleMessage> warnings;
  for (const ConsoleMessage& message : Messages()) {
    if (message.IsWarning()) warnings.push_back(message);
  }
  return warnings;
}

void HeadlessChromium::ClearMessages() { impl_->messages().clear(); }

pid_t HeadlessChromium::browser_pid() const { return impl_->browser_pid(); }

}  // namespace rgbds::testing
