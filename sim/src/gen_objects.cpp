// Object models: buildings with facade relief, walls/fences, trees, hedges, poles, vehicles,
// pedestrians. All sizes in metres; z is taken from the ground under the object.
#include <algorithm>
#include <cmath>

#include "gen_internal.hpp"

namespace reloc::sim {

Primitive frame_box(const Frame2& f, double u, double w, double hu, double hw, double z0, double z1, Material m,
                    PointClass cls) {
  const Eigen::Vector2d c = f.to_world(u, w);
  return make_box(Eigen::Vector3d(c.x(), c.y(), 0.5 * (z0 + z1)), Eigen::Vector3d(hu, hw, 0.5 * (z1 - z0)), f.yaw, m,
                  cls);
}

namespace {

Material facade_material(Rng& rng) {
  const double r = rng.uniform();
  if (r < 0.35) return Material::kBrick;
  if (r < 0.7) return Material::kPlaster;
  return Material::kConcrete;
}

// Lowest ground under a footprint (sample corners + centre) so buildings never float.
double min_ground(const World& world, const Frame2& f, double u0, double u1, double w0, double w1) {
  double z = 1e9;
  for (double u : {u0, 0.5 * (u0 + u1), u1})
    for (double w : {w0, 0.5 * (w0 + w1), w1}) {
      const Eigen::Vector2d p = f.to_world(u, w);
      z = std::min(z, world.ground.height(p.x(), p.y()));
    }
  return z;
}

void push(World& world, Primitive p, float reflect) {
  p.reflect = reflect;
  world.prims.push_back(p);
}

}  // namespace

void add_building(World& world, Rng& rng, const Frame2& f, double u0, double frontage, double setback, double depth) {
  const PointClass B = PointClass::kBuilding;
  const Material mat = facade_material(rng);
  const float refl = static_cast<float>(rng.uniform(0.75, 1.25));
  // Heights: mostly 2-5 storeys, some towers.
  const double floor_h = rng.uniform(2.9, 3.6);
  int floors = rng.chance(0.12) ? rng.integer(7, 12) : rng.integer(1, 5);
  const double height = floors * floor_h + rng.uniform(0.3, 1.2);
  const double u1 = u0 + frontage, w0 = setback, w1 = setback + depth;
  const double zb = min_ground(world, f, u0, u1, w0, w1) - 0.5;
  const double top = zb + 0.5 + height;
  const double um = 0.5 * (u0 + u1);
  push(world, frame_box(f, um, 0.5 * (w0 + w1), 0.5 * frontage, 0.5 * depth, zb, top, mat, B), refl);

  // Footprint variety: an L wing behind, or a tiered set-back top.
  const double shape = rng.uniform();
  if (shape < 0.3 && frontage > 12) {
    const double wing_u = rng.uniform(0.3, 0.5) * frontage;
    const double wing_d = rng.uniform(6, 14);
    const bool left = rng.chance(0.5);
    const double cu = left ? u0 + 0.5 * wing_u : u1 - 0.5 * wing_u;
    push(
        world,
        frame_box(f, cu, w1 + 0.5 * wing_d, 0.5 * wing_u, 0.5 * wing_d, zb, top - rng.uniform(0, 0.5) * height, mat, B),
        refl);
  } else if (shape < 0.55 && floors >= 3) {
    const double inset = rng.uniform(1.5, 4.0);
    const double extra = rng.integer(1, 3) * floor_h;
    push(world,
         frame_box(f, um, 0.5 * (w0 + w1) + 0.5 * inset, 0.5 * frontage - inset, 0.5 * depth - inset, top, top + extra,
                   mat, B),
         refl);
  }

  // Facade relief on the street side.
  const double zg = zb + 0.5;  // ground floor level
  if (rng.chance(0.5)) {  // pilasters
    const double step = rng.uniform(3.0, 5.5);
    const double proud = rng.uniform(0.2, 0.45);
    for (double u = u0 + 0.3; u <= u1 - 0.3; u += step)
      push(world, frame_box(f, u, w0 - 0.5 * proud, 0.22, 0.5 * proud, zb, top - 0.2, mat, B), refl);
  }
  if (rng.chance(0.6)) {  // floor ledges
    for (int k = 1; k < floors; ++k) {
      const double z = zg + k * floor_h;
      push(world, frame_box(f, um, w0 - 0.15, 0.5 * frontage, 0.15, z - 0.12, z + 0.12, Material::kConcrete, B), 1.0f);
    }
  }
  if (rng.chance(0.55)) {  // ribbon windows, slightly proud so they can win the ray
    for (int k = (rng.chance(0.5) ? 0 : 1); k < floors; ++k) {
      const double z = zg + k * floor_h;
      push(world,
           frame_box(f, um, w0 - 0.02, 0.5 * frontage - 0.8, 0.02, z + 0.9, z + floor_h - 0.6, Material::kGlass, B),
           1.0f);
    }
  }
  if (floors >= 2 && rng.chance(0.3)) {  // balconies
    const double bw = rng.uniform(2.0, 3.5);
    for (int k = 1; k < floors; ++k)
      for (double u = u0 + 2.0; u + bw <= u1 - 1.0; u += bw + rng.uniform(1.5, 3.0))
        push(world,
             frame_box(f, u + 0.5 * bw, w0 - 0.6, 0.5 * bw, 0.6, zg + k * floor_h - 0.1, zg + k * floor_h + 1.0,
                       Material::kMetal, B),
             1.0f);
  }
  if (rng.chance(0.35)) {  // shop awning over the sidewalk
    const double z = zg + rng.uniform(2.6, 3.2);
    push(world, frame_box(f, um, w0 - 0.8, 0.5 * frontage - 0.5, 0.8, z, z + 0.25, Material::kPlaster, B),
         static_cast<float>(rng.uniform(0.6, 1.6)));
  }
  push(world,
       frame_box(f, um, 0.5 * (w0 + w1), 0.5 * frontage + 0.3, 0.5 * depth + 0.3, top - 0.5, top, Material::kConcrete,
                 B),
       1.0f);  // cornice
  ++world.num_buildings;
}

void add_wall(World& world, Rng& rng, const Eigen::Vector2d& a, const Eigen::Vector2d& b, bool fence) {
  const Eigen::Vector2d d = b - a;
  const double len = d.norm();
  if (len < 0.5) return;
  const double yaw = std::atan2(d.y(), d.x());
  const Eigen::Vector2d m = 0.5 * (a + b);
  const double z0 = std::min(world.ground.height(a.x(), a.y()), world.ground.height(b.x(), b.y())) - 0.3;
  const double h = fence ? rng.uniform(1.1, 1.8) : rng.uniform(1.2, 2.6);
  Primitive p = make_box(Eigen::Vector3d(m.x(), m.y(), z0 + 0.5 * (h + 0.3)),
                         Eigen::Vector3d(0.5 * len, fence ? 0.03 : 0.15, 0.5 * (h + 0.3)), yaw,
                         fence ? Material::kMetal : (rng.chance(0.5) ? Material::kBrick : Material::kConcrete),
                         PointClass::kWall);
  if (fence) p.porosity = 0.55f;  // mesh: many pulses go through
  world.prims.push_back(p);
  if (fence) {
    const int posts = static_cast<int>(len / 2.5);
    for (int k = 0; k <= posts; ++k) {
      const Eigen::Vector2d q = a + d * (posts > 0 ? static_cast<double>(k) / posts : 0.0);
      world.prims.push_back(make_cylinder(q.x(), q.y(), z0, z0 + h + 0.4, 0.05, Material::kMetal, PointClass::kWall));
    }
  }
}

void add_tree(World& world, Rng& rng, const Eigen::Vector2d& xy, double scale) {
  const double z = world.ground.height(xy.x(), xy.y());
  const double trunk_h = rng.uniform(1.8, 3.5) * scale;
  const double trunk_r = rng.uniform(0.12, 0.3) * scale;
  world.prims.push_back(
      make_cylinder(xy.x(), xy.y(), z - 0.3, z + trunk_h + 0.8, trunk_r, Material::kBark, PointClass::kVegetation));
  const double rxy = rng.uniform(1.6, 3.4) * scale, rz = rng.uniform(1.4, 2.8) * scale;
  const double cz = z + trunk_h + 0.7 * rz;
  // Seasons: 0 summer (dense), 1 autumn (thinner, smaller), 2 winter (bare branches).
  const double scales[kNumSeasons] = {1.0, 0.85, 0.6};
  const float porosity[kNumSeasons] = {0.2f, 0.4f, 0.75f};
  for (int s = 0; s < kNumSeasons; ++s) {
    Primitive p = make_ellipsoid(Eigen::Vector3d(xy.x(), xy.y(), cz - (1 - scales[s]) * 0.5 * rz),
                                 Eigen::Vector3d(rxy, rxy, rz) * scales[s],
                                 s == 2 ? Material::kBark : Material::kFoliage, PointClass::kVegetation);
    p.group = kSeasonGroup0 + s;
    p.flags = kLabelTransientFlag;
    p.porosity = porosity[s];
    p.depth = 0.35f;
    world.prims.push_back(p);
  }
  world.trees.push_back(xy);
}

void add_hedge(World& world, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double height) {
  const Eigen::Vector2d d = b - a;
  const double len = d.norm();
  if (len < 0.5) return;
  const Eigen::Vector2d m = 0.5 * (a + b);
  const double z0 = world.ground.height(m.x(), m.y()) - 0.2;
  Primitive p = make_box(Eigen::Vector3d(m.x(), m.y(), z0 + 0.5 * (height + 0.2)),
                         Eigen::Vector3d(0.5 * len, 0.5, 0.5 * (height + 0.2)), std::atan2(d.y(), d.x()),
                         Material::kFoliage, PointClass::kVegetation);
  p.porosity = 0.1f;
  p.depth = 0.3f;
  world.prims.push_back(p);
}

void add_street_light(World& world, Rng& rng, const Eigen::Vector2d& xy, double yaw_to_road) {
  const double z = world.ground.height(xy.x(), xy.y());
  const double h = rng.uniform(6.0, 8.5);
  world.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.2, z + h, 0.09, Material::kMetal, PointClass::kPole));
  const Frame2 f{xy, yaw_to_road};
  const double arm = rng.uniform(1.0, 2.2);
  world.prims.push_back(
      frame_box(f, 0.5 * arm, 0, 0.5 * arm, 0.05, z + h - 0.15, z + h, Material::kMetal, PointClass::kPole));
  world.prims.push_back(
      frame_box(f, arm, 0, 0.35, 0.15, z + h - 0.3, z + h - 0.05, Material::kMetal, PointClass::kPole));
}

