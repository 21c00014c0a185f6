// The second scene: the Livox-like rosette sensor (cone, point count, non-repetitive pattern), the
// courtyard site (content, determinism, a walkway clear of obstacles) and its walks (speed,
// gait pitch / roll, height, both directions), and the `site` preset's dataset on disk.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "reloc/io/cloud_io.hpp"
#include "reloc/io/dataset.hpp"
#include "sim_test_util.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace reloc;
using namespace reloc::sim;
using reloc::sim::testing::expect_same_scan;
using reloc::sim::testing::scan_of;
namespace fs = std::filesystem;

namespace {
constexpr double kDeg = M_PI / 180.0;

GenConfig site(int scans) {
  GenConfig c = preset_config("site");
  c.scans = scans;
  c.progress = false;
  return c;
}

struct Fixture {
  GenConfig cfg = site(250);
  Plan plan = make_plan(cfg);
  Raycaster caster{plan.world};
};
Fixture& fx() {
  static Fixture f;
  return f;
}

double off_axis_deg(const Eigen::Vector3d& d) { return std::acos(std::clamp(d.normalized().x(), -1.0, 1.0)) / kDeg; }
// T_world_lidar = Rz(yaw) Ry(pitch) Rx(roll); positive pitch looks down.
double pitch_down(const Pose& p) { return std::asin(std::clamp(-p.linear()(2, 0), -1.0, 1.0)); }
double roll_of(const Pose& p) { return std::atan2(p.linear()(2, 1), p.linear()(2, 2)); }

// 0.5 deg cells of the cone (direction projected on the y-z plane).
int64_t cone_cell(const Eigen::Vector3d& d) {
  const double off = off_axis_deg(d), az = std::atan2(d.z(), d.y());
  const auto y = static_cast<int64_t>(std::floor(off * std::cos(az) / 0.5)) + 1000;
  const auto z = static_cast<int64_t>(std::floor(off * std::sin(az) / 0.5)) + 1000;
  return y * 100000 + z;
}

std::vector<Eigen::Vector3d> directions(const SensorModel& s, double t0) {
  std::vector<Eigen::Vector3d> out;
  const int n = s.points_per_scan;
  for (int i = 0; i < n; ++i) out.push_back(rosette_direction(s, t0 + i / (s.rate_hz * n)));
  return out;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
}  // namespace

TEST(SimSite, LivoxPresetDrawsARosetteInsideTheCone) {
  const SensorModel s = sensor_preset("livox");
  EXPECT_EQ(s.pattern, ScanPattern::kRosette);
  EXPECT_EQ(s.points_per_scan, 5000);
  EXPECT_EQ(s.rays_per_scan(), 5000);
  EXPECT_NEAR(s.fov_deg, 70.4, 1e-9);
  EXPECT_DOUBLE_EQ(s.rate_hz, 10.0);
  EXPECT_DOUBLE_EQ(s.max_range, 40.0);
  EXPECT_NEAR(s.range_noise, 0.02, 1e-12);
  EXPECT_NE(std::find(sensor_names().begin(), sensor_names().end(), "livox"), sensor_names().end());
  SensorModel copy = s;
  EXPECT_THROW(set_beam_count(&copy, 16), std::invalid_argument);
  double lo = 180, hi = 0;
  for (const Eigen::Vector3d& d : directions(s, 12.3)) {
    ASSERT_NEAR(d.norm(), 1.0, 1e-12);
    lo = std::min(lo, off_axis_deg(d)), hi = std::max(hi, off_axis_deg(d));
  }
  EXPECT_LE(hi, 35.2 + 1e-9);  // a 70.4 deg cone around x
  EXPECT_GT(hi, 34.0);  // out to its edge
  EXPECT_LT(lo, 2.0);  // and through its centre (r1 = r2)
}

TEST(SimSite, SuccessiveScansCoverOtherDirections) {
  const SensorModel s = sensor_preset("livox");
  std::set<int64_t> first, all;
  for (const auto& d : directions(s, 100.0)) first.insert(cone_cell(d));
  // Scan k + 1 repeats few of scan k's directions (within ~0.05 deg) ...
  const auto a = directions(s, 100.0), b = directions(s, 100.1);
  int repeated = 0;
  for (std::size_t i = 0; i < b.size(); i += 5) {
    double best = 1;
    for (const auto& q : a) best = std::min(best, (q - b[i]).squaredNorm());
    repeated += std::sqrt(best) < 0.05 * kDeg;
  }
  EXPECT_LT(repeated, static_cast<int>(b.size() / 5) / 10) << "successive scans repeat their directions";
  // ... and ten scans together fill much more of the cone than one.
  for (int k = 0; k < 10; ++k)
    for (const auto& d : directions(s, 100.0 + 0.1 * k)) all.insert(cone_cell(d));
  std::printf("0.5 deg cells: one scan %zu, ten scans %zu\n", first.size(), all.size());
  EXPECT_GT(all.size(), 2.5 * first.size());
}

TEST(SimSite, ScanPointsAreInTheConeWithRangesAndLabels) {
  const auto& f = fx();
  std::set<uint16_t> classes;
  for (std::size_t k : {0u, 60u, 130u, 249u}) {
    const Scan s = scan_of(f.plan, f.caster, f.cfg, 1, k);
    EXPECT_GT(s.cloud.size(), 3500u) << "scan " << k;
    EXPECT_LE(s.cloud.size(), 5000u) << "scan " << k;
    ASSERT_EQ(s.labels.size(), s.cloud.size());
    for (std::size_t i = 0; i < s.cloud.size(); ++i) {
      const Eigen::Vector3d p = s.cloud.xyz[i].cast<double>();
      ASSERT_TRUE(p.allFinite());
      EXPECT_LE(off_axis_deg(p), 35.2 + 0.01);
      EXPECT_GE(p.norm(), f.cfg.sensor.min_range - 1e-4);
      EXPECT_LE(p.norm(), f.cfg.sensor.max_range + 1e-4);
      EXPECT_GE(s.cloud.intensity[i], 0.f);
      EXPECT_LE(s.cloud.intensity[i], 1.f);
      classes.insert(s.labels[i].cls);
    }
  }
  EXPECT_TRUE(classes.count(static_cast<uint16_t>(PointClass::kGround)));
  EXPECT_TRUE(classes.count(static_cast<uint16_t>(PointClass::kBuilding)));
  EXPECT_GE(classes.size(), 4u);
  // Noise and dropouts on: fewer returns than with them off, same pose and time.
  GenConfig clean = f.cfg;
  clean.sensor.range_noise = 0, clean.sensor.dropout = 0;
  EXPECT_GT(scan_of(f.plan, f.caster, clean, 0, 10).cloud.size(), scan_of(f.plan, f.caster, f.cfg, 0, 10).cloud.size());
}

TEST(SimSite, CourtyardHasStructureAndEnclosure) {
  const World& w = fx().plan.world;
  const Eigen::Vector2d lo = w.walk_lo, hi = w.walk_hi;
  EXPECT_GT(hi.x() - lo.x(), 13.0);
  EXPECT_LT(hi.x() - lo.x(), 19.0);
  EXPECT_GT(hi.y() - lo.y(), 13.0);
  EXPECT_LT(hi.y() - lo.y(), 19.0);
  int inside = 0, movable = 0;
  std::set<PointClass> kinds;
  for (const Primitive& p : w.prims) {
    const bool in = p.c.x() > lo.x() && p.c.x() < hi.x() && p.c.y() > lo.y() && p.c.y() < hi.y();
    if (!in) continue;
    ++inside;
    kinds.insert(p.cls);
    movable += p.group >= 3;  // after the three season groups
  }
  std::printf("courtyard %.1f x %.1f m: %d primitives inside (%d movable), %zu classes, walk loop %.1f m\n",
              hi.x() - lo.x(), hi.y() - lo.y(), inside, movable, kinds.size(), fx().plan.loop.length);
  EXPECT_GT(inside, 15);
  EXPECT_GT(movable, 0);
  EXPECT_GE(kinds.size(), 3u);
  EXPECT_GT(w.num_buildings, 3);
  EXPECT_GT(fx().plan.loop.length, 20.0);
}

TEST(SimSite, WalksLikeAPersonWithTheSensorInHand) {
  const auto& f = fx();
  const World& w = f.plan.world;
  for (const Drive& d : f.plan.drives) {
    ASSERT_EQ(d.T_world_lidar.size(), 250u);
    double roll_max = 0, roll_sq = 0, pitch_lo = 1, pitch_hi = -1, pitch_sum = 0, pitch_sq = 0;
    for (std::size_t k = 0; k < d.T_world_lidar.size(); ++k) {
      const Pose& p = d.T_world_lidar[k];
      ASSERT_TRUE((p.linear().transpose() * p.linear()).isIdentity(1e-9));
      const Eigen::Vector3d t = p.translation();
      // Inside the courtyard, away from the facades.
      EXPECT_GT(t.x(), w.walk_lo.x() + 1.5) << d.spec.name << " " << k;
      EXPECT_LT(t.x(), w.walk_hi.x() - 1.5) << d.spec.name << " " << k;
      EXPECT_GT(t.y(), w.walk_lo.y() + 1.5) << d.spec.name << " " << k;
      EXPECT_LT(t.y(), w.walk_hi.y() - 1.5) << d.spec.name << " " << k;
      const double h = t.z() - w.ground.terrain(t.x(), t.y());
      EXPECT_GT(h, 1.2);
      EXPECT_LT(h, 1.65);
      const double r = roll_of(p), pd = pitch_down(p);
      roll_max = std::max(roll_max, std::abs(r)), roll_sq += r * r;
      pitch_lo = std::min(pitch_lo, pd), pitch_hi = std::max(pitch_hi, pd);
      pitch_sum += pd, pitch_sq += pd * pd;
      if (k > 0) {
        const double step = (t - d.T_world_lidar[k - 1].translation()).head<2>().norm();
        EXPECT_GT(step, 0.03) << d.spec.name << " " << k;  // slowest in a U-turn
        EXPECT_LT(step, 0.18) << d.spec.name << " " << k;
      }
    }
    const double n = static_cast<double>(d.T_world_lidar.size());
    const double speed = d.length / d.times.back();
    const double pitch_sd = std::sqrt(std::max(0.0, pitch_sq / n - (pitch_sum / n) * (pitch_sum / n)));
    std::printf("%s (%s): %.2f m/s, roll rms %.2f max %.2f deg, looks down %.1f..%.1f deg (sd %.2f)\n",
                d.spec.name.c_str(), route_kind_name(d.spec.kind), speed, std::sqrt(roll_sq / n) / kDeg,
                roll_max / kDeg, pitch_lo / kDeg, pitch_hi / kDeg, pitch_sd / kDeg);
    EXPECT_GT(speed, 0.9) << d.spec.name;
    EXPECT_LT(speed, 1.6) << d.spec.name;
    EXPECT_GT(std::sqrt(roll_sq / n), 0.5 * kDeg) << "gait roll";
    EXPECT_LT(roll_max, 5.0 * kDeg);
    EXPECT_GT(pitch_sd, 0.4 * kDeg) << "gait pitch";
    EXPECT_GT(pitch_lo, -1.0 * kDeg);
    EXPECT_LT(pitch_hi, 12.0 * kDeg);
  }
}

TEST(SimSite, WalkwayIsClearOfObstacles) {
  const auto& f = fx();
  for (const Drive& d : f.plan.drives)
    for (std::size_t k = 0; k < d.T_world_lidar.size(); ++k) {
      const Eigen::Vector3d o = d.T_world_lidar[k].translation();
      for (const Primitive& p : f.plan.world.prims) {
        const Eigen::Vector3d lo = p.lo(), hi = p.hi();
        if (lo.z() > o.z() + 0.6) continue;  // overhead (crowns, arcade roof, balconies)
        const double dx = std::max({lo.x() - o.x(), 0.0, o.x() - hi.x()});
        const double dy = std::max({lo.y() - o.y(), 0.0, o.y() - hi.y()});
        ASSERT_GT(std::hypot(dx, dy), 0.35) << d.spec.name << " scan " << k << " walks into a primitive";
      }
    }
}

TEST(SimSite, TrainAndTestWalksDifferAndGoBothWays) {
  const auto& f = fx();
  const Loop& loop = f.plan.loop;
  // Direction round the loop: sign of heading . tangent, averaged over the walk.
  const auto direction = [&](const Drive& d, std::size_t k0, std::size_t k1) {
    double sum = 0;
    for (std::size_t k = k0; k < k1; ++k) {
      const Eigen::Vector3d t = d.T_world_lidar[k].translation();
      double best = 1e9, best_s = 0;
      for (std::size_t i = 0; i < loop.pts.size(); ++i) {
        const double dd = (loop.pts[i] - t.head<2>()).norm();
        if (dd < best) best = dd, best_s = loop.s[i];
      }
      Eigen::Vector2d tan;
      loop.at(best_s, &tan);
      sum += tan.dot(d.T_world_lidar[k].linear().col(0).head<2>().normalized());
    }
    return sum / static_cast<double>(k1 - k0);
  };
  int train_fwd = 0, train_rev = 0, test_rev = 0;
  for (const Drive& d : f.plan.drives) {
    const double dir = direction(d, 0, d.T_world_lidar.size() / 3);
    EXPECT_GT(std::abs(dir), 0.8) << d.spec.name;
    if (d.spec.role == "train")
      (dir > 0 ? train_fwd : train_rev) += 1;
    else
      test_rev += dir < 0;
  }
  EXPECT_GE(train_fwd, 1);
  EXPECT_GE(train_rev, 1);
  EXPECT_GE(test_rev, 1) << "no test walk goes the loop the other way";
  for (const Drive& a : f.plan.drives)
    for (const Drive& b : f.plan.drives) {
      if (a.spec.role != "train" || b.spec.role != "test") continue;
      EXPECT_GT((a.T_world_lidar[0].translation() - b.T_world_lidar[0].translation()).norm(), 0.3)
          << a.spec.name << " " << b.spec.name;
      EXPECT_NE(a.spec.speed, b.spec.speed);
      EXPECT_NE(a.spec.lane_offset, b.spec.lane_offset);
      EXPECT_NE(a.group_on, b.group_on);  // season or movable furniture differ
    }
  // The U-turn pattern (third test walk) turns round half-way.
  GenConfig c = f.cfg;
  c.scans = 120, c.train = 0, c.test = 3;
  const Plan p = make_plan(c);
  const Drive& u = p.drives[2];
  ASSERT_EQ(u.spec.kind, RouteKind::kUTurn);
  EXPECT_GT(direction(u, 0, 36), 0.8);
  EXPECT_LT(direction(u, 84, 120), -0.8);
}

TEST(SimSite, SameSeedSameSiteOtherSeedOther) {
  GenConfig a = site(20), b = site(20), c = site(20);
  c.seed = 2;
  const Plan pa = make_plan(a), pb = make_plan(b), pc = make_plan(c);
  ASSERT_EQ(pa.world.prims.size(), pb.world.prims.size());
  for (std::size_t i = 0; i < pa.world.prims.size(); ++i) {
    ASSERT_EQ(pa.world.prims[i].c, pb.world.prims[i].c) << i;
    ASSERT_EQ(pa.world.prims[i].h, pb.world.prims[i].h) << i;
  }
  ASSERT_EQ(pa.drives.size(), pb.drives.size());
  for (std::size_t d = 0; d < pa.drives.size(); ++d)
    for (std::size_t k = 0; k < pa.drives[d].T_world_lidar.size(); ++k)
      ASSERT_TRUE(pa.drives[d].T_world_lidar[k].isApprox(pb.drives[d].T_world_lidar[k], 0)) << d << " " << k;
  bool differs = pa.world.prims.size() != pc.world.prims.size();
  for (std::size_t i = 0; !differs && i < pa.world.prims.size(); ++i)
    differs = pa.world.prims[i].c != pc.world.prims[i].c;
  EXPECT_TRUE(differs) << "seed 2 gives the same layout as seed 1";
  EXPECT_FALSE(pa.drives[0].T_world_lidar[0].isApprox(pc.drives[0].T_world_lidar[0], 1e-6));
}

TEST(SimSite, PresetWritesAReadableDataset) {
  const std::string out = reloc::sim::testing::temp_dir("site"), again = reloc::sim::testing::temp_dir("site_again");
  GenConfig cfg = site(5);
  cfg.out = out;
  generate_dataset(cfg);
  const Dataset ds = load_dataset(out);
  ASSERT_EQ(ds.sequences.size(), 4u);
  EXPECT_EQ(ds.with_role("train").size(), 2u);
  EXPECT_EQ(ds.with_role("test").size(), 2u);
  EXPECT_EQ(ds.manifest.at("preset"), "site");
  EXPECT_EQ(ds.manifest.at("sensor").at("pattern"), "rosette");
  EXPECT_EQ(ds.manifest.at("sensor").at("points_per_scan"), 5000);
  EXPECT_EQ(ds.manifest.at("world").at("kind"), "site");
  EXPECT_TRUE(ds.manifest.at("world").contains("walkable"));
  const Plan plan = make_plan(cfg);
  for (std::size_t q = 0; q < ds.sequences.size(); ++q) {
    const Sequence& s = ds.sequences[q];
    ASSERT_EQ(s.size(), 5u) << s.name;
    ASSERT_EQ(s.T_world_lidar.size(), 5u);
    ASSERT_EQ(s.times.size(), 5u);
    for (std::size_t k = 0; k < s.size(); ++k) {
      const PointCloud c = s.scan(k);
      const fs::path label = fs::path(out) / s.name / "labels" / (fs::path(s.scan_paths[k]).stem().string() + ".label");
      const auto labels = read_labels(label.string());
      EXPECT_GT(c.size(), 3500u);
      EXPECT_EQ(labels.size(), c.size());
      for (const auto& p : c.xyz) ASSERT_LE(off_axis_deg(p.cast<double>()), 35.21);
      EXPECT_LT((s.T_world_lidar[k].translation() - plan.drives[q].T_world_lidar[k].translation()).norm(), 1e-4);
    }
  }
  cfg.out = again;  // the same seed again: byte-identical scans
  generate_dataset(cfg);
  EXPECT_EQ(slurp(fs::path(out) / "test_01" / "velodyne" / "000004.bin"),
            slurp(fs::path(again) / "test_01" / "velodyne" / "000004.bin"));
  fs::remove_all(out);
  fs::remove_all(again);
}

// Every seed gives a walkable site: the walks stay inside the courtyard and clear of obstacles,
// and there is structure to localize against.
TEST(SimSite, ManySeedsGiveWalkableSites) {
  int min_inside = 1 << 30;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    GenConfig c = site(250);
    c.seed = seed;
    c.test = 3;  // forward, reverse, U-turn
    const Plan p = make_plan(c);
    const World& w = p.world;
    int inside = 0;
    for (const Primitive& q : w.prims)
      inside +=
          q.c.x() > w.walk_lo.x() && q.c.x() < w.walk_hi.x() && q.c.y() > w.walk_lo.y() && q.c.y() < w.walk_hi.y();
    min_inside = std::min(min_inside, inside);
    EXPECT_GT(inside, 20) << "seed " << seed;
    EXPECT_GT(w.num_buildings, 2) << "seed " << seed;
    for (const Drive& d : p.drives)
      for (std::size_t k = 0; k < d.T_world_lidar.size(); ++k) {
        const Eigen::Vector3d o = d.T_world_lidar[k].translation();
        ASSERT_GT(o.x(), w.walk_lo.x() + 1.5) << "seed " << seed << " " << d.spec.name;
        ASSERT_LT(o.x(), w.walk_hi.x() - 1.5) << "seed " << seed << " " << d.spec.name;
        ASSERT_GT(o.y(), w.walk_lo.y() + 1.5) << "seed " << seed << " " << d.spec.name;
        ASSERT_LT(o.y(), w.walk_hi.y() - 1.5) << "seed " << seed << " " << d.spec.name;
        for (const Primitive& q : w.prims) {
          const Eigen::Vector3d lo = q.lo(), hi = q.hi();
          if (lo.z() > o.z() + 0.6) continue;
          const double dx = std::max({lo.x() - o.x(), 0.0, o.x() - hi.x()});
          const double dy = std::max({lo.y() - o.y(), 0.0, o.y() - hi.y()});
          ASSERT_GT(std::hypot(dx, dy), 0.35) << "seed " << seed << " " << d.spec.name << " scan " << k;
        }
      }
  }
  std::printf("fewest primitives inside a courtyard over 40 seeds: %d\n", min_inside);
}

TEST(SimSite, RosetteScanSameForAnyThreadCount) {
#ifdef _OPENMP
  const auto& f = fx();
  const int before = omp_get_max_threads();
  omp_set_num_threads(1);
  const Scan a = scan_of(f.plan, f.caster, f.cfg, 2, 17);
  omp_set_num_threads(2);
  const Scan b = scan_of(f.plan, f.caster, f.cfg, 2, 17);
  omp_set_num_threads(before);
  expect_same_scan(a, b);
#else
  GTEST_SKIP() << "built without OpenMP";
#endif
}
