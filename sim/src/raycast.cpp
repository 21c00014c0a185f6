#include "reloc/sim/raycast.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "reloc/sim/rng.hpp"

namespace reloc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

bool hit_box(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t0, double* t1,
             Eigen::Vector3d* n) {
  const double px = o.x() - p.c.x(), py = o.y() - p.c.y(), pz = o.z() - p.c.z();
  const double c = p.cos_yaw, s = p.sin_yaw;
  const double lo[3] = {c * px + s * py, -s * px + c * py, pz};
  const double ld[3] = {c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z()};
  double tn = -kInf, tf = kInf;
  int axis = 0;
  double sign = 1;
  for (int k = 0; k < 3; ++k) {
    const double hk = p.h[k];
    if (std::abs(ld[k]) < 1e-12) {
      if (lo[k] < -hk || lo[k] > hk) return false;
      continue;
    }
    const double inv = 1.0 / ld[k];
    double ta = (-hk - lo[k]) * inv, tb = (hk - lo[k]) * inv;
    double sg = -1;  // entering through the -hk face when ld > 0
    if (ta > tb) {
      std::swap(ta, tb);
      sg = 1;
    }
    if (ta > tn) {
      tn = ta;
      axis = k;
      sign = sg;
    }
    tf = std::min(tf, tb);
    if (tn > tf) return false;
  }
  if (tn <= 0) return false;  // behind or inside
  *t0 = tn;
  *t1 = tf;
  if (axis == 2) {
    *n = Eigen::Vector3d(0, 0, sign);
  } else {
    const double lx = axis == 0 ? sign : 0, ly = axis == 1 ? sign : 0;
    *n = Eigen::Vector3d(c * lx - s * ly, s * lx + c * ly, 0);
  }
  return true;
}

bool hit_cylinder(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t0, double* t1,
                  Eigen::Vector3d* n) {
  const double px = o.x() - p.c.x(), py = o.y() - p.c.y();
  const double r = p.h.x();
  const double a = d.x() * d.x() + d.y() * d.y();
  double ts0 = -kInf, ts1 = kInf;
  if (a > 1e-14) {
    const double b = px * d.x() + py * d.y();
    const double cc = px * px + py * py - r * r;
    const double disc = b * b - a * cc;
    if (disc <= 0) return false;
    const double sq = std::sqrt(disc);
    ts0 = (-b - sq) / a;
    ts1 = (-b + sq) / a;
  } else if (px * px + py * py > r * r) {
    return false;
  }
  const double z0 = p.c.z() - p.h.z(), z1 = p.c.z() + p.h.z();
  double tz0 = -kInf, tz1 = kInf;
  if (std::abs(d.z()) > 1e-12) {
    tz0 = (z0 - o.z()) / d.z();
    tz1 = (z1 - o.z()) / d.z();
    if (tz0 > tz1) std::swap(tz0, tz1);
  } else if (o.z() < z0 || o.z() > z1) {
    return false;
  }
  const double tn = std::max(ts0, tz0), tf = std::min(ts1, tz1);
  if (tn >= tf || tn <= 0) return false;
  *t0 = tn;
  *t1 = tf;
  if (ts0 >= tz0) {
    *n = Eigen::Vector3d(px + d.x() * tn, py + d.y() * tn, 0) / r;
  } else {
    *n = Eigen::Vector3d(0, 0, d.z() > 0 ? -1 : 1);
  }
  return true;
}

bool hit_ellipsoid(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t0, double* t1,
                   Eigen::Vector3d* n) {
  const Eigen::Vector3d q = (o - p.c).cwiseQuotient(p.h);
  const Eigen::Vector3d e = d.cwiseQuotient(p.h);
  const double a = e.squaredNorm(), b = q.dot(e), c = q.squaredNorm() - 1.0;
  const double disc = b * b - a * c;
  if (disc <= 0) return false;
  const double sq = std::sqrt(disc);
  const double tn = (-b - sq) / a;
  if (tn <= 0) return false;
  *t0 = tn;
  *t1 = (-b + sq) / a;
  *n = (q + e * tn).cwiseQuotient(p.h).normalized();
  return true;
}

double line_distance(const std::vector<double>& lines, double v) {
  auto it = std::lower_bound(lines.begin(), lines.end(), v);
  double best = kInf;
  if (it != lines.end()) best = *it - v;
  if (it != lines.begin()) best = std::min(best, v - *(it - 1));
  return best;
}

}  // namespace

