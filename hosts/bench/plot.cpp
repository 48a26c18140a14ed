#include "plot.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace vantage::bench {
namespace {

constexpr double kWidth = 460, kHeight = 340, kLeft = 70, kRight = 20, kTop = 40, kBottom = 50;
const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

void chart(std::ostringstream& o, const Chart& c, double x_offset) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = 0, y0 = x0, y1 = 0;
  for (const auto& s : c.series)
    for (const auto& [x, y] : s.points) {
      if (x <= 0 || y <= 0) continue;
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
  if (!(x1 > 0)) return;
  // Whole decades around the data.
  const double lx0 = std::floor(std::log10(x0)), lx1 = std::max(lx0 + 1, std::ceil(std::log10(x1)));
  const double ly0 = std::floor(std::log10(y0)), ly1 = std::max(ly0 + 1, std::ceil(std::log10(y1)));
  const double w = kWidth - kLeft - kRight, h = kHeight - kTop - kBottom;
  auto px = [&](double x) { return x_offset + kLeft + (std::log10(x) - lx0) / (lx1 - lx0) * w; };
  auto py = [&](double y) { return kTop + h - (std::log10(y) - ly0) / (ly1 - ly0) * h; };
  o << "<text x='" << x_offset + kWidth / 2 << "' y='22' text-anchor='middle' font-size='14'>" << escape(c.title)
    << "</text>\n";
  o << "<rect x='" << x_offset + kLeft << "' y='" << kTop << "' width='" << w << "' height='" << h
    << "' fill='none' stroke='#444'/>\n";
  for (double d = lx0; d <= lx1; ++d) {
    const double x = px(std::pow(10, d));
    o << "<line x1='" << x << "' y1='" << kTop << "' x2='" << x << "' y2='" << kTop + h << "' stroke='#ddd'/>\n"
      << "<text x='" << x << "' y='" << kTop + h + 16 << "' text-anchor='middle' font-size='11'>" << std::pow(10, d)
      << "</text>\n";
  }
  for (double d = ly0; d <= ly1; ++d) {
    const double y = py(std::pow(10, d));
    o << "<line x1='" << x_offset + kLeft << "' y1='" << y << "' x2='" << x_offset + kLeft + w << "' y2='" << y
      << "' stroke='#ddd'/>\n"
      << "<text x='" << x_offset + kLeft - 6 << "' y='" << y + 4 << "' text-anchor='end' font-size='11'>"
      << std::pow(10, d) << "</text>\n";
  }
  o << "<text x='" << x_offset + kLeft + w / 2 << "' y='" << kHeight - 12 << "' text-anchor='middle' font-size='12'>"
    << escape(c.x_label) << "</text>\n"
    << "<text transform='translate(" << x_offset + 16 << "," << kTop + h / 2
    << ") rotate(-90)' text-anchor='middle' font-size='12'>" << escape(c.y_label) << "</text>\n";
  for (std::size_t i = 0; i < c.series.size(); ++i) {
    const auto& s = c.series[i];
    const char* colour = kColours[i % (sizeof kColours / sizeof *kColours)];
    std::ostringstream path;
    bool first = true;
    for (const auto& [x, y] : s.points) {
      if (x <= 0 || y <= 0) continue;
      path << (first ? "M" : " L") << px(x) << " " << py(y);
      first = false;
      o << "<circle cx='" << px(x) << "' cy='" << py(y) << "' r='3' fill='" << colour << "'/>\n";
    }
    if (!first) o << "<path d='" << path.str() << "' fill='none' stroke='" << colour << "' stroke-width='2'/>\n";
    const double ly = kTop + 14 + 16.0 * static_cast<double>(i);
    o << "<text x='" << x_offset + kLeft + 8 << "' y='" << ly << "' font-size='11' fill='" << colour << "'>"
      << escape(s.label) << "</text>\n";
  }
}

}  // namespace

std::string svg(const std::vector<Chart>& charts) {
  std::ostringstream o;
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << kWidth * static_cast<double>(charts.size())
    << "' height='" << kHeight << "' font-family='sans-serif'>\n<rect width='100%' height='100%' fill='white'/>\n";
  for (std::size_t i = 0; i < charts.size(); ++i) chart(o, charts[i], kWidth * static_cast<double>(i));
  o << "</svg>\n";
  return o.str();
}

}  // namespace vantage::bench
