#include "reloc/server/gate.hpp"

#include <cstdio>

namespace reloc::server {
namespace {

std::string g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

SceneGate choose_gate(const ServerOptions& opt, const std::optional<models::ConfidenceGate>& bundle_gate) {
  SceneGate s;
  s.min_inliers = opt.min_inliers;
  s.min_inlier_ratio = opt.min_inlier_ratio;
  if (!bundle_gate) {
    s.source = opt.min_inliers_given || opt.min_inlier_ratio_given ? "the command line's (the bundle has no gate)"
                                                                   : "the server's defaults (the bundle has no gate)";
    return s;
  }
  const models::ConfidenceGate& b = *bundle_gate;
  const std::string calibrated = "calibrated " + b.date + " for precision " + g(b.target_precision) + ": precision " +
                                 g(b.precision) + ", coverage " + g(b.coverage);
  if (!opt.min_inliers_given) s.min_inliers = b.min_inliers;
  if (!opt.min_inlier_ratio_given) s.min_inlier_ratio = b.min_inlier_ratio;
  if (opt.min_inliers_given && opt.min_inlier_ratio_given)
    s.source = "the command line's (--min-inliers, --min-inlier-ratio), not the bundle's gate (" + calibrated + ")";
  else if (opt.min_inliers_given)
    s.source = "--min-inliers with the bundle's min_inlier_ratio (its gate " + calibrated + ")";
  else if (opt.min_inlier_ratio_given)
    s.source = "--min-inlier-ratio with the bundle's min_inliers (its gate " + calibrated + ")";
  else
    s.source = "the bundle's gate (" + calibrated + ")";
  return s;
}

bool gate_passes(const SceneGate& gate, int inliers, double inlier_ratio) {
  return !(inliers < gate.min_inliers || inlier_ratio < gate.min_inlier_ratio);
}

std::string describe(const SceneGate& gate) {
  return "min_inliers " + std::to_string(gate.min_inliers) + ", min_inlier_ratio " + g(gate.min_inlier_ratio) + ": " +
         gate.source;
}

}  // namespace reloc::server
