#include "reloc/eval/plots.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "reloc/plot/plot.hpp"

namespace reloc::eval {
namespace {

namespace pl = reloc::plot;

std::string svg_path(const std::string& png) {
  const auto dot = png.rfind('.');
  return (dot == std::string::npos ? png : png.substr(0, dot)) + ".svg";
}

pl::Chart trajectory_chart(const std::string& title, const std::vector<QueryEval>& qs,
                           const Sequence& gt, double vmax) {
  pl::Chart c;
  c.title = title;
  c.x_label = "x (m)";
  c.y_label = "y (m)";
  c.equal_aspect = true;
  c.colorbar_max = vmax;
  std::vector<double> gx, gy;
  for (const auto& p : gt.poses) gx.push_back(p.translation().x()), gy.push_back(p.translation().y());
  c.series.push_back(pl::line_series(gx, gy, pl::kGrey, "ground truth", 2.0));
  std::vector<double> ex, ey, err, fx, fy;
  for (const auto& q : qs) {
    if (q.failed) {
      fx.push_back(q.gt_position.x()), fy.push_back(q.gt_position.y());
    } else {
      ex.push_back(q.est_position.x()), ey.push_back(q.est_position.y());
      err.push_back(q.t_err);
    }
  }
  c.series.push_back(pl::heat_scatter_series(ex, ey, err, vmax, "estimate (error, m)", 2.5));
  if (!fx.empty()) c.series.push_back(pl::scatter_series(fx, fy, pl::kBlack, "failure", 2.0));
  return c;
}

pl::Chart error_chart(const std::string& title, const std::vector<QueryEval>& qs, bool rotation) {
  pl::Chart c;
  c.title = title;
  c.x_label = "scan index";
  c.y_label = rotation ? "rotation error (deg)" : "translation error (m)";
  c.y_min = 0;
  std::vector<double> x, y, fx, fy;
  for (const auto& q : qs) {
    x.push_back(q.index);
    y.push_back(rotation ? q.r_err : q.t_err);  // NaN for failures breaks the line
    if (q.failed) fx.push_back(q.index), fy.push_back(0.0);
  }
  auto s = pl::line_series(x, y, rotation ? pl::palette(1) : pl::palette(0), c.y_label, 1.2);
  s.style = pl::SeriesStyle::kLineDots;
  s.dot_radius = 1.5;
  c.series.push_back(std::move(s));
  if (!fx.empty()) c.series.push_back(pl::scatter_series(fx, fy, pl::kRed, "failure", 2.5));
  return c;
}

std::vector<pl::BarChart> class_bars(const std::vector<std::string>& methods,
                                     const std::vector<std::vector<ClassStats>>& stats) {
  pl::BarChart err, inl;
  err.title = "median regression error by class";
  err.y_label = "m";
  inl.title = "inlier ratio by class";
  inl.y_label = "%";
  for (const auto& s : stats)
    for (const auto& c : s)
      if (c.name != "all" &&
          std::find(err.categories.begin(), err.categories.end(), c.name) == err.categories.end())
        err.categories.push_back(c.name);
  inl.categories = err.categories;
  err.series_labels = inl.series_labels = methods;
  for (const auto& s : stats) {
    std::vector<double> e, r;
    for (const auto& cat : err.categories) {
      auto it = std::find_if(s.begin(), s.end(), [&](const ClassStats& c) { return c.name == cat; });
      const bool has = it != s.end() && it->count > 0;
      e.push_back(has ? it->median_error : std::numeric_limits<double>::quiet_NaN());
      r.push_back(has ? 100.0 * it->inlier_ratio : std::numeric_limits<double>::quiet_NaN());
    }
    err.values.push_back(e);
    inl.values.push_back(r);
  }
  return {err, inl};
}

}  // namespace

std::string slug(const std::string& name) {
  std::string out;
  for (char c : name) {
    if (std::isalnum(static_cast<unsigned char>(c))) out += char(std::tolower(static_cast<unsigned char>(c)));
    else if (c == '-' || c == '_') out += c;
    else if (!out.empty() && out.back() != '_') out += '_';
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  return out.empty() ? "unnamed" : out;
}

void plot_trajectory(const std::string& png_path, const std::string& title,
                     const std::vector<QueryEval>& queries, const Sequence& gt,
                     const PlotOptions& opt) {
  const auto chart = trajectory_chart(title, queries, gt, opt.vmax);
  pl::save_chart_png(png_path, chart, opt.width, opt.height);
  if (opt.svg) pl::save_chart_svg(svg_path(png_path), chart, opt.width, opt.height);
}

void plot_errors_over_time(const std::string& png_path, const std::string& title,
                           const std::vector<QueryEval>& queries, const PlotOptions& opt) {
  const auto top = error_chart(title, queries, false), bottom = error_chart("", queries, true);
  const int h1 = opt.height / 2;
  pl::Canvas c(opt.width, opt.height);
  pl::draw_chart(c, {0, 0, opt.width, h1}, top);
  pl::draw_chart(c, {0, h1, opt.width, opt.height - h1}, bottom);
  pl::write_png(png_path, c);
  if (opt.svg) {
    pl::Svg svg(opt.width, opt.height);
    pl::draw_chart_svg(svg, {0, 0, opt.width, h1}, top);
    pl::draw_chart_svg(svg, {0, h1, opt.width, opt.height - h1}, bottom);
    svg.save(svg_path(png_path));
  }
}

void plot_per_class(const std::string& png_path, const std::vector<std::string>& methods,
                    const std::vector<std::vector<ClassStats>>& stats, const PlotOptions& opt) {
  const auto bars = class_bars(methods, stats);
  const int w1 = opt.width / 2;
  pl::Canvas c(opt.width, opt.height);
  pl::draw_bar_chart(c, {0, 0, w1, opt.height}, bars[0]);
  pl::draw_bar_chart(c, {w1, 0, opt.width - w1, opt.height}, bars[1]);
  pl::write_png(png_path, c);
  if (opt.svg) {
    pl::Svg svg(opt.width, opt.height);
    pl::draw_bar_chart_svg(svg, {0, 0, w1, opt.height}, bars[0]);
    pl::draw_bar_chart_svg(svg, {w1, 0, opt.width - w1, opt.height}, bars[1]);
    svg.save(svg_path(png_path));
  }
}

}  // namespace reloc::eval
