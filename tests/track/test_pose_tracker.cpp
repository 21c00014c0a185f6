// The per-robot tracker (core/pose_tracker): its filter algebra, gating, loss and re-localization.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "reloc/core/geometry.hpp"
#include "reloc/core/pose_tracker.hpp"

using namespace reloc;

namespace {

Eigen::Isometry3d pose_xyyaw(double x, double y, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, 0);
  return t;
}

Matrix6d diag_cov(double sigma_r, double sigma_t) {
  Vector6d d;
  d << sigma_r * sigma_r, sigma_r * sigma_r, sigma_r * sigma_r, sigma_t * sigma_t, sigma_t * sigma_t, sigma_t * sigma_t;
  return d.asDiagonal();
}

Vector6d sample(std::mt19937& rng, const Matrix6d& cov) {
  std::normal_distribution<double> n(0, 1);
  Vector6d z;
  for (int i = 0; i < 6; ++i) z(i) = n(rng);
  return Eigen::LLT<Matrix6d>(cov).matrixL() * z;
}

// Ground truth of a drive along a gentle arc, 1 m per scan.
std::vector<Eigen::Isometry3d> arc_drive(int n) {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < n; ++i)
    poses.push_back(pose_xyyaw(0, 0, 0.3) * pose_xyyaw(i * 1.0, 0, 0) * pose_xyyaw(0, 0, 0.01 * i));
  return poses;
}

// Exact-model filter: declared covariances are the true noise, nothing added.
TrackerParams exact_params() {
  TrackerParams p;
  p.measurement_scale = 1;
  p.min_sigma_r = p.min_sigma_t = 0;
  p.process_sigma_r = p.process_sigma_t = 0;
  p.gate_chi2 = 1e9;
  p.bias_scale = 0;  // white noise only: the reported covariance is the filter's
  return p;
}

}  // namespace

TEST(PoseTracker, PerturbationDifferenceAndPlusAreInverse) {
  const Eigen::Isometry3d a = pose_xyyaw(3, -2, 0.7);
  Vector6d d;
  d << 0.1, -0.05, 0.2, 1.5, -0.3, 0.2;
  const Eigen::Isometry3d b = pose_plus(a, d);
  EXPECT_LT((pose_difference(a, b) - d).norm(), 1e-12);
  EXPECT_LT(pose_difference(a, a).norm(), 1e-12);
}

TEST(PoseTracker, PredictedCovarianceMatchesMonteCarloThroughTheOdometry) {
  // Sample the track's error, move by the odometry, measure the spread in the new frame: the
  // filter's A P A^T + Q must match it (checks the adjoint, rotation-translation coupling included).
  TrackerParams p = exact_params();
  PoseTracker tracker(p);
  const Eigen::Isometry3d start = pose_xyyaw(10, 5, 0.4);
  Matrix6d p0 = diag_cov(0.02, 0.3);
  p0(2, 3) = p0(3, 2) = 0.001;
  OdometryStep odo;
  odo.T_prev_curr = pose_xyyaw(4.0, 1.0, 0.2);
  odo.covariance = diag_cov(0.005, 0.05);
  tracker.update(std::nullopt, ScanPose{start, p0});
  const TrackUpdate u = tracker.update(odo, std::nullopt);
  ASSERT_EQ(u.state, TrackState::kTracking);

  std::mt19937 rng(7);
  Matrix6d empirical = Matrix6d::Zero();
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    const Eigen::Isometry3d truth_prev = pose_plus(start, sample(rng, p0));
    const Eigen::Isometry3d truth_now = pose_plus(truth_prev * odo.T_prev_curr, sample(rng, odo.covariance));
    const Vector6d e = pose_difference(u.T_world_lidar, truth_now);
    empirical += e * e.transpose() / n;
  }
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c)
      EXPECT_NEAR(empirical(r, c), u.covariance(r, c), 0.05 * std::sqrt(u.covariance(r, r) * u.covariance(c, c)))
          << "entry " << r << "," << c;
}