bool intersect(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tmax, double* t_entry,
               double* t_exit, Eigen::Vector3d* normal) {
  bool ok = false;
  switch (p.type) {
    case PrimType::kBox: ok = hit_box(p, o, d, t_entry, t_exit, normal); break;
    case PrimType::kCylinder: ok = hit_cylinder(p, o, d, t_entry, t_exit, normal); break;
    case PrimType::kEllipsoid: ok = hit_ellipsoid(p, o, d, t_entry, t_exit, normal); break;
  }
  return ok && *t_entry <= tmax;
}

DynamicScene::DynamicScene(std::vector<Primitive> prims, const Eigen::Vector3d& origin, double max_range, int bins)
    : prims_(std::move(prims)), bins_(bins) {
  std::vector<std::vector<int>> per_bin(static_cast<std::size_t>(bins_));
  const double bin_w = 2 * kPi / bins_;
  for (int k = 0; k < static_cast<int>(prims_.size()); ++k) {
    const Eigen::Vector3d lo = prims_[k].lo(), hi = prims_[k].hi();
    const double cx = 0.5 * (lo.x() + hi.x()) - origin.x(), cy = 0.5 * (lo.y() + hi.y()) - origin.y();
    const double rad = 0.5 * std::hypot(hi.x() - lo.x(), hi.y() - lo.y()) + 0.05;
    const double dist = std::hypot(cx, cy);
    if (dist > max_range + rad) continue;
    if (dist <= rad * 1.02) {
      for (auto& b : per_bin) b.push_back(k);
      continue;
    }
    const double az = std::atan2(cy, cx), half = std::asin(rad / dist);
    const int b0 = static_cast<int>(std::floor((az - half + kPi) / bin_w)) - 1;
    const int b1 = static_cast<int>(std::floor((az + half + kPi) / bin_w)) + 1;
    for (int b = b0; b <= b1; ++b) per_bin[static_cast<std::size_t>(((b % bins_) + bins_) % bins_)].push_back(k);
  }
  offsets_.assign(static_cast<std::size_t>(bins_) + 1, 0);
  for (int b = 0; b < bins_; ++b) offsets_[b + 1] = offsets_[b] + static_cast<int>(per_bin[b].size());
  ids_.reserve(static_cast<std::size_t>(offsets_.back()));
  for (const auto& b : per_bin) ids_.insert(ids_.end(), b.begin(), b.end());
}

void DynamicScene::candidates(double dx, double dy, const int** begin, const int** end) const {
  if (bins_ == 0 || ids_.empty()) {
    *begin = *end = nullptr;
    return;
  }
  int b = static_cast<int>(std::floor((std::atan2(dy, dx) + kPi) / (2 * kPi) * bins_));
  b = std::clamp(b, 0, bins_ - 1);
  *begin = ids_.data() + offsets_[b];
  *end = ids_.data() + offsets_[b + 1];
}

Raycaster::Raycaster(const World& world)
    : world_(world),
      nx_(world.ground.nx()),
      ny_(world.ground.ny()),
      x0_(world.ground.x0()),
      y0_(world.ground.y0()),
      cell_(world.ground.cell()) {
  const std::size_t ncell = static_cast<std::size_t>(nx_) * ny_;
  ground_zmax_.resize(ncell);
  for (int j = 0; j < ny_; ++j)
    for (int i = 0; i < nx_; ++i) {
      const double z = std::max({world.ground.vertex(i, j), world.ground.vertex(i + 1, j),
                                 world.ground.vertex(i, j + 1), world.ground.vertex(i + 1, j + 1)});
      ground_zmax_[static_cast<std::size_t>(j) * nx_ + i] = static_cast<float>(z + world.ground.curb_height() + 1e-3);
    }
  cell_zmax_ = ground_zmax_;
  global_zmax_ = *std::max_element(ground_zmax_.begin(), ground_zmax_.end());
  // Two passes (count, fill) build the CSR lists without per-cell vectors.
  std::vector<int> count(ncell, 0);
  const auto range = [&](const Primitive& p, int* i0, int* i1, int* j0, int* j1) {
    const Eigen::Vector3d lo = p.lo(), hi = p.hi();
    *i0 = std::clamp(static_cast<int>(std::floor((lo.x() - x0_) / cell_)), 0, nx_ - 1);
    *i1 = std::clamp(static_cast<int>(std::floor((hi.x() - x0_) / cell_)), 0, nx_ - 1);
    *j0 = std::clamp(static_cast<int>(std::floor((lo.y() - y0_) / cell_)), 0, ny_ - 1);
    *j1 = std::clamp(static_cast<int>(std::floor((hi.y() - y0_) / cell_)), 0, ny_ - 1);
  };
  for (const Primitive& p : world.prims) {
    int i0, i1, j0, j1;
    range(p, &i0, &i1, &j0, &j1);
    const float top = static_cast<float>(p.hi().z());
    global_zmax_ = std::max(global_zmax_, static_cast<double>(top));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
        ++count[c];
        cell_zmax_[c] = std::max(cell_zmax_[c], top);
      }
  }
  offsets_.assign(ncell + 1, 0);
  for (std::size_t c = 0; c < ncell; ++c) offsets_[c + 1] = offsets_[c] + count[c];
  ids_.resize(static_cast<std::size_t>(offsets_.back()));
  std::vector<int> fill(offsets_.begin(), offsets_.end() - 1);
  for (int k = 0; k < static_cast<int>(world.prims.size()); ++k) {
    int i0, i1, j0, j1;
    range(world.prims[k], &i0, &i1, &j0, &j1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) ids_[fill[static_cast<std::size_t>(j) * nx_ + i]++] = k;
  }
}

