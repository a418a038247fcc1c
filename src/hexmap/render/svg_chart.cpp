#include "hexmap/render/svg_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"

namespace hexmap::render {

namespace {

/// A coordinate in pixels, two decimals (snprintf: independent of the C++ stream locale).
std::string px(double v)
{
    char b[32];
    std::snprintf(b, sizeof b, "%.2f", v);
    return b;
}

/// A value for a label: four significant digits.
std::string value_text(double v)
{
    if (std::abs(v) < 1e-12)
        v = 0; // no "-0"
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", v);
    return b;
}

std::string escaped(const std::string& s)
{
    std::string r;
    for (char c : s) {
        switch (c) {
        case '&': r += "&amp;"; break;
        case '<': r += "&lt;"; break;
        case '>': r += "&gt;"; break;
        case '"': r += "&quot;"; break;
        default: r += c;
        }
    }
    return r;
}

/// A round tick step (1, 2 or 5 times a power of ten) giving about five ticks over `range`.
double tick_step(double range)
{
    const double raw = range / 5;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    const double n = raw / mag;
    return (n <= 1 ? 1 : n <= 2 ? 2 : n <= 5 ? 5 : 10) * mag;
}

} // namespace

std::string bar_chart_svg(const std::vector<Bar>& bars, const BarChartOptions& o)
{
    // The value range: the bars, the lines and 0, rounded out to whole ticks.
    double lo = 0, hi = 0;
    for (const Bar& b : bars)
        if (std::isfinite(b.value)) {
            lo = std::min(lo, b.value);
            hi = std::max(hi, b.value);
        }
    for (const GuideLine& l : o.lines)
        if (std::isfinite(l.value)) {
            lo = std::min(lo, l.value);
            hi = std::max(hi, l.value);
        }
    if (std::isfinite(o.y_min))
        lo = o.y_min;
    if (std::isfinite(o.y_max))
        hi = o.y_max;
    if (!(hi > lo))
        hi = lo + 1;
    const double step = tick_step(hi - lo);
    if (!std::isfinite(o.y_min))
        lo = std::floor(lo / step + 1e-9) * step;
    if (!std::isfinite(o.y_max))
        hi = std::ceil(hi * 1.08 / step - 1e-9) * step; // room for the value labels above the bars
    if (!(hi > lo))
        hi = lo + step;

    const double left = 80, right = 170, top = 70, bottom = 130, slot = 40, bar_w = 26;
    const double plot_w = std::max(300.0, slot * static_cast<double>(bars.size()));
    const double width = left + plot_w + right;
    const double height = std::max(300, o.height);
    const double plot_h = height - top - bottom;
    const auto y_of = [&](double v) { return top + plot_h * (hi - std::clamp(v, lo, hi)) / (hi - lo); };

    std::string s;
    s += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + px(width) + "\" height=\"" + px(height) +
         "\" viewBox=\"0 0 " + px(width) + " " + px(height) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
    s += "<rect x=\"0\" y=\"0\" width=\"" + px(width) + "\" height=\"" + px(height) + "\" fill=\"white\"/>\n";
    s += "<text x=\"" + px(width / 2) + "\" y=\"28\" text-anchor=\"middle\" font-size=\"16\">" + escaped(o.title) +
         "</text>\n";
    // Axis, ticks and grid.
    s += "<g stroke=\"#cccccc\" stroke-width=\"1\">\n";
    const int ticks = static_cast<int>(std::llround((hi - lo) / step));
    for (int k = 0; k <= ticks; ++k) {
        const double v = lo + k * step;
        s += "<line x1=\"" + px(left) + "\" y1=\"" + px(y_of(v)) + "\" x2=\"" + px(left + plot_w) + "\" y2=\"" +
             px(y_of(v)) + "\"/>\n";
    }
    s += "</g>\n<g text-anchor=\"end\">\n";
    for (int k = 0; k <= ticks; ++k) {
        const double v = lo + k * step;
        s += "<text x=\"" + px(left - 6) + "\" y=\"" + px(y_of(v) + 4) + "\">" + value_text(v) + "</text>\n";
    }
    s += "</g>\n";
    s += "<text transform=\"translate(20," + px(top + plot_h / 2) + ") rotate(-90)\" text-anchor=\"middle\">" +
         escaped(o.y_label) + "</text>\n";
    // Bars from the zero line (or the axis bottom when 0 is out of range).
    const double base = y_of(std::clamp(0.0, lo, hi));
    for (std::size_t i = 0; i < bars.size(); ++i) {
        const Bar& b = bars[i];
        const double cx = left + slot * (static_cast<double>(i) + 0.5);
        if (std::isfinite(b.value)) {
            const double y = y_of(b.value);
            s += "<rect x=\"" + px(cx - bar_w / 2) + "\" y=\"" + px(std::min(y, base)) + "\" width=\"" + px(bar_w) +
                 "\" height=\"" + px(std::abs(base - y)) + "\" fill=\"" + escaped(b.colour) + "\"><title>" +
                 escaped(b.label) + ": " + value_text(b.value) + "</title></rect>\n";
            const double ty = b.value >= 0 ? std::min(y, base) - 4 : std::max(y, base) + 12;
            s += "<text x=\"" + px(cx) + "\" y=\"" + px(ty) + "\" text-anchor=\"middle\" font-size=\"10\">" +
                 value_text(b.value) + "</text>\n";
        } else {
            s += "<text x=\"" + px(cx) + "\" y=\"" + px(base - 4) +
                 "\" text-anchor=\"middle\" font-size=\"10\" fill=\"#888888\">n/a</text>\n";
        }
        s += "<text transform=\"translate(" + px(cx + 4) + "," + px(top + plot_h + 10) +
             ") rotate(-50)\" text-anchor=\"end\">" + escaped(b.label) + "</text>\n";
    }
    s += "<line x1=\"" + px(left) + "\" y1=\"" + px(base) + "\" x2=\"" + px(left + plot_w) + "\" y2=\"" + px(base) +
         "\" stroke=\"black\" stroke-width=\"1\"/>\n";
    s += "<line x1=\"" + px(left) + "\" y1=\"" + px(top) + "\" x2=\"" + px(left) + "\" y2=\"" + px(top + plot_h) +
         "\" stroke=\"black\" stroke-width=\"1\"/>\n";
    for (const GuideLine& l : o.lines) {
        if (!std::isfinite(l.value))
            continue;
        const double y = y_of(l.value);
        s += "<line x1=\"" + px(left) + "\" y1=\"" + px(y) + "\" x2=\"" + px(left + plot_w) + "\" y2=\"" + px(y) +
             "\" stroke=\"" + escaped(l.colour) + "\" stroke-width=\"1.5\" stroke-dasharray=\"6,4\"/>\n";
        s += "<text x=\"" + px(left + plot_w + 6) + "\" y=\"" + px(y + 4) + "\" fill=\"" + escaped(l.colour) + "\">" +
             escaped(l.label) + "</text>\n";
    }
    // The legend in a row under the title (about 7 px per character of 12 px text).
    double lx = left;
    for (const LegendEntry& e : o.legend) {
        const double y = 50;
        s += "<rect x=\"" + px(lx) + "\" y=\"" + px(y - 10) + "\" width=\"12\" height=\"12\" fill=\"" +
             escaped(e.colour) + "\"/>\n";
        s += "<text x=\"" + px(lx + 18) + "\" y=\"" + px(y) + "\">" + escaped(e.label) + "</text>\n";
        lx += 18 + 7 * static_cast<double>(e.label.size()) + 20;
    }
    s += "</svg>\n";
    return s;
}

void write_bar_chart_svg(const std::filesystem::path& path, const std::vector<Bar>& bars,
                         const BarChartOptions& options)
{
    const std::string text = bar_chart_svg(bars, options);
    io::write_atomically(path, [&](const std::filesystem::path& tmp) {
        std::ofstream out(tmp, std::ios::binary);
        out << text;
        out.close();
        if (!out)
            throw IoError(path.string() + ": cannot write");
    });
}

} // namespace hexmap::render
