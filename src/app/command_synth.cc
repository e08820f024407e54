#include <cstdio>

#include <fmt/format.h>

#include "commands.h"
#include "rgbds/synth/synthetic_sequence.h"

namespace rgbds::app {

Action RegisterSynthCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "synth", "Render the synthetic RGB-D + semantic sequence (the embedded default)");
  auto out_dir = std::make_shared<std::string>();
  auto options = std::make_shared<SyntheticOptions>();
  command->add_option("--out", *out_dir, "Output folder (Semantic-NeRF Replica layout)")
      ->required();
  command->add_option("--frames", options->frames, "Number of frames")->capture_default_str();
  command->add_option("--width", options->width, "Image width")->capture_default_str();
  command->add_option("--height", options->height, "Image height")->capture_default_str();
  command->add_option("--fx", options->fx, "Focal length in pixels (default: width / 2)");
  command->add_option("--fy", options->fy, "Focal length in pixels (default: --fx or width / 2)");
  command->add_option("--cx", options->cx, "Principal point (default: the image centre)");
  command->add_option("--cy", options->cy, "Principal point (default: the image centre)");
  command->add_option("--textures", options->textures, "Texture style: blocky, smooth or soft")
      ->capture_default_str();
  command->add_option("--seed", options->seed, "Scene and noise seed")->capture_default_str();
  command->add_option("--fps", options->fps, "Frame rate (timestamps = index / fps)")
      ->capture_default_str();
  command
      ->add_option("--threads", options->threads,
                   "Rendering threads (0 = all cores; the output does not depend on it)")
      ->capture_default_str();
  command->add_flag("--noise", options->noise, "Kinect-like depth noise and holes, image noise");
  return [out_dir, options]() {
    std::optional<ProgressMeter> progress;
    const SyntheticStats stats =
        GenerateSyntheticSequence(*out_dir, *options, [&progress](int done, int total) {
          if (!progress) progress.emplace("synth", static_cast<std::size_t>(total));
          progress->Update(static_cast<std::size_t>(done));
        });
    fmt::print("synth: wrote {} frames of {}x{} to {} in {:.1f} s ({:.2f} frames/s)\n",
               stats.frames, options->width, options->height, *out_dir, stats.seconds,
               stats.frames_per_second);
    return 0;
  };
}

}  // namespace rgbds::app
