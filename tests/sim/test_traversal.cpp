// Traversals: pose spacing and attitude, reverse-direction test stretches, dynamic objects that
// differ between traversals, and static structure that is the same in every traversal.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <unordered_map>

#include "sim_test_util.hpp"

using namespace reloc;
using namespace reloc::sim;
using reloc::sim::testing::scan_of;

namespace {
double heading(const Pose& p) { return std::atan2(p.linear()(1, 0), p.linear()(0, 0)); }
double angle_diff(double a, double b) { return std::abs(std::remainder(a - b, 2 * M_PI)); }

struct Fixture {
  GenConfig cfg;
  Plan plan;
  Raycaster* caster = nullptr;
  Fixture() {
    cfg = reloc::sim::testing::tiny_hdl32(30);
    cfg.sensor.az_res_deg = 0.4;
    cfg.test = 3;  // forward, U-turn, reverse
    plan = make_plan(cfg);
    caster = new Raycaster(plan.world);
  }
};
Fixture& fx() {
  static Fixture f;
  return f;
}

// Voxel hash of world points for nearest-neighbour queries (0.5 m cells, 27-cell search).
struct Grid {
  std::unordered_map<int64_t, std::vector<Eigen::Vector3d>> cells;
  static int64_t key(const Eigen::Vector3d& p) {
    const int64_t x = static_cast<int64_t>(std::floor(p.x() * 2)) + 100000,
                  y = static_cast<int64_t>(std::floor(p.y() * 2)) + 100000,
                  z = static_cast<int64_t>(std::floor(p.z() * 2)) + 1000;
    return (x << 40) | (y << 16) | z;
  }
  void add(const Eigen::Vector3d& p) { cells[key(p)].push_back(p); }
  double nearest(const Eigen::Vector3d& p) const {
    double best = 1e9;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells.find(key(p + 0.5 * Eigen::Vector3d(dx, dy, dz)));
          if (it == cells.end()) continue;
          for (const auto& q : it->second) best = std::min(best, (q - p).norm());
        }
    return best;
  }
};

bool persistent_static(const PointLabel& l) {
  const auto c = static_cast<PointClass>(l.cls);
  return l.flags == 0 && (c == PointClass::kGround || c == PointClass::kBuilding || c == PointClass::kPole);
}

// The pair of scans (drive a, drive b) whose poses are closest.
std::pair<std::size_t, std::size_t> closest_pair(const Drive& a, const Drive& b) {
  double best = 1e9;
  std::pair<std::size_t, std::size_t> out{0, 0};
  for (std::size_t i = 0; i < a.T_world_lidar.size(); ++i)
    for (std::size_t j = 0; j < b.T_world_lidar.size(); ++j) {
      const double d = (a.T_world_lidar[i].translation() - b.T_world_lidar[j].translation()).norm();
      if (d < best) best = d, out = {i, j};
    }
  return out;
}
}  // namespace

TEST(SimTraversal, PosesLikeA10HzSensorOnACar) {
  for (const Drive& d : fx().plan.drives) {
    ASSERT_EQ(d.T_world_lidar.size(), 30u);
    ASSERT_EQ(d.times.size(), 30u);
    for (std::size_t k = 1; k < d.T_world_lidar.size(); ++k) {
      const double step = (d.T_world_lidar[k].translation() - d.T_world_lidar[k - 1].translation()).norm();
      EXPECT_GT(step, 0.1) << d.spec.name << " " << k;
      EXPECT_LT(step, 1.6) << d.spec.name << " " << k;
      EXPECT_NEAR(d.times[k] - d.times[k - 1], 0.1, 1e-12);
    }
    for (const Pose& p : d.T_world_lidar) {
      const Eigen::Vector3d up = p.linear().col(2);
      EXPECT_GT(up.z(), std::cos(6.0 * M_PI / 180));  // roll/pitch within a few degrees
      EXPECT_TRUE((p.linear().transpose() * p.linear()).isIdentity(1e-9));
      const Eigen::Vector3d t = p.translation();
      EXPECT_NEAR(t.z() - fx().plan.world.ground.terrain(t.x(), t.y()), fx().cfg.sensor.mount_height, 0.05);
    }
  }
}

TEST(SimTraversal, RollAndPitchFollowTheTerrain) {
  double max_tilt = 0;
  for (const Drive& d : fx().plan.drives)
    for (const Pose& p : d.T_world_lidar) max_tilt = std::max(max_tilt, std::acos(std::min(1.0, p.linear()(2, 2))));
  EXPECT_GT(max_tilt, 0.002);  // not perfectly level
}