TEST(PoseTracker, NoOdometryMeansEveryScanIsAnsweredAloneAsBefore) {
  PoseTracker tracker;
  for (int i = 0; i < 3; ++i) {
    const ScanPose s{pose_xyyaw(i * 5.0, 0, 0), diag_cov(0.01, 0.1)};
    const TrackUpdate u = tracker.update(std::nullopt, s);
    EXPECT_EQ(u.state, TrackState::kGlobal);
    EXPECT_TRUE(u.T_world_lidar.isApprox(s.T_world_lidar));
  }
  EXPECT_EQ(tracker.update(std::nullopt, std::nullopt).state, TrackState::kNone);
}

TEST(PoseTracker, FusingLowersTheErrorAndTheCovarianceIsConsistent) {
  // Declared covariances equal the simulated noise: the fused error must be well below the scans'
  // and its NEES must average 6 (chi-square, 6 DOF).
  const auto truth = arc_drive(200);
  const Matrix6d scan_cov = diag_cov(0.01, 0.4), odo_cov = diag_cov(0.002, 0.02);
  double scan_err = 0, fused_err = 0, nees = 0;
  int runs = 0;
  for (int seed = 0; seed < 20; ++seed) {
    std::mt19937 rng(seed);
    PoseTracker tracker(exact_params());
    for (std::size_t i = 0; i < truth.size(); ++i) {
      std::optional<OdometryStep> odo;
      if (i > 0) {
        const Eigen::Isometry3d rel = truth[i - 1].inverse() * truth[i];
        odo = OdometryStep{pose_plus(rel, sample(rng, odo_cov)), odo_cov};
      }
      const ScanPose s{pose_plus(truth[i], sample(rng, scan_cov)), scan_cov};
      const TrackUpdate u = tracker.update(odo, s);
      ASSERT_EQ(u.state, i == 0 ? TrackState::kGlobal : TrackState::kTracking);
      if (i < 20) continue;  // after the filter settles
      scan_err += translation_error(truth[i], s.T_world_lidar);
      fused_err += translation_error(truth[i], u.T_world_lidar);
      nees += pose_nees(truth[i], u.T_world_lidar, u.covariance);
      ++runs;
    }
  }
  EXPECT_LT(fused_err, 0.5 * scan_err);
  const double mean_nees = nees / runs;
  EXPECT_GT(mean_nees, 5.5);
  EXPECT_LT(mean_nees, 6.5);
}

TEST(PoseTracker, TheReportedCovarianceCarriesABiasTheScansShareAndThePosesStayTheSame) {
  // Scan errors = white noise + a bias that repeats over consecutive scans (correlated over 20 m,
  // 4x the white covariance), as a place's regression error does. The filter averages the bias as
  // if white, so its own covariance is overconfident; the reported one (bias_scale) is consistent.
  // The gain is the same, so the poses are too.
  const auto truth = arc_drive(200);
  const Matrix6d white = diag_cov(0.01, 0.4), odo_cov = diag_cov(0.002, 0.02);
  const double bias_scale = 4, length = 20, rho = std::exp(-1.0 / length);
  TrackerParams with_bias = exact_params();
  with_bias.bias_scale = bias_scale;
  with_bias.bias_length_m = length;
  double nees_filter = 0, nees_reported = 0, max_pose_gap = 0;
  int runs = 0;
  for (int seed = 0; seed < 20; ++seed) {
    std::mt19937 rng(seed);
    PoseTracker plain(exact_params()), biased(with_bias);
    Vector6d bias = sample(rng, bias_scale * white);
    for (std::size_t i = 0; i < truth.size(); ++i) {
      std::optional<OdometryStep> odo;
      if (i > 0) {
        const Eigen::Isometry3d rel = truth[i - 1].inverse() * truth[i];
        odo = OdometryStep{pose_plus(rel, sample(rng, odo_cov)), odo_cov};
        bias = rho * bias + std::sqrt(1 - rho * rho) * sample(rng, bias_scale * white);
      }
      const ScanPose s{pose_plus(truth[i], bias + sample(rng, white)), white};
      const TrackUpdate a = plain.update(odo, s), b = biased.update(odo, s);
      max_pose_gap = std::max(max_pose_gap, pose_difference(a.T_world_lidar, b.T_world_lidar).norm());
      if (i < 20) continue;
      nees_filter += pose_nees(truth[i], a.T_world_lidar, a.covariance);
      nees_reported += pose_nees(truth[i], b.T_world_lidar, b.covariance);
      ++runs;
    }
  }
  EXPECT_LT(max_pose_gap, 1e-9);
  nees_filter /= runs;
  nees_reported /= runs;
  std::cout << "mean NEES: filter " << nees_filter << ", reported " << nees_reported << "\n";
  EXPECT_GT(nees_filter, 15);  // overconfident
  EXPECT_GT(nees_reported, 4.5);
  EXPECT_LT(nees_reported, 8.0);
}

