// Procedural site: a paved courtyard (about 15 m across) enclosed by building facades and walls,
// with passages, an arcade, a central feature, benches, planters, trees, lamps, bollards, columns
// and movable furniture (a transient group each). The walking loop is drawn first and everything
// below head height is kept clear of it, so every traversal can walk it. One Rng seeded by
// params.seed, drawn in a fixed order: the same seed always gives the same site.
// Classes: facades, arcade and columns kBuilding; walls, benches, planters, bins kWall; lamps and
// bollards kPole; trees and shrubs kVegetation; movable furniture kUnknown + transient flag.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gen_internal.hpp"

namespace reloc::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kCell = 1.0;  // ground and ray-casting grid
constexpr double kOuter = 16.0;  // ground beyond the facades: building depth + a lane behind
constexpr double kHead = 2.2;  // objects reaching below this (above the floor) must stay clear
// Walkway centre line to any such object: lane offset (<= 0.6) + wander (0.25) + body (0.4) + 0.2.
constexpr double kClear = 1.45;

struct Rect {
  double x0, y0, x1, y1;
};

// The four sides of the courtyard as frames: u along the facade, w outwards (into the buildings),
// so the courtyard side is w < 0. 0 south, 1 north, 2 west, 3 east.
Frame2 side_frame(const Rect& c, int side, double* length) {
  *length = side < 2 ? c.x1 - c.x0 : c.y1 - c.y0;
  switch (side) {
    case 0: return {{c.x1, c.y0}, kPi};
    case 1: return {{c.x0, c.y1}, 0.0};
    case 2: return {{c.x0, c.y0}, 0.5 * kPi};
    default: return {{c.x1, c.y1}, -0.5 * kPi};
  }
}

// Closed walking loop: a rounded rectangle inset from the facades (inset per side) with a smooth
// lateral meander that closes on itself (an integer number of waves per loop). 0.1 m samples.
std::vector<Eigen::Vector2d> walk_loop(Rng& rng, const Rect& c, const double inset[4]) {
  const double x0 = c.x0 + inset[2], x1 = c.x1 - inset[3], y0 = c.y0 + inset[0], y1 = c.y1 - inset[1];
  const double rc = std::min(rng.uniform(1.8, 3.0), 0.45 * std::min(x1 - x0, y1 - y0));
  const Eigen::Vector2d corners[4] = {{x1 - rc, y0 + rc}, {x1 - rc, y1 - rc}, {x0 + rc, y1 - rc}, {x0 + rc, y0 + rc}};
  std::vector<Eigen::Vector2d> pts;  // counter-clockwise: a quarter arc per corner, then a side
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d& a = corners[k];
    const double th0 = -0.5 * kPi + 0.5 * kPi * k;
    const int na = std::max(4, static_cast<int>(0.5 * kPi * rc / 0.1));
    for (int q = 0; q < na; ++q) {
      const double th = th0 + 0.5 * kPi * q / na;
      pts.push_back(a + rc * Eigen::Vector2d(std::cos(th), std::sin(th)));
    }
    const Eigen::Vector2d p = a + rc * Eigen::Vector2d(std::cos(th0 + 0.5 * kPi), std::sin(th0 + 0.5 * kPi));
    const Eigen::Vector2d& b = corners[(k + 1) % 4];
    const Eigen::Vector2d q_end = b + rc * Eigen::Vector2d(std::cos(th0 + 0.5 * kPi), std::sin(th0 + 0.5 * kPi));
    const int ns = std::max(1, static_cast<int>((q_end - p).norm() / 0.1));
    for (int q = 0; q < ns; ++q) pts.push_back(p + (q_end - p) * (static_cast<double>(q) / ns));
  }
  std::vector<double> s(pts.size(), 0.0);
  for (std::size_t i = 1; i < pts.size(); ++i) s[i] = s[i - 1] + (pts[i] - pts[i - 1]).norm();
  const double len = s.back() + (pts.front() - pts.back()).norm();
  const double amp = rng.uniform(0.25, 0.6), phase = rng.uniform(0, 2 * kPi);
  const int waves = rng.integer(2, 3);
  std::vector<Eigen::Vector2d> out(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d t = (pts[(i + 1) % pts.size()] - pts[(i + pts.size() - 1) % pts.size()]).normalized();
    const Eigen::Vector2d outward(t.y(), -t.x());
    out[i] = pts[i] + amp * std::sin(2 * kPi * waves * s[i] / len + phase) * outward;
  }
  return out;
}

