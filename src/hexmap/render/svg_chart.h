#pragma once
/// \file svg_chart.h
/// \brief Bar charts as SVG text: no rendering library, no display, the same bytes for the same
/// input (fixed formatting, no time stamp), so they can be compared and kept under version control.

#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace hexmap::render {

/// One bar: its label under the axis, its value (NaN: no bar, "n/a" written instead) and its
/// fill colour (an SVG colour such as "#2a9d8f").
struct Bar {
    std::string label;
    double value = 0;
    std::string colour = "#4c72b0";
};

/// A horizontal line across the chart at `value` (a goal), dashed, labelled at its right end.
struct GuideLine {
    double value = 0;
    std::string label;
    std::string colour = "#d62728";
};

/// A legend entry: a colour swatch and its meaning.
struct LegendEntry {
    std::string colour;
    std::string label;
};

/// How a bar chart looks.
struct BarChartOptions {
    std::string title;
    std::string y_label;              ///< the axis title, with its unit ("mm")
    std::vector<GuideLine> lines;     ///< goal lines
    std::vector<LegendEntry> legend;  ///< drawn top right when not empty
    /// Value range of the axis; NaN: from the bars and lines (0 included, a margin added).
    double y_min = std::numeric_limits<double>::quiet_NaN();
    double y_max = std::numeric_limits<double>::quiet_NaN();
    int height = 420;                 ///< pixels; the width follows from the number of bars
};

/// \brief The SVG text of a vertical bar chart: one bar per entry, in order, with its value
/// above it, a y axis with round ticks, and the guide lines.
[[nodiscard]] std::string bar_chart_svg(const std::vector<Bar>& bars, const BarChartOptions& options);

/// \brief Writes bar_chart_svg to `path` through a temporary file.
/// \throw IoError naming the file when it cannot be written.
void write_bar_chart_svg(const std::filesystem::path& path, const std::vector<Bar>& bars,
                         const BarChartOptions& options);

} // namespace hexmap::render