TEST(PoseTracker, AnOutlierScanIsRejectedAndTheTrackCoasts) {
  PoseTracker tracker;
  const auto truth = arc_drive(10);
  const Matrix6d cov = diag_cov(0.001, 0.01);
  for (int i = 0; i < 10; ++i) {
    std::optional<OdometryStep> odo;
    if (i > 0) odo = OdometryStep{truth[i - 1].inverse() * truth[i], diag_cov(0.001, 0.02)};
    ScanPose s{truth[i], cov};
    if (i == 6) s.T_world_lidar = pose_plus(truth[i], (Vector6d() << 0, 0, 0.5, 8, 3, 0).finished());
    const TrackUpdate u = tracker.update(odo, s);
    if (i == 6) {
      EXPECT_TRUE(u.scan_rejected);
      EXPECT_EQ(u.state, TrackState::kTracking);
      EXPECT_GT(u.mahalanobis2, 100);
      EXPECT_EQ(u.rejections, 1);
    }
    EXPECT_LT(translation_error(truth[i], u.T_world_lidar), 0.1) << "scan " << i;
  }
}

TEST(PoseTracker, AKidnappedRobotIsRelocalizedAfterRelocalizeAfterScans) {
  TrackerParams p;
  p.relocalize_after = 3;
  PoseTracker tracker(p);
  auto truth = arc_drive(30);
  for (std::size_t i = 15; i < truth.size(); ++i) truth[i] = pose_xyyaw(200, -80, 2.0) * truth[i];  // teleported
  std::vector<TrackUpdate> updates;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    std::optional<OdometryStep> odo;
    // The robot does not know it was moved: its odometry says one ordinary step.
    if (i > 0) odo = OdometryStep{truth[i == 15 ? 0 : i - 1].inverse() * truth[i == 15 ? 1 : i], diag_cov(0.001, 0.02)};
    updates.push_back(tracker.update(odo, ScanPose{truth[i], diag_cov(0.001, 0.01)}));
    if (i >= 15 + 2) {
      EXPECT_LT(translation_error(truth[i], updates.back().T_world_lidar), 0.5) << "scan " << i;
    }
  }
  EXPECT_EQ(updates[15].state, TrackState::kTracking);  // first disagreement: rejected, coasting
  EXPECT_TRUE(updates[15].scan_rejected);
  EXPECT_EQ(updates[16].state, TrackState::kTracking);
  EXPECT_EQ(updates[17].state, TrackState::kGlobal);  // third agreeing rejection: re-localized
  EXPECT_TRUE(updates[17].relocalized);
  EXPECT_EQ(updates[18].state, TrackState::kTracking);
  EXPECT_TRUE(updates[18].scan_used);
}

