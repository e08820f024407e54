#include <csignal>
#include <filesystem>
#include <optional>
#include <string>

#include <pthread.h>

#include <fmt/format.h>

#include "commands.h"
#include "rgbds/core/error.h"
#include "rgbds/core/settings.h"
#include "rgbds/viewer/viewer_server.h"
#include "rgbds/viewer/viewer_site.h"

namespace rgbds::app {
namespace {

struct ViewArguments {
  std::string run_dir;
  std::string export_dir;
  viewer::ViewerServerOptions server;
  DatasetArguments dataset;
};

std::string Megabytes(std::uintmax_t bytes) {
  return fmt::format("{:.1f} MB", static_cast<double>(bytes) / 1e6);
}

int RunView(const ViewArguments& arguments) {
  // Checked before the (seconds-long) conversion of a large map.
  RGBDS_CHECK(arguments.server.port >= 0 && arguments.server.port <= 65535,
              "--port is {}, expected 0..65535", arguments.server.port);
  // Bound first: a port in use fails at once, not after the conversion of a large map.
  std::optional<viewer::ViewerServer> server;
  if (arguments.export_dir.empty()) server.emplace(arguments.server);
  std::optional<Settings> settings;
  viewer::ViewerSiteOptions options;
  options.dataset_dir = arguments.dataset.dataset_dir;
  if (!arguments.dataset.config_path.empty()) {
    settings = LoadSettings(arguments.dataset.config_path);
    options.settings = &*settings;
  }
  std::string layout = arguments.dataset.layout;
  if (layout == "auto" && settings) layout = settings->dataset.layout;
  options.layout = ParseLayout(layout);

  const viewer::ViewerSite site = viewer::ViewerSite::Build(arguments.run_dir, options);
  for (const std::string& warning : site.warnings()) fmt::print(stderr, "warning: {}\n", warning);
  const nlohmann::json& scene = site.scene();
  fmt::print("view: {} Gaussians, {} keyframes, {} sparse points\n",
             scene["gaussians"]["count"].get<std::size_t>(), scene["keyframes"].size(),
             scene["points"].is_null() ? 0 : scene["points"]["count"].get<std::size_t>());

  if (!arguments.export_dir.empty()) {
    site.Export(arguments.export_dir);
    const std::uintmax_t bytes = FolderBytes(arguments.export_dir);
    fmt::print(
        "view: wrote {} files ({}) to {}; serve that folder with any web server, e.g. "
        "`python3 -m http.server -d {}`, and open its index.html (browsers do not run the "
        "page's modules from file://)\n",
        site.Paths().size(), Megabytes(bytes), arguments.export_dir, arguments.export_dir);
    return 0;
  }

  // SIGINT / SIGTERM are taken by sigwait below, not by a handler: blocked here, before the
  // server's threads start, so that every thread inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  server->Start(site);
  const bool loopback = viewer::IsLoopbackHost(arguments.server.host);
  std::string address = server->url();
  if (arguments.server.host == "0.0.0.0" || arguments.server.host == "::") {
    address = fmt::format("http://<this machine's address>:{}/", server->port());
  }
  fmt::print("view: serving {} at {}  ({}; Ctrl-C stops)\n", arguments.run_dir, address,
             loopback ? "loopback only: this machine's browsers"
                      : "reachable from the network: anyone who can reach this port reads the map");
  std::fflush(stdout);
  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  server->Stop();
  fmt::print("view: stopped ({}) after {} requests\n",
             signal_number == SIGINT ? "SIGINT" : "SIGTERM", server->requests());
  return 0;
}

}  // namespace

Action RegisterViewCommand(CLI::App& app) {
  auto arguments = std::make_shared<ViewArguments>();
  CLI::App* command = app.add_subcommand(
      "view",
      "Show a run folder in the browser: the Gaussian map (RGB or semantic), the trajectory and "
      "ground truth, keyframe frusta, the sparse map and each keyframe's image beside the map's "
      "render. Serves a local page (loopback only unless --host) or writes it as static files "
      "(--export)");
  command->add_option("run", arguments->run_dir, "Run folder (the output of `run` or `map`)")
      ->required();
  command->add_option("--port", arguments->server.port, "Port to serve on (0: any free port)")
      ->capture_default_str();
  command
      ->add_option("--host", arguments->server.host,
                   "Address to listen on; the default serves this machine only, 0.0.0.0 the "
                   "network")
      ->capture_default_str();
  command->add_option("--export", arguments->export_dir,
                      "Write the viewer as a folder of static files (the map as .splat) instead "
                      "of serving it; replaces an earlier export, refuses any other folder");
  arguments->dataset.AddTo(*command, /*dataset_required=*/false);
  command->get_option("--dataset")
      ->description(
          "The run's dataset, for keyframe images and ground truth (default: the one "
          "the run recorded in map/source.json, when it still exists)");
  return [arguments] { return RunView(*arguments); };
}

}  // namespace rgbds::app
