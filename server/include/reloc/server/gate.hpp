#pragma once
// The confidence gate of a scene's replies: a pose is answered `ok` when its inliers >= min_inliers
// and its inlier ratio >= min_inlier_ratio, else `low_confidence`. A scene bundle may carry a gate
// calibrated for it (`reloc_eval calibrate-gate`, stored by `reloc_model set-gate`); the server
// uses it unless the operator gave --min-inliers / --min-inlier-ratio (each one given wins for its
// own threshold), and its built-in defaults for bundles without one.
#include <optional>
#include <string>

#include "reloc/models/bundle.hpp"
#include "reloc/server/server.hpp"

namespace reloc::server {

struct SceneGate {
  int min_inliers = 20;
  double min_inlier_ratio = 0.1;
  std::string source;  // where the thresholds came from (for the load log)
};

// opt.min_inliers / opt.min_inlier_ratio are the operator's values when opt.*_given, else the
// defaults a bundle's gate replaces.
SceneGate choose_gate(const ServerOptions& opt, const std::optional<models::ConfidenceGate>& bundle_gate);
// The rule the calibration models (reloc::eval::gate_passes): ok unless inliers < min_inliers or
// ratio < min_inlier_ratio.
bool gate_passes(const SceneGate& gate, int inliers, double inlier_ratio);
// "min_inliers 37, min_inlier_ratio 0.125 (the bundle's gate, calibrated ...)" for the load log.
std::string describe(const SceneGate& gate);

}  // namespace reloc::server
