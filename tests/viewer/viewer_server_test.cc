#include "rgbds/viewer/viewer_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "viewer_test_support.h"

namespace rgbds::viewer {
namespace {

struct HttpReply {
  int status = 0;
  std::string head;  // status line and headers
  std::string body;
};

// Sends `request` as it is (no normalisation of the path, unlike an HTTP client library) to
// 127.0.0.1:port and reads the reply until the server closes the connection.
HttpReply RawRequest(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  EXPECT_GE(fd, 0);
  timeval timeout{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  HttpReply reply;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    ADD_FAILURE() << "cannot connect to port " << port;
    ::close(fd);
    return reply;
  }
  EXPECT_EQ(::send(fd, request.data(), request.size(), 0), static_cast<ssize_t>(request.size()));
  std::string all;
  char buffer[65536];
  ssize_t got = 0;
  while ((got = ::recv(fd, buffer, sizeof(buffer), 0)) > 0) all.append(buffer, got);
  ::close(fd);
  const std::size_t split = all.find("\r\n\r\n");
  if (split == std::string::npos) return reply;
  reply.head = all.substr(0, split);
  reply.body = all.substr(split + 4);
  std::istringstream(reply.head.substr(reply.head.find(' ') + 1)) >> reply.status;
  return reply;
}

HttpReply Get(int port, const std::string& target, const std::string& host = "127.0.0.1") {
  return RawRequest(port, fmt::format("GET {} HTTP/1.1\r\nHost: {}:{}\r\nConnection: close\r\n\r\n",
                                      target, host, port));
}

TEST(SitePathOfRequest, MapsSitePathsAndRefusesAnyWayOut) {
  EXPECT_EQ(SitePathOfRequest("/"), "index.html");
  EXPECT_EQ(SitePathOfRequest("/scene.json"), "scene.json");
  EXPECT_EQ(SitePathOfRequest("/js/main.js"), "js/main.js");
  EXPECT_EQ(SitePathOfRequest("/keyframes/12.png"), "keyframes/12.png");
  for (const char* bad :
       {"", "scene.json", "/..", "/../scene.json", "/js/../../etc/passwd", "/./scene.json",
        "/js/./main.js", "//etc/passwd", "/js//main.js", "/js/", "/..\\..\\etc\\passwd", "/a\\b"}) {
    EXPECT_FALSE(SitePathOfRequest(bad).has_value()) << bad;
  }
  EXPECT_FALSE(SitePathOfRequest(std::string("/scene.json\0/x", 14)).has_value());
}

TEST(IsLoopbackHost, KnowsTheLoopbackNames) {
  EXPECT_TRUE(IsLoopbackHost("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackHost("127.1.2.3"));
  EXPECT_TRUE(IsLoopbackHost("localhost"));
  EXPECT_TRUE(IsLoopbackHost("::1"));
  EXPECT_FALSE(IsLoopbackHost("0.0.0.0"));
  EXPECT_FALSE(IsLoopbackHost("192.168.1.5"));
  EXPECT_FALSE(IsLoopbackHost("evil.example"));
  EXPECT_FALSE(IsLoopbackHost(""));
}

class ViewerServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    run_ = MakeSmallRun(dir_.path());
    site_ = std::make_unique<ViewerSite>(ViewerSite::Build(run_.run_dir));
    ViewerServerOptions options;
    options.port = 0;
    server_ = std::make_unique<ViewerServer>(options);
    server_->Start(*site_);
  }

  TempDir dir_;
  SmallRun run_;
  std::unique_ptr<ViewerSite> site_;
  std::unique_ptr<ViewerServer> server_;
};

TEST_F(ViewerServerTest, ServesTheSitesFiles) {
  const int port = server_->port();
  EXPECT_EQ(server_->url(), fmt::format("http://127.0.0.1:{}/", port));
  const HttpReply index = Get(port, "/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.body, *site_->Find("index.html")->bytes);
  EXPECT_NE(index.head.find("Content-Type: text/html"), std::string::npos) << index.head;
  EXPECT_NE(index.head.find("Content-Security-Policy: default-src 'self'"), std::string::npos);
  for (const std::string& path : site_->Paths()) {
    const HttpReply reply = Get(port, "/" + path);
    EXPECT_EQ(reply.status, 200) << path;
    EXPECT_EQ(reply.body, *site_->Find(path)->bytes) << path;
  }
  const HttpReply head =
      RawRequest(port, fmt::format("HEAD /scene.json HTTP/1.1\r\nHost: localhost:{}\r\nConnection: "
                                   "close\r\n\r\n",
                                   port));
  EXPECT_EQ(head.status, 200);
  EXPECT_TRUE(head.body.empty());
  EXPECT_EQ(Get(port, "/missing.js").status, 404);
  EXPECT_EQ(Get(port, "/keyframes/7.png").status, 404);
  EXPECT_EQ(RawRequest(port, fmt::format("POST /scene.json HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n"
                                         "Content-Length: 0\r\nConnection: close\r\n\r\n",
                                         port))
                .status,
            405);
}

TEST_F(ViewerServerTest, RefusesRequestsOutsideTheSite) {
  // A file outside the run folder that a traversal would reach.
  const std::filesystem::path secret = dir_.path() / "secret.txt";
  std::ofstream(secret) << "SECRET-CONTENT";
  const int port = server_->port();
  for (const std::string& target :
       {std::string("/../secret.txt"), std::string("/../../secret.txt"),
        std::string("/%2e%2e/secret.txt"), std::string("/%2E%2E%2Fsecret.txt"),
        std::string("/js/..%2f..%2fsecret.txt"), std::string("/..%5c..%5csecret.txt"),
        std::string("/keyframes/../../secret.txt"), std::string("//etc/passwd"),
        "/" + secret.string(), std::string("/../../../../../../etc/passwd"),
        std::string("/scene.json%00.png")}) {
    const HttpReply reply = Get(port, target);
    EXPECT_TRUE(reply.status == 400 || reply.status == 404) << target << ": " << reply.status;
    EXPECT_EQ(reply.body.find("SECRET-CONTENT"), std::string::npos) << target;
    EXPECT_EQ(reply.body.find("root:"), std::string::npos) << target;
  }
  EXPECT_EQ(Get(port, "/../secret.txt").status, 400);
  EXPECT_EQ(Get(port, "/%2e%2e/secret.txt").status, 400);
}

TEST_F(ViewerServerTest, AnswersOnlyRequestsForItsLoopbackName) {
  const int port = server_->port();
  EXPECT_EQ(Get(port, "/scene.json", "localhost").status, 200);
  // DNS rebinding: a page of evil.example whose name now resolves to 127.0.0.1.
  EXPECT_EQ(Get(port, "/scene.json", "evil.example").status, 403);
  EXPECT_EQ(RawRequest(port, "GET /scene.json HTTP/1.0\r\n\r\n").status, 403);  // no Host
}

// The listening socket's address in /proc/net/tcp (hex "0100007F:1F90" for 127.0.0.1:8080),
// "" when not listed.
std::string ListeningAddress(int port) {
  std::ifstream table("/proc/net/tcp");
  std::string line;
  const std::string port_hex = fmt::format(":{:04X}", port);
  while (std::getline(table, line)) {
    std::istringstream fields(line);
    std::string slot, local, remote, state;
    fields >> slot >> local >> remote >> state;
    if (state == "0A" && local.size() > 5 && local.substr(local.size() - 5) == port_hex) {
      return local.substr(0, local.size() - 5);
    }
  }
  return "";
}

TEST_F(ViewerServerTest, ListensOnLoopbackOnlyByDefault) {
  if (!std::filesystem::exists("/proc/net/tcp")) GTEST_SKIP() << "no /proc/net/tcp here";
  EXPECT_EQ(ListeningAddress(server_->port()), "0100007F");  // 127.0.0.1, not 0.0.0.0
  ViewerServerOptions all;
  all.host = "0.0.0.0";
  all.port = 0;
  ViewerServer open(all);
  open.Start(*site_);
  EXPECT_EQ(ListeningAddress(open.port()), "00000000");
  // Bound to every address, a request for another Host is answered (the user asked for it).
  EXPECT_EQ(Get(open.port(), "/scene.json", "192.0.2.7").status, 200);
}

TEST_F(ViewerServerTest, ABusyPortIsAClearError) {
  ViewerServerOptions same;
  same.port = server_->port();
  EXPECT_ERROR_MENTIONS(ViewerServer{same}, fmt::format("127.0.0.1:{}", same.port), "in use",
                        "--port");
  ViewerServerOptions bad;
  bad.port = 70000;
  EXPECT_ERROR_MENTIONS(ViewerServer{bad}, "70000", "0..65535");
  // The first server still serves.
  EXPECT_EQ(Get(server_->port(), "/scene.json").status, 200);
}

TEST_F(ViewerServerTest, StopsAndReleasesThePort) {
  const int port = server_->port();
  server_->Stop();
  server_->Stop();  // idempotent
  ViewerServerOptions same;
  same.port = port;
  ViewerServer again(same);
  again.Start(*site_);
  EXPECT_EQ(Get(port, "/scene.json").status, 200);
}

}  // namespace
}  // namespace rgbds::viewer
