#include "rgbds/eval/html_report.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "html_text.h"
#include "report_images.h"
#include "rgbds/core/atomic_file.h"
#include "rgbds/core/error.h"
#include "rgbds/core/units.h"
#include "svg_plot.h"

namespace rgbds {
namespace {

constexpr const char* kGroundTruthColour = "#b0b0b0";
constexpr const char* kEstimateColour = "#d62728";
constexpr const char* kStartColour = "#2ca02c";
constexpr const char* kSeriesColour = "#1f77b4";
constexpr const char* kReferenceLineColour = "#ff7f0e";

constexpr const char* kStyle = R"(
body { font-family: sans-serif; font-size: 14px; color: #222; margin: 24px; max-width: 1280px; }
h1 { font-size: 22px; margin-bottom: 4px; }
h2 { font-size: 18px; border-bottom: 1px solid #ccc; padding-bottom: 4px; margin-top: 32px; }
h3 { font-size: 15px; margin: 16px 0 6px; }
.meta { color: #555; margin: 2px 0; }
.note { color: #8a5a00; background: #fff7e0; border-left: 3px solid #e0a800; padding: 6px 10px; }
table.figures { border-collapse: collapse; margin: 6px 0 12px; }
table.figures th, table.figures td { border: 1px solid #ddd; padding: 3px 8px; text-align: right; }
table.figures th { background: #f3f3f3; }
table.figures td.name, table.figures th.name { text-align: left; }
.plots { display: flex; flex-wrap: wrap; gap: 16px; }
.plots figure { margin: 0; }
svg.plot { font-size: 11px; font-family: sans-serif; background: #fafafa; }
.frames { display: flex; flex-wrap: wrap; gap: 16px 24px; }
figure.frame { margin: 0; }
figure.frame figcaption { font-weight: bold; margin-bottom: 4px; }
table.images { border-collapse: collapse; }
table.images th { font-weight: normal; color: #555; padding: 2px 6px; }
table.images td { padding: 2px; vertical-align: top; }
table.images td.missing { color: #999; text-align: center; font-style: italic; }
table.images img { display: block; image-rendering: pixelated; }
.depth-scale { display: flex; align-items: center; gap: 6px; color: #555; margin-top: 4px; }
.depth-scale span.bar { display: inline-block; width: 160px; height: 10px; }
)";

// A node of metrics.json with its dotted key (for messages); absent and null nodes are empty.
class MetricsNode {
 public:
  MetricsNode(const nlohmann::json* value, std::string key)
      : value_(value != nullptr && !value->is_null() ? value : nullptr), key_(std::move(key)) {}

  MetricsNode operator[](const std::string& key) const {
    const std::string child_key = key_.empty() ? key : key_ + "." + key;
    if (value_ == nullptr) return {nullptr, child_key};
    RGBDS_CHECK(value_->is_object(), "metrics.json: '{}' is {}, expected an object", Name(),
                Abbreviated(*value_));
    const auto found = value_->find(key);
    return {found == value_->end() ? nullptr : &*found, child_key};
  }

  bool exists() const { return value_ != nullptr; }
  const nlohmann::json& json() const { return *value_; }

  // The number here; std::nullopt when absent or null.
  std::optional<double> Number() const {
    if (value_ == nullptr) return std::nullopt;
    RGBDS_CHECK(value_->is_number(), "metrics.json: '{}' is {}, expected a number or null", Name(),
                Abbreviated(*value_));
    return value_->get<double>();
  }

  // The text here; empty when absent or null.
  std::string Text() const {
    if (value_ == nullptr) return "";
    RGBDS_CHECK(value_->is_string(), "metrics.json: '{}' is {}, expected a string", Name(),
                Abbreviated(*value_));
    return value_->get<std::string>();
  }

 private:
  std::string Name() const { return key_.empty() ? "(the whole file)" : key_; }
  static std::string Abbreviated(const nlohmann::json& value) {
    const std::string text = value.dump();
    return text.size() > 40 ? text.substr(0, 40) + "..." : text;
  }

  const nlohmann::json* value_;
  std::string key_;
};

std::string Figure(const std::optional<double>& value, int decimals) {
  if (!value || !std::isfinite(*value)) return "n/a";
  return fmt::format("{:.{}f}", *value, decimals);
}

std::string Note(const std::string& text) {
  return fmt::format("<p class=\"note\">{}</p>\n", HtmlEscape(text));
}

// One row of a two-column table of figures.
std::string FigureRow(const std::string& name, const std::string& value) {
  return fmt::format("<tr><td class=\"name\">{}</td><td>{}</td></tr>\n", HtmlEscape(name),
                     HtmlEscape(value));
}

// "ATE RMSE (cm)", "ATE mean (cm)", ...
std::string StatisticsRows(const std::string& name, const std::string& unit,
                           const MetricsNode& stats, int decimals) {
  std::string rows;
  for (const char* statistic : {"rmse", "mean", "median", "max"}) {
    const std::string label = statistic == std::string("rmse") ? "RMSE" : statistic;
    rows += FigureRow(fmt::format("{} {} ({})", name, label, unit),
                      Figure(stats[statistic].Number(), decimals));
  }
  return rows;
}

std::string TrajectoryTable(const MetricsNode& trajectory) {
  std::string html = "<h3>Trajectory</h3>\n";
  if (!trajectory.exists()) html += Note("metrics.json has no trajectory figures.");
  html +=
      "<table class=\"figures\" id=\"trajectory-figures\">\n"
      "<tr><th class=\"name\">figure</th><th>value</th></tr>\n";
  const std::optional<double> associated = trajectory["associated_poses"].Number();
  const std::optional<double> estimated = trajectory["estimated_poses"].Number();
  html += FigureRow("associated poses",
                    fmt::format("{} of {}", Figure(associated, 0), Figure(estimated, 0)));
  std::string alignment = trajectory["alignment"].Text();
  if (alignment.empty()) alignment = "n/a";
  if (alignment == "sim3") {
    alignment += fmt::format(" (scale {})", Figure(trajectory["alignment_scale"].Number(), 6));
  }
  html += FigureRow("alignment", alignment);
  html += StatisticsRows("ATE", "cm", trajectory["ate_cm"], 3);
  for (const char* key : {"rpe_frames", "rpe_distance"}) {
    const MetricsNode rpe = trajectory[key];
    std::string delta = key == std::string("rpe_frames") ? "frame delta" : "distance delta";
    const std::optional<double> delta_value = rpe["delta"].Number();
    if (delta_value) {
      delta =
          fmt::format("{:g} {}", *delta_value, rpe["delta_unit"].Text() == "m" ? "m" : "frame(s)");
    }
    html += FigureRow(fmt::format("RPE {} translation RMSE (cm)", delta),
                      Figure(rpe["translation_cm"]["rmse"].Number(), 3));
    html += FigureRow(fmt::format("RPE {} rotation RMSE (deg)", delta),
                      Figure(rpe["rotation_deg"]["rmse"].Number(), 3));
  }
  html += "</table>\n";
  return html;
}

std::string ImagesTable(const MetricsNode& metrics) {
  std::string html = "<h3>Images</h3>\n";
  const MetricsNode images = metrics["images"];
  if (!images.exists()) {
    const std::string note = metrics["images_note"].Text();
    return html + Note(note.empty() ? "metrics.json has no image figures." : note);
  }
  RGBDS_CHECK(images.json().is_object(),
              "metrics.json: 'images' is {}, expected an object of protocols",
              images.json().dump().substr(0, 40));
  html +=
      "<table class=\"figures\" id=\"image-figures\">\n<tr><th class=\"name\">protocol</th>"
      "<th>rendered frames</th><th>PSNR (dB)</th><th>PSNR valid depth (dB)</th><th>SSIM</th>"
      "<th>SSIM (3DGS)</th><th>LPIPS</th><th>depth L1 (cm)</th><th>mIoU</th>"
      "<th>pixel accuracy</th></tr>\n";
  std::vector<std::string> notes;
  for (const auto& item : images.json().items()) {
    const MetricsNode protocol = images[item.key()];
    const std::string name = HtmlEscape(item.key());
    const std::string protocol_note = protocol["note"].Text();
    if (!protocol_note.empty()) {
      html += fmt::format("<tr><td class=\"name\">{}</td><td colspan=\"9\">{}</td></tr>\n", name,
                          HtmlEscape(protocol_note));
      continue;
    }
    const MetricsNode semantic = protocol["semantic"];
    html += fmt::format("<tr><td class=\"name\">{}</td>", name);
    for (const std::string& value :
         {Figure(protocol["rendered_frames"].Number(), 0), Figure(protocol["psnr_db"].Number(), 2),
          Figure(protocol["psnr_valid_depth_db"].Number(), 2), Figure(protocol["ssim"].Number(), 4),
          Figure(protocol["ssim_3dgs"].Number(), 4), Figure(protocol["lpips"].Number(), 4),
          Figure(protocol["depth_l1_cm"].Number(), 3), Figure(semantic["miou"].Number(), 4),
          Figure(semantic["pixel_accuracy"].Number(), 4)}) {
      html += fmt::format("<td>{}</td>", HtmlEscape(value));
    }
    html += "</tr>\n";
    for (const char* key : {"psnr_note", "lpips_note"}) {
      const std::string note = protocol[key].Text();
      if (!note.empty() && std::find(notes.begin(), notes.end(), note) == notes.end()) {
        notes.push_back(note);
      }
    }
  }
  html += "</table>\n";
  for (const std::string& note : notes) html += Note(note);
  return html;
}

std::string TimingTable(const MetricsNode& timing, const RunFolder& run) {
  std::string html = "<h3>Timing</h3>\n";
  if (!timing.exists()) html += Note("metrics.json has no timing figures (no timing.json).");
  html +=
      "<table class=\"figures\" id=\"timing-figures\">\n"
      "<tr><th class=\"name\">figure</th><th>value</th></tr>\n";
  html += FigureRow("tracked frames", Figure(timing["tracked_frames"].Number(), 0));
  html += FigureRow("tracking time median (ms)", Figure(timing["tracking_ms_median"].Number(), 2));
  html += FigureRow("tracking time p95 (ms)", Figure(timing["tracking_ms_p95"].Number(), 2));
  html += FigureRow("tracking time mean (ms)", Figure(timing["tracking_ms_mean"].Number(), 2));
  html += FigureRow("tracking FPS", Figure(timing["tracking_fps"].Number(), 2));
  html += FigureRow("mapping iterations per second",
                    Figure(timing["mapping_iterations_per_second"].Number(), 1));
  html += FigureRow("mapping FPS", Figure(timing["mapping_fps"].Number(), 2));
  html += FigureRow("keyframes mapped per second",
                    Figure(timing["keyframes_mapped_per_second"].Number(), 2));
  html += FigureRow("wall time (s)", Figure(timing["wall_seconds"].Number(), 1));
  html += FigureRow("peak memory (MB)", Figure(timing["peak_memory_mb"].Number(), 0));
  std::optional<double> gaussians;
  if (run.timing() && !run.timing()->mapping_timeline.empty()) {
    gaussians = run.timing()->mapping_timeline.back().gaussians;
  }
  html += FigureRow("Gaussians (last timeline sample)", Figure(gaussians, 0));
  html += "</table>\n";
  return html;
}

std::string MetricsSection(const nlohmann::json& metrics_json, const RunFolder& run) {
  RGBDS_CHECK(metrics_json.is_null() || metrics_json.is_object(),
              "metrics.json: the file is {}, expected a JSON object of figures",
              metrics_json.dump().substr(0, 40));
  const MetricsNode metrics(&metrics_json, "");
  std::string html = "<section id=\"metrics\">\n<h2>Metrics</h2>\n";
  if (!metrics.exists() || metrics_json.empty()) {
    html += Note("No metrics were given (metrics.json was not written): every figure is n/a.");
  }
  html += TrajectoryTable(metrics["trajectory"]);
  html += ImagesTable(metrics);
  html += TimingTable(metrics["timing"], run);
  const MetricsNode warnings = metrics["warnings"];
  if (warnings.exists() && warnings.json().is_array() && !warnings.json().empty()) {
    html += "<h3>Warnings</h3>\n<ul class=\"warnings\">\n";
    for (const nlohmann::json& warning : warnings.json()) {
      html += fmt::format(
          "<li>{}</li>\n",
          HtmlEscape(warning.is_string() ? warning.get<std::string>() : warning.dump()));
    }
    html += "</ul>\n";
  }
  return html + "</section>\n";
}

std::string PlotFigure(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  const std::string svg = SvgLinePlot(series, options);
  if (svg.empty()) return Note(options.title + ": nothing to plot.");
  return fmt::format("<figure>\n<figcaption><h3>{}</h3></figcaption>\n{}</figure>\n",
                     HtmlEscape(options.title), svg);
}

std::string TrajectorySection(const RunFolder& run, const Dataset& dataset,
                              const HtmlReportOptions& options) {
  std::string html = "<section id=\"trajectory\">\n<h2>Trajectory</h2>\n";
  const Trajectory& estimate = run.trajectory();
  const Trajectory reference = dataset.ReferenceTrajectory();
  std::optional<TrajectoryEvaluation> evaluation;
  if (reference.empty()) {
    html += Note(
        "The dataset has no ground truth: the estimate is shown as it is, with no alignment and "
        "no errors.");
  } else {
    TrajectoryEvaluationOptions trajectory_options = options.trajectory;
    trajectory_options.estimate_name = (run.root() / "trajectory.txt").string();
    trajectory_options.reference_name = dataset.root().string() + " ground truth";
    try {
      evaluation = EvaluateTrajectory(estimate, reference, trajectory_options);
    } catch (const Error& error) {
      html += Note(fmt::format(
          "The estimate could not be aligned to the ground truth ({}): it is shown as it is.",
          error.what()));
    }
  }

  std::vector<Eigen::Vector3d> estimated_positions;
  for (const StampedPose& pose : estimate) {
    const Eigen::Vector3d position = pose.T_world_cam.translation();
    estimated_positions.push_back(evaluation ? evaluation->ate.alignment.Apply(position)
                                             : position);
  }
  std::vector<Eigen::Vector3d> reference_positions;
  for (const StampedPose& pose : reference) {
    reference_positions.push_back(pose.T_world_cam.translation());
  }
  // The view from above: the two axes along which the ground truth (else the estimate) extends
  // most, in axis order.
  const std::vector<Eigen::Vector3d>& extent_source =
      reference_positions.empty() ? estimated_positions : reference_positions;
  std::array<double, 3> extents{};
  for (int axis = 0; axis < 3; ++axis) {
    double low = extent_source.front()[axis], high = low;
    for (const Eigen::Vector3d& p : extent_source) {
      low = std::min(low, p[axis]);
      high = std::max(high, p[axis]);
    }
    extents[axis] = high - low;
  }
  int dropped = 0;
  for (int axis = 1; axis < 3; ++axis) {
    if (extents[axis] < extents[dropped]) dropped = axis;
  }
  const int horizontal = dropped == 0 ? 1 : 0;
  const int vertical = dropped == 2 ? 1 : 2;
  static const char* const kAxisNames[] = {"x", "y", "z"};

  const auto series_of = [&](const std::vector<Eigen::Vector3d>& positions,
                             const std::string& label, const std::string& colour) {
    PlotSeries series;
    series.label = label;
    series.colour = colour;
    for (const Eigen::Vector3d& p : positions) {
      series.x.push_back(p[horizontal]);
      series.y.push_back(p[vertical]);
    }
    return series;
  };
  std::vector<PlotSeries> top_view;
  if (!reference_positions.empty()) {
    // Wide and light under the estimate, so that both show where they coincide.
    top_view.push_back(series_of(reference_positions, "ground truth", kGroundTruthColour));
    top_view.back().line_width = 4.0;
  }
  top_view.push_back(series_of(
      estimated_positions,
      evaluation ? fmt::format("estimate ({}-aligned)", AlignmentName(options.trajectory.alignment))
                 : "estimate",
      kEstimateColour));
  PlotSeries start = series_of({estimated_positions.front()}, "start", kStartColour);
  start.markers = true;
  top_view.push_back(start);
  PlotOptions top_view_options;
  top_view_options.title = fmt::format("Trajectory from above ({}-{} plane)",
                                       kAxisNames[horizontal], kAxisNames[vertical]);
  top_view_options.x_label = fmt::format("{} (m)", kAxisNames[horizontal]);
  top_view_options.y_label = fmt::format("{} (m)", kAxisNames[vertical]);
  top_view_options.width = 560;
  top_view_options.height = 480;
  top_view_options.equal_aspect = true;
  html += "<div class=\"plots\">\n" + PlotFigure(top_view, top_view_options);

  if (evaluation) {
    const AbsoluteTrajectoryError& ate = evaluation->ate;
    PlotSeries errors;
    errors.label = "translation error";
    errors.colour = kSeriesColour;
    const double start_time = estimate[evaluation->association.front().first].timestamp;
    for (std::size_t k = 0; k < evaluation->association.size(); ++k) {
      errors.x.push_back(estimate[evaluation->association[k].first].timestamp - start_time);
      errors.y.push_back(ate.errors[k] * kCentimetresPerMetre);
    }
    PlotSeries rmse;
    rmse.label = fmt::format("RMSE {:.3f} cm", ate.translation.rmse * kCentimetresPerMetre);
    rmse.colour = kReferenceLineColour;
    rmse.dashed = true;
    rmse.x = {errors.x.front(), errors.x.back()};
    rmse.y = {ate.translation.rmse * kCentimetresPerMetre,
              ate.translation.rmse * kCentimetresPerMetre};
    PlotOptions error_options;
    error_options.title = "Translation error per frame (after alignment)";
    error_options.x_label = "time since the first frame (s)";
    error_options.y_label = "error (cm)";
    error_options.width = 560;
    error_options.height = 480;
    error_options.x_from_zero = true;
    error_options.y_from_zero = true;
    error_options.min_y_span = 0.1;  // 1 mm: a perfect estimate shows as a flat line at 0
    html += PlotFigure({errors, rmse}, error_options);
  }
  return html + "</div>\n</section>\n";
}

std::string TimingSection(const RunFolder& run) {
  std::string html = "<section id=\"timing\">\n<h2>Timing</h2>\n";
  if (!run.timing()) {
    return html + Note("The run folder has no timing.json: no timing plots.") + "</section>\n";
  }
  const RunTiming& timing = *run.timing();
  html += "<div class=\"plots\">\n";
  if (timing.tracking_ms.empty()) {
    html += Note("timing.json has no tracking_ms: no tracking-time plot.");
  } else {
    PlotSeries tracking;
    tracking.label = "tracking time";
    tracking.colour = kSeriesColour;
    for (std::size_t k = 0; k < timing.tracking_ms.size(); ++k) {
      tracking.x.push_back(static_cast<double>(k));
      tracking.y.push_back(timing.tracking_ms[k]);
    }
    PlotOptions tracking_options;
    tracking_options.title = "Tracking time per frame";
    tracking_options.x_label = "tracked frame";
    tracking_options.y_label = "time (ms)";
    tracking_options.x_from_zero = true;
    tracking_options.y_from_zero = true;
    html += PlotFigure({tracking}, tracking_options);
  }
  const std::vector<MappingTimelineSample>& timeline = timing.mapping_timeline;
  if (timeline.empty()) {
    html += Note(
        "timing.json has no mapping_timeline (written by `rgbds_slam run`): no plots of mapping "
        "speed and Gaussian count over time.");
  } else {
    PlotSeries rate;
    rate.label = "mapping iterations / s";
    rate.colour = kSeriesColour;
    for (std::size_t k = 1; k < timeline.size(); ++k) {
      const double dt = timeline[k].seconds - timeline[k - 1].seconds;
      if (dt <= 0.0) continue;
      rate.x.push_back(timeline[k].seconds);
      rate.y.push_back((timeline[k].iterations - timeline[k - 1].iterations) / dt);
    }
    PlotOptions rate_options;
    rate_options.title = "Mapping iterations per second over time";
    rate_options.x_label = "time since the start (s)";
    rate_options.y_label = "iterations / s";
    rate_options.x_from_zero = true;
    rate_options.y_from_zero = true;
    if (rate.x.empty()) {
      html += Note(
          "mapping_timeline has fewer than two samples at distinct times: no "
          "iterations-per-second plot.");
    } else {
      html += PlotFigure({rate}, rate_options);
    }
    PlotSeries gaussians;
    gaussians.label = "Gaussians";
    gaussians.colour = kEstimateColour;
    for (const MappingTimelineSample& sample : timeline) {
      gaussians.x.push_back(sample.seconds);
      gaussians.y.push_back(sample.gaussians);
    }
    PlotOptions gaussian_options;
    gaussian_options.title = "Gaussian count over time";
    gaussian_options.x_label = "time since the start (s)";
    gaussian_options.y_label = "Gaussians";
    gaussian_options.x_from_zero = true;
    gaussian_options.y_from_zero = true;
    html += PlotFigure({gaussians}, gaussian_options);
  }
  return html + "</div>\n</section>\n";
}

std::string ImageCell(const cv::Mat& rgb, const std::string& alt, const std::string& missing) {
  if (rgb.empty()) return fmt::format("<td class=\"missing\">{}</td>", HtmlEscape(missing));
  return "<td>" + InlinePngImage(rgb, alt) + "</td>";
}

std::string FrameFigure(const RunFolder& run, const Dataset& dataset, std::size_t index,
                        const HtmlReportOptions& options) {
  const FrameData frame = dataset.Load(index);
  const int width = options.max_image_width;
  const cv::Mat rendered_rgb = run.LoadRgbRender(index);
  const cv::Mat rendered_depth = run.LoadDepthRender(index, options.png_depth_factor);
  const cv::Mat rendered_semantic = run.LoadSemanticRender(index);
  const DepthRange range = ValidDepthRange(rendered_depth, frame.depth);
  const auto depth_image = [&](const cv::Mat& depth) {
    if (depth.empty()) return cv::Mat();
    return ColourMappedDepth(Downscaled(depth, width, Resampling::kNearest), range);
  };
  const auto colour_image = [&](const cv::Mat& image, Resampling resampling) {
    return image.empty() ? cv::Mat() : Downscaled(image, width, resampling);
  };
  const std::string frame_name = fmt::format("frame {}", index);
  std::string html = fmt::format(
      "<figure class=\"frame\" id=\"frame-{}\">\n<figcaption>{} (t = {:.3f} s)</figcaption>\n"
      "<table class=\"images\">\n<tr><th></th><th>RGB</th><th>depth</th><th>semantic</th></tr>\n",
      index, HtmlEscape(frame_name), dataset.timestamp(index));
  html += "<tr><th>render</th>";
  html += ImageCell(colour_image(rendered_rgb, Resampling::kArea), frame_name + " rendered RGB",
                    "no RGB render");
  html += ImageCell(depth_image(rendered_depth), frame_name + " rendered depth", "no depth render");
  html += ImageCell(colour_image(rendered_semantic, Resampling::kNearest),
                    frame_name + " rendered semantics", "no semantic render");
  html += "</tr>\n<tr><th>ground truth</th>";
  html += ImageCell(colour_image(frame.rgb, Resampling::kArea), frame_name + " ground-truth RGB",
                    "no RGB");
  html += ImageCell(depth_image(frame.depth), frame_name + " ground-truth depth", "no depth");
  html += ImageCell(colour_image(frame.semantic_rgb, Resampling::kNearest),
                    frame_name + " ground-truth semantics", "no semantics in the dataset");
  html += "</tr>\n</table>\n";
  if (range.high > 0.0) {
    std::string gradient;
    for (const std::string& colour : DepthScaleColours(9)) {
      gradient += (gradient.empty() ? "" : ", ") + colour;
    }
    html += fmt::format(
        "<div class=\"depth-scale\">depth {:.2f} m <span class=\"bar\" "
        "style=\"background: linear-gradient(to right, {});\"></span> {:.2f} m "
        "(black: no depth)</div>\n",
        range.low, gradient, range.high);
  }
  return html + "</figure>\n";
}

std::string ImagesSection(const RunFolder& run, const Dataset& dataset,
                          const HtmlReportOptions& options) {
  std::string html = "<section id=\"images\">\n<h2>Renders</h2>\n";
  if (!run.has_renders()) {
    return html + Note("The run folder has no renders/ folder: no images to show.") +
           "</section>\n";
  }
  const std::vector<std::size_t> rendered = RenderedFrames(run, dataset.size());
  if (rendered.empty()) {
    return html + Note("renders/ holds no render of a frame of this dataset.") + "</section>\n";
  }
  if (options.max_image_frames == 0) {
    return html + Note("The image grid is turned off (max_image_frames = 0).") + "</section>\n";
  }
  const std::vector<std::size_t> shown = EvenlySpaced(rendered, options.max_image_frames);
  html += fmt::format(
      "<p class=\"meta\">{} of the {} rendered frames, evenly spaced; renders above, the "
      "dataset below; depth on one colour scale per frame.</p>\n",
      shown.size(), rendered.size());
  html += "<div class=\"frames\">\n";
  for (std::size_t index : shown) html += FrameFigure(run, dataset, index, options);
  return html + "</div>\n</section>\n";
}

}  // namespace

void HtmlReportOptions::Check() const {
  RGBDS_CHECK(max_image_width >= 16,
              "HTML report: max_image_width is {} pixels, expected at least 16", max_image_width);
  RGBDS_CHECK(png_depth_factor > 0.0,
              "HTML report: png_depth_factor is {}, expected a positive value per metre",
              png_depth_factor);
  trajectory.Check();
}

std::string BuildHtmlReport(const RunFolder& run, const Dataset& dataset,
                            const nlohmann::json& metrics, const HtmlReportOptions& options) {
  options.Check();
  const std::string title =
      options.title.empty() ? "RGBDS-SLAM run " + run.root().filename().string() : options.title;
  std::string html = fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      // Nothing but the page itself: a reference to anything outside would be blocked (and
      // logged by the browser), so the page shows the same offline as online.
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
      "img-src data:; style-src 'unsafe-inline'\">\n"
      "<title>{0}</title>\n<style>{1}</style>\n</head>\n<body>\n<h1>{0}</h1>\n",
      HtmlEscape(title), kStyle);
  html += fmt::format("<p class=\"meta\">run folder: {}</p>\n", HtmlEscape(run.root().string()));
  html += fmt::format("<p class=\"meta\">dataset: {} ({}, {} frames)</p>\n",
                      HtmlEscape(dataset.root().string()), HtmlEscape(LayoutName(dataset.layout())),
                      dataset.size());
  html += MetricsSection(metrics, run);
  html += TrajectorySection(run, dataset, options);
  html += TimingSection(run);
  html += ImagesSection(run, dataset, options);
  return html + "</body>\n</html>\n";
}

void WriteHtmlReport(const RunFolder& run, const Dataset& dataset, const nlohmann::json& metrics,
                     const HtmlReportOptions& options, const std::filesystem::path& out_file) {
  const std::string html = BuildHtmlReport(run, dataset, metrics, options);
  WriteFileAtomically(out_file, [&](std::ostream& file) { file << html; });
}

}  // namespace rgbds