TEST(SimTraversal, TrainAndTestShareStreetsAndSomeTestsDriveAgainstTraining) {
  const auto& drives = fx().plan.drives;
  int against = 0, with = 0;
  for (const Drive& t : drives) {
    if (t.spec.role != "test") continue;
    for (const Pose& q : t.T_world_lidar) {
      double best = 1e9, dh = 0;
      for (const Drive& r : drives) {
        if (r.spec.role != "train") continue;
        for (const Pose& p : r.T_world_lidar) {
          const double d = (p.translation() - q.translation()).head<2>().norm();
          if (d < best) best = d, dh = angle_diff(heading(p), heading(q));
        }
      }
      if (best > 8.0) continue;  // not covered by training
      (dh > 0.75 * M_PI ? against : with) += 1;
    }
  }
  EXPECT_GT(with, 20);
  EXPECT_GT(against, 10) << "no test stretch drives against the training heading";
}

TEST(SimTraversal, DynamicObjectsPresentAndDifferentBetweenTraversals) {
  const auto& f = fx();
  const auto [i, j] = closest_pair(f.plan.drives[0], f.plan.drives[1]);
  const Scan a = scan_of(f.plan, *f.caster, f.cfg, 0, i), b = scan_of(f.plan, *f.caster, f.cfg, 1, j);
  Grid gb;
  int dyn_a = 0, dyn_b = 0, matched = 0;
  for (std::size_t k = 0; k < b.cloud.size(); ++k)
    if (b.labels[k].dynamic()) gb.add(f.plan.drives[1].T_world_lidar[j] * b.cloud.xyz[k].cast<double>()), ++dyn_b;
  for (std::size_t k = 0; k < a.cloud.size(); ++k) {
    if (!a.labels[k].dynamic()) continue;
    ++dyn_a;
    const auto c = static_cast<PointClass>(a.labels[k].cls);
    EXPECT_TRUE(c == PointClass::kMovingCar || c == PointClass::kPedestrian);
    matched += gb.nearest(f.plan.drives[0].T_world_lidar[i] * a.cloud.xyz[k].cast<double>()) < 0.3;
  }
  EXPECT_GT(dyn_a, 50);
  EXPECT_GT(dyn_b, 50);
  EXPECT_LT(matched, dyn_a / 4) << "dynamic objects are in the same places in two traversals";
  EXPECT_NE(f.plan.drives[0].group_on, f.plan.drives[1].group_on);  // parked cars / season differ
}

// A static world point seen in traversal A is seen again at the same place from traversal B:
// cast a ray from B's pose towards it and the return must land on it within the range noise.
TEST(SimTraversal, StaticStructureReobservedWithinNoise) {
  const auto& f = fx();
  const Drive& da = f.plan.drives[0];
  const Drive& db = f.plan.drives[1];
  const auto [i, j] = closest_pair(da, db);
  const Scan a = scan_of(f.plan, *f.caster, f.cfg, 0, i);
  const Scan b = scan_of(f.plan, *f.caster, f.cfg, 1, j);
  const DynamicScene dyn(dynamic_prims(f.plan.world, db, j), db.T_world_lidar[j].translation(), 100);
  const Eigen::Vector3d ob = db.T_world_lidar[j].translation();
  int same = 0, occluded = 0, missing = 0;
  for (std::size_t k = 0; k < a.cloud.size(); k += 7) {
    if (!persistent_static(a.labels[k])) continue;
    const Eigen::Vector3d p = da.T_world_lidar[i] * a.cloud.xyz[k].cast<double>();
    const double dist = (p - ob).norm();
    if (dist < 2 || dist > 90) continue;
    Hit hit;
    const bool found = f.caster->cast(ob, (p - ob) / dist, 0.5, 100, db.group_on, &dyn, k, &hit);
    if (!found || hit.t > dist + 0.1)
      ++missing;
    else if (hit.t < dist - 0.1)
      ++occluded;
    else
      ++same;
  }
  EXPECT_GT(same, 1000);
  EXPECT_LT(missing, (same + occluded + missing) / 50) << "static structure changed between traversals";

  // And in the recorded scans themselves: points on facades and poles of A have a neighbour in
  // B (vertical surfaces: ring spacing there is ~0.2 m at 10 m, unlike on the ground).
  const auto vertical = [](const PointLabel& l) {
    return l.flags == 0 &&
           (l.cls == static_cast<uint16_t>(PointClass::kBuilding) || l.cls == static_cast<uint16_t>(PointClass::kPole));
  };
  Grid gb;
  for (std::size_t k = 0; k < b.cloud.size(); ++k)
    if (vertical(b.labels[k])) gb.add(db.T_world_lidar[j] * b.cloud.xyz[k].cast<double>());
  std::vector<double> nn;
  for (std::size_t k = 0; k < a.cloud.size(); k += 3)
    if (vertical(a.labels[k])) {
      const Eigen::Vector3d p = da.T_world_lidar[i] * a.cloud.xyz[k].cast<double>();
      if ((p - da.T_world_lidar[i].translation()).norm() < 30) nn.push_back(gb.nearest(p));
    }
  ASSERT_GT(nn.size(), 200u);
  std::sort(nn.begin(), nn.end());
  EXPECT_LT(nn[nn.size() / 2], 0.15) << "median NN distance of static points";
  std::printf("re-observed %d, occluded %d, missing %d; facade NN median %.3f m over %zu points\n", same, occluded,
              missing, nn[nn.size() / 2], nn.size());
}