void add_sign(World& world, Rng& rng, const Eigen::Vector2d& xy, double yaw_to_road) {
  const double z = world.ground.height(xy.x(), xy.y());
  const double h = rng.uniform(2.2, 3.0);
  world.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.2, z + h, 0.04, Material::kMetal, PointClass::kPole));
  // The plate faces the traffic: it spans across the pole, perpendicular to the road direction.
  const Frame2 f{xy, yaw_to_road};
  const double s = rng.uniform(0.3, 0.45);
  world.prims.push_back(frame_box(f, 0.06, 0, 0.02, s, z + h - 2 * s, z + h, Material::kSign, PointClass::kPole));
}

void add_traffic_light(World& world, const Eigen::Vector2d& xy, double yaw_to_road) {
  const double z = world.ground.height(xy.x(), xy.y());
  world.prims.push_back(make_cylinder(xy.x(), xy.y(), z - 0.2, z + 4.2, 0.1, Material::kMetal, PointClass::kPole));
  const Frame2 f{xy, yaw_to_road};
  world.prims.push_back(frame_box(f, 0.2, 0, 0.15, 0.18, z + 3.0, z + 4.0, Material::kMetal, PointClass::kPole));
}

void add_car(std::vector<Primitive>& out, const Eigen::Vector2d& xy, double ground_z, double yaw, int kind,
             double paint_jitter, PointClass cls, uint16_t flags, int group) {
  static const double kLen[3] = {4.5, 4.8, 5.6}, kWid[3] = {1.8, 1.95, 2.05}, kBody[3] = {0.75, 0.95, 2.0},
                      kCab[3] = {0.5, 0.65, 0.0};
  kind = std::clamp(kind, 0, 2);
  const Frame2 f{xy, yaw};
  const double zb = ground_z + 0.25;
  const auto add = [&](Primitive p, float refl) {
    p.flags = flags;
    p.group = group;
    p.reflect = refl;
    out.push_back(p);
  };
  const float paint = static_cast<float>(std::clamp(1.0 + paint_jitter, 0.3, 2.0));
  add(frame_box(f, 0, 0, 0.5 * kLen[kind], 0.5 * kWid[kind], zb, zb + kBody[kind], Material::kCarPaint, cls), paint);
  if (kCab[kind] > 0)  // glass cabin, set back from the bonnet
    add(frame_box(f, -0.25, 0, 0.28 * kLen[kind], 0.45 * kWid[kind], zb + kBody[kind], zb + kBody[kind] + kCab[kind],
                  Material::kGlass, cls),
        1.0f);
  // Wheels: dark blocks under the body so the ground shows between them.
  for (double su : {-1.0, 1.0})
    for (double sw : {-1.0, 1.0})
      add(frame_box(f, su * 0.33 * kLen[kind], sw * (0.5 * kWid[kind] - 0.15), 0.32, 0.12, ground_z - 0.05, zb + 0.35,
                    Material::kAsphalt, cls),
          1.0f);
}

void add_pedestrian(std::vector<Primitive>& out, const Eigen::Vector2d& xy, double ground_z, double height,
                    uint16_t flags) {
  Primitive body = make_cylinder(xy.x(), xy.y(), ground_z, ground_z + 0.86 * height, 0.2, Material::kPlaster,
                                 PointClass::kPedestrian);
  body.flags = flags;
  out.push_back(body);
  Primitive head = make_ellipsoid(Eigen::Vector3d(xy.x(), xy.y(), ground_z + 0.93 * height),
                                  Eigen::Vector3d(0.1, 0.1, 0.12), Material::kSkin, PointClass::kPedestrian);
  head.flags = flags;
  out.push_back(head);
}

}  // namespace reloc::sim
