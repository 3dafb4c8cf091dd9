#include "service/report/svg_plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "solver/core/fnv.hpp"
#include "solver/io/xdmf.hpp"

namespace boxdem::report {

namespace {

constexpr std::array<const char*, 8> kPalette = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                                 "#9467bd", "#8c564b", "#e377c2", "#17becf"};

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
};

// A data range turned into an axis range: forced ends kept, a degenerate range widened so that
// a constant series still gets an axis, a little air left at free ends.
Range axis_range(Range r, std::optional<double> force_lo, std::optional<double> force_hi) {
  if (r.empty()) r = {0.0, 1.0};
  if (force_lo) r.lo = *force_lo;
  if (force_hi) r.hi = *force_hi;
  if (r.hi - r.lo <= 1e-12 * std::max(1.0, std::abs(r.hi))) {
    const double pad = r.hi == 0 ? 1.0 : 0.1 * std::abs(r.hi);
    if (!force_lo) r.lo -= pad;
    if (!force_hi) r.hi += pad;
    if (r.hi <= r.lo) r.hi = r.lo + 1.0;
  }
  const double air = 0.04 * (r.hi - r.lo);
  if (!force_lo) r.lo -= air;
  if (!force_hi) r.hi += air;
  return r;
}

std::string coord(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

bool finite_point(const Series& s, std::size_t i) {
  return i < s.x.size() && i < s.y.size() && std::isfinite(s.x[i]) && std::isfinite(s.y[i]);
}

std::size_t drawn_count(const Series& s) {
  std::size_t n = 0;
  if (s.style == Series::Style::kSegments) {
    for (std::size_t i = 0; i + 1 < s.x.size(); i += 2) {
      n += finite_point(s, i) && finite_point(s, i + 1) ? 1 : 0;
    }
    return n;
  }
  for (std::size_t i = 0; i < s.x.size(); ++i) n += finite_point(s, i) ? 1 : 0;
  return n;
}

}  // namespace

Series make_series(std::string label, std::vector<double> x, std::vector<double> y,
                   Series::Style style) {
  Series s;
  s.label = std::move(label);
  s.x = std::move(x);
  s.y = std::move(y);
  s.style = style;
  return s;
}

const char* palette_colour(std::size_t k) {
  return kPalette[k % kPalette.size()];
}

std::string xml_escape(std::string_view text) {
  // Names and warnings are shown, not stored: a control character is dropped rather than
  // refused (io::xml_escape refuses it, as a file must not silently change).
  std::string kept;
  kept.reserve(text.size());
  for (char c : text) {
    if (static_cast<unsigned char>(c) >= 0x20 || c == '\t' || c == '\n') kept += c;
  }
  return io::xml_escape(kept);
}

std::string format_number(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  if (v == 0) return "0";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", std::clamp(digits, 1, 17), v);
  std::string s = buf;
  // %g leaves "1e+06"; shorten the exponent for axes.
  if (const auto e = s.find("e+0"); e != std::string::npos) s.erase(e + 1, 2);
  if (const auto e = s.find("e-0"); e != std::string::npos) s.erase(e + 2, 1);
  return s;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi) || hi <= lo || target < 1) return ticks;
  const double raw = (hi - lo) / target;
  const int e = static_cast<int>(std::floor(std::log10(raw)));
  // A tick is n * m * 10^e; dividing by an exact power of ten (e < 0) rounds once, so 0.6 comes
  // out as 0.6 and not 3 * 0.2.
  const double pow10 = std::pow(10.0, std::abs(e));
  auto value = [&](double units) { return e < 0 ? units / pow10 : units * pow10; };
  double m = 1;
  for (double candidate : {1.0, 2.0, 5.0, 10.0}) {
    m = candidate;
    if (value(m) >= raw) break;
  }
  const double step = value(m);
  const double first = std::ceil(lo / step - 1e-9);
  for (int i = 0; i <= 100; ++i) {
    double t = value((first + i) * m);
    if (t > hi + 1e-9 * step) break;
    if (std::abs(t) < 1e-12 * step) t = 0;  // no "-0" at the origin
    ticks.push_back(t);
  }
  return ticks;
}