namespace {
// Test scans with no training scan within 3 m (xy) and 30 deg of heading: queries outside the
// mapped area for their heading.
int uncovered_test_scans(const Plan& plan, bool with_uturns = true) {
  int uncovered = 0;
  for (const Drive& t : plan.drives) {
    if (t.spec.role != "test" || (!with_uturns && t.spec.kind == RouteKind::kUTurn)) continue;
    for (const Pose& q : t.T_world_lidar) {
      bool covered = false;
      for (const Drive& r : plan.drives) {
        if (r.spec.role != "train") continue;
        for (const Pose& p : r.T_world_lidar)
          covered = covered || ((p.translation() - q.translation()).head<2>().norm() < 3.0 &&
                                angle_diff(heading(p), heading(q)) < M_PI / 6);
      }
      uncovered += covered ? 0 : 1;
    }
  }
  return uncovered;
}
}  // namespace

TEST(SimTraversal, TrainCoverStretchesTrainingOverEveryTestScanAndLeavesTestsAlone) {
  GenConfig cfg = reloc::sim::testing::tiny_hdl32(30);
  cfg.train = 2, cfg.test = 3;  // training both ways; tests forward, U-turn, reverse
  cfg.train_reverse = true;
  const Plan plain = make_plan(cfg);
  cfg.train_cover = true;
  const Plan covered = make_plan(cfg);
  ASSERT_EQ(plain.drives.size(), covered.drives.size());
  EXPECT_GT(uncovered_test_scans(plain), 0) << "the plain plan already covers its tests: no test of the option";
  EXPECT_EQ(uncovered_test_scans(covered), 0);
  for (std::size_t i = 0; i < covered.drives.size(); ++i) {
    const Drive &a = plain.drives[i], &b = covered.drives[i];
    if (a.spec.role == "test") {  // the same drive, pose for pose
      ASSERT_EQ(a.T_world_lidar.size(), b.T_world_lidar.size());
      for (std::size_t k = 0; k < a.T_world_lidar.size(); ++k)
        EXPECT_LT((a.T_world_lidar[k].matrix() - b.T_world_lidar[k].matrix()).norm(), 1e-12);
    } else {  // longer, at the same cruise speed, so the same spacing
      EXPECT_GT(b.T_world_lidar.size(), a.T_world_lidar.size());
      EXPECT_EQ(b.spec.scans, static_cast<int>(b.T_world_lidar.size()));
      EXPECT_DOUBLE_EQ(a.spec.speed, b.spec.speed);
    }
  }
}

// The bench preset: nominal drives nearly a loop long, that fall short of it at their drawn speeds.
// Its tests start anywhere round the loop, so their unwrapped span exceeds a loop: the cover is the
// shortest arc holding them (before, these presets got no cover, and 18 % of the test scans were
// outside every training view of their heading). The U-turns' half circles stay uncovered: headings
// no drive along the loop has.
TEST(SimTraversal, TrainCoverAlsoWhenTheTestsGoRoundTheLoop) {
  GenConfig cfg = reloc::sim::preset_config("bench");
  cfg.train_cover = false;
  const Plan plain = make_plan(cfg);
  cfg.train_cover = true;
  const Plan covered = make_plan(cfg);
  EXPECT_GT(uncovered_test_scans(plain, /*with_uturns=*/false), 100);
  EXPECT_EQ(uncovered_test_scans(covered, /*with_uturns=*/false), 0);
  for (const Drive& d : covered.drives)  // at most a loop and its margins, not two loops
    if (d.spec.role == "train") EXPECT_LT(d.spec.cover_m, covered.loop.length + 20.0) << d.spec.name;
}
