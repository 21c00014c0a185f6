// The server's per-robot tracks (server/track_table) and the MotionHint checks (dds/motion): hints
// joined to their scans, motion chained over requests that were never localized, bounds, expiry.
#include <gtest/gtest.h>

#include <thread>

#include "reloc/dds/motion.hpp"
#include "reloc/server/track_table.hpp"

using namespace reloc;
using reloc::server::TrackTable;
using reloc::server::TrackTableParams;
using Clock = TrackTable::Clock;

namespace {

Eigen::Isometry3d forward(double x, double yaw = 0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, 0, 0);
  return t;
}

Matrix6d cov(double sigma_r, double sigma_t) {
  Vector6d d;
  d << sigma_r * sigma_r, sigma_r * sigma_r, sigma_r * sigma_r, sigma_t * sigma_t, sigma_t * sigma_t, sigma_t * sigma_t;
  return d.asDiagonal();
}

// A hint as it comes off the wire, through the same checks the server runs.
dds::MotionCheck hint(uint64_t id, uint64_t since, std::optional<Eigen::Isometry3d> motion,
                      std::optional<Eigen::Isometry3d> initial = std::nullopt) {
  msg::MotionHint h;
  h.request_id(id);
  std::optional<OdometryStep> m;
  if (motion) m = OdometryStep{*motion, cov(0.001, 0.01)};
  std::optional<ScanPose> p;
  if (initial) p = ScanPose{*initial, cov(0.01, 0.2)};
  dds::fill_motion_hint(since, m, p, h);
  return dds::motion_from_hint(h);
}

ScanPose scan_at(const Eigen::Isometry3d& T) { return ScanPose{T, cov(0.0005, 0.002)}; }

// The robot's first request: its hint, then a scan pose at x (the track's first fix).
void first_fix(TrackTable& table, uint64_t id, double x, Clock::time_point now) {
  table.add_hint("r1", id, hint(id, 0, std::nullopt), now);
  TrackTable::Step s = table.begin("r1", id, "town", now);
  table.finish(s, scan_at(forward(x)), now);
}

TrackTableParams fast_params() {
  TrackTableParams p;
  p.hint_wait_s = 0.0;
  return p;
}

}  // namespace

TEST(MotionHint, ChecksEveryNumberItCarries) {
  EXPECT_TRUE(hint(2, 1, forward(1.0)).input);
  EXPECT_TRUE(hint(1, 0, std::nullopt).input);  // a first scan: no motion
  msg::MotionHint h;
  h.request_id(2);
  dds::fill_motion_hint(1, OdometryStep{forward(1.0), cov(0.001, 0.01)}, std::nullopt, h);
  msg::MotionHint bad = h;
  bad.motion_position()[0] = std::nan("");
  EXPECT_NE(dds::motion_from_hint(bad).error.find("finite"), std::string::npos);
  bad = h;
  bad.motion_orientation()[3] = 2.0;
  EXPECT_NE(dds::motion_from_hint(bad).error.find("unit quaternion"), std::string::npos);
  bad = h;
  bad.motion_covariance()[1] = 0.5;  // (0,1) without (1,0)
  EXPECT_NE(dds::motion_from_hint(bad).error.find("symmetric"), std::string::npos);
  bad = h;
  bad.motion_covariance()[0] = -1.0;
  EXPECT_NE(dds::motion_from_hint(bad).error.find("positive definite"), std::string::npos);
  bad = h;
  bad.motion_position()[0] = 1e4;
  EXPECT_NE(dds::motion_from_hint(bad).error.find("between two scans"), std::string::npos);
  bad = h;
  bad.since_request_id(0);
  EXPECT_NE(dds::motion_from_hint(bad).error.find("since_request_id"), std::string::npos);
  EXPECT_FALSE(dds::motion_from_hint(bad).input);
}

TEST(TrackTable, ARobotWithoutHintsIsServedAlone) {
  TrackTable table(fast_params());
  TrackTable::Step step = table.begin("r1", 7, "town", Clock::now());
  EXPECT_FALSE(step.tracked);
  EXPECT_FALSE(step.prior);
  EXPECT_FALSE(table.knows("r1"));
}

