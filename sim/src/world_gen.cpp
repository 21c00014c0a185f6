// Procedural city: street grid on gentle terrain, blocks of varied type, street furniture,
// curb-side parking slots. Everything is drawn from one Rng seeded by params.seed, in a fixed
// order, so the same seed always gives the same world.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gen_internal.hpp"

namespace reloc::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSidewalk = 4.0;
constexpr double kGroundCell = 2.0;

struct Rect {
  double x0, y0, x1, y1;
  double w() const { return x1 - x0; }
  double h() const { return y1 - y0; }
};

std::vector<double> road_centres(Rng& rng, double half, double bmin, double bmax) {
  std::vector<double> c;
  for (double v = -half + rng.uniform(0.45, 0.7) * bmin; v < half - 0.35 * bmin; v += rng.uniform(bmin, bmax))
    c.push_back(v);
  return c;
}

// Gentle rolling terrain: two sine layers plus a tilt; slopes stay below ~6 %.
std::vector<double> terrain_heights(Rng& rng, double x0, double y0, int nx, int ny) {
  const double a1 = rng.uniform(0.8, 1.6), l1x = rng.uniform(250, 420), l1y = rng.uniform(250, 420);
  const double a2 = rng.uniform(0.2, 0.45), l2x = rng.uniform(70, 130), l2y = rng.uniform(70, 130);
  const double p1 = rng.uniform(0, 2 * kPi), p2 = rng.uniform(0, 2 * kPi), p3 = rng.uniform(0, 2 * kPi);
  const double tilt = rng.uniform(0.002, 0.012), tdir = rng.uniform(0, 2 * kPi);
  std::vector<double> h(static_cast<std::size_t>(nx + 1) * (ny + 1));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = x0 + i * kGroundCell, y = y0 + j * kGroundCell;
      h[static_cast<std::size_t>(j) * (nx + 1) + i] =
          a1 * std::sin(2 * kPi * x / l1x + p1) * std::cos(2 * kPi * y / l1y + p2) +
          a2 * std::sin(2 * kPi * (x / l2x + y / l2y) + p3) + tilt * (x * std::cos(tdir) + y * std::sin(tdir));
    }
  return h;
}

// Frames for the four sides of a lot: u runs along the street, w points into the block.
Frame2 side_frame(const Rect& lot, int side) {
  switch (side) {
    case 0: return {{lot.x0, lot.y0}, 0.0};  // south side, faces -y
    case 1: return {{lot.x1, lot.y1}, kPi};  // north, faces +y
    case 2: return {{lot.x0, lot.y1}, -0.5 * kPi};  // west, faces -x
    default: return {{lot.x1, lot.y0}, 0.5 * kPi};  // east, faces +x
  }
}

void urban_block(World& world, Rng& rng, const Rect& lot) {
  const double cap_y = std::min(24.0, 0.5 * lot.h() - 1.0);  // depth of south/north rows
  const double cap_x = std::min(24.0, 0.5 * lot.w() - 1.0);
  for (int side = 0; side < 4; ++side) {
    const Frame2 f = side_frame(lot, side);
    const bool ns = side < 2;
    const double len = ns ? lot.w() : lot.h();
    const double cap = ns ? cap_y : cap_x;
    const double u_start = ns ? 0.0 : cap_y, u_end = ns ? len : len - cap_y;
    double u = u_start;
    while (u < u_end - 5.0) {
      double frontage = rng.uniform(8.0, 28.0);
      if (u_end - (u + frontage) < 7.0) frontage = u_end - u;
      if (rng.uniform() < world.params.building_density && cap > 6.0) {
        const double setback = rng.chance(0.5) ? 0.0 : rng.uniform(0.5, 3.0);
        const double depth = rng.uniform(std::min(9.0, cap - setback), cap - setback);
        if (depth > 4.0) add_building(world, rng, f, u, frontage, setback, depth);
      } else {
        // An open lot: a wall, fence or hedge along the front, sometimes a tree behind it.
        const double r = rng.uniform();
        const Eigen::Vector2d a = f.to_world(u + 0.5, 0.3), b = f.to_world(u + frontage - 0.5, 0.3);
        if (r < 0.35)
          add_wall(world, rng, a, b, false);
        else if (r < 0.7)
          add_wall(world, rng, a, b, true);
        else
          add_hedge(world, a, b, rng.uniform(0.8, 1.6));
        if (rng.chance(0.6) && cap > 8)
          add_tree(world, rng, f.to_world(u + 0.5 * frontage, rng.uniform(4.0, cap - 2.0)), 1.0);
      }
      u += frontage + (rng.chance(0.5) ? 0.0 : rng.uniform(1.0, 5.0));
    }
  }
  // Courtyard trees in large blocks.
  if (lot.w() > 2 * cap_x + 10 && lot.h() > 2 * cap_y + 10) {
    const int n = rng.integer(0, 3);
    for (int k = 0; k < n; ++k)
      add_tree(
          world, rng,
          {rng.uniform(lot.x0 + cap_x + 3, lot.x1 - cap_x - 3), rng.uniform(lot.y0 + cap_y + 3, lot.y1 - cap_y - 3)},
          1.1);
  }
}

