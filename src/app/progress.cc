#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include <fmt/format.h>

#include "commands.h"

namespace rgbds::app {

std::string FormatDuration(double seconds) {
  const long long total = std::llround(std::max(0.0, seconds));
  if (total < 60) return fmt::format("{}s", total);
  if (total < 3600) return fmt::format("{}m{:02}s", total / 60, total % 60);
  return fmt::format("{}h{:02}m", total / 3600, (total % 3600) / 60);
}

std::optional<double> SecondsLeft(double elapsed_seconds, std::size_t done, std::size_t total) {
  if (done == 0 || done > total || !(elapsed_seconds >= 0.0)) return std::nullopt;
  return elapsed_seconds * static_cast<double>(total - done) / static_cast<double>(done);
}

std::string ProgressLine(const std::string& label, const std::string& unit, std::size_t done,
                         std::size_t total, const std::string& details, double elapsed_seconds) {
  std::string line = fmt::format("{}: {} {}/{}", label, unit, done, total);
  if (!details.empty()) line += "  " + details;
  if (done == total) {
    line += fmt::format("  done in {}", FormatDuration(elapsed_seconds));
  } else if (const std::optional<double> left = SecondsLeft(elapsed_seconds, done, total)) {
    line += fmt::format("  ~{} left", FormatDuration(*left));
  }
  return line;
}

ProgressMeter::ProgressMeter(std::string label, std::size_t total, std::string unit)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      start_(std::chrono::steady_clock::now()) {}

void ProgressMeter::Update(std::size_t done, const std::string& details) {
  if (total_ == 0 || done == last_done_) return;
  const std::size_t previous = last_done_ == kNone ? 0 : last_done_;
  last_done_ = done;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const std::string line = ProgressLine(label_, unit_, done, total_, details, elapsed);
  if (::isatty(STDERR_FILENO) != 0) {
    // "\033[K" clears what a longer previous line left behind.
    fmt::print(stderr, "\r{}\033[K", line);
    if (done == total_) fmt::print(stderr, "\n");
  } else if (done == total_ || (done * 10) / total_ != (previous * 10) / total_) {
    fmt::print(stderr, "{}\n", line);
  }
}

void WithProgressPolling(const std::function<void()>& work, const std::function<void()>& poll,
                         std::chrono::milliseconds interval) {
  std::mutex mutex;
  std::condition_variable done_changed;
  bool done = false;
  std::thread poller([&] {
    std::unique_lock<std::mutex> lock(mutex);
    while (!done_changed.wait_for(lock, interval, [&] { return done; })) {
      lock.unlock();
      poll();
      lock.lock();
    }
  });
  const auto stop = [&] {
    {
      std::lock_guard<std::mutex> lock(mutex);
      done = true;
    }
    done_changed.notify_all();
    poller.join();
  };
  try {
    work();
  } catch (...) {
    stop();
    throw;
  }
  stop();
  poll();
}

}  // namespace rgbds::app