double dist_to_box(const Eigen::Vector2d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const double dx = std::max({lo.x() - p.x(), 0.0, p.x() - hi.x()});
  const double dy = std::max({lo.y() - p.y(), 0.0, p.y() - hi.y()});
  return std::hypot(dx, dy);
}

// Places objects without overlaps and keeps the walkway clear: an object is added, checked, and
// rolled back (primitives, trees, groups) if any of its parts below head height is too close.
class Placer {
 public:
  explicit Placer(World& w) : w_(w) {}

  template <class AddFn>
  bool place(const Eigen::Vector2d& xy, double radius, AddFn&& add) {
    for (const Eigen::Vector3d& t : taken_)
      if ((t.head<2>() - xy).norm() < t.z() + radius + 0.3) return false;
    const std::size_t n_prims = w_.prims.size(), n_trees = w_.trees.size();
    const int n_groups = w_.num_groups;
    add();
    if (!clear_of_walkway(n_prims)) {
      w_.prims.resize(n_prims);
      w_.trees.resize(n_trees);
      w_.num_groups = n_groups;
      return false;
    }
    taken_.emplace_back(xy.x(), xy.y(), radius);
    return true;
  }

 private:
  bool clear_of_walkway(std::size_t first) const {
    for (std::size_t i = first; i < w_.prims.size(); ++i) {
      const Primitive& p = w_.prims[i];
      const Eigen::Vector3d lo = p.lo(), hi = p.hi();
      if (lo.z() > w_.ground.height(p.c.x(), p.c.y()) + kHead) continue;  // overhead: fine
      for (const Eigen::Vector2d& q : w_.walkway)
        if (dist_to_box(q, lo, hi) < kClear) return false;
    }
    return true;
  }

  World& w_;
  std::vector<Eigen::Vector3d> taken_;  // x, y, radius
};

double floor_at(const World& w, const Eigen::Vector2d& xy) { return w.ground.height(xy.x(), xy.y()); }

// Draws in a fixed order (function arguments are evaluated in an unspecified one).
Eigen::Vector2d uniform2(Rng& rng, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  const double x = rng.uniform(lo.x(), hi.x());
  return {x, rng.uniform(lo.y(), hi.y())};
}

Primitive tagged(Primitive p, int group, uint16_t flags, float reflect = 1.f) {
  p.group = group;
  p.flags = flags;
  p.reflect = reflect;
  return p;
}

void add_bench(World& w, Rng& rng, const Frame2& f) {
  const double z = floor_at(w, f.o), len = rng.uniform(0.7, 1.0);
  w.prims.push_back(frame_box(f, 0, 0, len, 0.23, z - 0.05, z + 0.45, Material::kConcrete, PointClass::kWall));
  if (rng.chance(0.6))  // backrest on the outer (w > 0) edge
    w.prims.push_back(frame_box(f, 0, 0.2, len, 0.04, z + 0.45, z + 0.9, Material::kMetal, PointClass::kWall));
}

void add_planter(World& w, Rng& rng, const Frame2& f) {
  const double z = floor_at(w, f.o), hu = rng.uniform(0.4, 0.7), hw = rng.uniform(0.4, 0.7);
  const double top = z + rng.uniform(0.45, 0.85);
  w.prims.push_back(frame_box(f, 0, 0, hu, hw, z - 0.05, top, Material::kConcrete, PointClass::kWall));
  Primitive shrub = make_ellipsoid(Eigen::Vector3d(f.o.x(), f.o.y(), top + 0.2),
                                   Eigen::Vector3d(0.9 * hu, 0.9 * hw, rng.uniform(0.35, 0.7)), Material::kFoliage,
                                   PointClass::kVegetation);
  shrub.porosity = 0.15f;
  shrub.depth = 0.3f;
  w.prims.push_back(shrub);
}

void add_lamp(World& w, Rng& rng, const Eigen::Vector2d& xy) {
  const double z = floor_at(w, xy), h = rng.uniform(3.4, 4.6);
  w.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.1, z + h, 0.06, Material::kMetal, PointClass::kPole));
  w.prims.push_back(make_ellipsoid(Eigen::Vector3d(xy.x(), xy.y(), z + h + 0.15), Eigen::Vector3d(0.22, 0.22, 0.2),
                                   Material::kPlaster, PointClass::kPole));
}