void park_block(World& world, Rng& rng, const Rect& lot) {
  std::vector<Eigen::Vector2d> placed;
  const int n = static_cast<int>(lot.w() * lot.h() / rng.uniform(60.0, 110.0));
  for (int k = 0, tries = 0; k < n && tries < 20 * n; ++tries) {
    const Eigen::Vector2d p(rng.uniform(lot.x0 + 1.5, lot.x1 - 1.5), rng.uniform(lot.y0 + 1.5, lot.y1 - 1.5));
    bool ok = true;
    for (const auto& q : placed) ok = ok && (p - q).norm() > 5.5;
    if (!ok) continue;
    placed.push_back(p);
    add_tree(world, rng, p, rng.uniform(0.8, 1.35));
    ++k;
  }
  for (int side = 0; side < 4; ++side) {
    if (!rng.chance(0.5)) continue;
    const Frame2 f = side_frame(lot, side);
    const double len = side < 2 ? lot.w() : lot.h();
    add_hedge(world, f.to_world(2.0, 0.6), f.to_world(0.45 * len, 0.6), rng.uniform(0.7, 1.3));
    add_hedge(world, f.to_world(0.55 * len, 0.6), f.to_world(len - 2.0, 0.6), rng.uniform(0.7, 1.3));
  }
  if (rng.chance(0.6)) {  // a kiosk / pavilion
    const Frame2 f{{rng.uniform(lot.x0 + 6, lot.x1 - 6), rng.uniform(lot.y0 + 6, lot.y1 - 6)}, rng.uniform(0, kPi)};
    const double z = world.ground.height(f.o.x(), f.o.y());
    world.prims.push_back(frame_box(f, 0, 0, 2.0, 2.5, z - 0.3, z + 3.2, Material::kPlaster, PointClass::kBuilding));
  }
}

void parking_block(World& world, Rng& rng, const Rect& lot) {
  // Rows of perpendicular bays; every bay is a transient slot.
  for (double y = lot.y0 + 4.0; y + 5.0 < lot.y1 - 2.0; y += 14.0) {
    for (int rowside = 0; rowside < 2; ++rowside) {
      const double cy = y + (rowside == 0 ? 2.5 : 9.0);
      if (cy + 2.5 > lot.y1 - 1.0) continue;
      for (double x = lot.x0 + 3.0; x + 2.0 < lot.x1 - 2.0; x += 2.8)
        world.parking.push_back({{x + 1.0, cy}, rowside == 0 ? 0.5 * kPi : -0.5 * kPi, -1});
    }
    add_street_light(world, rng, {0.5 * (lot.x0 + lot.x1), y + 5.75}, 0.0);
  }
  const Frame2 f = side_frame(lot, rng.integer(0, 3));
  add_wall(world, rng, f.to_world(1.0, 0.4), f.to_world(12.0, 0.4), false);
}