// relocalize_independence 0: the scans that replaced the track count as one measurement, so the
// new track's covariance is support (3) times what fusing them as independent gives.
TEST(PoseTracker, RelocalizeIndependenceSetsHowMuchTheAgreeingScansShrinkTheNewTrack) {
  auto truth = arc_drive(20);
  for (std::size_t i = 10; i < truth.size(); ++i) truth[i] = pose_xyyaw(150, 40, -1.0) * truth[i];
  auto relocalized_covariance = [&](double independence) {
    TrackerParams p;
    p.bias_scale = 0;  // the reply's covariance is then the filter's own, which this is about
    p.relocalize_independence = independence;
    PoseTracker tracker(p);
    for (std::size_t i = 0; i < truth.size(); ++i) {
      std::optional<OdometryStep> odo;
      if (i > 0)
        odo = OdometryStep{truth[i == 10 ? 0 : i - 1].inverse() * truth[i == 10 ? 1 : i], diag_cov(0.001, 0.02)};
      const TrackUpdate u = tracker.update(odo, ScanPose{truth[i], diag_cov(0.001, 0.01)});
      if (u.relocalized) return u.covariance;
    }
    ADD_FAILURE() << "never relocalized";
    return Matrix6d(Matrix6d::Zero());
  };
  const Matrix6d fused = relocalized_covariance(1.0), one_scan = relocalized_covariance(0.0);
  EXPECT_NEAR(one_scan.trace() / fused.trace(), 3.0, 1e-6);
  EXPECT_NEAR(relocalized_covariance(0.5).trace() / fused.trace(), std::sqrt(3.0), 1e-6);
  TrackerParams bad;
  bad.relocalize_independence = 1.5;
  EXPECT_THROW(PoseTracker{bad}, std::invalid_argument);
}

TEST(PoseTracker, ScansThatAgreeWithNothingNeitherMoveTheTrackNorReplaceItThenItIsLost) {
  TrackerParams p;
  p.relocalize_after = 3;
  p.lost_after = 6;
  PoseTracker tracker(p);
  const auto truth = arc_drive(20);
  std::vector<TrackUpdate> updates;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    std::optional<OdometryStep> odo;
    if (i > 0) odo = OdometryStep{truth[i - 1].inverse() * truth[i], diag_cov(0.0005, 0.01)};
    ScanPose s{truth[i], diag_cov(0.001, 0.01)};
    // Scans 8..15: wrong, each in another direction (a stretch where the regressor is weak).
    if (i >= 8 && i < 16)
      s.T_world_lidar =
          pose_plus(truth[i], (Vector6d() << 0, 0, 0.3 * (i % 3), 5.0 * (i % 4) - 7, 4.0 * (i % 2) + 3, 0).finished());
    updates.push_back(tracker.update(odo, s));
  }
  for (std::size_t i = 8; i < 13; ++i) {
    EXPECT_EQ(updates[i].state, TrackState::kTracking) << i;
    EXPECT_TRUE(updates[i].scan_rejected) << i;
    EXPECT_LT(translation_error(truth[i], updates[i].T_world_lidar), 0.3) << i;  // coasting, still right
  }
  EXPECT_EQ(updates[13].state, TrackState::kLost);  // the sixth rejection in a row
  EXPECT_EQ(updates[14].state, TrackState::kGlobal);
  EXPECT_EQ(updates[16].state, TrackState::kTracking);
}

TEST(PoseTracker, MissingScanPosesCoastOnOdometryWithGrowingCovariance) {
  PoseTracker tracker;
  const auto truth = arc_drive(6);
  tracker.update(std::nullopt, ScanPose{truth[0], diag_cov(0.001, 0.01)});
  double last_var = 0;
  for (int i = 1; i < 6; ++i) {
    const TrackUpdate u =
        tracker.update(OdometryStep{truth[i - 1].inverse() * truth[i], diag_cov(0.001, 0.05)}, std::nullopt);
    EXPECT_EQ(u.state, TrackState::kTracking);
    EXPECT_FALSE(u.scan_used);
    EXPECT_GT(u.covariance(3, 3), last_var);
    last_var = u.covariance(3, 3);
    EXPECT_LT(translation_error(truth[i], u.T_world_lidar), 1e-9);
  }
}

TEST(PoseTracker, TheSolverCovarianceIsScaledAndFloored) {
  TrackerParams p;
  p.measurement_scale = 4;
  p.min_sigma_t = 0.3;
  p.min_sigma_r = 0.01;
  PoseTracker tracker(p);
  const Matrix6d c = tracker.measurement_covariance(diag_cov(0.001, 0.5));
  EXPECT_NEAR(c(0, 0), 1e-4, 1e-12);  // 4 * 1e-6 is below the floor 1e-4
  EXPECT_NEAR(c(3, 3), 1.0, 1e-12);  // 4 * 0.25
  Matrix6d bad = Matrix6d::Zero();
  bad(0, 0) = std::nan("");
  EXPECT_NEAR(tracker.measurement_covariance(bad)(4, 4), 0.09, 1e-12);
}