void add_column(World& w, Rng& rng, const Eigen::Vector2d& xy, double r, double h) {
  const double z = floor_at(w, xy);
  w.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.1, z + h, r,
                                  rng.chance(0.5) ? Material::kConcrete : Material::kPlaster, PointClass::kBuilding));
}

// The centre of the loop: a fountain, a sculpture on a plinth, or a big tree with a round bench.
void add_centre_piece(World& w, Rng& rng, const Eigen::Vector2d& xy, double room) {
  const double z = floor_at(w, xy), r = rng.uniform();
  if (r < 0.4) {
    const double rb = std::min(room, rng.uniform(1.2, 1.8));
    w.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.1, z + 0.5, rb, Material::kConcrete, PointClass::kWall));
    const double top = z + rng.uniform(1.1, 1.7);
    w.prims.push_back(make_cylinder(xy.x(), xy.y(), z + 0.5, top, 0.25, Material::kConcrete, PointClass::kWall));
  } else if (r < 0.7) {
    const Frame2 f{xy, rng.uniform(0, kPi)};
    const double ph = rng.uniform(0.9, 1.4), su = rng.uniform(0.2, 0.4), sw = rng.uniform(0.15, 0.3);
    const double sh = rng.uniform(0.8, 1.6);
    w.prims.push_back(frame_box(f, 0, 0, 0.45, 0.45, z - 0.05, z + ph, Material::kConcrete, PointClass::kWall));
    w.prims.push_back(frame_box(f, 0.1, 0, su, sw, z + ph, z + ph + sh, Material::kMetal, PointClass::kWall));
  } else {
    add_tree(w, rng, xy, rng.uniform(0.9, 1.1));
    w.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.1, z + 0.45, std::min(room, rng.uniform(0.9, 1.2)),
                                    Material::kConcrete, PointClass::kWall));
  }
}

// Movable furniture: there in some traversals only (one group each).
void add_movable(World& w, Rng& rng, const Frame2& f) {
  const int g = w.new_group();
  const uint16_t fl = kLabelTransientFlag;
  const PointClass U = PointClass::kUnknown;
  const double z = floor_at(w, f.o), r = rng.uniform();
  const float refl = static_cast<float>(rng.uniform(0.6, 1.5));
  if (r < 0.45) {  // cafe table with chairs
    w.prims.push_back(
        tagged(make_cylinder(f.o.x(), f.o.y(), z + 0.71, z + 0.75, 0.4, Material::kMetal, U), g, fl, refl));
    w.prims.push_back(tagged(make_cylinder(f.o.x(), f.o.y(), z, z + 0.71, 0.04, Material::kMetal, U), g, fl));
    const int chairs = rng.integer(2, 4);
    for (int k = 0; k < chairs; ++k) {
      const Frame2 c{f.to_world(0.65 * std::cos(2 * kPi * k / chairs), 0.65 * std::sin(2 * kPi * k / chairs)),
                     f.yaw + 2 * kPi * k / chairs};
      w.prims.push_back(tagged(frame_box(c, 0.05, 0, 0.2, 0.2, z, z + 0.45, Material::kMetal, U), g, fl, refl));
      w.prims.push_back(tagged(frame_box(c, 0.23, 0, 0.03, 0.2, z + 0.45, z + 0.9, Material::kMetal, U), g, fl, refl));
    }
  } else if (r < 0.75) {  // a stack of crates
    double zt = z;
    for (int k = rng.integer(1, 3); k > 0; --k) {
      const double hz = rng.uniform(0.2, 0.35), du = rng.uniform(-0.1, 0.1), dw = rng.uniform(-0.1, 0.1);
      const double hu = rng.uniform(0.25, 0.45), hw = rng.uniform(0.25, 0.4);
      w.prims.push_back(tagged(frame_box(f, du, dw, hu, hw, zt, zt + 2 * hz, Material::kPlaster, U), g, fl, refl));
      zt += 2 * hz;
    }
  } else if (r < 0.9) {  // a cart
    w.prims.push_back(tagged(frame_box(f, 0, 0, 0.8, 0.45, z + 0.25, z + 1.0, Material::kMetal, U), g, fl, refl));
    w.prims.push_back(tagged(frame_box(f, 0, 0, 0.7, 0.4, z, z + 0.25, Material::kAsphalt, U), g, fl));
  } else {  // a sandwich board
    w.prims.push_back(tagged(frame_box(f, 0, 0, 0.3, 0.2, z, z + 1.0, Material::kSign, U), g, fl));
  }
}

