#pragma once

#include <string>
#include <vector>

namespace rgbds {

// One curve of a plot.
struct PlotSeries {
  std::string label;        // legend text; empty = not in the legend
  std::string colour;       // CSS colour, e.g. "#1f77b4"
  std::vector<double> x;    // [N]
  std::vector<double> y;    // [N]; a non-finite x or y breaks the line there
  bool markers = false;     // a dot at every point instead of a line
  bool dashed = false;      // a dashed line
  double line_width = 1.6;  // pixels
};

struct PlotOptions {
  std::string title;    // the accessible name of the figure (aria-label)
  std::string x_label;  // axis titles, with their units
  std::string y_label;
  int width = 560;  // pixels
  int height = 300;
  // One unit as long on both axes (a map seen from above); otherwise each axis spans its data.
  bool equal_aspect = false;
  // An axis starts at 0 when all its values are positive (times, counts, errors).
  bool x_from_zero = false;
  bool y_from_zero = false;
  // The y axis spans at least this much, so that noise about a constant (an error of 1e-9 cm)
  // is not blown up to fill the plot.
  double min_y_span = 0.0;
};

// An inline SVG element (for an HTML page; no namespace declaration, no external resources) with
// axes, ticks, axis titles, a legend and the series. Every text is HTML-escaped. Empty when no
// series has a finite point.
std::string SvgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options);

}  // namespace rgbds
