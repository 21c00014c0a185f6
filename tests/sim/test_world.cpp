// World generation and ray casting: determinism, content, terrain, and the acceleration grid
// against brute force.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>

#include "reloc/sim/raycast.hpp"
#include "reloc/sim/rng.hpp"
#include "reloc/sim/world.hpp"

using namespace reloc;
using namespace reloc::sim;

namespace {
WorldParams small_world(uint64_t seed) {
  WorldParams p;
  p.seed = seed;
  p.size = 200;
  p.block_min = 48;
  p.block_max = 65;
  return p;
}

bool same_prim(const Primitive& a, const Primitive& b) {
  return a.type == b.type && a.material == b.material && a.cls == b.cls && a.group == b.group && a.c == b.c &&
         a.h == b.h && a.cos_yaw == b.cos_yaw && a.sin_yaw == b.sin_yaw && a.porosity == b.porosity &&
         a.reflect == b.reflect;
}
}  // namespace

TEST(SimWorld, SameSeedSameWorldOtherSeedOtherWorld) {
  const World a = build_world(small_world(7)), b = build_world(small_world(7));
  ASSERT_EQ(a.prims.size(), b.prims.size());
  for (std::size_t i = 0; i < a.prims.size(); ++i) ASSERT_TRUE(same_prim(a.prims[i], b.prims[i])) << i;
  const World c = build_world(small_world(8));
  bool differs = c.prims.size() != a.prims.size();
  for (std::size_t i = 0; !differs && i < a.prims.size(); ++i) differs = !same_prim(a.prims[i], c.prims[i]);
  EXPECT_TRUE(differs);
}

TEST(SimWorld, HasEveryKindOfObject) {
  const World w = build_world(small_world(3));
  std::map<PointClass, int> count;
  for (const Primitive& p : w.prims) ++count[p.cls];
  EXPECT_GE(w.num_buildings, 10);
  EXPECT_GT(count[PointClass::kBuilding], 3 * w.num_buildings);  // facade relief, wings, cornices
  EXPECT_GT(count[PointClass::kVegetation], 20);
  EXPECT_GT(count[PointClass::kPole], 20);
  EXPECT_GT(count[PointClass::kParkedCar], 20);
  EXPECT_GT(count[PointClass::kWall], 0);
  EXPECT_GT(w.parking.size(), 10u);
  EXPECT_GE(w.road_x.size(), 2u);
  EXPECT_GE(w.road_y.size(), 2u);
  // Buildings of varied height.
  double hmin = 1e9, hmax = 0;
  for (const Primitive& p : w.prims)
    if (p.cls == PointClass::kBuilding && p.group < 0) {
      const double h = p.hi().z() - w.ground.height(p.c.x(), p.c.y());
      if (h > 3) hmin = std::min(hmin, h), hmax = std::max(hmax, h);
    }
  EXPECT_GT(hmax - hmin, 8.0);
}

TEST(SimWorld, TerrainIsGentleAndCurbsAreSteps) {
  const World w = build_world(small_world(5));
  const Ground& g = w.ground;
  double max_slope = 0, zmin = 1e9, zmax = -1e9;
  for (int j = 0; j < g.ny(); ++j)
    for (int i = 0; i < g.nx(); ++i) {
      max_slope = std::max(max_slope, std::abs(g.vertex(i + 1, j) - g.vertex(i, j)) / g.cell());
      max_slope = std::max(max_slope, std::abs(g.vertex(i, j + 1) - g.vertex(i, j)) / g.cell());
      zmin = std::min(zmin, g.vertex(i, j));
      zmax = std::max(zmax, g.vertex(i, j));
    }
  EXPECT_LT(max_slope, 0.08);
  EXPECT_GT(zmax - zmin, 0.3);  // not flat
  const Road& r = g.roads().front();
  const double x = 0.5 * (w.road_x[0] + w.road_x[1]);  // mid-block, away from intersections
  const double y_in = r.centre + r.half_width - 0.01, y_out = r.centre + r.half_width + 0.01;
  EXPECT_TRUE(g.on_road(x, y_in));
  EXPECT_FALSE(g.on_road(x, y_out));
  EXPECT_NEAR(g.height(x, y_out) - g.height(x, y_in), g.curb_height(), 0.01);
}