// One side of the enclosure: a row of buildings (maybe with a passage, maybe bridged) or a wall
// with a gate and trees behind it.
void enclosure_side(World& w, Rng& rng, const Frame2& f, double len, bool wall) {
  const double zc = floor_at(w, f.o);
  if (wall) {
    const double h = rng.uniform(2.4, 3.4), gate_w = rng.uniform(2.5, 3.5);
    const double gate_u = rng.chance(0.7) ? rng.uniform(2.0, len - 2.0 - gate_w) : len + 1.0;
    const Material m = rng.chance(0.5) ? Material::kBrick : Material::kConcrete;
    const auto wall_seg = [&](double u0, double u1) {
      if (u1 - u0 < 0.3) return;
      w.prims.push_back(
          frame_box(f, 0.5 * (u0 + u1), 0.2, 0.5 * (u1 - u0), 0.2, zc - 0.4, zc + h, m, PointClass::kWall));
    };
    wall_seg(-0.4, std::min(gate_u, len + 0.4));
    if (gate_u < len) {
      wall_seg(gate_u + gate_w, len + 0.4);
      for (double u : {gate_u - 0.25, gate_u + gate_w + 0.25})  // gate posts
        w.prims.push_back(frame_box(f, u, 0.2, 0.3, 0.3, zc - 0.4, zc + h + 0.4, m, PointClass::kWall));
    }
    for (int k = rng.integer(1, 3); k > 0; --k) {
      const Eigen::Vector2d uw = uniform2(rng, {1.0, 3.0}, {len - 1.0, 6.0});
      add_tree(w, rng, f.to_world(uw.x(), uw.y()), 1.0);
    }
    const double u0 = rng.uniform(-4.0, 2.0), frontage = len + rng.uniform(0.0, 4.0);
    const double setback = rng.uniform(8.0, 10.0), depth = rng.uniform(5.0, 6.0);
    add_building(w, rng, f, u0, frontage, setback, depth);
    return;
  }
  const bool passage = rng.chance(0.5);
  const double pw = rng.uniform(2.4, 3.4), pu = rng.uniform(2.5, std::max(2.6, len - 2.5 - pw));
  const auto row = [&](double a, double b) {
    for (double u = a; u < b - 0.5;) {
      double frontage = rng.uniform(5.0, 11.0);
      if (b - (u + frontage) < 4.0) frontage = b - u;
      const double setback = rng.chance(0.7) ? 0.0 : rng.uniform(0.1, 0.5), depth = rng.uniform(6.0, 10.0);
      add_building(w, rng, f, u, frontage, setback, depth);
      u += frontage;
    }
  };
  if (!passage) {
    row(0.0, len);
    return;
  }
  row(0.0, pu);
  row(pu + pw, len);
  if (rng.chance(0.5)) {  // a bridge (gate building) over the passage
    const double zb = zc + rng.uniform(3.2, 3.8);
    w.prims.push_back(frame_box(f, pu + 0.5 * pw, 3.0, 0.5 * pw + 0.2, 3.0, zb, zb + rng.uniform(3.0, 6.0),
                                Material::kPlaster, PointClass::kBuilding));
  }
}

}  // namespace

