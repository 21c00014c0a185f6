// Chart rendering on the raster canvas.
#include <algorithm>
#include <cmath>

#include "internal.hpp"

namespace reloc::plot {
namespace {

// Liang-Barsky: clips segment to [x0,x1]x[y0,y1]; false when nothing is left.
bool clip_segment(double& ax, double& ay, double& bx, double& by, double x0, double y0, double x1,
                  double y1) {
  double t0 = 0, t1 = 1;
  const double dx = bx - ax, dy = by - ay;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {ax - x0, x1 - ax, ay - y0, y1 - ay};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
    } else {
      const double t = q[i] / p[i];
      if (p[i] < 0) t0 = std::max(t0, t);
      else t1 = std::min(t1, t);
    }
  }
  if (t0 > t1) return false;
  const double nax = ax + t0 * dx, nay = ay + t0 * dy;
  bx = ax + t1 * dx, by = ay + t1 * dy;
  ax = nax, ay = nay;
  return true;
}

void draw_series(Canvas& c, const detail::ChartLayout& L, const Series& s) {
  const std::size_t n = std::min(s.x.size(), s.y.size());
  if (s.style != SeriesStyle::kDots) {
    for (std::size_t i = 1; i < n; ++i) {
      double ax = s.x[i - 1], ay = s.y[i - 1], bx = s.x[i], by = s.y[i];
      if (!std::isfinite(ax) || !std::isfinite(ay) || !std::isfinite(bx) || !std::isfinite(by))
        continue;
      if (!clip_segment(ax, ay, bx, by, L.x_min, L.y_min, L.x_max, L.y_max)) continue;
      c.line(L.px(ax), L.py(ay), L.px(bx), L.py(by), s.color, s.line_width);
    }
  }
  if (s.style != SeriesStyle::kLine) {
    for (std::size_t i = 0; i < n; ++i) {
      const double x = s.x[i], y = s.y[i];
      if (!std::isfinite(x) || !std::isfinite(y) || x < L.x_min || x > L.x_max || y < L.y_min ||
          y > L.y_max)
        continue;
      const Rgb col = i < s.point_colors.size() ? s.point_colors[i] : s.color;
      c.dot(L.px(x), L.py(y), s.dot_radius, col);
    }
  }
}

template <class ToPixel>
void draw_y_ticks(Canvas& c, const Rect& plot, const std::vector<double>& ticks, double step,
                  const ToPixel& py, bool grid) {
  for (double t : ticks) {
    const int y = int(std::lround(py(t)));
    if (grid) c.fill_rect(plot.x + 1, y, plot.x + plot.w - 1, y, kLightGrey);
    c.fill_rect(plot.x - 5, y, plot.x - 1, y, kBlack);
    const std::string lab = tick_label(t, step);
    c.text(plot.x - 8 - Canvas::text_width(lab), y - 3, lab, kBlack);
  }
}

}  // namespace

void draw_chart(Canvas& c, const Rect& vp, const Chart& chart) {
  const auto L = detail::layout_chart(chart, vp, false);
  const Rect& p = L.plot;
  auto py = [&L](double y) { return L.py(y); };
  draw_y_ticks(c, p, L.y_ticks, L.y_step, py, chart.grid);
  for (double t : L.x_ticks) {
    const int x = int(std::lround(L.px(t)));
    if (chart.grid) c.fill_rect(x, p.y + 1, x, p.y + p.h - 1, kLightGrey);
    c.fill_rect(x, p.y + p.h + 1, x, p.y + p.h + 5, kBlack);
    const std::string lab = tick_label(t, L.x_step);
    c.text(x - Canvas::text_width(lab) / 2, p.y + p.h + 9, lab, kBlack);
  }
  for (const auto& s : chart.series) draw_series(c, L, s);
  c.rect(p.x, p.y, p.x + p.w, p.y + p.h, kBlack);

  if (chart.colorbar_max && L.colorbar.w > 0) {
    const Rect& b = L.colorbar;
    const double vmax = *chart.colorbar_max;
    for (int y = 0; y <= b.h; ++y)
      c.fill_rect(b.x, b.y + b.h - y, b.x + b.w, b.y + b.h - y, heat_color(vmax * y / b.h, vmax));
    c.rect(b.x, b.y, b.x + b.w, b.y + b.h, kBlack);
    const auto ticks = nice_ticks(0, vmax, 5);
    const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
    for (double t : ticks) {
      const int y = int(std::lround(b.y + b.h - t / vmax * b.h));
      c.fill_rect(b.x + b.w + 1, y, b.x + b.w + 4, y, kBlack);
      c.text(b.x + b.w + 7, y - 3, tick_label(t, step), kBlack);
    }
  }
}

Canvas render_chart(const Chart& chart, int width, int height) {
  Canvas c(width, height);
  draw_chart(c, {0, 0, width, height}, chart);
  return c;
}

void save_chart_png(const std::string& path, const Chart& chart, int width, int height) {
  write_png(path, render_chart(chart, width, height));
}

void draw_bar_chart(Canvas& c, const Rect& vp, const BarChart& chart) {
  const auto L = detail::layout_bars(chart, vp, false);
  const Rect& p = L.plot;
  auto py = [&L](double y) { return L.py(y); };
  draw_y_ticks(c, p, L.y_ticks, L.y_step, py, true);
  const std::size_t ns = chart.values.size(), nc = chart.categories.size();
  for (std::size_t s = 0; s < ns; ++s)
    for (std::size_t k = 0; k < nc && k < chart.values[s].size(); ++k) {
      const double v = chart.values[s][k];
      if (!std::isfinite(v)) continue;
      const double x = L.bar_x(s, k, ns, nc), w = L.bar_w(ns, nc);
      c.fill_rect(int(std::lround(x)), int(std::lround(L.py(std::max(v, 0.0)))),
                  int(std::lround(x + w)) - 1, p.y + p.h, detail::bar_color(chart, s));
    }
  c.rect(p.x, p.y, p.x + p.w, p.y + p.h, kBlack);
}

void save_bar_chart_png(const std::string& path, const BarChart& chart, int width, int height) {
  Canvas c(width, height);
  draw_bar_chart(c, {0, 0, width, height}, chart);
  write_png(path, c);
}

}  // namespace reloc::plot