// The grid traversal must find exactly what testing every primitive finds.
TEST(SimWorld, GridCastMatchesBruteForce) {
  const World w = build_world(small_world(11));
  const Raycaster caster(w);
  std::vector<uint8_t> on(static_cast<std::size_t>(w.num_groups), 1);
  Rng rng(99);
  int prim_hits = 0, ground_hits = 0;
  for (int k = 0; k < 3000; ++k) {
    const Eigen::Vector3d o(rng.uniform(-60, 60), rng.uniform(-60, 60), 0);
    const Eigen::Vector3d origin(o.x(), o.y(), w.ground.height(o.x(), o.y()) + rng.uniform(1.5, 3.0));
    const double az = rng.uniform(0, 6.283), el = rng.uniform(-0.5, 0.2);
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    Hit hit;
    const bool found = caster.cast(origin, d, 0.5, 100, on, nullptr, 0, &hit);
    // Brute force over primitives (porous ones are randomised; skip rays whose answer is one).
    double best = 100;
    int best_id = -1;
    for (int i = 0; i < static_cast<int>(w.prims.size()); ++i) {
      double t0, t1;
      Eigen::Vector3d n;
      if (w.prims[i].porosity == 0 && intersect(w.prims[i], origin, d, best, &t0, &t1, &n) && t0 > 0.5)
        best = t0, best_id = i;
    }
    if (found && hit.prim >= 0 && w.prims[hit.prim].porosity > 0) continue;
    if (found && hit.prim == -1) {
      ++ground_hits;
      const Eigen::Vector3d p = origin + d * hit.t;
      const bool face = std::abs(hit.normal.z()) < 1e-9;  // a curb's vertical face
      if (!face) {
        EXPECT_NEAR(p.z(), w.ground.height(p.x(), p.y()), 1e-6);
      }
      EXPECT_LE(hit.t, best + 1e-9) << "ground hit behind a primitive";
      continue;
    }
    if (best_id >= 0) {
      ++prim_hits;
      ASSERT_TRUE(found) << "grid missed primitive " << best_id;
      EXPECT_NEAR(hit.t, best, 1e-9);
    }
  }
  EXPECT_GT(prim_hits, 300);
  EXPECT_GT(ground_hits, 300);
}

TEST(SimWorld, PrimitiveIntersections) {
  const Primitive box = make_box({0, 0, 1}, {1, 2, 1}, 0.5, Material::kBrick, PointClass::kBuilding);
  double t0, t1;
  Eigen::Vector3d n;
  ASSERT_TRUE(intersect(box, {-10, 0, 1}, {1, 0, 0}, 100, &t0, &t1, &n));
  EXPECT_LT(n.x(), 0);  // faces the ray
  EXPECT_FALSE(intersect(box, {0, 0, 1}, {1, 0, 0}, 100, &t0, &t1, &n));  // origin inside
  const Primitive cyl = make_cylinder(5, 0, 0, 3, 0.5, Material::kMetal, PointClass::kPole);
  ASSERT_TRUE(intersect(cyl, {0, 0, 1}, {1, 0, 0}, 100, &t0, &t1, &n));
  EXPECT_NEAR(t0, 4.5, 1e-12);
  EXPECT_NEAR(t1, 5.5, 1e-12);
  EXPECT_FALSE(intersect(cyl, {0, 0, 3.5}, {1, 0, 0}, 100, &t0, &t1, &n));  // above the top
  const Primitive ell = make_ellipsoid({0, 10, 2}, {1, 1, 2}, Material::kFoliage, PointClass::kVegetation);
  ASSERT_TRUE(intersect(ell, {0, 0, 2}, {0, 1, 0}, 100, &t0, &t1, &n));
  EXPECT_NEAR(t0, 9.0, 1e-12);
  EXPECT_NEAR(n.y(), -1.0, 1e-9);
}
