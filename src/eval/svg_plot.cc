#include "svg_plot.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "html_text.h"

namespace rgbds {
namespace {

constexpr double kMarginLeft = 64.0;
constexpr double kMarginRight = 16.0;
constexpr double kMarginTop = 28.0;
constexpr double kMarginBottom = 44.0;
constexpr int kTargetTicks = 6;

struct Range {
  double low = std::numeric_limits<double>::infinity();
  double high = -std::numeric_limits<double>::infinity();

  void Add(double value) {
    low = std::min(low, value);
    high = std::max(high, value);
  }
  bool empty() const { return !(low <= high); }
  double span() const { return high - low; }
};

// 1, 2 or 5 times a power of ten, near `rough`.
double NiceStep(double rough) {
  const double power = std::pow(10.0, std::floor(std::log10(rough)));
  const double mantissa = rough / power;
  if (mantissa < 1.5) return power;
  if (mantissa < 3.5) return 2.0 * power;
  if (mantissa < 7.5) return 5.0 * power;
  return 10.0 * power;
}

// A range that a plot can show: a single value (or none) gets a unit around it.
Range Widened(Range range) {
  if (range.span() <= 0.0) {
    const double half = std::max(0.5, 0.05 * std::abs(range.low));
    range.low -= half;
    range.high += half;
  }
  return range;
}

Range SnappedToTicks(const Range& range, double step) {
  Range snapped;
  snapped.low = std::floor(range.low / step + 1e-9) * step;
  snapped.high = std::ceil(range.high / step - 1e-9) * step;
  return snapped;
}

// Stretches the range about its centre to `span`.
Range Stretched(const Range& range, double span) {
  const double centre = 0.5 * (range.low + range.high);
  return {centre - 0.5 * span, centre + 0.5 * span};
}

// The multiples of `step` inside the range.
std::vector<double> Ticks(const Range& range, double step) {
  std::vector<double> ticks;
  const double first = std::ceil(range.low / step - 1e-9);
  for (double k = first; k * step <= range.high + 1e-9 * step; k += 1.0) ticks.push_back(k * step);
  return ticks;
}

std::string TickLabel(double value, double step) {
  if (std::abs(value) < 1e-9 * step) return "0";  // no "-0"
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  // Very small or large steps in scientific notation, short enough for the margin.
  if (decimals > 4 || std::abs(value) >= 1e7) return fmt::format("{:.3g}", value);
  return fmt::format("{:.{}f}", value, decimals);
}

}  // namespace

std::string SvgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  Range x_range, y_range;
  for (const PlotSeries& curve : series) {
    for (std::size_t k = 0; k < std::min(curve.x.size(), curve.y.size()); ++k) {
      if (!std::isfinite(curve.x[k]) || !std::isfinite(curve.y[k])) continue;
      x_range.Add(curve.x[k]);
      y_range.Add(curve.y[k]);
    }
  }
  if (x_range.empty()) return "";
  const bool x_non_negative = x_range.low >= 0.0;
  const bool y_non_negative = y_range.low >= 0.0;
  if (options.x_from_zero && x_non_negative) x_range.low = 0.0;
  if (options.y_from_zero && y_non_negative) y_range.low = 0.0;
  if (y_range.span() < options.min_y_span) {
    y_range = y_range.low == 0.0 ? Range{0.0, options.min_y_span}
                                 : Stretched(y_range, options.min_y_span);
  }
  x_range = Widened(x_range);
  y_range = Widened(y_range);
  if (options.x_from_zero && x_non_negative) x_range.low = 0.0;
  if (options.y_from_zero && y_non_negative) y_range.low = 0.0;

  const double plot_width = options.width - kMarginLeft - kMarginRight;
  const double plot_height = options.height - kMarginTop - kMarginBottom;
  double x_step, y_step;
  if (options.equal_aspect) {
    // Some room around the data, then the shorter side stretched to the plot's proportions.
    x_range = Stretched(x_range, 1.08 * x_range.span());
    y_range = Stretched(y_range, 1.08 * y_range.span());
    const double units_per_pixel =
        std::max(x_range.span() / plot_width, y_range.span() / plot_height);
    x_range = Stretched(x_range, units_per_pixel * plot_width);
    y_range = Stretched(y_range, units_per_pixel * plot_height);
    x_step = y_step = NiceStep(std::max(x_range.span(), y_range.span()) / kTargetTicks);
  } else {
    x_step = NiceStep(x_range.span() / kTargetTicks);
    y_step = NiceStep(y_range.span() / (kTargetTicks - 1));
    x_range = SnappedToTicks(x_range, x_step);
    y_range = SnappedToTicks(y_range, y_step);
  }
  const auto to_x = [&](double x) {
    return kMarginLeft + (x - x_range.low) / x_range.span() * plot_width;
  };
  const auto to_y = [&](double y) {
    return kMarginTop + (y_range.high - y) / y_range.span() * plot_height;
  };

