#include "reloc/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace reloc::sim {

double material_reflectivity(Material m) {
  switch (m) {
    case Material::kAsphalt: return 0.12;
    case Material::kRoadMarking: return 0.75;
    case Material::kConcrete: return 0.32;
    case Material::kBrick: return 0.38;
    case Material::kPlaster: return 0.55;
    case Material::kGlass: return 0.08;
    case Material::kMetal: return 0.45;
    case Material::kBark: return 0.28;
    case Material::kFoliage: return 0.50;  // vegetation is bright in near infrared
    case Material::kCarPaint: return 0.40;
    case Material::kSign: return 0.95;  // retro-reflective
    case Material::kSkin: return 0.30;
    case Material::kCount: break;
  }
  return 0.3;
}

double material_dropout(Material m) {
  switch (m) {
    case Material::kGlass: return 0.45;  // specular: most pulses are lost
    case Material::kFoliage: return 0.08;
    case Material::kAsphalt: return 0.02;
    default: return 0.0;
  }
}

Eigen::Vector3d Primitive::lo() const {
  if (type == PrimType::kBox) {
    const double ex = std::abs(cos_yaw) * h.x() + std::abs(sin_yaw) * h.y();
    const double ey = std::abs(sin_yaw) * h.x() + std::abs(cos_yaw) * h.y();
    return c - Eigen::Vector3d(ex, ey, h.z());
  }
  return c - h;
}

Eigen::Vector3d Primitive::hi() const {
  if (type == PrimType::kBox) {
    const double ex = std::abs(cos_yaw) * h.x() + std::abs(sin_yaw) * h.y();
    const double ey = std::abs(sin_yaw) * h.x() + std::abs(cos_yaw) * h.y();
    return c + Eigen::Vector3d(ex, ey, h.z());
  }
  return c + h;
}

Primitive make_box(const Eigen::Vector3d& c, const Eigen::Vector3d& half, double yaw, Material m, PointClass cls) {
  Primitive p;
  p.type = PrimType::kBox;
  p.c = c;
  p.h = half;
  p.cos_yaw = std::cos(yaw);
  p.sin_yaw = std::sin(yaw);
  p.material = m;
  p.cls = cls;
  return p;
}

Primitive make_cylinder(double x, double y, double z0, double z1, double r, Material m, PointClass cls) {
  Primitive p;
  p.type = PrimType::kCylinder;
  p.c = Eigen::Vector3d(x, y, 0.5 * (z0 + z1));
  p.h = Eigen::Vector3d(r, r, 0.5 * (z1 - z0));
  p.material = m;
  p.cls = cls;
  return p;
}

Primitive make_ellipsoid(const Eigen::Vector3d& c, const Eigen::Vector3d& radii, Material m, PointClass cls) {
  Primitive p;
  p.type = PrimType::kEllipsoid;
  p.c = c;
  p.h = radii;
  p.material = m;
  p.cls = cls;
  return p;
}

Ground::Ground(double x0, double y0, double cell, int nx, int ny, std::vector<double> heights, std::vector<Road> roads,
               double curb_height)
    : x0_(x0),
      y0_(y0),
      cell_(cell),
      nx_(nx),
      ny_(ny),
      h_(std::move(heights)),
      roads_(std::move(roads)),
      curb_(curb_height) {
  if (h_.size() != static_cast<std::size_t>(nx + 1) * static_cast<std::size_t>(ny + 1))
    throw std::invalid_argument("Ground: height grid size mismatch");
  for (const Road& r : roads_) {
    auto& lines = r.along_x ? curb_y_ : curb_x_;
    lines.push_back(r.centre - r.half_width);
    lines.push_back(r.centre + r.half_width);
  }
  std::sort(curb_x_.begin(), curb_x_.end());
  std::sort(curb_y_.begin(), curb_y_.end());
}

double Ground::terrain(double x, double y) const {
  double fx = (x - x0_) / cell_, fy = (y - y0_) / cell_;
  fx = std::clamp(fx, 0.0, static_cast<double>(nx_) - 1e-9);
  fy = std::clamp(fy, 0.0, static_cast<double>(ny_) - 1e-9);
  const int i = static_cast<int>(fx), j = static_cast<int>(fy);
  const double u = fx - i, v = fy - j;
  const double h00 = vertex(i, j), h10 = vertex(i + 1, j), h01 = vertex(i, j + 1), h11 = vertex(i + 1, j + 1);
  if (u >= v) return h00 + (h10 - h00) * u + (h11 - h10) * v;
  return h00 + (h11 - h01) * u + (h01 - h00) * v;
}

namespace {
// Inside a strip iff an odd number of sorted curb lines lie at or below the coordinate.
bool inside_strips(const std::vector<double>& lines, double v) {
  const auto n = std::upper_bound(lines.begin(), lines.end(), v) - lines.begin();
  return (n & 1) != 0;
}
}  // namespace

bool Ground::on_road(double x, double y) const { return inside_strips(curb_x_, x) || inside_strips(curb_y_, y); }

double Ground::height(double x, double y) const { return terrain(x, y) + (on_road(x, y) ? 0.0 : curb_); }

Material Ground::material_at(double x, double y) const {
  const bool in_x = inside_strips(curb_x_, x), in_y = inside_strips(curb_y_, y);
  if (!in_x && !in_y) return Material::kConcrete;  // sidewalks and lots
  if (in_x && in_y) return Material::kAsphalt;  // no markings inside intersections
  for (const Road& r : roads_) {
    if (r.along_x != in_y) continue;
    const double across = (r.along_x ? y : x) - r.centre;
    const double along = r.along_x ? x : y;
    const double a = std::abs(across);
    if (a > r.half_width) continue;
    if (a < 0.08 && std::fmod(std::abs(along), 9.0) < 3.0) return Material::kRoadMarking;
    if (a > r.half_width - 2.6 && a < r.half_width - 2.45) return Material::kRoadMarking;
    return Material::kAsphalt;
  }
  return Material::kAsphalt;
}

}  // namespace reloc::sim
