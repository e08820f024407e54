#include "rgbds/viewer/viewer_server.h"

#include <sys/socket.h>

#include <chrono>

#include <fmt/format.h>
#include <httplib.h>

#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"

namespace rgbds::viewer {
namespace {

// Everything from the site itself; blob: for the sort worker's transferred buffers and images,
// data: for generated images. No network, no inline script.
constexpr const char* kContentSecurityPolicy =
    "default-src 'self'; img-src 'self' blob: data:; worker-src 'self' blob:; "
    "connect-src 'self'; style-src 'self'; script-src 'self'; object-src 'none'; "
    "base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

// The Host header without its port ("127.0.0.1:8080" -> "127.0.0.1", "[::1]:80" -> "::1").
std::string HostName(const std::string& header) {
  if (!header.empty() && header.front() == '[') {
    const std::size_t close = header.find(']');
    return close == std::string::npos ? header : header.substr(1, close - 1);
  }
  const std::size_t colon = header.rfind(':');
  return colon == std::string::npos ? header : header.substr(0, colon);
}

void SetPlainText(httplib::Response& response, int status, const std::string& text) {
  response.status = status;
  response.set_content(text + "\n", "text/plain; charset=utf-8");
}

}  // namespace

bool IsLoopbackHost(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::optional<std::string> SitePathOfRequest(const std::string& decoded_path) {
  if (decoded_path.empty() || decoded_path.front() != '/') return std::nullopt;
  if (decoded_path == "/") return std::string("index.html");
  const std::string path = decoded_path.substr(1);
  if (path.find('\\') != std::string::npos || path.find('\0') != std::string::npos) {
    return std::nullopt;
  }
  std::size_t start = 0;
  while (true) {
    const std::size_t end = path.find('/', start);
    const std::string segment = path.substr(start, end == std::string::npos ? end : end - start);
    if (segment.empty() || segment == "." || segment == "..") return std::nullopt;
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return path;
}

struct ViewerServer::Impl {
  httplib::Server server;
};

ViewerServer::ViewerServer(const ViewerServerOptions& options)
    : impl_(std::make_unique<Impl>()), host_(options.host) {
  RGBDS_CHECK(options.port >= 0 && options.port <= 65535, "--port is {}, expected 0..65535",
              options.port);
  httplib::Server& server = impl_->server;
  // SO_REUSEADDR only: cpp-httplib's default adds SO_REUSEPORT, with which a second server on the
  // same port would share it silently instead of failing.
  server.set_socket_options([](socket_t socket) {
    int yes = 1;
    setsockopt(socket, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  if (options.port == 0) {
    port_ = server.bind_to_any_port(options.host);
  } else {
    port_ = server.bind_to_port(options.host, options.port) ? options.port : -1;
  }
  RGBDS_CHECK(port_ > 0,
              "cannot listen on {}:{}: the port is in use (another server?) or {} is not an "
              "address of this machine; pick another with --port (0 = any free port) or --host",
              options.host, options.port, options.host);
}

void ViewerServer::Start(ViewerSite site) {
  RGBDS_CHECK(!thread_.joinable(), "the viewer server on port {} is already serving", port_);
  httplib::Server& server = impl_->server;
  server.set_keep_alive_max_count(1000);
  const bool loopback = IsLoopbackHost(host_);
  server.set_pre_routing_handler(
      [this, loopback](const httplib::Request& request, httplib::Response& response) {
        ++requests_;
        response.set_header("Content-Security-Policy", kContentSecurityPolicy);
        response.set_header("X-Content-Type-Options", "nosniff");
        response.set_header("Cache-Control", "no-cache");
        if (request.method != "GET" && request.method != "HEAD") {
          SetPlainText(response, 405, "only GET and HEAD are served");
          return httplib::Server::HandlerResponse::Handled;
        }
        if (loopback && !IsLoopbackHost(HostName(request.get_header_value("Host")))) {
          SetPlainText(response, 403, "this server answers requests for its loopback address only");
          return httplib::Server::HandlerResponse::Handled;
        }
        if (!SitePathOfRequest(request.path)) {
          SetPlainText(response, 400, "the path leaves the site or is malformed");
          return httplib::Server::HandlerResponse::Handled;
        }
        return httplib::Server::HandlerResponse::Unhandled;
      });
  server.Get(
      ".*", [site = std::move(site)](const httplib::Request& request, httplib::Response& response) {
        const std::string path = *SitePathOfRequest(request.path);
        std::optional<SiteFile> file;
        try {
          file = site.Find(path);
        } catch (const std::exception& error) {
          SetPlainText(response, 500, error.what());
          return;
        }
        if (!file) {
          SetPlainText(response, 404, "not a file of this viewer: /" + path);
          return;
        }
        // The bytes stay alive with the response: the provider holds the shared pointer.
        const std::shared_ptr<const std::string> bytes = file->bytes;
        response.set_content_provider(
            bytes->size(), file->content_type,
            [bytes](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
              return sink.write(bytes->data() + offset, length);
            });
      });

  thread_ = std::thread([this] {
    impl_->server.listen_after_bind();
    listen_returned_ = true;
  });
  // stop() before the server runs would be lost (and Stop() would then wait forever): return only
  // once it serves.
  while (!impl_->server.is_running() && !listen_returned_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (listen_returned_) {
    thread_.join();
    ThrowError("the server on {}:{} stopped at once", host_, port_);
  }
}

ViewerServer::~ViewerServer() { Stop(); }

std::string ViewerServer::url() const {
  const bool ipv6 = host_.find(':') != std::string::npos;
  return ipv6 ? fmt::format("http://[{}]:{}/", host_, port_)
              : fmt::format("http://{}:{}/", host_, port_);
}

void ViewerServer::Stop() {
  if (!thread_.joinable()) return;
  impl_->server.stop();
  thread_.join();
}

}  // namespace rgbds::viewer
