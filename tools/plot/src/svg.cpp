// SVG writer and the vector versions of the charts (with title, axis labels and legend).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "internal.hpp"

namespace reloc::plot {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", std::isfinite(v) ? v : 0.0);
  return buf;
}

std::string escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += ch;
    }
  }
  return out;
}

}  // namespace

Svg::Svg(int width, int height, Rgb background) : width_(width), height_(height) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("Svg: size must be positive");
  rect(0, 0, width, height, background);
}

void Svg::line(double x0, double y0, double x1, double y1, Rgb c, double width) {
  body_ += "<line x1=\"" + num(x0) + "\" y1=\"" + num(y0) + "\" x2=\"" + num(x1) + "\" y2=\"" +
           num(y1) + "\" stroke=\"" + to_hex(c) + "\" stroke-width=\"" + num(width) + "\"/>\n";
}

void Svg::polyline(const std::vector<double>& xs, const std::vector<double>& ys, Rgb c,
                   double width) {
  const std::size_t n = std::min(xs.size(), ys.size());
  std::string pts;
  auto flush = [&] {
    if (!pts.empty())
      body_ += "<polyline fill=\"none\" stroke=\"" + to_hex(c) + "\" stroke-width=\"" + num(width) +
               "\" stroke-linejoin=\"round\" points=\"" + pts + "\"/>\n";
    pts.clear();
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(xs[i]) || !std::isfinite(ys[i])) {
      flush();
      continue;
    }
    pts += num(xs[i]) + "," + num(ys[i]) + " ";
  }
  flush();
}

void Svg::circle(double cx, double cy, double r, Rgb fill) {
  body_ += "<circle cx=\"" + num(cx) + "\" cy=\"" + num(cy) + "\" r=\"" + num(r) + "\" fill=\"" +
           to_hex(fill) + "\"/>\n";
}

void Svg::rect(double x, double y, double w, double h, std::optional<Rgb> fill,
               std::optional<Rgb> stroke) {
  body_ += "<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(w) + "\" height=\"" +
           num(h) + "\" fill=\"" + (fill ? to_hex(*fill) : std::string("none")) + "\"" +
           (stroke ? " stroke=\"" + to_hex(*stroke) + "\"" : std::string()) + "/>\n";
}

void Svg::text(double x, double y, const std::string& s, double size, Rgb c,
               const std::string& anchor, double rotate) {
  body_ += "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\" font-family=\"sans-serif\" font-size=\"" +
           num(size) + "\" fill=\"" + to_hex(c) + "\" text-anchor=\"" + escape(anchor) + "\"";
  if (rotate != 0)
    body_ += " transform=\"rotate(" + num(rotate) + " " + num(x) + " " + num(y) + ")\"";
  body_ += ">" + escape(s) + "</text>\n";
}

void Svg::begin_clip(double x, double y, double w, double h) {
  const std::string id = "clip" + std::to_string(clip_ids_++);
  body_ += "<clipPath id=\"" + id + "\"><rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" +
           num(w) + "\" height=\"" + num(h) + "\"/></clipPath>\n<g clip-path=\"url(#" + id + ")\">\n";
}

void Svg::end_clip() { body_ += "</g>\n"; }

std::string Svg::str() const {
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
         std::to_string(width_) + "\" height=\"" + std::to_string(height_) + "\" viewBox=\"0 0 " +
         std::to_string(width_) + " " + std::to_string(height_) + "\">\n" + body_ + "</svg>\n";
}

void Svg::save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f << str();
  if (!f) throw std::runtime_error(path + ": write failed");
}