void industrial_block(World& world, Rng& rng, const Rect& lot) {
  const Frame2 f = side_frame(lot, rng.integer(0, 1));
  const double len = lot.w(), deep = lot.h();
  const double frontage = rng.uniform(0.55, 0.8) * len, depth = rng.uniform(0.5, 0.75) * deep;
  const double u0 = rng.uniform(2.0, len - frontage - 2.0), w0 = rng.uniform(4.0, 8.0);
  const double z = world.ground.height(f.to_world(u0, w0).x(), f.to_world(u0, w0).y()) - 0.8;
  const double h = rng.uniform(6.0, 12.0);
  const PointClass B = PointClass::kBuilding;
  world.prims.push_back(
      frame_box(f, u0 + 0.5 * frontage, w0 + 0.5 * depth, 0.5 * frontage, 0.5 * depth, z, z + h, Material::kMetal, B));
  for (double u = u0 + 3.0; u + 4.0 < u0 + frontage; u += rng.uniform(7.0, 12.0))  // loading docks
    world.prims.push_back(frame_box(f, u + 2.0, w0 - 0.6, 2.0, 0.6, z, z + 2.1, Material::kConcrete, B));
  for (int k = 0; k < 3; ++k)  // roof units
    world.prims.push_back(frame_box(f, u0 + rng.uniform(3, frontage - 3), w0 + rng.uniform(3, depth - 3),
                                    rng.uniform(0.8, 2.0), rng.uniform(0.8, 2.0), z + h, z + h + rng.uniform(1, 2.5),
                                    Material::kMetal, B));
  add_wall(world, rng, f.to_world(0.5, 0.3), f.to_world(u0 - 1.0, 0.3), true);
  add_wall(world, rng, f.to_world(u0 + frontage + 1.0, 0.3), f.to_world(len - 0.5, 0.3), true);
  ++world.num_buildings;
}

// Sidewalk furniture and curb-side parking along one side of a road segment.
void road_side(World& world, Rng& rng, const Road& road, double a, double b, int sign) {
  const double hw = road.half_width;
  const auto at = [&](double along, double off) {  // off > 0: away from the road centre
    const double across = road.centre + sign * (hw + off);
    return road.along_x ? Eigen::Vector2d(along, across) : Eigen::Vector2d(across, along);
  };
  // yaw pointing from the sidewalk toward the road centre
  const double to_road = road.along_x ? (sign > 0 ? -0.5 * kPi : 0.5 * kPi) : (sign > 0 ? kPi : 0.0);
  const double seg = b - a;
  if (seg < 8.0) return;
  const double light_step = rng.uniform(24.0, 34.0);
  for (double s = a + rng.uniform(3.0, 0.5 * light_step); s < b - 3.0; s += light_step)
    add_street_light(world, rng, at(s, 0.6), to_road);
  if (rng.chance(0.45)) {  // an avenue of trees
    const double step = rng.uniform(8.0, 12.0);
    for (double s = a + 0.5 * step; s < b - 2.0; s += step)
      if (std::fmod(s - a, light_step) > 2.0) add_tree(world, rng, at(s, 1.7), rng.uniform(0.8, 1.1));
  }
  if (rng.chance(0.6)) add_sign(world, rng, at(b - rng.uniform(2.0, 5.0), 0.5), to_road);
  // Parallel parking in the lane next to the curb; cars face the local traffic direction.
  if (seg > 24.0 && rng.chance(0.7)) {
    const double yaw = road.along_x ? (sign < 0 ? 0.0 : kPi) : (sign < 0 ? kPi : 0.0);
    const double z0 = rng.uniform(a + 6.0, a + 0.4 * seg), z1 = rng.uniform(z0 + 0.3 * seg, b - 6.0);
    for (double s = z0; s + 5.5 < z1; s += rng.uniform(6.0, 7.5))
      world.parking.push_back({at(s + 2.8, -1.25), yaw, -1});
  }
}

void streets(World& world, Rng& rng, const std::vector<Road>& roads) {
  for (const Road& r : roads) {
    // Crossing roads split this road into segments.
    std::vector<std::pair<double, double>> cross;
    for (const Road& o : roads)
      if (o.along_x != r.along_x) cross.emplace_back(o.centre - o.half_width, o.centre + o.half_width);
    std::sort(cross.begin(), cross.end());
    double lo = r.along_x ? world.x_min : world.y_min;
    const double hi_end = r.along_x ? world.x_max : world.y_max;
    cross.emplace_back(hi_end, hi_end);
    for (const auto& c : cross) {
      for (int sign : {-1, 1}) road_side(world, rng, r, lo + 1.0, c.first - 1.0, sign);
      lo = c.second;
    }
  }
  // Traffic lights at some intersections.
  for (const Road& rx : roads) {
    if (rx.along_x) continue;
    for (const Road& ry : roads) {
      if (!ry.along_x || !rng.chance(0.5)) continue;
      for (int sx : {-1, 1})
        for (int sy : {-1, 1}) {
          const Eigen::Vector2d p(rx.centre + sx * (rx.half_width + 0.8), ry.centre + sy * (ry.half_width + 0.8));
          add_traffic_light(world, p, std::atan2(-sy, -sx));
        }
    }
  }
}

