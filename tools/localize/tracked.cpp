// reloc_localize --track (see tracked.hpp).
#include "tracked.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "reloc/io/config.hpp"
#include "reloc/io/progress.hpp"
#include "reloc/io/results_csv.hpp"

namespace reloc::tools {
namespace {

constexpr double kFixT = 2.0, kFixR = 5.0;  // the (2 m, 5 deg) recall bound: "a fix"
constexpr double kFineT = 0.5, kFineR = 1.0;  // (0.5 m, 1 deg)
constexpr int kRecoveryScans = 5;  // the kidnap goal

// Odometry from scan a to scan b > a: the steps a+1..b composed.
OdometryStep compose(const Sequence& s, int a, int b) {
  OdometryStep out = s.odometry[static_cast<std::size_t>(a + 1)];
  for (int i = a + 2; i <= b; ++i) out = compose_odometry(out, s.odometry[static_cast<std::size_t>(i)]);
  return out;
}

// Wilson-Hilferty: the q-quantile of chi-square with k degrees of freedom (z: the normal quantile).
double chi2_quantile(double k, double z) {
  const double c = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - c + z * std::sqrt(c), 3.0);
}

double us_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t).count();
}

struct NeesSum {
  long n = 0, inside = 0;
  double sum = 0;
  void add(double nees, double lo, double hi) {
    if (!std::isfinite(nees)) return;
    ++n;
    sum += nees;
    inside += nees >= lo && nees <= hi;
  }
};

struct Totals {
  long steps = 0, with_pose = 0, after_fix = 0, after_fix_within = 0, after_fix_fine = 0;
  long scan_within = 0, rejected = 0, lost = 0, global = 0, tracking = 0;
  long confirmed = 0, confirmed_within = 0;  // tracking with this scan's pose fused: a gate for tracked robots
  long nees_n = 0, nees_inside = 0;
  double nees_sum = 0;
  std::vector<double> track_us;  // per scan
  std::vector<int> first_fix, recoveries;  // scans to the first fix per drive; per kidnap
  int kidnaps = 0, recovered = 0;
};

}  // namespace

