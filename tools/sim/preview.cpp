// Top-down preview of a plan: roads, buildings shaded by height, walls, vegetation, poles, parked
// cars, and the traversals (train in blues, test in reds, dashed) with a start marker each.
// Optionally overlays one simulated scan (points in the world frame, coloured by class).
// The picture is a list of shapes rendered either to SVG or (".png") with the rasteriser.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "generate.hpp"
#include "raster.hpp"

namespace reloc::sim {
namespace {

struct Shape {
  enum Kind { kPolygon, kDisc, kPolyline } kind = kPolygon;
  std::vector<Eigen::Vector2d> pts;  // world metres (disc: centre)
  double r = 0;                      // disc radius (m) / line width (px)
  Rgb c;
  double alpha = 1;
  bool dashed = false;
};

Rgb class_colour(PointClass cls) {
  switch (cls) {
    case PointClass::kGround: return {150, 150, 150};
    case PointClass::kBuilding: return {200, 120, 40};
    case PointClass::kVegetation: return {40, 160, 40};
    case PointClass::kPole: return {20, 20, 20};
    case PointClass::kParkedCar: return {60, 120, 220};
    case PointClass::kMovingCar: return {230, 20, 20};
    case PointClass::kPedestrian: return {230, 0, 200};
    case PointClass::kWall: return {90, 60, 40};
    default: return {0, 0, 0};
  }
}

void add_prim(std::vector<Shape>& out, const Primitive& p, Rgb c, double alpha) {
  Shape s;
  s.c = c;
  s.alpha = alpha;
  if (p.type == PrimType::kBox) {
    for (int k = 0; k < 4; ++k) {
      const double u = (k == 0 || k == 3) ? -p.h.x() : p.h.x();
      const double w = (k < 2) ? -p.h.y() : p.h.y();
      s.pts.emplace_back(p.c.x() + p.cos_yaw * u - p.sin_yaw * w, p.c.y() + p.sin_yaw * u + p.cos_yaw * w);
    }
  } else {
    s.kind = Shape::kDisc;
    s.pts.emplace_back(p.c.x(), p.c.y());
    s.r = p.h.x();
  }
  out.push_back(s);
}

std::string css(Rgb c) {
  return "rgb(" + std::to_string(c.r) + "," + std::to_string(c.g) + "," + std::to_string(c.b) + ")";
}

}  // namespace

void write_preview(const Plan& plan, const std::string& path, const Scan* scan, const Pose* scan_pose) {
  const World& w = plan.world;
  std::vector<Shape> shapes;
  const auto rect = [&](double x0, double y0, double x1, double y1, Rgb c) {
    Shape s;
    s.pts = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
    s.c = c;
    shapes.push_back(s);
  };
  rect(w.x_min, w.y_min, w.x_max, w.y_max, {230, 226, 216});
  for (const Road& r : w.ground.roads()) {
    if (r.along_x) rect(w.x_min, r.centre - r.half_width, w.x_max, r.centre + r.half_width, {138, 138, 138});
    else rect(r.centre - r.half_width, w.y_min, r.centre + r.half_width, w.y_max, {138, 138, 138});
  }
  const int first_parking_group = w.parking.empty() ? 0 : w.parking.front().group;
  for (const Primitive& p : w.prims) {
    if (p.group >= 0 && p.cls == PointClass::kVegetation) continue;
    if (p.cls == PointClass::kParkedCar && (p.group - first_parking_group) % 2 != 0) continue;
    Rgb c = class_colour(p.cls);
    if (p.cls == PointClass::kBuilding) {  // darker = taller
      const double rel = std::clamp((p.hi().z() - w.ground.height(p.c.x(), p.c.y())) / 30.0, 0.0, 1.0);
      const int v = static_cast<int>(215 - 130 * rel);
      c = {static_cast<uint8_t>(v + 25), static_cast<uint8_t>(v), static_cast<uint8_t>(v - 35)};
    }
    add_prim(shapes, p, c, p.cls == PointClass::kParkedCar ? 0.6 : 0.95);
  }
  for (const Primitive& p : w.prims)
    if (p.cls == PointClass::kVegetation && p.group == 0) add_prim(shapes, p, {47, 125, 50}, 0.55);

  static const Rgb kTrain[] = {{31, 79, 209}, {43, 140, 190}, {106, 81, 163}, {8, 81, 156}, {65, 182, 196}};
  static const Rgb kTest[] = {{215, 48, 31}, {252, 141, 89}, {179, 0, 0}, {231, 41, 138}, {247, 104, 161}};
  int ntr = 0, nte = 0;
  std::vector<std::pair<std::string, Rgb>> legend;
  for (const Drive& d : plan.drives) {
    const bool train = d.spec.role == "train";
    const Rgb col = train ? kTrain[ntr++ % 5] : kTest[nte++ % 5];
    Shape line;
    line.kind = Shape::kPolyline;
    line.c = col;
    line.r = 2.0;
    line.alpha = 0.85;
    line.dashed = !train;
    for (const Pose& p : d.poses) line.pts.emplace_back(p.translation().x(), p.translation().y());
    shapes.push_back(line);
    Shape start;
    start.kind = Shape::kDisc;
    start.pts = {line.pts.front()};
    start.r = std::clamp(0.004 * (w.x_max - w.x_min), 0.3, 1.6);  // metres: a site is small
    start.c = col;
    shapes.push_back(start);
    std::ostringstream label;
    label << d.spec.name << " (" << route_kind_name(d.spec.kind) << ", " << static_cast<int>(d.length) << " m)";
    legend.emplace_back(label.str(), col);
  }
  double vx0 = w.x_min, vy0 = w.y_min, vx1 = w.x_max, vy1 = w.y_max;
  if (scan && scan_pose) {
    for (std::size_t i = 0; i < scan->cloud.size(); ++i) {
      const Eigen::Vector3d p = *scan_pose * scan->cloud.xyz[i].cast<double>();
      Shape s;
      s.kind = Shape::kDisc;
      s.pts = {{p.x(), p.y()}};
      s.r = 0.12;
      s.c = class_colour(static_cast<PointClass>(scan->labels[i].cls));
      shapes.push_back(s);
    }
    const Eigen::Vector3d o = scan_pose->translation();  // zoom to the scan's neighbourhood
    vx0 = std::max(w.x_min, o.x() - 60), vx1 = std::min(w.x_max, o.x() + 60);
    vy0 = std::max(w.y_min, o.y() - 60), vy1 = std::min(w.y_max, o.y() + 60);
  }

  const double scale = std::clamp(1400.0 / std::max(vx1 - vx0, vy1 - vy0), 1.0, 12.0);
  const double W = std::ceil((vx1 - vx0) * scale), H = std::ceil((vy1 - vy0) * scale), footer = 24.0 * ((legend.size() + 3) / 4);
  const auto px = [&](const Eigen::Vector2d& p) { return Eigen::Vector2d((p.x() - vx0) * scale, (vy1 - p.y()) * scale); };
  const bool png = path.size() >= 4 && path.compare(path.size() - 4, 4, ".png") == 0;
  if (png) {
    Image img(static_cast<int>(W), static_cast<int>(H + footer), {255, 255, 255});
    for (const Shape& s : shapes) {
      if (s.kind == Shape::kPolygon) {
        std::vector<Eigen::Vector2d> q;
        for (const auto& p : s.pts) q.push_back(px(p));
        img.polygon(q, s.c, s.alpha);
      } else if (s.kind == Shape::kDisc) {
        const auto c = px(s.pts[0]);
        img.disc(c.x(), c.y(), s.r * scale, s.c, s.alpha);
      } else {
        for (std::size_t i = 0; i + 1 < s.pts.size(); ++i) {
          if (s.dashed && (i / 3) % 2 == 1) continue;
          const auto a = px(s.pts[i]), b = px(s.pts[i + 1]);
          img.line(a.x(), a.y(), b.x(), b.y(), s.r, s.c, s.alpha);
        }
      }
    }
    for (std::size_t k = 0; k < legend.size(); ++k)  // colour swatches (no text in PNG)
      img.polygon({{8.0 + 60 * k, H + 6}, {58.0 + 60 * k, H + 6}, {58.0 + 60 * k, H + 18}, {8.0 + 60 * k, H + 18}},
                  legend[k].second, 1.0);
    img.save_png(path);
    return;
  }
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(2);
  out << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H + footer
      << "\" viewBox=\"0 0 " << W << " " << H + footer << "\">\n";
  for (const Shape& s : shapes) {
    if (s.kind == Shape::kDisc) {
      const auto c = px(s.pts[0]);
      out << "<circle cx=\"" << c.x() << "\" cy=\"" << c.y() << "\" r=\"" << std::max(0.5, s.r * scale)
          << "\" fill=\"" << css(s.c) << "\" fill-opacity=\"" << s.alpha << "\"/>\n";
      continue;
    }
    out << (s.kind == Shape::kPolygon ? "<polygon" : "<polyline fill=\"none\"");
    if (s.kind == Shape::kPolygon) out << " fill=\"" << css(s.c) << "\" fill-opacity=\"" << s.alpha << "\"";
    else out << " stroke=\"" << css(s.c) << "\" stroke-width=\"" << s.r << "\" stroke-opacity=\"" << s.alpha << "\""
             << (s.dashed ? " stroke-dasharray=\"6,3\"" : "");
    out << " points=\"";
    for (const auto& p : s.pts) {
      const auto q = px(p);
      out << q.x() << "," << q.y() << " ";
    }
    out << "\"/>\n";
  }
  for (std::size_t k = 0; k < legend.size(); ++k)
    out << "<text x=\"" << 8 + 250 * (k % 4) << "\" y=\"" << H + 17 + 24 * (k / 4)
        << "\" font-family=\"sans-serif\" font-size=\"13\" fill=\"" << css(legend[k].second) << "\">"
        << legend[k].first << "</text>\n";
  out << "</svg>\n";
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write '" + path + "'");
  f << out.str();
  if (!f.flush()) throw std::runtime_error("failed writing '" + path + "'");
}

}  // namespace reloc::sim