bool Raycaster::test_prim(const Primitive& p, int index, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                          double t_min, double best, uint64_t ray_key, Hit* hit) const {
  double t0, t1;
  Eigen::Vector3d n;
  if (!intersect(p, o, d, best, &t0, &t1, &n) || t0 <= t_min) return false;
  if (p.porosity > 0) {
    const uint64_t h = hash_keys(ray_key, static_cast<uint64_t>(index) + 0x9000);
    if (u01_from_bits(h) < p.porosity) return false;
    t0 += p.depth * u01_from_bits(splitmix64(h)) * (t1 - t0);
    if (t0 >= best) return false;
  }
  hit->t = t0;
  hit->prim = index;
  hit->normal = n;
  hit->material = p.material;
  hit->cls = p.cls;
  hit->flags = p.flags;
  hit->reflect = p.reflect;
  return true;
}

bool Raycaster::ground_in_cell(int i, int j, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1,
                               double* prev_f, Hit* hit) const {
  const Ground& g = world_.ground;
  const double xi = x0_ + i * cell_, yj = y0_ + j * cell_;
  // Breakpoints inside [t0, t1]: the triangle diagonal and curb lines.
  double bp[12];
  int nb = 0;
  bp[nb++] = t0;
  const double ddiag = d.x() - d.y();
  if (std::abs(ddiag) > 1e-12) {
    const double t = ((o.y() - yj) - (o.x() - xi)) / ddiag;
    if (t > t0 && t < t1) bp[nb++] = t;
  }
  const auto add_lines = [&](const std::vector<double>& lines, double lo, double org, double dir) {
    if (std::abs(dir) < 1e-12) return;
    auto it = std::upper_bound(lines.begin(), lines.end(), lo);
    for (; it != lines.end() && *it < lo + cell_ && nb < 11; ++it) {
      const double t = (*it - org) / dir;
      if (t > t0 && t < t1) bp[nb++] = t;
    }
  };
  add_lines(g.curb_lines_x(), xi, o.x(), d.x());
  add_lines(g.curb_lines_y(), yj, o.y(), d.y());
  bp[nb++] = t1;
  for (int a = 2; a < nb - 1; ++a)  // insertion sort of the (at most 10) interior breakpoints
    for (int b = a; b > 1 && bp[b] < bp[b - 1]; --b) std::swap(bp[b], bp[b - 1]);
  const double h00 = g.vertex(i, j), h10 = g.vertex(i + 1, j), h01 = g.vertex(i, j + 1), h11 = g.vertex(i + 1, j + 1);
  for (int k = 0; k + 1 < nb; ++k) {
    const double ta = bp[k], tb = bp[k + 1];
    if (tb - ta <= 0) continue;
    const double tm = 0.5 * (ta + tb);
    const double xm = o.x() + d.x() * tm, ym = o.y() + d.y() * tm;
    const bool tri_a = (xm - xi) >= (ym - yj);
    const double bx = (tri_a ? h10 - h00 : h11 - h01) / cell_;
    const double by = (tri_a ? h11 - h10 : h01 - h00) / cell_;
    const double off = g.on_road(xm, ym) ? 0.0 : g.curb_height();
    const auto f = [&](double t) {
      return o.z() + d.z() * t - (h00 + off + bx * (o.x() + d.x() * t - xi) + by * (o.y() + d.y() * t - yj));
    };
    const double fa = f(ta), fb = f(tb);
    if (*prev_f > 0 && fa <= 0) {  // stepped into a raised curb: hit its vertical face
      const double xa = o.x() + d.x() * ta, ya = o.y() + d.y() * ta;
      // The face is on whichever curb line (x = const or y = const) the ray just crossed.
      Eigen::Vector3d n(0, 0, 0);
      if (line_distance(g.curb_lines_x(), xa) <= line_distance(g.curb_lines_y(), ya))
        n.x() = d.x() > 0 ? -1 : 1;
      else
        n.y() = d.y() > 0 ? -1 : 1;
      hit->t = ta;
      hit->normal = n;
      hit->prim = -1;
      hit->cls = PointClass::kGround;
      hit->material = Material::kConcrete;
      hit->flags = 0;
      hit->reflect = 1;
      return true;
    }
    if (fa > 0 && fb <= 0) {
      hit->t = ta + fa / (fa - fb) * (tb - ta);
      hit->normal = Eigen::Vector3d(-bx, -by, 1).normalized();
      hit->prim = -1;
      hit->cls = PointClass::kGround;
      const Eigen::Vector3d p = o + d * hit->t;
      hit->material = g.material_at(p.x(), p.y());
      hit->flags = 0;
      hit->reflect = 1;
      return true;
    }
    *prev_f = fb;
  }
  return false;
}