// Each parking slot gets two car variants; a traversal switches on at most one of them.
void parking_cars(World& world, Rng& rng) {
  for (ParkingSlot& slot : world.parking) {
    slot.group = world.num_groups;
    for (int v = 0; v < 2; ++v) {
      const int g = world.new_group();
      const double kind_r = rng.uniform();
      const int kind = kind_r < 0.6 ? 0 : (kind_r < 0.9 ? 1 : 2);
      const Eigen::Vector2d d(std::cos(slot.yaw), std::sin(slot.yaw));
      const Eigen::Vector2d xy = slot.xy + d * rng.uniform(-0.4, 0.4);
      add_car(world.prims, xy, world.ground.height(xy.x(), xy.y()), slot.yaw + rng.uniform(-0.03, 0.03), kind,
              rng.uniform(-0.6, 0.8), PointClass::kParkedCar, kLabelTransientFlag, g);
    }
  }
}

}  // namespace

World build_world(const WorldParams& params) {
  if (params.kind == WorldKind::kSite) return build_site(params);
  if (!(params.size >= 60.0)) throw std::invalid_argument("world size must be >= 60 m");
  if (!(params.block_min >= 30.0 && params.block_max >= params.block_min))
    throw std::invalid_argument("block sizes must satisfy 30 <= min <= max");
  World world;
  world.params = params;
  Rng rng(hash_keys(params.seed, 0x574F524CULL));  // "WORL"
  const double half = 0.5 * params.size;
  world.x_min = world.y_min = -half;
  world.x_max = world.y_max = half;
  world.num_groups = kSeasonGroup0 + kNumSeasons;

  world.road_x = road_centres(rng, half, params.block_min, params.block_max);
  world.road_y = road_centres(rng, half, params.block_min, params.block_max);
  std::vector<Road> roads;
  double min_hw = 1e9;
  for (double c : world.road_y) roads.push_back({true, c, rng.uniform(5.6, 7.2)});
  for (double c : world.road_x) roads.push_back({false, c, rng.uniform(5.6, 7.2)});
  for (const Road& r : roads) min_hw = std::min(min_hw, r.half_width);
  world.road_half_width = min_hw;

  const int n = static_cast<int>(std::ceil(params.size / kGroundCell));
  world.ground = Ground(-half, -half, kGroundCell, n, n, terrain_heights(rng, -half, -half, n, n), roads, 0.15);

  // Blocks between roads (and the world edge).
  const auto intervals = [&](bool along_x) {
    std::vector<std::pair<double, double>> iv;
    double lo = -half;
    for (const Road& r : roads) {
      if (r.along_x != along_x) continue;
      iv.emplace_back(lo, r.centre - r.half_width);
      lo = r.centre + r.half_width;
    }
    iv.emplace_back(lo, half);
    return iv;
  };
  const auto xs = intervals(false), ys = intervals(true);
  for (const auto& bx : xs)
    for (const auto& by : ys) {
      const Rect lot{bx.first + kSidewalk, by.first + kSidewalk, bx.second - kSidewalk, by.second - kSidewalk};
      if (lot.w() < 12.0 || lot.h() < 12.0) continue;
      // The traversal loop runs near the centre, where SCR needs distinctive structure: parks
      // and parking lots only appear away from it.
      const double r = rng.uniform();
      const double centre_dist = std::hypot(0.5 * (lot.x0 + lot.x1), 0.5 * (lot.y0 + lot.y1));
      const bool outer = centre_dist > 0.3 * params.size;
      if (r < 0.72)
        urban_block(world, rng, lot);
      else if (r < 0.82 && outer)
        park_block(world, rng, lot);
      else if (r < 0.9 && outer && lot.w() > 25 && lot.h() > 20)
        parking_block(world, rng, lot);
      else if (r >= 0.9 && lot.w() > 30 && lot.h() > 30)
        industrial_block(world, rng, lot);
      else
        urban_block(world, rng, lot);
    }
  streets(world, rng, roads);
  parking_cars(world, rng);
  return world;
}

}  // namespace reloc::sim