TEST(TrackTable, FirstFixThenTrackingWithThePredictionAsPrior) {
  TrackTable table(fast_params());
  const auto now = Clock::now();
  table.add_hint("r1", 1, hint(1, 0, std::nullopt), now);
  TrackTable::Step s1 = table.begin("r1", 1, "town", now);
  ASSERT_TRUE(s1.tracked);
  EXPECT_TRUE(s1.error.empty());
  EXPECT_FALSE(s1.prior);  // nothing to predict from
  EXPECT_EQ(table.finish(s1, scan_at(forward(10)), now).state, TrackState::kGlobal);

  table.add_hint("r1", 2, hint(2, 1, forward(1.0)), now);
  TrackTable::Step s2 = table.begin("r1", 2, "town", now);
  ASSERT_TRUE(s2.prior);
  EXPECT_TRUE(s2.motion_used);
  EXPECT_NEAR(s2.prior->T_world_lidar.translation().x(), 11.0, 1e-9);
  const TrackUpdate u = table.finish(s2, scan_at(forward(11.05)), now);
  EXPECT_EQ(u.state, TrackState::kTracking);
  EXPECT_TRUE(u.scan_used);
  EXPECT_NEAR(u.T_world_lidar.translation().x(), 11.0, 0.06);
}

TEST(TrackTable, MotionChainsOverRequestsThatWereNeverLocalized) {
  TrackTable table(fast_params());
  const auto now = Clock::now();
  first_fix(table, 10, 0, now);
  // Requests 11 and 12 were refused (overloaded): their hints are all the server saw of them.
  table.add_hint("r1", 11, hint(11, 10, forward(1.0)), now);
  table.add_hint("r1", 12, hint(12, 11, forward(1.0)), now);
  table.add_hint("r1", 13, hint(13, 12, forward(1.0)), now);
  TrackTable::Step s13 = table.begin("r1", 13, "town", now);
  ASSERT_TRUE(s13.prior);
  EXPECT_TRUE(s13.motion_used);
  EXPECT_NEAR(s13.prior->T_world_lidar.translation().x(), 3.0, 1e-9);
  table.finish(s13, std::nullopt, now);
  // A gap (the hint of 14 never arrived): the motion since the track's scan is unknown.
  table.add_hint("r1", 15, hint(15, 14, forward(1.0)), now);
  TrackTable::Step s15 = table.begin("r1", 15, "town", now);
  EXPECT_TRUE(s15.tracked);
  EXPECT_FALSE(s15.motion_used);
  EXPECT_FALSE(s15.prior);
  EXPECT_EQ(table.finish(s15, scan_at(forward(5)), now).state, TrackState::kGlobal);
}

TEST(TrackTable, NoScanPoseCoastsOnTheOdometry) {
  TrackTable table(fast_params());
  const auto now = Clock::now();
  first_fix(table, 1, 0, now);
  for (uint64_t id = 2; id <= 5; ++id) {
    table.add_hint("r1", id, hint(id, id - 1, forward(2.0, 0.01)), now);
    TrackTable::Step step = table.begin("r1", id, "town", now);
    const TrackUpdate u = table.finish(step, std::nullopt, now);
    EXPECT_EQ(u.state, TrackState::kTracking);
    EXPECT_FALSE(u.scan_used);
  }
  Eigen::Isometry3d expected = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 4; ++i) expected = expected * forward(2.0, 0.01);
  table.add_hint("r1", 6, hint(6, 5, Eigen::Isometry3d::Identity()), now);
  TrackTable::Step s6 = table.begin("r1", 6, "town", now);
  ASSERT_TRUE(s6.prior);
  EXPECT_LT((s6.prior->T_world_lidar.translation() - expected.translation()).norm(), 1e-9);
  table.finish(s6, std::nullopt, now);
}