void run_tracked(const Localizer& localizer, const SceneInfo& scene, const std::vector<const Sequence*>& seqs,
                 const TrackedRunOptions& opt) {
  if (opt.every < 1) throw std::invalid_argument("--every must be >= 1");
  if (opt.kidnap_every > 0 && !opt.results_csv.empty())
    throw std::invalid_argument("with kidnaps a scan can be visited twice: write --track-out, not --out");
  for (const Sequence* s : seqs)
    if (s->odometry.size() != s->size())
      throw std::runtime_error("sequence '" + s->name +
                               "' has no odometry.txt (reloc_sim odometry --dataset DIR adds it)");
  if (!opt.results_csv.empty()) std::remove(opt.results_csv.c_str());
  std::ofstream track;
  if (!opt.track_csv.empty()) {
    track.open(opt.track_csv, std::ios::trunc);
    if (!track) throw std::runtime_error("cannot write " + opt.track_csv);
    track << "sequence,step,index,state,scan_pose,scan_used,scan_rejected,mahalanobis2,prior_kept,kidnap,"
             "t_err,r_err,scan_t_err,scan_r_err,nees,scan_nees_raw,track_us\n";
  }
  const double nees_lo = chi2_quantile(6, -1.959964), nees_hi = chi2_quantile(6, 1.959964);
  Totals tot;
  std::vector<NeesSum> sweep_nees(opt.bias_sweep.size());
  long total_steps = 0, done = 0;
  for (const Sequence* s : seqs) total_steps += (static_cast<long>(s->size()) + opt.every - 1) / opt.every;
  ProgressBar bar("track " + scene.scene, total_steps);
  for (const Sequence* s : seqs) {
    const int n = static_cast<int>(s->size());
    const int jump = opt.kidnap_jump > 0 ? opt.kidnap_jump : std::max(1, n / 3);
    const int steps = (n + opt.every - 1) / opt.every;
    PoseTracker tracker(opt.tracker);
    std::vector<PoseTracker> sweep;
    for (const auto& [scale, length] : opt.bias_sweep) {
      TrackerParams p = opt.tracker;
      p.bias_scale = scale;
      p.bias_length_m = length;
      sweep.emplace_back(p);
    }
    int pos = 0, first_fix = -1, kidnap_step = -1;
    for (int step = 0; step < steps; ++step) {
      std::optional<OdometryStep> odo;
      bool kidnap = false;
      if (step > 0) {
        int next = pos + opt.every;
        const int ordinary_from = next < n ? pos : pos - opt.every;  // the step the wheels report
        odo = compose(*s, ordinary_from, ordinary_from + opt.every);
        if (opt.kidnap_every > 0 && step % opt.kidnap_every == 0) next += jump;
        if (next >= n) {
          if (opt.kidnap_every == 0) break;
          next %= n;
        }
        kidnap = next != pos + opt.every;  // teleported (a planned kidnap or the wrap to the start)
        pos = next;
      }
      const auto t0 = std::chrono::steady_clock::now();
      tracker.predict(odo);
      for (auto& t : sweep) t.predict(odo);
      const std::optional<PosePrior> prior = opt.use_prior ? tracker.prior() : std::nullopt;
      double track_us = us_since(t0);
      const PointCloud cloud = s->scan(static_cast<std::size_t>(pos));
      LocalizeQuery q;
      q.scene = scene.scene;
      q.cloud = &cloud;
      q.prior = prior ? &*prior : nullptr;
      const LocalizeResult r = localizer.localize({q}).at(0);
      std::optional<ScanPose> scan;
      if (r.ok && r.solve.valid) scan = ScanPose{r.solve.T_world_lidar, r.solve.covariance};
      const auto t1 = std::chrono::steady_clock::now();
      const TrackUpdate u = tracker.correct(scan);
      track_us += us_since(t1);

      const Pose& truth = s->T_world_lidar[static_cast<std::size_t>(pos)];
      for (std::size_t k = 0; k < sweep.size(); ++k) {
        const TrackUpdate v = sweep[k].correct(scan);
        if (v.state != TrackState::kNone)
          sweep_nees[k].add(pose_nees(truth, v.T_world_lidar, v.covariance), nees_lo, nees_hi);
      }
      const bool has_pose = u.state != TrackState::kNone;
      const double nan = std::nan("");
      const double t_err = has_pose ? translation_error(truth, u.T_world_lidar) : nan;
      const double r_err = has_pose ? rotation_error_deg(truth, u.T_world_lidar) : nan;
      const double st_err = scan ? translation_error(truth, scan->T_world_lidar) : nan;
      const double sr_err = scan ? rotation_error_deg(truth, scan->T_world_lidar) : nan;
      const double nees = has_pose ? pose_nees(truth, u.T_world_lidar, u.covariance) : nan;
      // The scan pose against the solver's own covariance: what --track-scale is calibrated from.
      const double scan_nees_raw = scan ? pose_nees(truth, scan->T_world_lidar, scan->covariance) : nan;
      const bool fix = has_pose && t_err <= kFixT && r_err <= kFixR;
      ++tot.steps;
      tot.with_pose += has_pose;
      tot.scan_within += scan && st_err <= kFixT && sr_err <= kFixR;
      tot.rejected += u.scan_rejected;
      tot.lost += u.state == TrackState::kLost;
      tot.global += u.state == TrackState::kGlobal;
      tot.tracking += u.state == TrackState::kTracking;
      if (u.state == TrackState::kTracking && u.scan_used) {
        ++tot.confirmed;
        tot.confirmed_within += fix;
      }
      tot.track_us.push_back(track_us);
      if (has_pose && std::isfinite(nees)) {
        ++tot.nees_n;
        tot.nees_sum += nees;
        tot.nees_inside += nees >= nees_lo && nees <= nees_hi;
      }
      if (first_fix < 0 && fix) {
        first_fix = step;
        tot.first_fix.push_back(step + 1);
      }
      if (first_fix >= 0 && first_fix < step) {
        ++tot.after_fix;
        tot.after_fix_within += fix;
        tot.after_fix_fine += has_pose && t_err <= kFineT && r_err <= kFineR;
      }
      if (kidnap) {
        ++tot.kidnaps;
        kidnap_step = step;
      }
      if (kidnap_step >= 0 && fix) {
        const int scans = step - kidnap_step + 1;
        tot.recoveries.push_back(scans);
        tot.recovered += scans <= kRecoveryScans;
        kidnap_step = -1;
      }
      if (!opt.results_csv.empty()) {
        ResultRow row;
        row.sequence = s->name;
        row.index = pos;
        row.timestamp = s->times[static_cast<std::size_t>(pos)];
        row.status = has_pose ? "ok" : "failed";
        if (has_pose) {
          row.t = u.T_world_lidar.translation();
          row.q = Eigen::Quaterniond(u.T_world_lidar.linear());
        }
        row.inliers = r.solve.num_inliers;
        row.correspondences = r.num_correspondences;
        row.inlier_ratio = r.solve.inlier_ratio;
        row.latency_ms = r.timings.total_ms + track_us / 1000.0;
        append_result_row(opt.results_csv, row);
      }
      if (track.is_open())
        track << s->name << ',' << step << ',' << pos << ',' << track_state_name(u.state) << ',' << (scan ? 1 : 0)
              << ',' << u.scan_used << ',' << u.scan_rejected << ',' << u.mahalanobis2 << ',' << r.num_prior_kept << ','
              << kidnap << ',' << t_err << ',' << r_err << ',' << st_err << ',' << sr_err << ',' << nees << ','
              << scan_nees_raw << ',' << track_us << '\n';
      bar.update(++done, s->name);
    }
    if (kidnap_step >= 0) tot.recoveries.push_back(-1);  // the drive ended before it recovered
  }
  bar.finish();

  const auto frac = [](long a, long b) { return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : 0.0; };
  const double n = static_cast<double>(std::max(1L, tot.nees_n));
  double mean_us = 0, p99_us = 0;
  if (!tot.track_us.empty()) {
    for (double t : tot.track_us) mean_us += t / static_cast<double>(tot.track_us.size());
    std::vector<double> sorted = tot.track_us;
    std::sort(sorted.begin(), sorted.end());
    p99_us = sorted[static_cast<std::size_t>(0.99 * static_cast<double>(sorted.size() - 1))];
  }
  nlohmann::json j = {
      {"scene", scene.scene},
      {"scans", tot.steps},
      {"with_pose", tot.with_pose},
      {"states", {{"global", tot.global}, {"tracking", tot.tracking}, {"lost", tot.lost}}},
      {"scan_poses_rejected", tot.rejected},
      {"scans_to_first_fix", tot.first_fix},
      {"after_first_fix",
       {{"scans", tot.after_fix},
        {"within_2m_5deg", frac(tot.after_fix_within, tot.after_fix)},
        {"within_0.5m_1deg", frac(tot.after_fix_fine, tot.after_fix)}}},
      {"single_scan_within_2m_5deg", frac(tot.scan_within, tot.steps)},
      // Poses of state tracking whose scan was fused (the gate passed it): how far a
      // tracked robot can trust them, and how often it gets one.
      {"confirmed",
       {{"coverage", frac(tot.confirmed, tot.steps)}, {"within_2m_5deg", frac(tot.confirmed_within, tot.confirmed)}}},
      {"kidnaps",
       {{"count", tot.kidnaps},
        {"recovery_scans", tot.recoveries},
        {"recovered_within_5", frac(tot.recovered, tot.kidnaps)}}},
      {"nees",
       {{"scans", tot.nees_n},
        {"mean", tot.nees_sum / n},
        // The mean of N chi-square(6) values: N * mean ~ chi-square(6 N).
        {"mean_bounds_95", {chi2_quantile(6 * n, -1.959964) / n, chi2_quantile(6 * n, 1.959964) / n}},
        {"fraction_inside_95", frac(tot.nees_inside, tot.nees_n)}}},
      {"track_us", {{"mean", mean_us}, {"median", median(tot.track_us)}, {"p99", p99_us}}}};
  spdlog::info(
      "tracked: confirmed poses (tracking, the scan fused) on {:.1f} % of scans, {:.1f} % of them within (2 m, 5 deg)",
      100 * frac(tot.confirmed, tot.steps), 100 * frac(tot.confirmed_within, tot.confirmed));
  for (std::size_t k = 0; k < sweep_nees.size(); ++k) {
    const NeesSum& e = sweep_nees[k];
    j["bias_sweep"].push_back({{"bias_scale", opt.bias_sweep[k].first},
                               {"bias_length_m", opt.bias_sweep[k].second},
                               {"nees_mean", e.sum / static_cast<double>(std::max(1L, e.n))},
                               {"fraction_inside_95", frac(e.inside, e.n)}});
    spdlog::info("bias sweep: scale {} length {} m: NEES mean {:.2f}, {:.1f} % inside the 95 % bounds",
                 opt.bias_sweep[k].first, opt.bias_sweep[k].second, e.sum / static_cast<double>(std::max(1L, e.n)),
                 100 * frac(e.inside, e.n));
  }
  spdlog::info(
      "tracked: {} scans, after the first fix {:.1f} % within (2 m, 5 deg) and {:.1f} % within "
      "(0.5 m, 1 deg) (single scans {:.1f} %); kidnaps {} recovered within 5 scans {:.0f} %; "
      "NEES mean {:.2f}; filter {:.0f} us/scan",
      tot.steps, 100 * frac(tot.after_fix_within, tot.after_fix), 100 * frac(tot.after_fix_fine, tot.after_fix),
      100 * frac(tot.scan_within, tot.steps), tot.kidnaps, 100 * frac(tot.recovered, tot.kidnaps), tot.nees_sum / n,
      mean_us);
  if (!opt.summary_json.empty()) write_file_atomic(opt.summary_json, j.dump(2) + "\n");
}

}  // namespace reloc::tools
