// SVG bar charts: well-formed text, one bar per value, goal lines, the same bytes every time.
#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "hexmap/render/svg_chart.h"

namespace hexmap {
namespace {

std::size_t occurrences(const std::string& s, const std::string& what)
{
    std::size_t n = 0;
    for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1))
        ++n;
    return n;
}

TEST(SvgChart, BarsLinesAndLabels)
{
    const std::vector<render::Bar> bars = {{"A", 0.5, "#2a9d8f"}, {"B<1>", 0.2, "#e9c46a"},
                                           {"C", std::nan(""), "#e76f51"}, {"D", -0.1, "#2a9d8f"}};
    render::BarChartOptions o;
    o.title = "minimum scaled Jacobian";
    o.lines = {{0.3, "goal 0.3", "#d62728"}};
    o.legend = {{"#2a9d8f", "pass"}, {"#e76f51", "failed"}};
    const std::string s = render::bar_chart_svg(bars, o);
    EXPECT_EQ(s.rfind("<?xml", 0), 0u);
    EXPECT_NE(s.find("<svg xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
    EXPECT_EQ(s.substr(s.size() - 7), "</svg>\n");
    // 3 bars with values, plus the background and 2 legend swatches.
    EXPECT_EQ(occurrences(s, "<rect"), 3u + 1u + 2u);
    EXPECT_EQ(occurrences(s, "<title>"), 3u);
    EXPECT_EQ(occurrences(s, ">n/a<"), 1u);
    EXPECT_EQ(occurrences(s, "stroke-dasharray"), 1u);
    EXPECT_NE(s.find(">goal 0.3<"), std::string::npos);
    EXPECT_NE(s.find("B&lt;1&gt;"), std::string::npos) << "labels are escaped";
    EXPECT_EQ(s.find("B<1>"), std::string::npos);
    EXPECT_EQ(s, render::bar_chart_svg(bars, o)) << "deterministic";
}

// The goal line sits where its value maps on the axis: between the bars of 0.2 and 0.5.
TEST(SvgChart, GoalLineBetweenBarsAboveAndBelowIt)
{
    render::BarChartOptions o;
    o.lines = {{0.3, "goal", "#d62728"}};
    const std::string s = render::bar_chart_svg({{"lo", 0.2, "#000001"}, {"hi", 0.5, "#000002"}}, o);
    auto bar_top = [&](const std::string& colour) {
        const std::size_t p = s.rfind("<rect", s.find(colour));
        const std::size_t y = s.find(" y=\"", p) + 4;
        return std::stod(s.substr(y));
    };
    const std::size_t l = s.find("stroke-dasharray");
    const std::size_t y1 = s.rfind("y1=\"", l) + 4;
    const double line_y = std::stod(s.substr(y1));
    EXPECT_LT(bar_top("#000002"), line_y) << "the 0.5 bar reaches above the goal (smaller y)";
    EXPECT_GT(bar_top("#000001"), line_y);
}

} // namespace
} // namespace hexmap