TEST(PoseTracker, BadParametersAreRefusedWithTheirName) {
  TrackerParams p;
  p.relocalize_after = 0;
  try {
    PoseTracker t(p);
    FAIL() << "accepted relocalize_after = 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("relocalize_after"), std::string::npos);
  }
  p = {};
  p.lost_after = 2;
  EXPECT_THROW(PoseTracker{p}, std::invalid_argument);
  p = {};
  p.gate_chi2 = -1;
  EXPECT_THROW(PoseTracker{p}, std::invalid_argument);
  p = {};
  p.bias_scale = -1;
  EXPECT_THROW(PoseTracker{p}, std::invalid_argument);
  p = {};
  p.bias_length_m = 0;
  EXPECT_THROW(PoseTracker{p}, std::invalid_argument);
}

TEST(PosePrior, KeepsThePairsThePredictionExplainsAndIgnoresAPriorNoneAgreeWith) {
  const Eigen::Isometry3d truth = pose_xyyaw(50, 20, 1.0);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p(std::cos(i) * 20, std::sin(i * 1.3) * 20, (i % 5) - 2.0);
    src.push_back(p);
    // Every third pair is an outlier 30 m off; the rest are regressed within ~1 m.
    dst.push_back(truth * p + (i % 3 == 0 ? Eigen::Vector3d(30, -10, 0) : Eigen::Vector3d(0.5, -0.5, 0.2)));
  }
  PosePrior prior;
  prior.T_world_lidar = pose_plus(truth, (Vector6d() << 0, 0, 0.01, 1, 0.5, 0).finished());
  prior.sigma_t = 0.5;
  prior.sigma_r = 0.01;
  const std::vector<int> kept = select_by_prior(src, dst, prior);
  EXPECT_EQ(kept.size(), 66u);
  for (int i : kept) EXPECT_NE(i % 3, 0);
  prior.T_world_lidar = pose_xyyaw(-300, 0, 0);  // a prior nothing agrees with is not trusted
  EXPECT_EQ(select_by_prior(src, dst, prior).size(), src.size());
}

TEST(PoseTracker, PriorIsThePredictionWithItsLargestSpread) {
  PoseTracker tracker;
  EXPECT_FALSE(tracker.prior().has_value());
  tracker.update(std::nullopt, ScanPose{pose_xyyaw(1, 2, 0.3), diag_cov(0.001, 0.01)});
  tracker.predict(OdometryStep{pose_xyyaw(2, 0, 0), diag_cov(0.001, 0.5)});
  const auto prior = tracker.prior();
  ASSERT_TRUE(prior.has_value());
  EXPECT_TRUE(prior->T_world_lidar.isApprox(pose_xyyaw(1, 2, 0.3) * pose_xyyaw(2, 0, 0)));
  EXPECT_GT(prior->sigma_t, 0.5);
  EXPECT_LT(prior->sigma_t, 0.7);
  tracker.predict(std::nullopt);  // no odometry: the track is gone
  EXPECT_FALSE(tracker.prior().has_value());
}

TEST(PoseTracker, ComposedOdometryPredictsLikeItsStepsOneByOne) {
  const OdometryStep a{pose_xyyaw(1.0, 0.2, 0.1), diag_cov(0.002, 0.03)};
  const OdometryStep b{pose_xyyaw(0.8, -0.1, -0.05), diag_cov(0.001, 0.05)};
  TrackerParams p = exact_params();
  PoseTracker one_by_one(p), composed(p);
  const ScanPose start{pose_xyyaw(5, 5, 0.5), diag_cov(0.01, 0.2)};
  one_by_one.update(std::nullopt, start);
  composed.update(std::nullopt, start);
  one_by_one.predict(a);
  one_by_one.predict(b);
  composed.predict(compose_odometry(a, b));
  EXPECT_TRUE(one_by_one.T_world_lidar().isApprox(composed.T_world_lidar(), 1e-12));
  EXPECT_LT((one_by_one.covariance() - composed.covariance()).norm(), 1e-12);
}
