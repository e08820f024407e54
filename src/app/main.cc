#include <cstdio>
#include <exception>
#include <map>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "commands.h"
#include "rgbds/core/error.h"
#include "rgbds/core/logging.h"

int main(int argc, char** argv) {
  CLI::App app{
      "RGBDS-SLAM: RGB-D semantic dense SLAM with a multi-level Gaussian map.\n"
      "Run `rgbds_slam <command> --help` for the options of a command."};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "debug, info, warning, error or off")
      ->check(CLI::IsMember({"debug", "info", "warning", "error", "off"}));

  std::map<const CLI::App*, rgbds::app::Action> actions;
  for (const auto& register_command :
       {rgbds::app::RegisterSynthCommand, rgbds::app::RegisterEvalCommand,
        rgbds::app::RegisterInfoCommand, rgbds::app::RegisterDevicesCommand,
        rgbds::app::RegisterRenderCommand, rgbds::app::RegisterMapCommand,
        rgbds::app::RegisterTrackCommand, rgbds::app::RegisterRunCommand,
        rgbds::app::RegisterTableCommand, rgbds::app::RegisterViewCommand,
        rgbds::app::RegisterVocabCommand}) {
    rgbds::app::Action action = register_command(app);
    actions[app.get_subcommands({}).back()] = std::move(action);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error);
  }

  const std::map<std::string, rgbds::LogLevel> levels = {{"debug", rgbds::LogLevel::kDebug},
                                                         {"info", rgbds::LogLevel::kInfo},
                                                         {"warning", rgbds::LogLevel::kWarning},
                                                         {"error", rgbds::LogLevel::kError},
                                                         {"off", rgbds::LogLevel::kOff}};
  rgbds::SetLogLevel(levels.at(log_level));

  try {
    for (const CLI::App* command : app.get_subcommands()) {
      return actions.at(command)();
    }
  } catch (const rgbds::Error& error) {
    fmt::print(stderr, "rgbds_slam: error: {}\n", error.what());
    return 1;
  } catch (const std::exception& error) {
    fmt::print(stderr, "rgbds_slam: internal error: {}\n", error.what());
    return 2;
  }
  return 1;
}
