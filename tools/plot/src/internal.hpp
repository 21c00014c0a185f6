#pragma once
// Shared between the PNG and SVG chart renderers: one layout so both pictures agree.
#include <array>
#include <cstdint>
#include <vector>

#include "reloc/plot/plot.hpp"

namespace reloc::plot::detail {

// 7 rows of 5 bits (bit 4 = leftmost column) for the tick-number glyphs; nullptr when the
// character has no glyph.
const std::array<uint8_t, 7>* glyph(char c);

struct ChartLayout {
  Rect plot;  // the data area inside the viewport, in pixels
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;
  std::vector<double> x_ticks, y_ticks;
  double x_step = 1, y_step = 1;
  Rect colorbar;  // w == 0 when there is none
  double px(double x) const { return plot.x + (x - x_min) / (x_max - x_min) * plot.w; }
  double py(double y) const { return plot.y + plot.h - (y - y_min) / (y_max - y_min) * plot.h; }
};
// `with_text` reserves room for title/axis labels/legend (SVG); PNG only needs tick numbers.
ChartLayout layout_chart(const Chart& chart, const Rect& viewport, bool with_text);

struct BarLayout {
  Rect plot;
  double y_max = 1;
  std::vector<double> y_ticks;
  double y_step = 1;
  double py(double y) const { return plot.y + plot.h - y / y_max * plot.h; }
  // Left edge and width of bar (series s, category c).
  double bar_x(std::size_t s, std::size_t c, std::size_t n_series, std::size_t n_cat) const;
  double bar_w(std::size_t n_series, std::size_t n_cat) const;
};
BarLayout layout_bars(const BarChart& chart, const Rect& viewport, bool with_text);
Rgb bar_color(const BarChart& chart, std::size_t s);

}  // namespace reloc::plot::detail
