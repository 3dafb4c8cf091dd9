// Figures as self-contained SVG: the one drawing routine behind `boxdem plot` and the service's
// web page, so that a figure looks the same in a browser and in a folder of files. Pure
// functions of their inputs; no file or network access.
//
// The SVG uses presentation attributes only (no <style>, no style="..."), so a page can inline it
// under a Content-Security-Policy without 'unsafe-inline', and every text it carries (titles,
// labels, notes: some are user-supplied job names) is XML-escaped here.
#pragma once
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace boxdem::report {

struct Series {
  enum class Style {
    kLine,         // a polyline; a non-finite y breaks it
    kMarkers,      // one circle a point
    kLineMarkers,  // both
    kSegments,     // x and y hold segment ends pairwise: (x[2i], y[2i]) to (x[2i+1], y[2i+1])
  };
  std::string label;
  std::vector<double> x, y;
  Style style = Style::kLineMarkers;
  // kSegments: each segment's relative width in [0, 1] (e.g. force / max force); empty: 1.
  std::vector<double> weight;
  // Symmetric error bars (e.g. one standard deviation), one per point; empty: none.
  std::vector<double> y_err;
  std::string colour;  // "#rrggbb"; empty: the palette's next colour
  double stroke_width = 1.8;
  bool dashed = false;
  double opacity = 1.0;
};

struct Figure {
  std::string id;  // file and URL name: lower case, digits and '_' only
  std::string title, x_label, y_label;
  std::vector<Series> series;
  std::vector<std::string> notes;                    // printed under the plot, one line each
  bool equal_aspect = false;                         // same scale on both axes (geometry views)
  bool integer_x = false;                            // ticks on whole numbers only (cycle counts)
  std::optional<double> x_min, x_max, y_min, y_max;  // forced bounds; else from the data
};

// A series from its data, for the common case of no weights, error bars or styling.
Series make_series(std::string label, std::vector<double> x, std::vector<double> y,
                   Series::Style style = Series::Style::kLineMarkers);

// The k-th colour of the palette that series without a colour of their own get, in order.
const char* palette_colour(std::size_t k);

// Round tick values ("1, 2, 5 x 10^k" steps) covering [lo, hi] with about `target` ticks.
std::vector<double> nice_ticks(double lo, double hi, int target);

// The SVG document of `fig`, `width` x `height` pixels (notes add height below). Each series is
// a <g class="series"> carrying data-label and data-points (its count of finite points, or of
// segments), so a test or a browser check can count what was drawn without parsing paths.
std::string render_svg(const Figure& fig, int width = 720, int height = 420);

// &, <, >, " and ' as entities; control characters other than tab/newline dropped (XML 1.0
// cannot carry them).
std::string xml_escape(std::string_view text);

// A short, stable number format for axes and tables: up to `digits` significant digits, no
// trailing zeros, "-" for non-finite values.
std::string format_number(double v, int digits = 4);

}  // namespace boxdem::report