World build_site(const WorldParams& params) {
  if (!(params.size >= 10.0 && params.size <= 60.0)) throw std::invalid_argument("site size must be in [10, 60] m");
  World w;
  w.params = params;
  Rng rng(hash_keys(params.seed, 0x53495445ULL));  // "SITE"
  w.num_groups = kSeasonGroup0 + kNumSeasons;
  const double hx = 0.5 * params.size * rng.uniform(0.92, 1.08), hy = 0.5 * params.size * rng.uniform(0.92, 1.08);
  const Rect c{-hx, -hy, hx, hy};
  w.walk_lo = {c.x0, c.y0};
  w.walk_hi = {c.x1, c.y1};

  // Paving with a drainage tilt and a few centimetres of unevenness; no roads, no curbs.
  const double gx0 = c.x0 - kOuter, gy0 = c.y0 - kOuter;
  const int nx = static_cast<int>(std::ceil((c.x1 - c.x0 + 2 * kOuter) / kCell));
  const int ny = static_cast<int>(std::ceil((c.y1 - c.y0 + 2 * kOuter) / kCell));
  const double tilt = rng.uniform(0.003, 0.012), tdir = rng.uniform(0, 2 * kPi);
  const double bump = rng.uniform(0.01, 0.04), lx = rng.uniform(6, 12), ly = rng.uniform(6, 12);
  const double ph = rng.uniform(0, 2 * kPi);
  std::vector<double> h(static_cast<std::size_t>(nx + 1) * (ny + 1));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = gx0 + i * kCell, y = gy0 + j * kCell;
      h[static_cast<std::size_t>(j) * (nx + 1) + i] =
          tilt * (x * std::cos(tdir) + y * std::sin(tdir)) +
          bump * std::sin(2 * kPi * x / lx + ph) * std::cos(2 * kPi * y / ly);
    }
  w.ground = Ground(gx0, gy0, kCell, nx, ny, std::move(h), {}, 0.0);
  w.x_min = gx0, w.y_min = gy0, w.x_max = gx0 + nx * kCell, w.y_max = gy0 + ny * kCell;

  // Sides: mostly buildings, sometimes a wall; an arcade along one building side.
  bool wall_side[4];
  for (bool& b : wall_side) b = rng.chance(0.25);
  const int arcade = rng.chance(0.65) ? rng.integer(0, 3) : -1;
  if (arcade >= 0) wall_side[arcade] = false;
  double inset[4];
  for (int k = 0; k < 4; ++k) inset[k] = k == arcade ? rng.uniform(3.9, 4.3) : rng.uniform(3.2, 3.9);
  w.walkway = walk_loop(rng, c, inset);

  for (int k = 0; k < 4; ++k) {
    double len;
    const Frame2 f = side_frame(c, k, &len);
    enclosure_side(w, rng, f, len, wall_side[k]);
    // The outer ring: what a ray through a passage or over a wall ends on.
    const double zr = floor_at(w, f.o) - 0.5;
    w.prims.push_back(frame_box(f, 0.5 * len, kOuter - 1.5, 0.5 * len + kOuter, 1.5, zr, zr + rng.uniform(8.0, 18.0),
                                Material::kBrick, PointClass::kBuilding));
    // The square behind each corner (between this side's row and the next one's).
    const Eigen::Vector2d corner = f.to_world(len, 0);
    const double cz = floor_at(w, corner) - 0.5;
    w.prims.push_back(frame_box(f, len + 4.0, 4.0, 4.0, 4.0, cz, cz + rng.uniform(4.0, 12.0), Material::kPlaster,
                                PointClass::kBuilding));
  }

  Placer pl(w);
  if (arcade >= 0) {  // columns 1.5 m in front of the facade, a roof slab back to it
    double len;
    const Frame2 f = side_frame(c, arcade, &len);
    const double step = rng.uniform(2.6, 3.4), r = rng.uniform(0.18, 0.26), top = rng.uniform(3.3, 4.0);
    for (double u = 1.2; u < len - 1.0; u += step)
      pl.place(f.to_world(u, -1.5), r, [&] { add_column(w, rng, f.to_world(u, -1.5), r, top + 0.3); });
    const double z = floor_at(w, f.to_world(0.5 * len, 0)) + top;
    w.prims.push_back(
        frame_box(f, 0.5 * len, -0.9, 0.5 * len, 0.9 + r, z, z + 0.35, Material::kConcrete, PointClass::kBuilding));
  }

  // Inside the loop: a centre piece, columns and benches; by the facades and anywhere else in the
  // courtyard: benches, planters, trees, lamps, bollards, bins and movable furniture.
  Eigen::Vector2d lo = w.walkway.front(), hi = lo;
  for (const auto& p : w.walkway) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  const double room = 0.5 * std::min(hi.x() - lo.x(), hi.y() - lo.y()) - kClear - 0.7;
  for (int t = 0; t < 6; ++t) {
    const Eigen::Vector2d xy = mid + uniform2(rng, {-1, -1}, {1, 1});
    if (pl.place(xy, std::max(0.8, room), [&] { add_centre_piece(w, rng, xy, std::max(0.8, room)); })) break;
  }
  const auto anywhere = [&]() { return uniform2(rng, {c.x0 + 0.4, c.y0 + 0.4}, {c.x1 - 0.4, c.y1 - 0.4}); };
  const auto near_mid = [&]() { return Eigen::Vector2d(mid + uniform2(rng, {-room, -room}, {room, room})); };
  // A point 0.8 m or more from the corners, depth_min..depth_max in front of a random facade.
  const auto by_facade = [&](double depth_min, double depth_max, double* yaw) {
    double len;
    const Frame2 f = side_frame(c, rng.integer(0, 3), &len);
    *yaw = f.yaw;
    const Eigen::Vector2d uw = uniform2(rng, {0.8, depth_min}, {len - 0.8, depth_max});
    return f.to_world(uw.x(), -uw.y());
  };
  const auto tries = [&](int n, auto&& one) {
    for (int k = 0, t = 0; k < n && t < 15 * n; ++t) k += one() ? 1 : 0;
  };
  tries(rng.integer(1, 3), [&] {
    const Eigen::Vector2d xy = near_mid();
    const double r = rng.uniform(0.22, 0.4), top = rng.uniform(3.2, 5.0);
    return pl.place(xy, r, [&] { add_column(w, rng, xy, r, top); });
  });
  tries(rng.integer(3, 6), [&] {
    double yaw;  // along the facade, the backrest towards it
    const Eigen::Vector2d xy = by_facade(0.5, 0.9, &yaw);
    return pl.place(xy, 1.0, [&] { add_bench(w, rng, Frame2{xy, yaw}); });
  });
  tries(rng.integer(1, 3), [&] {
    const Eigen::Vector2d xy = near_mid();
    return pl.place(xy, 1.0, [&] { add_bench(w, rng, Frame2{xy, rng.uniform(0, kPi)}); });
  });
  tries(rng.integer(2, 5), [&] {
    double yaw;
    const Eigen::Vector2d xy = rng.chance(0.5) ? by_facade(0.7, 1.4, &yaw) : anywhere();
    return pl.place(xy, 0.9, [&] { add_planter(w, rng, Frame2{xy, rng.chance(0.5) ? 0.0 : rng.uniform(0, kPi)}); });
  });
  // Nothing tall under the arcade roof (it spans 2.1 m from its facade).
  const auto off_arcade = [&](const Eigen::Vector2d& xy, double margin) {
    const double in[4] = {xy.y() - c.y0, c.y1 - xy.y(), xy.x() - c.x0, c.x1 - xy.x()};
    return arcade < 0 || in[arcade] > 2.1 + margin;
  };
  tries(rng.integer(2, 4), [&] {
    const Eigen::Vector2d xy = anywhere();
    return off_arcade(xy, 2.5) && pl.place(xy, 2.0, [&] { add_tree(w, rng, xy, rng.uniform(0.75, 1.0)); });
  });
  tries(rng.integer(2, 4), [&] {
    double yaw;
    const Eigen::Vector2d xy = rng.chance(0.6) ? by_facade(0.4, 1.0, &yaw) : anywhere();
    return off_arcade(xy, 0.4) && pl.place(xy, 0.3, [&] { add_lamp(w, rng, xy); });
  });
  tries(rng.integer(3, 8), [&] {  // bollards and bins
    double yaw;
    const Eigen::Vector2d xy = rng.chance(0.5) ? by_facade(0.3, 1.3, &yaw) : anywhere();
    const bool bin = rng.chance(0.3);
    return pl.place(xy, bin ? 0.35 : 0.15, [&] {
      const double z = floor_at(w, xy);
      w.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.1, z + (bin ? 1.0 : 0.9), bin ? 0.3 : 0.1, Material::kMetal,
                                      bin ? PointClass::kWall : PointClass::kPole));
    });
  });
  tries(rng.integer(4, 8), [&] {
    const Eigen::Vector2d xy = anywhere();
    return pl.place(xy, 1.0, [&] { add_movable(w, rng, Frame2{xy, rng.uniform(0, 2 * kPi)}); });
  });
  return w;
}

}  // namespace reloc::sim
