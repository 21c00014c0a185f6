#pragma once
// Small plotting library: an RGB raster canvas written as PNG (libpng), an SVG writer, colour maps
// and line/scatter/bar chart helpers. No dependency beyond libpng (kept out of this header).
//
//   reloc::plot::Chart c;
//   c.title = "loss";  c.x_label = "step";
//   c.series.push_back(reloc::plot::line_series(steps, loss, reloc::plot::palette(0), "train"));
//   reloc::plot::save_chart_png("loss.png", c, 800, 500);   // axes, ticks, tick numbers
//   reloc::plot::save_chart_svg("loss.svg", c, 800, 500);   // the same plus title/labels/legend
//
// PNG output draws tick numbers with a built-in 5x7 digit font but no words (titles, axis labels
// and legends need the SVG output).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace reloc::plot {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
  bool operator!=(const Rgb& o) const { return !(*this == o); }
};
constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kGrey{160, 160, 160};
constexpr Rgb kLightGrey{225, 225, 225};
constexpr Rgb kRed{214, 39, 40};

// Categorical colours (matplotlib's tab10), cycling.
Rgb palette(std::size_t i);
// Heat map for errors: blue (0) -> cyan -> green -> yellow -> red (>= vmax), like the paper's
// Fig. 6/7 (vmax = 5 m there). NaN maps to grey.
Rgb heat_color(double value, double vmax = 5.0);
// "#rrggbb" for SVG.
std::string to_hex(Rgb c);

// Row-major RGB8 image. Drawing clips to the canvas; coordinates are pixels with (0,0) the top-left
// pixel's centre. Lines and dots are anti-aliased (coverage blended over what is there).
class Canvas {
 public:
  Canvas(int width, int height, Rgb background = kWhite);  // throws std::invalid_argument if <= 0
  int width() const { return width_; }
  int height() const { return height_; }
  Rgb get(int x, int y) const;  // throws std::out_of_range
  void set(int x, int y, Rgb c);  // ignored outside
  void blend(int x, int y, Rgb c, double alpha);  // ignored outside
  void line(double x0, double y0, double x1, double y1, Rgb c, double width = 1.0);
  void polyline(const std::vector<double>& xs, const std::vector<double>& ys, Rgb c,
                double width = 1.0);  // NaN points break the line
  void dot(double cx, double cy, double radius, Rgb c);
  void fill_rect(int x0, int y0, int x1, int y1, Rgb c);  // inclusive corners, any order
  void rect(int x0, int y0, int x1, int y1, Rgb c);       // 1-pixel outline
  // Tick-number text: digits, '.', '-', '+', 'e', ' '; other characters draw as blanks. Returns
  // the width drawn. scale multiplies the 5x7 glyph size.
  int text(int x, int y, const std::string& s, Rgb c, int scale = 1);
  static int text_width(const std::string& s, int scale = 1);
  static int text_height(int scale = 1) { return 7 * scale; }
  const std::vector<uint8_t>& pixels() const { return px_; }

 private:
  int width_, height_;
  std::vector<uint8_t> px_;
};

// PNG IO; both throw std::runtime_error naming the file. read_png converts any PNG to RGB8.
void write_png(const std::string& path, const Canvas& canvas);
Canvas read_png(const std::string& path);

// ---- charts ----------------------------------------------------------------------------------

enum class SeriesStyle { kLine, kDots, kLineDots };

struct Series {
  std::vector<double> x, y;  // NaN entries are skipped (and break lines)
  Rgb color = kBlack;
  std::string label;  // legend text (SVG only)
  SeriesStyle style = SeriesStyle::kLine;
  double line_width = 1.5;
  double dot_radius = 2.5;
  std::vector<Rgb> point_colors;  // optional per-point dot colours (same length as x)
};
Series line_series(std::vector<double> x, std::vector<double> y, Rgb color,
                   std::string label = "", double width = 1.5);
Series scatter_series(std::vector<double> x, std::vector<double> y, Rgb color,
                      std::string label = "", double radius = 2.5);
// Dots coloured by `values` through heat_color(v, vmax).
Series heat_scatter_series(std::vector<double> x, std::vector<double> y,
                           const std::vector<double>& values, double vmax,
                           std::string label = "", double radius = 2.5);

struct Chart {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  std::optional<double> x_min, x_max, y_min, y_max;  // default: data range, padded
  bool equal_aspect = false;  // one data unit = same pixels on both axes (trajectories)
  bool grid = true;
  int target_ticks = 6;
  // Draw a vertical heat colour bar from 0 to colorbar_max on the right when set.
  std::optional<double> colorbar_max;
};

struct Rect {
  int x = 0, y = 0, w = 0, h = 0;
};

// Draws into `viewport` of an existing canvas (several charts per picture).
void draw_chart(Canvas& canvas, const Rect& viewport, const Chart& chart);
Canvas render_chart(const Chart& chart, int width, int height);
void save_chart_png(const std::string& path, const Chart& chart, int width, int height);

// Grouped bars: one group per category, one bar per series inside it. NaN values leave a gap.
struct BarChart {
  std::string title, y_label;
  std::vector<std::string> categories;
  std::vector<std::string> series_labels;
  std::vector<std::vector<double>> values;  // [series][category]
  std::vector<Rgb> colors;                  // per series; palette() when empty
};
void draw_bar_chart(Canvas& canvas, const Rect& viewport, const BarChart& chart);
void save_bar_chart_png(const std::string& path, const BarChart& chart, int width, int height);

// ---- SVG ---------------------------------------------------------------------------------------

class Svg {
 public:
  Svg(int width, int height, Rgb background = kWhite);
  void line(double x0, double y0, double x1, double y1, Rgb c, double width = 1.0);
  void polyline(const std::vector<double>& xs, const std::vector<double>& ys, Rgb c,
                double width = 1.0);  // NaN points break the line
  void circle(double cx, double cy, double r, Rgb fill);
  // fill = nullopt: outline only.
  void rect(double x, double y, double w, double h, std::optional<Rgb> fill,
            std::optional<Rgb> stroke = {});
  // anchor: "start", "middle" or "end"; rotate in degrees about (x, y).
  void text(double x, double y, const std::string& s, double size = 12, Rgb c = kBlack,
            const std::string& anchor = "start", double rotate = 0);
  // Clips everything drawn until end_clip() to the rectangle (nesting is allowed).
  void begin_clip(double x, double y, double w, double h);
  void end_clip();
  std::string str() const;
  void save(const std::string& path) const;  // throws std::runtime_error naming the file

 private:
  int width_, height_;
  int clip_ids_ = 0;
  std::string body_;
};

void draw_chart_svg(Svg& svg, const Rect& viewport, const Chart& chart);
void save_chart_svg(const std::string& path, const Chart& chart, int width, int height);
void draw_bar_chart_svg(Svg& svg, const Rect& viewport, const BarChart& chart);
void save_bar_chart_svg(const std::string& path, const BarChart& chart, int width, int height);

// "Nice" tick positions (1, 2, 5 x 10^k steps) covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);
// Shortest readable label for a tick value given the step between ticks.
std::string tick_label(double value, double step);

}  // namespace reloc::plot
