#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "rgbds/viewer/viewer_site.h"

namespace rgbds::viewer {

struct ViewerServerOptions {
  // The address to listen on: loopback by default, so that only this machine sees the map;
  // "0.0.0.0" (or a host's own address) shares it with the network.
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port (port() tells which)
};

// True for 127.0.0.0/8, ::1 and "localhost".
bool IsLoopbackHost(const std::string& host);

// The site path a request path asks for ("/" -> "index.html", "/js/main.js" -> "js/main.js"), or
// std::nullopt when the path is not one a site can hold: not starting with '/', holding a "." or
// ".." segment, an empty segment, a backslash or a NUL. `decoded_path` is after percent-decoding,
// so "%2e%2e" counts as "..".
std::optional<std::string> SitePathOfRequest(const std::string& decoded_path);

// Serves a ViewerSite over HTTP/1.1 (GET and HEAD) on worker threads. Only the site's files are
// served: any other path is 404, a path that tries to leave the site (see SitePathOfRequest) is
// 400, other methods 405. Bound to loopback, it also refuses (403) requests whose Host header
// names another host, so that a web page elsewhere cannot read the map through DNS rebinding.
// Responses carry a Content-Security-Policy that lets the page load nothing but the site itself.
class ViewerServer {
 public:
  // Binds the address (no request is answered before Start). Throws rgbds::Error naming the
  // address when it cannot listen there (port in use: another server holds it; an address not of
  // this machine), so that a command can fail before it converts a large map.
  explicit ViewerServer(const ViewerServerOptions& options);
  ~ViewerServer();  // Stop()
  ViewerServer(const ViewerServer&) = delete;
  ViewerServer& operator=(const ViewerServer&) = delete;

  int port() const { return port_; }
  // "http://127.0.0.1:8080/" (the address to open; the host bracketed for IPv6).
  std::string url() const;
  std::size_t requests() const { return requests_.load(); }
  // Serves `site` on worker threads until Stop(). Call once.
  void Start(ViewerSite site);
  // Stops listening and waits for the worker threads. Idempotent.
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string host_;
  int port_ = 0;
  std::atomic<std::size_t> requests_{0};
  std::atomic<bool> listen_returned_{false};
  std::thread thread_;
};

}  // namespace rgbds::viewer