bool Raycaster::cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
                     const std::vector<uint8_t>& group_on, const DynamicScene* dynamic, uint64_t ray_key,
                     Hit* hit) const {
  double best = t_max;
  bool found = false;
  if (dynamic != nullptr) {
    const int *b, *e;
    dynamic->candidates(d.x(), d.y(), &b, &e);
    for (const int* it = b; it != e; ++it)
      if (test_prim(dynamic->prims()[*it], *it, o, d, t_min, best, ray_key ^ 0xD1ULL, hit)) {
        best = hit->t;
        hit->prim = -2 - *it;
        found = true;
      }
  }
  // Clip to the grid's xy box.
  double ts = 0, te = best;
  const double gx1 = x0_ + nx_ * cell_, gy1 = y0_ + ny_ * cell_;
  for (int k = 0; k < 2; ++k) {
    const double org = o[k], dir = d[k], lo = k == 0 ? x0_ : y0_, hi = k == 0 ? gx1 : gy1;
    if (std::abs(dir) < 1e-12) {
      if (org < lo || org > hi) return found;
      continue;
    }
    double ta = (lo - org) / dir, tb = (hi - org) / dir;
    if (ta > tb) std::swap(ta, tb);
    ts = std::max(ts, ta);
    te = std::min(te, tb);
  }
  if (ts >= te) return found;
  const Eigen::Vector3d ps = o + d * (ts + 1e-9);
  int i = std::clamp(static_cast<int>(std::floor((ps.x() - x0_) / cell_)), 0, nx_ - 1);
  int j = std::clamp(static_cast<int>(std::floor((ps.y() - y0_) / cell_)), 0, ny_ - 1);
  const int si = d.x() > 0 ? 1 : -1, sj = d.y() > 0 ? 1 : -1;
  const double dtx = std::abs(d.x()) > 1e-12 ? cell_ / std::abs(d.x()) : kInf;
  const double dty = std::abs(d.y()) > 1e-12 ? cell_ / std::abs(d.y()) : kInf;
  double tnx = std::abs(d.x()) > 1e-12 ? (x0_ + (i + (si > 0)) * cell_ - o.x()) / d.x() : kInf;
  double tny = std::abs(d.y()) > 1e-12 ? (y0_ + (j + (sj > 0)) * cell_ - o.y()) / d.y() : kInf;
  double t = ts, prev_f = 1.0;
  while (t < te && t < best) {
    const double t_next = std::min({tnx, tny, te});
    const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
    const double z_lo = o.z() + d.z() * (d.z() > 0 ? t : t_next);
    if (d.z() > 0 && z_lo > global_zmax_) break;
    if (z_lo <= cell_zmax_[c]) {
      Hit h;
      if (z_lo <= ground_zmax_[c]) {
        if (ground_in_cell(i, j, o, d, t, std::min(t_next, best), &prev_f, &h) && h.t > t_min && h.t < best) {
          *hit = h;
          best = h.t;
          found = true;
        }
      } else {
        prev_f = 1.0;
      }
      for (int k = offsets_[c]; k < offsets_[c + 1]; ++k) {
        const int id = ids_[k];
        const Primitive& p = world_.prims[id];
        if (p.group >= 0 && !group_on[static_cast<std::size_t>(p.group)]) continue;
        if (test_prim(p, id, o, d, t_min, best, ray_key, &h)) {
          *hit = h;
          best = h.t;
          found = true;
        }
      }
    } else {
      prev_f = 1.0;
    }
    if (best <= t_next) break;
    t = t_next;
    if (tnx < tny) {
      i += si;
      tnx += dtx;
      if (i < 0 || i >= nx_) break;
    } else {
      j += sj;
      tny += dty;
      if (j < 0 || j >= ny_) break;
    }
  }
  return found;
}

}  // namespace reloc::sim
