// Which confidence gate a scene's replies are judged by (reloc/server/gate.hpp).
#include <gtest/gtest.h>

#include "reloc/server/gate.hpp"

using reloc::models::ConfidenceGate;
using namespace reloc::server;

namespace {

ConfidenceGate calibrated() {
  ConfidenceGate g;
  g.min_inliers = 37;
  g.min_inlier_ratio = 0.25;
  g.target_precision = 0.99;
  g.precision = 0.995;
  g.coverage = 0.92;
  g.date = "2026-12-21T10:00:00Z";
  return g;
}

}  // namespace

TEST(Gate, TheBundleGateAppliesUnlessTheOperatorGaveThresholds) {
  ServerOptions opt;  // defaults 20 / 0.1, nothing given
  // No gate in the bundle: the server's values.
  SceneGate s = choose_gate(opt, std::nullopt);
  EXPECT_EQ(s.min_inliers, 20);
  EXPECT_DOUBLE_EQ(s.min_inlier_ratio, 0.1);
  EXPECT_NE(describe(s).find("the server's defaults"), std::string::npos) << describe(s);
  // The bundle's gate replaces the defaults.
  s = choose_gate(opt, calibrated());
  EXPECT_EQ(s.min_inliers, 37);
  EXPECT_DOUBLE_EQ(s.min_inlier_ratio, 0.25);
  EXPECT_NE(describe(s).find("min_inliers 37, min_inlier_ratio 0.25: the bundle's gate (calibrated 2026-12-21"),
            std::string::npos)
      << describe(s);
  // An explicit --min-inliers wins for its threshold only; the bundle keeps the ratio.
  opt.min_inliers = 15;
  opt.min_inliers_given = true;
  s = choose_gate(opt, calibrated());
  EXPECT_EQ(s.min_inliers, 15);
  EXPECT_DOUBLE_EQ(s.min_inlier_ratio, 0.25);
  EXPECT_NE(describe(s).find("--min-inliers with the bundle's min_inlier_ratio"), std::string::npos) << describe(s);
  // Both given: the command line's, even when they equal the defaults.
  opt.min_inliers = 20;
  opt.min_inlier_ratio = 0.1;
  opt.min_inlier_ratio_given = true;
  s = choose_gate(opt, calibrated());
  EXPECT_EQ(s.min_inliers, 20);
  EXPECT_DOUBLE_EQ(s.min_inlier_ratio, 0.1);
  EXPECT_NE(describe(s).find("not the bundle's gate"), std::string::npos) << describe(s);
  // Only the ratio given.
  opt.min_inliers_given = false;
  opt.min_inlier_ratio = 0.3;
  s = choose_gate(opt, calibrated());
  EXPECT_EQ(s.min_inliers, 37);
  EXPECT_DOUBLE_EQ(s.min_inlier_ratio, 0.3);
  // Given, with a bundle without a gate.
  s = choose_gate(opt, std::nullopt);
  EXPECT_DOUBLE_EQ(s.min_inlier_ratio, 0.3);
  EXPECT_NE(describe(s).find("the command line's"), std::string::npos) << describe(s);
}

TEST(Gate, PassesAtTheThresholdsAndBelowEitherIsLowConfidence) {
  SceneGate g;
  g.min_inliers = 37;
  g.min_inlier_ratio = 0.25;
  EXPECT_TRUE(gate_passes(g, 37, 0.25));  // at both: ok (what the calibration counted as passed)
  EXPECT_TRUE(gate_passes(g, 500, 0.9));
  EXPECT_FALSE(gate_passes(g, 36, 0.9));  // too few inliers
  EXPECT_FALSE(gate_passes(g, 500, 0.2499));  // ratio too low
  EXPECT_FALSE(gate_passes(g, 0, 0.0));
}