TEST(TrackTable, AnInitialPoseReplacesThePredictionAndChecksTheScan) {
  TrackTable table(fast_params());
  const auto now = Clock::now();
  table.add_hint("r1", 1, hint(1, 0, std::nullopt, forward(50)), now);
  TrackTable::Step s = table.begin("r1", 1, "town", now);
  ASSERT_TRUE(s.prior);
  EXPECT_NEAR(s.prior->T_world_lidar.translation().x(), 50.0, 1e-9);
  const TrackUpdate far = table.finish(s, scan_at(forward(80)), now);  // 30 m off the operator's pose
  EXPECT_TRUE(far.scan_rejected);
  EXPECT_NEAR(far.T_world_lidar.translation().x(), 50.0, 1e-9);
}

TEST(TrackTable, ARefusedHintRefusesItsRequestAndLeavesTheTrack) {
  TrackTable table(fast_params());
  const auto now = Clock::now();
  first_fix(table, 1, 0, now);
  msg::MotionHint bad;
  bad.request_id(2);
  dds::fill_motion_hint(1, OdometryStep{forward(1.0), cov(0.001, 0.01)}, std::nullopt, bad);
  bad.motion_covariance()[0] = -1;
  table.add_hint("r1", 2, dds::motion_from_hint(bad), now);
  TrackTable::Step s2 = table.begin("r1", 2, "town", now);
  EXPECT_TRUE(s2.tracked);
  EXPECT_NE(s2.error.find("positive definite"), std::string::npos);
  EXPECT_THROW(table.finish(s2, std::nullopt, now), std::logic_error);
}

TEST(TrackTable, AnotherSceneStartsAFreshTrack) {
  TrackTable table(fast_params());
  const auto now = Clock::now();
  first_fix(table, 1, 0, now);
  table.add_hint("r1", 2, hint(2, 1, forward(1.0)), now);
  TrackTable::Step s2 = table.begin("r1", 2, "harbour", now);
  EXPECT_FALSE(s2.prior);
  EXPECT_EQ(table.finish(s2, scan_at(forward(100)), now).state, TrackState::kGlobal);
}

TEST(TrackTable, BoundedInRobotsAndHintsAndIdleTracksExpire) {
  TrackTableParams p = fast_params();
  p.max_robots = 3;
  p.hints_per_robot = 4;
  p.max_idle_s = 10;
  TrackTable table(p);
  const auto t0 = Clock::now();
  for (int r = 0; r < 10; ++r) table.add_hint("r" + std::to_string(r), 1, hint(1, 0, std::nullopt), t0);
  EXPECT_EQ(table.robots(), 3u);
  EXPECT_TRUE(table.knows("r9"));
  EXPECT_FALSE(table.knows("r0"));
  for (uint64_t id = 1; id <= 100; ++id) table.add_hint("r9", id, hint(id, id - 1, forward(1.0)), t0);
  EXPECT_FALSE(table.begin("r9", 50, "town", t0).tracked);  // dropped: only the latest 4 wait
  EXPECT_TRUE(table.begin("r9", 99, "town", t0).tracked);
  // 11 s later a new hint sweeps out the silent robots.
  table.add_hint("new", 1, hint(1, 0, std::nullopt), t0 + std::chrono::seconds(11));
  EXPECT_EQ(table.robots(), 1u);
  EXPECT_FALSE(table.knows("r9"));
}

TEST(TrackTable, AScanWaitsForAHintThatIsOnItsWay) {
  TrackTableParams p;
  p.hint_wait_s = 2.0;
  TrackTable table(p);
  const auto now = Clock::now();
  first_fix(table, 1, 0, now);
  std::thread late([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    table.add_hint("r1", 2, hint(2, 1, forward(1.0)), Clock::now());
  });
  TrackTable::Step s2 = table.begin("r1", 2, "town", Clock::now());
  late.join();
  EXPECT_TRUE(s2.tracked);
  EXPECT_TRUE(s2.motion_used);
  table.finish(s2, std::nullopt, Clock::now());
}