void draw_chart_svg(Svg& svg, const Rect& vp, const Chart& chart) {
  const auto L = detail::layout_chart(chart, vp, true);
  const Rect& p = L.plot;
  for (double t : L.y_ticks) {
    const double y = L.py(t);
    if (chart.grid) svg.line(p.x, y, p.x + p.w, y, kLightGrey);
    svg.line(p.x - 5, y, p.x, y, kBlack);
    svg.text(p.x - 8, y + 4, tick_label(t, L.y_step), 11, kBlack, "end");
  }
  for (double t : L.x_ticks) {
    const double x = L.px(t);
    if (chart.grid) svg.line(x, p.y, x, p.y + p.h, kLightGrey);
    svg.line(x, p.y + p.h, x, p.y + p.h + 5, kBlack);
    svg.text(x, p.y + p.h + 18, tick_label(t, L.x_step), 11, kBlack, "middle");
  }
  svg.begin_clip(p.x, p.y, p.w, p.h);
  for (const auto& s : chart.series) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (s.style != SeriesStyle::kDots) {
      std::vector<double> xs(n), ys(n);
      for (std::size_t i = 0; i < n; ++i)
        xs[i] = std::isfinite(s.x[i]) ? L.px(s.x[i]) : NAN, ys[i] = std::isfinite(s.y[i]) ? L.py(s.y[i]) : NAN;
      svg.polyline(xs, ys, s.color, s.line_width);
    }
    if (s.style != SeriesStyle::kLine)
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          svg.circle(L.px(s.x[i]), L.py(s.y[i]), s.dot_radius,
                     i < s.point_colors.size() ? s.point_colors[i] : s.color);
  }
  svg.end_clip();
  svg.rect(p.x, p.y, p.w, p.h, std::nullopt, kBlack);
  if (!chart.title.empty()) svg.text(vp.x + vp.w / 2.0, vp.y + 18, chart.title, 14, kBlack, "middle");
  if (!chart.x_label.empty())
    svg.text(p.x + p.w / 2.0, p.y + p.h + 36, chart.x_label, 12, kBlack, "middle");
  if (!chart.y_label.empty())
    svg.text(vp.x + 14, p.y + p.h / 2.0, chart.y_label, 12, kBlack, "middle", -90);
  // Legend (top-left inside the plot) for labelled series.
  double ly = p.y + 16;
  for (const auto& s : chart.series) {
    if (s.label.empty()) continue;
    svg.rect(p.x + 8, ly - 9, 12, 10, s.color);
    svg.text(p.x + 24, ly, s.label, 11);
    ly += 15;
  }
  if (chart.colorbar_max && L.colorbar.w > 0) {
    const Rect& b = L.colorbar;
    const double vmax = *chart.colorbar_max;
    const int steps = 50;
    for (int i = 0; i < steps; ++i)
      svg.rect(b.x, b.y + b.h - (i + 1) * double(b.h) / steps, b.w, double(b.h) / steps + 0.5,
               heat_color(vmax * (i + 0.5) / steps, vmax));
    const auto ticks = nice_ticks(0, vmax, 5);
    const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
    for (double t : ticks)
      svg.text(b.x + b.w + 4, b.y + b.h - t / vmax * b.h + 4, tick_label(t, step), 10);
  }
}

void save_chart_svg(const std::string& path, const Chart& chart, int width, int height) {
  Svg svg(width, height);
  draw_chart_svg(svg, {0, 0, width, height}, chart);
  svg.save(path);
}

void draw_bar_chart_svg(Svg& svg, const Rect& vp, const BarChart& chart) {
  const auto L = detail::layout_bars(chart, vp, true);
  const Rect& p = L.plot;
  for (double t : L.y_ticks) {
    const double y = L.py(t);
    svg.line(p.x, y, p.x + p.w, y, kLightGrey);
    svg.text(p.x - 8, y + 4, tick_label(t, L.y_step), 11, kBlack, "end");
  }
  const std::size_t ns = chart.values.size(), nc = chart.categories.size();
  for (std::size_t s = 0; s < ns; ++s)
    for (std::size_t k = 0; k < nc && k < chart.values[s].size(); ++k) {
      const double v = chart.values[s][k];
      if (!std::isfinite(v)) continue;
      const double top = L.py(std::max(v, 0.0));
      svg.rect(L.bar_x(s, k, ns, nc), top, L.bar_w(ns, nc), p.y + p.h - top, detail::bar_color(chart, s));
    }
  for (std::size_t k = 0; k < nc; ++k)
    svg.text(L.bar_x(0, k, 1, nc) + L.bar_w(1, nc) / 2, p.y + p.h + 16, chart.categories[k], 11,
             kBlack, "middle");
  svg.line(p.x, p.y + p.h, p.x + p.w, p.y + p.h, kBlack);
  svg.line(p.x, p.y, p.x, p.y + p.h, kBlack);
  if (!chart.title.empty()) svg.text(vp.x + vp.w / 2.0, vp.y + 18, chart.title, 14, kBlack, "middle");
  if (!chart.y_label.empty())
    svg.text(vp.x + 14, p.y + p.h / 2.0, chart.y_label, 12, kBlack, "middle", -90);
  for (std::size_t s = 0; s < chart.series_labels.size(); ++s) {
    const double x = vp.x + 60 + double(s % 4) * 170, y = vp.y + 38 + double(s / 4) * 16;
    svg.rect(x, y - 9, 12, 10, detail::bar_color(chart, s));
    svg.text(x + 16, y, chart.series_labels[s], 11);
  }
}

void save_bar_chart_svg(const std::string& path, const BarChart& chart, int width, int height) {
  Svg svg(width, height);
  draw_bar_chart_svg(svg, {0, 0, width, height}, chart);
  svg.save(path);
}

}  // namespace reloc::plot