std::string render_svg(const Figure& fig, int width, int height) {
  const double left = 72, right = 18, top = 34, bottom = 48;
  const double pw = width - left - right, ph = height - top - bottom;

  Range xr, yr;
  for (const Series& s : fig.series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!finite_point(s, i)) continue;
      xr.add(s.x[i]);
      const double e = i < s.y_err.size() && std::isfinite(s.y_err[i]) ? s.y_err[i] : 0.0;
      yr.add(s.y[i] - e);
      yr.add(s.y[i] + e);
    }
  }
  const bool has_data = !xr.empty();
  xr = axis_range(xr, fig.x_min, fig.x_max);
  yr = axis_range(yr, fig.y_min, fig.y_max);
  if (fig.equal_aspect) {
    // Widen the axis with the finer scale so one metre is as long on both.
    const double sx = pw / (xr.hi - xr.lo), sy = ph / (yr.hi - yr.lo);
    if (sx > sy) {
      const double grow = (pw / sy - (xr.hi - xr.lo)) / 2;
      xr.lo -= grow;
      xr.hi += grow;
    } else {
      const double grow = (ph / sx - (yr.hi - yr.lo)) / 2;
      yr.lo -= grow;
      yr.hi += grow;
    }
  }
  auto px = [&](double x) { return left + (x - xr.lo) / (xr.hi - xr.lo) * pw; };
  auto py = [&](double y) { return top + ph - (y - yr.lo) / (yr.hi - yr.lo) * ph; };

  // Legend rows and notes below the axes; the SVG grows to hold them.
  std::vector<const Series*> legend;
  for (const Series& s : fig.series) {
    if (!s.label.empty()) legend.push_back(&s);
  }
  std::size_t longest = 0;
  for (const Series* s : legend)
    longest = std::max(longest, std::min<std::size_t>(s->label.size(), 40));
  // About 7 px a character at 12 px sans-serif, plus the swatch.
  const double column = std::clamp(7.0 * static_cast<double>(longest) + 36.0, 110.0, pw);
  const int per_row = std::max(1, static_cast<int>(pw / column));
  const int legend_rows = (static_cast<int>(legend.size()) + per_row - 1) / per_row;
  const double legend_top = height + 4;
  const double notes_top = legend_top + legend_rows * 18 + 6;
  const int total_height =
      static_cast<int>(notes_top + static_cast<double>(fig.notes.size()) * 16 + 6);

  Fnv1a h;
  h.add_bytes(fig.id.data(), fig.id.size());
  h.add_bytes(fig.title.data(), fig.title.size());
  const std::string clip = "clip-" + fig.id + "-" + std::to_string(h.value() % 1000000);

  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\""
    << total_height << "\" viewBox=\"0 0 " << width << " " << total_height
    << "\" font-family=\"sans-serif\" font-size=\"12\" data-figure=\"" << xml_escape(fig.id)
    << "\">\n";
  o << "<title>" << xml_escape(fig.title) << "</title>\n";
  o << "<rect width=\"" << width << "\" height=\"" << total_height << "\" fill=\"#ffffff\"/>\n";
  o << "<text x=\"" << width / 2 << "\" y=\"20\" text-anchor=\"middle\" font-size=\"14\" "
    << "font-weight=\"bold\">" << xml_escape(fig.title) << "</text>\n";
  o << "<defs><clipPath id=\"" << clip << "\"><rect x=\"" << coord(left) << "\" y=\"" << coord(top)
    << "\" width=\"" << coord(pw) << "\" height=\"" << coord(ph) << "\"/></clipPath></defs>\n";

  // Grid and ticks.
  o << "<g class=\"axes\" stroke=\"#dddddd\" stroke-width=\"1\">\n";
  std::vector<double> xt = nice_ticks(xr.lo, xr.hi, 7), yt = nice_ticks(yr.lo, yr.hi, 6);
  if (fig.integer_x) {
    std::erase_if(xt, [](double t) { return std::abs(t - std::round(t)) > 1e-9; });
    if (xt.empty()) {
      for (double t = std::ceil(xr.lo); t <= xr.hi; t += 1) xt.push_back(t);
    }
  }
  for (double t : xt) {
    o << "<line x1=\"" << coord(px(t)) << "\" y1=\"" << coord(top) << "\" x2=\"" << coord(px(t))
      << "\" y2=\"" << coord(top + ph) << "\"/>\n";
  }
  for (double t : yt) {
    o << "<line x1=\"" << coord(left) << "\" y1=\"" << coord(py(t)) << "\" x2=\""
      << coord(left + pw) << "\" y2=\"" << coord(py(t)) << "\"/>\n";
  }
  o << "</g>\n<g class=\"ticks\" fill=\"#333333\">\n";
  for (double t : xt) {
    o << "<text x=\"" << coord(px(t)) << "\" y=\"" << coord(top + ph + 16)
      << "\" text-anchor=\"middle\">" << format_number(t) << "</text>\n";
  }
  for (double t : yt) {
    o << "<text x=\"" << coord(left - 6) << "\" y=\"" << coord(py(t) + 4)
      << "\" text-anchor=\"end\">" << format_number(t) << "</text>\n";
  }
  o << "</g>\n";
  o << "<rect x=\"" << coord(left) << "\" y=\"" << coord(top) << "\" width=\"" << coord(pw)
    << "\" height=\"" << coord(ph) << "\" fill=\"none\" stroke=\"#333333\"/>\n";
  o << "<text x=\"" << coord(left + pw / 2) << "\" y=\"" << coord(top + ph + 36)
    << "\" text-anchor=\"middle\">" << xml_escape(fig.x_label) << "</text>\n";
  o << "<text transform=\"translate(16 " << coord(top + ph / 2)
    << ") rotate(-90)\" text-anchor=\"middle\">" << xml_escape(fig.y_label) << "</text>\n";
  if (!has_data) {
    o << "<text x=\"" << coord(left + pw / 2) << "\" y=\"" << coord(top + ph / 2)
      << "\" text-anchor=\"middle\" fill=\"#888888\">no data</text>\n";
  }

  // Series, clipped to the plot area.
  std::size_t palette_at = 0;
  std::vector<std::string> colours;
  for (const Series& s : fig.series) {
    colours.push_back(s.colour.empty() ? palette_colour(palette_at++) : s.colour);
  }
  o << "<g clip-path=\"url(#" << clip << ")\">\n";
  for (std::size_t k = 0; k < fig.series.size(); ++k) {
    const Series& s = fig.series[k];
    const std::string& c = colours[k];
    o << "<g class=\"series\" data-label=\"" << xml_escape(s.label) << "\" data-points=\""
      << drawn_count(s) << "\"";
    if (s.opacity < 1) o << " opacity=\"" << format_number(s.opacity, 3) << "\"";
    o << ">\n";
    const std::string dash = s.dashed ? " stroke-dasharray=\"5 3\"" : "";
    if (s.style == Series::Style::kSegments) {
      for (std::size_t i = 0; i + 1 < s.x.size(); i += 2) {
        if (!finite_point(s, i) || !finite_point(s, i + 1)) continue;
        const double w = i / 2 < s.weight.size() ? std::clamp(s.weight[i / 2], 0.0, 1.0) : 1.0;
        o << "<line x1=\"" << coord(px(s.x[i])) << "\" y1=\"" << coord(py(s.y[i])) << "\" x2=\""
          << coord(px(s.x[i + 1])) << "\" y2=\"" << coord(py(s.y[i + 1])) << "\" stroke=\"" << c
          << "\" stroke-width=\"" << format_number(0.3 + 4.5 * w, 3) << "\"/>\n";
      }
      o << "</g>\n";
      continue;
    }
    const bool line = s.style == Series::Style::kLine || s.style == Series::Style::kLineMarkers;
    const bool markers =
        s.style == Series::Style::kMarkers || s.style == Series::Style::kLineMarkers;
    if (line) {
      std::string pts;
      auto flush = [&] {
        if (pts.empty()) return;
        o << "<polyline fill=\"none\" stroke=\"" << c << "\" stroke-width=\""
          << format_number(s.stroke_width, 3) << "\"" << dash << " points=\"" << pts << "\"/>\n";
        pts.clear();
      };
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!finite_point(s, i)) {
          flush();
          continue;
        }
        if (!pts.empty()) pts += ' ';
        pts += coord(px(s.x[i])) + "," + coord(py(s.y[i]));
      }
      flush();
    }
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!finite_point(s, i)) continue;
      if (i < s.y_err.size() && std::isfinite(s.y_err[i]) && s.y_err[i] > 0) {
        const double x = px(s.x[i]), y0 = py(s.y[i] - s.y_err[i]), y1 = py(s.y[i] + s.y_err[i]);
        o << "<path fill=\"none\" stroke=\"" << c << "\" stroke-width=\"1.2\" d=\"M" << coord(x)
          << " " << coord(y0) << "V" << coord(y1) << "M" << coord(x - 4) << " " << coord(y0)
          << "h8M" << coord(x - 4) << " " << coord(y1) << "h8\"/>\n";
      }
      if (markers) {
        o << "<circle cx=\"" << coord(px(s.x[i])) << "\" cy=\"" << coord(py(s.y[i]))
          << "\" r=\"3\" fill=\"" << c << "\"/>\n";
      }
    }
    o << "</g>\n";
  }
  o << "</g>\n";

  // Legend, then notes.
  for (std::size_t k = 0; k < legend.size(); ++k) {
    const Series& s = *legend[k];
    const auto at = static_cast<std::size_t>(&s - fig.series.data());
    const double x = left + static_cast<double>(k % per_row) * column;
    const double y = legend_top + static_cast<double>(k / per_row) * 18 + 9;
    o << "<line x1=\"" << coord(x) << "\" y1=\"" << coord(y) << "\" x2=\"" << coord(x + 18)
      << "\" y2=\"" << coord(y) << "\" stroke=\"" << colours[at] << "\" stroke-width=\"3\""
      << (s.dashed ? " stroke-dasharray=\"5 3\"" : "") << "/>\n";
    std::string label = s.label;
    if (label.size() > 40) label = label.substr(0, 39) + "...";
    o << "<text x=\"" << coord(x + 24) << "\" y=\"" << coord(y + 4) << "\">" << xml_escape(label)
      << "</text>\n";
  }
  for (std::size_t k = 0; k < fig.notes.size(); ++k) {
    o << "<text class=\"note\" x=\"8\" y=\"" << coord(notes_top + static_cast<double>(k) * 16 + 10)
      << "\" fill=\"#555555\" font-size=\"11\">" << xml_escape(fig.notes[k]) << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace boxdem::report
