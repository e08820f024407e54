#include <fmt/format.h>

#include "commands.h"

namespace rgbds::app {

Action RegisterInfoCommand(CLI::App& app) {
  CLI::App* command =
      app.add_subcommand("info", "Detect a dataset's layout and print what the reader sees");
  auto arguments = std::make_shared<DatasetArguments>();
  arguments->AddTo(*command);
  return [arguments]() {
    std::optional<Settings> settings;
    const std::unique_ptr<Dataset> dataset = arguments->Open(&settings);
    const PinholeCamera& camera = dataset->camera();
    std::size_t with_ground_truth = 0;
    for (std::size_t i = 0; i < dataset->size(); ++i) {
      with_ground_truth += dataset->ground_truth(i).has_value() ? 1 : 0;
    }
    fmt::print("dataset      {}\n", dataset->root().string());
    fmt::print("layout       {}\n", LayoutName(dataset->layout()));
    fmt::print("frames       {}\n", dataset->size());
    if (dataset->size() > 0) {
      fmt::print("time         {:.6f} .. {:.6f} s\n", dataset->timestamp(0),
                 dataset->timestamp(dataset->size() - 1));
    }
    fmt::print("camera       {}x{} fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f}{}\n", camera.width(),
               camera.height(), camera.fx(), camera.fy(), camera.cx(), camera.cy(),
               camera.distortion().IsZero() ? "" : " (distorted)");
    fmt::print("ground truth {} of {} frames\n", with_ground_truth, dataset->size());
    fmt::print("semantics    {}\n", dataset->has_semantics() ? "yes" : "no");
    return 0;
  };
}

Action RegisterDevicesCommand(CLI::App& app) {
  app.add_subcommand("devices",
                     "Print the compute devices this build can use for Gaussian mapping and "
                     "which one --device auto picks");
  return []() {
    fmt::print("cuda back-end  {}\n", CudaBackendBuilt() ? "built" : "not built");
    const int count = CudaDeviceCount();
    fmt::print("cuda devices   {}\n", count);
    if (count > 0) fmt::print("cuda device 0  {}\n", CudaDeviceDescription());
    const std::string reason = CudaUnavailableReason();
    if (!reason.empty()) fmt::print("cuda           unavailable: {}\n", reason);
    fmt::print("auto selects   {}\n",
               ComputeDeviceName(ResolveComputeDevice(ComputeDevice::kAuto)));
    return 0;
  };
}

}  // namespace rgbds::app
