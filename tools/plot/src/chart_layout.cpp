// Axis ranges, ticks and margins shared by the PNG and SVG renderers.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "internal.hpp"

namespace reloc::plot {

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo <= 0) return {lo};
  const double raw = (hi - lo) / std::max(target, 1);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double step = (norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10) * mag;
  std::vector<double> ticks;
  const double eps = step * 1e-9;
  for (double k = std::ceil((lo - eps) / step); k * step <= hi + eps && ticks.size() < 1000; ++k) {
    const double v = k * step;
    ticks.push_back(std::abs(v) < eps ? 0.0 : v);
  }
  return ticks;
}

std::string tick_label(double value, double step) {
  char buf[32];
  if (!std::isfinite(value)) return "";
  if (std::abs(value) < std::abs(step) * 1e-9) value = 0;
  const double a = std::abs(value);
  if (a >= 1e6 || (a > 0 && a < 1e-4)) {
    std::snprintf(buf, sizeof(buf), "%.2g", value);
    return buf;
  }
  int decimals = 0;
  if (step > 0 && std::isfinite(step)) decimals = std::clamp(int(-std::floor(std::log10(step) + 1e-9)), 0, 6);
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  return buf;
}

Series line_series(std::vector<double> x, std::vector<double> y, Rgb color, std::string label,
                   double width) {
  Series s;
  s.x = std::move(x), s.y = std::move(y), s.color = color, s.label = std::move(label);
  s.style = SeriesStyle::kLine, s.line_width = width;
  return s;
}

Series scatter_series(std::vector<double> x, std::vector<double> y, Rgb color, std::string label,
                      double radius) {
  Series s;
  s.x = std::move(x), s.y = std::move(y), s.color = color, s.label = std::move(label);
  s.style = SeriesStyle::kDots, s.dot_radius = radius;
  return s;
}

Series heat_scatter_series(std::vector<double> x, std::vector<double> y,
                           const std::vector<double>& values, double vmax, std::string label,
                           double radius) {
  Series s = scatter_series(std::move(x), std::move(y), heat_color(0, vmax), std::move(label), radius);
  s.point_colors.reserve(values.size());
  for (double v : values) s.point_colors.push_back(heat_color(v, vmax));
  return s;
}

namespace detail {
namespace {

void data_range(const Chart& chart, bool use_x, double& lo, double& hi) {
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  for (const auto& s : chart.series) {
    const auto& v = use_x ? s.x : s.y;
    const auto& o = use_x ? s.y : s.x;
    for (std::size_t i = 0; i < v.size() && i < o.size(); ++i)
      if (std::isfinite(v[i]) && std::isfinite(o[i])) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
  }
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  if (hi - lo <= 0) {
    const double pad = std::max(std::abs(lo) * 0.1, 0.5);
    lo -= pad, hi += pad;
  } else {
    const double pad = (hi - lo) * 0.03;
    lo -= pad, hi += pad;
  }
}

double tick_step(const std::vector<double>& t) { return t.size() >= 2 ? t[1] - t[0] : 1.0; }

int max_label_width(const std::vector<double>& ticks, double step) {
  int w = 0;
  for (double t : ticks) w = std::max(w, Canvas::text_width(tick_label(t, step)));
  return w;
}

}  // namespace

ChartLayout layout_chart(const Chart& chart, const Rect& vp, bool with_text) {
  ChartLayout L;
  data_range(chart, true, L.x_min, L.x_max);
  data_range(chart, false, L.y_min, L.y_max);
  if (chart.x_min) L.x_min = *chart.x_min;
  if (chart.x_max) L.x_max = *chart.x_max;
  if (chart.y_min) L.y_min = *chart.y_min;
  if (chart.y_max) L.y_max = *chart.y_max;
  if (!(L.x_max > L.x_min)) L.x_max = L.x_min + 1;
  if (!(L.y_max > L.y_min)) L.y_max = L.y_min + 1;

  // Margins: tick numbers (the y labels' width is estimated from a first tick pass).
  auto yt = nice_ticks(L.y_min, L.y_max, chart.target_ticks);
  const int left = max_label_width(yt, tick_step(yt)) + 12 + (with_text ? 22 : 0);
  const int bottom = Canvas::text_height() + 14 + (with_text ? 20 : 0);
  const int top = with_text && !chart.title.empty() ? 28 : 10;
  int right = 12;
  if (chart.colorbar_max) right += 56;
  L.plot = {vp.x + left, vp.y + top, std::max(vp.w - left - right, 10), std::max(vp.h - top - bottom, 10)};
  if (chart.colorbar_max)
    L.colorbar = {L.plot.x + L.plot.w + 14, L.plot.y, 12, L.plot.h};

  if (chart.equal_aspect) {
    // Grow the range of the axis with spare pixels so both axes have the same metres/pixel.
    const double sx = L.plot.w / (L.x_max - L.x_min), sy = L.plot.h / (L.y_max - L.y_min);
    if (sx > sy) {
      const double half = 0.5 * L.plot.w / sy, c = 0.5 * (L.x_min + L.x_max);
      L.x_min = c - half, L.x_max = c + half;
    } else {
      const double half = 0.5 * L.plot.h / sx, c = 0.5 * (L.y_min + L.y_max);
      L.y_min = c - half, L.y_max = c + half;
    }
  }
  L.x_ticks = nice_ticks(L.x_min, L.x_max, chart.target_ticks);
  L.y_ticks = nice_ticks(L.y_min, L.y_max, chart.target_ticks);
  L.x_step = tick_step(L.x_ticks);
  L.y_step = tick_step(L.y_ticks);
  return L;
}

BarLayout layout_bars(const BarChart& chart, const Rect& vp, bool with_text) {
  BarLayout L;
  double hi = 0;
  for (const auto& s : chart.values)
    for (double v : s)
      if (std::isfinite(v)) hi = std::max(hi, v);
  L.y_max = hi > 0 ? hi * 1.1 : 1.0;
  L.y_ticks = nice_ticks(0, L.y_max, 5);
  L.y_step = tick_step(L.y_ticks);
  const int left = max_label_width(L.y_ticks, L.y_step) + 12 + (with_text ? 22 : 0);
  const int bottom = with_text ? 40 : 10;
  const int top = with_text ? 28 + 16 * int((chart.series_labels.size() + 3) / 4) : 10;
  L.plot = {vp.x + left, vp.y + top, std::max(vp.w - left - 12, 10), std::max(vp.h - top - bottom, 10)};
  return L;
}

double BarLayout::bar_w(std::size_t n_series, std::size_t n_cat) const {
  const double group = double(plot.w) / double(std::max<std::size_t>(n_cat, 1));
  return group * 0.8 / double(std::max<std::size_t>(n_series, 1));
}

double BarLayout::bar_x(std::size_t s, std::size_t c, std::size_t n_series, std::size_t n_cat) const {
  const double group = double(plot.w) / double(std::max<std::size_t>(n_cat, 1));
  return plot.x + c * group + group * 0.1 + s * bar_w(n_series, n_cat);
}

Rgb bar_color(const BarChart& chart, std::size_t s) {
  return s < chart.colors.size() ? chart.colors[s] : palette(s);
}

}  // namespace detail
}  // namespace reloc::plot
