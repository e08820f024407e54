#include <memory>
#include <string>

#include "commands.h"
#include "rgbds/eval/run_evaluation.h"

namespace rgbds::app {

Action RegisterEvalCommand(CLI::App& app) {
  CLI::App* command = app.add_subcommand(
      "eval",
      "Evaluate a run folder against the dataset's ground truth (writes metrics.json and "
      "report.html)");
  auto run_dir = std::make_shared<std::string>();
  auto arguments = std::make_shared<DatasetArguments>();
  auto evaluation = std::make_shared<EvaluationArguments>();
  command->add_option("--run", *run_dir, "Run folder holding trajectory.txt (and renders/)")
      ->required();
  arguments->AddTo(*command);
  evaluation->AddTo(*command);
  return [run_dir, arguments, evaluation]() {
    const RunFolder run = RunFolder::Read(*run_dir);
    std::optional<Settings> settings;
    const std::unique_ptr<Dataset> dataset = arguments->Open(&settings);
    EvaluateAndPrint(run, *dataset, evaluation->Options(settings));
    return 0;
  };
}

}  // namespace rgbds::app
