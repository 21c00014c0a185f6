#include "reloc/io/tracker_options.hpp"

#include <CLI/CLI.hpp>

namespace reloc {

void add_tracker_options(CLI::App& app, TrackerParams& p, const std::string& when) {
  app.add_option("--track-scale", p.measurement_scale, when + "solver covariance multiplier")->capture_default_str();
  app.add_option("--track-min-sigma-t", p.min_sigma_t, when + "floor of a scan pose's sigma (m)")
      ->capture_default_str();
  app.add_option("--track-min-sigma-r", p.min_sigma_r, when + "floor of a scan pose's sigma (rad)")
      ->capture_default_str();
  app.add_option("--track-gate", p.gate_chi2, when + "chi-square gate on the innovation (6 DOF)")
      ->capture_default_str();
  app.add_option("--track-relocalize-after", p.relocalize_after,
                 when + "rejected scans in a row agreeing with each other that replace the track")
      ->capture_default_str();
  app.add_option("--track-relocalize-independence", p.relocalize_independence,
                 when + "how independent those scans count in the new track's covariance (1 fused, 0 one scan)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option(
         "--track-bias-scale", p.bias_scale,
         when + "a scan pose's bias, shared by consecutive scans, in the reported covariance (x the scan's; 0 none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--track-bias-length", p.bias_length_m, when + "distance over which that bias decorrelates (m)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--track-prior-radius", p.prior_radius,
                 when + "a correspondence the prediction misses by more than this (+3 sigma) is dropped (m)")
      ->capture_default_str();
  app.add_option("--track-lost-after", p.lost_after, when + "rejected scans in a row before lost")
      ->capture_default_str();
}

}  // namespace reloc
