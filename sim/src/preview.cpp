// The world preview as data: the top view's geometry (ground extent, roads, the footprint of every
// static primitive with its class and height, every traversal's path) and optionally one simulated
// scan in the world frame, as JSON. tools/plot/reloc_plot.py `world` draws it.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "gen_internal.hpp"
#include "reloc/sim/generate.hpp"

namespace reloc::sim {
namespace {

using nlohmann::json;

double cm(double v) { return std::round(v * 100.0) / 100.0; }  // centimetres keep the file small

json xy(double x, double y) { return json::array({cm(x), cm(y)}); }

// Boxes as their rotated 4-corner outline, round primitives as (x, y, radius).
json footprint(const Primitive& p, const World& w) {
  json f;
  f["class"] = point_class_name(p.cls);
  f["height_m"] = cm(p.hi().z() - w.ground.height(p.c.x(), p.c.y()));
  if (p.type == PrimType::kBox) {
    json poly = json::array();
    for (int k = 0; k < 4; ++k) {
      const double u = (k == 0 || k == 3) ? -p.h.x() : p.h.x();
      const double v = (k < 2) ? -p.h.y() : p.h.y();
      poly.push_back(xy(p.c.x() + p.cos_yaw * u - p.sin_yaw * v, p.c.y() + p.sin_yaw * u + p.cos_yaw * v));
    }
    f["polygon"] = poly;
  } else {
    f["circle"] = json::array({cm(p.c.x()), cm(p.c.y()), cm(p.h.x())});
  }
  return f;
}

}  // namespace

void write_preview(const Plan& plan, const std::string& path, const std::string& title, const PreviewScan* scan) {
  const World& w = plan.world;
  json doc;
  doc["format"] = "reloc_sim preview";
  doc["version"] = 1;
  doc["title"] = title;
  doc["bounds_m"] = {{"x_min", cm(w.x_min)}, {"x_max", cm(w.x_max)}, {"y_min", cm(w.y_min)}, {"y_max", cm(w.y_max)}};
  json roads = json::array();
  for (const Road& r : w.ground.roads())
    roads.push_back({{"along_x", r.along_x}, {"centre_m", cm(r.centre)}, {"half_width_m", cm(r.half_width)}});
  doc["roads"] = roads;
  json prims = json::array();
  // One variant of what traversals switch per drive: the summer foliage (season group 0) and the
  // first of each parking slot's two cars, so that alternatives are not drawn on top of each other.
  const int first_parking_group = w.parking.empty() ? 0 : w.parking.front().group;
  for (const Primitive& p : w.prims) {
    if (p.cls == PointClass::kVegetation && p.group > kSeasonGroup0) continue;
    if (p.cls == PointClass::kParkedCar && (p.group - first_parking_group) % 2 != 0) continue;
    prims.push_back(footprint(p, w));
  }
  doc["footprints"] = prims;
  json drives = json::array();
  for (const Drive& d : plan.drives) {
    json pts = json::array();
    for (const Pose& p : d.T_world_lidar) pts.push_back(xy(p.translation().x(), p.translation().y()));
    drives.push_back({{"name", d.spec.name},
                      {"role", d.spec.role},
                      {"route", route_kind_name(d.spec.kind)},
                      {"length_m", cm(d.length)},
                      {"xy_m", pts}});
  }
  doc["traversals"] = drives;
  if (scan) {
    json xs = json::array(), ys = json::array(), cls = json::array();
    for (std::size_t i = 0; i < scan->scan.cloud.size(); ++i) {
      const Eigen::Vector3d p = scan->pose * scan->scan.cloud.xyz[i].cast<double>();
      xs.push_back(cm(p.x()));
      ys.push_back(cm(p.y()));
      cls.push_back(point_class_name(static_cast<PointClass>(scan->scan.labels[i].cls)));
    }
    const Eigen::Vector3d o = scan->pose.translation();
    doc["scan"] = {{"name", scan->name}, {"origin_m", xy(o.x(), o.y())}, {"x_m", xs}, {"y_m", ys}, {"class", cls}};
  }
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write '" + path + "'");
  f << doc.dump() << '\n';
  if (!f.flush()) throw std::runtime_error("failed writing '" + path + "'");
}

}  // namespace reloc::sim