  std::string svg =
      fmt::format(R"(<svg class="plot" viewBox="0 0 {0} {1}" width="{0}" height="{1}" )"
                  R"(role="img" aria-label="{2}">)"
                  "\n",
                  options.width, options.height, HtmlEscape(options.title));
  svg += fmt::format(
      R"(<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" fill="#fff" stroke="#999"/>)"
      "\n",
      kMarginLeft, kMarginTop, plot_width, plot_height);
  // Grid lines and tick labels.
  for (const double tick : Ticks(x_range, x_step)) {
    const double x = to_x(tick);
    svg += fmt::format(
        R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{0:.1f}" y2="{2:.1f}" stroke="#e4e4e4"/>)"
        R"(<text x="{0:.1f}" y="{3:.1f}" text-anchor="middle">{4}</text>)"
        "\n",
        x, kMarginTop, kMarginTop + plot_height, kMarginTop + plot_height + 15,
        TickLabel(tick, x_step));
  }
  for (const double tick : Ticks(y_range, y_step)) {
    const double y = to_y(tick);
    svg += fmt::format(
        R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{2:.1f}" y2="{1:.1f}" stroke="#e4e4e4"/>)"
        R"(<text x="{3:.1f}" y="{4:.1f}" text-anchor="end">{5}</text>)"
        "\n",
        kMarginLeft, y, kMarginLeft + plot_width, kMarginLeft - 6, y + 4, TickLabel(tick, y_step));
  }
  svg += fmt::format(R"(<text x="{:.1f}" y="{:.1f}" text-anchor="middle">{}</text>)"
                     "\n",
                     kMarginLeft + 0.5 * plot_width, options.height - 8.0,
                     HtmlEscape(options.x_label));
  svg += fmt::format(
      R"svg(<text transform="translate(14 {:.1f}) rotate(-90)" text-anchor="middle">{}</text>)svg"
      "\n",
      kMarginTop + 0.5 * plot_height, HtmlEscape(options.y_label));

  // The curves, clipped to the plot area.
  svg += fmt::format(
      R"(<svg x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" viewBox="{:.1f} {:.1f} )"
      R"({:.1f} {:.1f}" overflow="hidden">)"
      "\n",
      kMarginLeft, kMarginTop, plot_width, plot_height, kMarginLeft, kMarginTop, plot_width,
      plot_height);
  for (const PlotSeries& curve : series) {
    const std::string colour = HtmlEscape(curve.colour);
    const std::size_t count = std::min(curve.x.size(), curve.y.size());
    if (curve.markers) {
      for (std::size_t k = 0; k < count; ++k) {
        if (!std::isfinite(curve.x[k]) || !std::isfinite(curve.y[k])) continue;
        svg += fmt::format(R"(<circle cx="{:.1f}" cy="{:.1f}" r="3.5" fill="{}"/>)",
                           to_x(curve.x[k]), to_y(curve.y[k]), colour);
      }
      svg += "\n";
      continue;
    }
    std::string points;
    const auto flush = [&]() {
      if (points.empty()) return;
      svg += fmt::format(
          R"(<polyline fill="none" stroke="{}" stroke-width="{:.1f}" stroke-linejoin="round"{} )"
          R"(points="{}"/>)"
          "\n",
          colour, curve.line_width, curve.dashed ? R"( stroke-dasharray="5 3")" : "", points);
      points.clear();
    };
    for (std::size_t k = 0; k < count; ++k) {
      if (!std::isfinite(curve.x[k]) || !std::isfinite(curve.y[k])) {
        flush();
        continue;
      }
      if (!points.empty()) points += ' ';
      points += fmt::format("{:.1f},{:.1f}", to_x(curve.x[k]), to_y(curve.y[k]));
    }
    flush();
  }
  svg += "</svg>\n";

  // Legend along the top edge.
  double legend_x = kMarginLeft;
  for (const PlotSeries& curve : series) {
    if (curve.label.empty()) continue;
    const std::string colour = HtmlEscape(curve.colour);
    if (curve.markers) {
      svg +=
          fmt::format(R"(<circle cx="{:.1f}" cy="14" r="3.5" fill="{}"/>)", legend_x + 9, colour);
    } else {
      svg += fmt::format(
          R"(<line x1="{:.1f}" y1="14" x2="{:.1f}" y2="14" stroke="{}" stroke-width="{:.1f}"{}/>)",
          legend_x, legend_x + 18, colour, std::max(2.0, curve.line_width),
          curve.dashed ? R"( stroke-dasharray="5 3")" : "");
    }
    svg += fmt::format(R"(<text x="{:.1f}" y="18">{}</text>)"
                       "\n",
                       legend_x + 24, HtmlEscape(curve.label));
    legend_x += 24 + 7.0 * curve.label.size() + 18;
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace rgbds
