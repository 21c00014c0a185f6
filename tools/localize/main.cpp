// reloc_localize: runs the Localizer in-process over a dataset's test sequences and writes the
// results CSV (+ per-correspondence CSV for the per-class analysis) that reloc_eval reads.
// --track: scan by scan with the drives' odometry through the per-robot tracker (tracked.hpp).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "reloc/io/dataset.hpp"
#include "reloc/io/log.hpp"
#include "reloc/io/progress.hpp"
#include "reloc/io/results_csv.hpp"
#include "reloc/io/tracker_options.hpp"
#include "reloc/eval/correspondences.hpp"
#include "reloc/models/localizer.hpp"
#include "tracked.hpp"

using namespace reloc;

int main(int argc, char** argv) {
  CLI::App app{"Localize a dataset's test scans in-process and write a results CSV"};
  std::string backbone, scene_bundle, dataset, sequence, out, corr_out, timings_out, solver = "sc2pcr", log_level;
  LocalizerOptions opt;
  int every = 1, batch = 1;
  app.add_option("--backbone", backbone, "shared backbone bundle")->required()->check(CLI::ExistingFile);
  app.add_option("--scene-bundle", scene_bundle, "scene bundle")->required()->check(CLI::ExistingFile);
  app.add_option("--dataset", dataset, "native dataset root")->required()->check(CLI::ExistingDirectory);
  app.add_option("--sequence", sequence, "one sequence (default: every test sequence)");
  app.add_option("--out", out, "results CSV (required unless --track writes --track-out)");
  app.add_option("--correspondences", corr_out, "also write per-correspondence records here");
  app.add_option("--timings", timings_out, "per-query phase timings CSV (speed benchmark)");
  app.add_option("--solver", solver, "sc2pcr | ransac")->check(CLI::IsMember({"sc2pcr", "ransac"}));
  app.add_option("--ransac-budget-ms", opt.ransac.time_budget_ms, "RANSAC time budget per query (0 = adaptive only)");
  app.add_option("--every", every, "localize every N-th scan")->check(CLI::PositiveNumber);
  app.add_option("--batch", batch, "scans per Localizer call")->check(CLI::PositiveNumber);
  app.add_option("--threads", opt.threads, "torch threads (0 = all cores)");
  app.add_option("--max-cells", opt.max_cells,
                 "stride-8 cells per scan through the LFE/regressor (-1 = the profile's, 0 = all)")
      ->check(CLI::Range(-1, 10000000));
  app.add_option("--device", opt.device, "cpu | cuda");
  app.add_flag("--override-scene-thresholds", opt.override_scene_geometry,
               "use the default solver thresholds even where the scene bundle has its own");
  bool track = false, no_prior = false;
  tools::TrackedRunOptions tr;
  app.add_flag("--track", track, "fuse each drive's scans with its odometry.txt (the per-robot tracker)");
  app.add_option("--track-out", tr.track_csv, "--track: per-scan track CSV (state, gate, errors, NEES)");
  app.add_option("--track-summary", tr.summary_json, "--track: the tracking figures as JSON");
  app.add_flag("--no-prior", no_prior, "--track: the solver sees every correspondence, not the predicted ones");
  app.add_option("--kidnap-every", tr.kidnap_every, "--track: teleport the robot every N scans (0 = never)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--kidnap-jump", tr.kidnap_jump, "--track: scans skipped by a kidnap (0 = a third of the drive)")
      ->check(CLI::NonNegativeNumber);
  add_tracker_options(app, tr.tracker, "--track: ");
  std::vector<std::string> sweep;
  app.add_option("--track-bias-sweep", sweep,
                 "--track: SCALE:LENGTH pairs whose reported covariance is scored in lockstep (NEES in the summary)");
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error");
  CLI11_PARSE(app, argc, argv);
  for (const std::string& pair : sweep) {
    const auto colon = pair.find(':');
    double scale = -1, length = -1;
    try {
      if (colon != std::string::npos)
        scale = std::stod(pair.substr(0, colon)), length = std::stod(pair.substr(colon + 1));
    } catch (const std::exception&) {
    }
    if (!(scale >= 0) || !(length > 0)) {
      std::fprintf(stderr,
                   "reloc_localize: error: --track-bias-sweep wants SCALE:LENGTH (SCALE >= 0, LENGTH > 0), got '%s'\n",
                   pair.c_str());
      return 2;
    }
    tr.bias_sweep.emplace_back(scale, length);
  }
  if (out.empty() && !(track && !tr.track_csv.empty())) {
    std::fprintf(stderr, "reloc_localize: error: --out is required (with --track, --out or --track-out)\n");
    return 2;
  }
  if (!track && (!tr.track_csv.empty() || !tr.summary_json.empty() || tr.kidnap_every > 0)) {
    std::fprintf(stderr, "reloc_localize: error: --track-out, --track-summary and --kidnap-every need --track\n");
    return 2;
  }
  setup_logging(log_level, "localize");
  opt.solver = solver == "ransac" ? SolverKind::kRansac : SolverKind::kSc2Pcr;
  try {
    const Dataset ds = load_dataset(dataset);
    auto loc = Localizer::open(backbone, opt);
    const SceneInfo info = loc->load_scene(scene_bundle);
    // The scene's own geometry (its manifest's, else the backbone's / the options'): say which.
    if (opt.solver == SolverKind::kSc2Pcr)
      spdlog::info("scene '{}': voxel {:.4g} m, SC2-PCR d_thre {:.4g} m, inlier threshold {:.4g} m ({})", info.scene,
                   info.voxel_size, info.sc2pcr_d_thre, info.sc2pcr_inlier_threshold,
                   info.scene_thresholds ? "scene bundle" : "defaults");
    else
      spdlog::info("scene '{}': voxel {:.4g} m, RANSAC inlier threshold {:.4g} m ({})", info.scene, info.voxel_size,
                   info.ransac_inlier_threshold, info.scene_thresholds ? "scene bundle" : "defaults");
    std::vector<const Sequence*> seqs;
    if (!sequence.empty())
      seqs.push_back(&ds.sequence(sequence));
    else
      seqs = ds.with_role("test");
    if (track) {
      if (!corr_out.empty() || !timings_out.empty() || batch != 1)
        throw std::invalid_argument("--track localizes one scan at a time: no --correspondences, --timings, --batch");
      tr.every = every;
      tr.use_prior = !no_prior;
      tr.results_csv = out;
      tools::run_tracked(*loc, info, seqs, tr);
      return 0;
    }
    std::filesystem::remove(out);
    std::unique_ptr<eval::CorrespondenceCsvWriter> corr;
    if (!corr_out.empty()) corr = std::make_unique<eval::CorrespondenceCsvWriter>(corr_out);
    std::ofstream timings;
    if (!timings_out.empty()) {
      timings.open(timings_out, std::ios::trunc);
      if (!timings) throw std::runtime_error("cannot write " + timings_out);
      timings << "sequence,index,batch,voxels,voxelize_ms,backbone_ms,global_ms,lfe_ms,regressor_ms,"
                 "solver_ms,total_ms,voxel_size\n";
    }
    long total = 0, done = 0;
    for (auto* s : seqs) total += (static_cast<long>(s->size()) + every - 1) / every;
    ProgressBar bar("localize " + info.scene, total);
    for (const Sequence* s : seqs) {
      std::vector<std::size_t> idx;
      for (std::size_t i = 0; i < s->size(); i += every) idx.push_back(i);
      for (std::size_t b = 0; b < idx.size(); b += batch) {
        std::vector<PointCloud> clouds;
        std::vector<LocalizeQuery> q;
        for (std::size_t k = b; k < std::min(idx.size(), b + batch); ++k) clouds.push_back(s->scan(idx[k]));
        for (const auto& c : clouds) q.push_back({info.scene, &c});
        const auto results = loc->localize(q, corr != nullptr);
        for (std::size_t k = 0; k < results.size(); ++k) {
          const LocalizeResult& r = results[k];
          const int i = static_cast<int>(idx[b + k]);
          ResultRow row;
          row.sequence = s->name;
          row.index = i;
          row.timestamp = s->times[i];
          row.status = r.ok && r.solve.valid ? "ok" : "failed";
          if (r.ok && r.solve.valid) {
            row.t = r.solve.T_world_lidar.translation();
            row.q = Eigen::Quaterniond(r.solve.T_world_lidar.linear());
          }
          row.inliers = r.solve.num_inliers;
          row.correspondences = r.num_correspondences;
          row.inlier_ratio = r.solve.inlier_ratio;
          // Per-query latency: a batch's time is shared by its scans.
          row.latency_ms = r.timings.total_ms;
          append_result_row(out, row);
          if (timings.is_open()) {
            const PhaseTimings& t = r.timings;
            timings << s->name << ',' << i << ',' << results.size() << ',' << r.num_voxels << ',' << t.voxelize_ms
                    << ',' << t.backbone_ms << ',' << t.global_ms << ',' << t.lfe_ms << ',' << t.regressor_ms << ','
                    << t.solver_ms << ',' << t.total_ms << ',' << r.voxel_size << '\n';
          }
          if (corr) {
            std::vector<bool> inl(r.corr_lidar.size(), false);
            for (int j : r.solve.inliers)
              if (j >= 0 && static_cast<std::size_t>(j) < inl.size()) inl[j] = true;
            for (std::size_t j = 0; j < r.corr_lidar.size(); ++j)
              corr->write({s->name, i, r.corr_lidar[j].cast<double>(), r.corr_world[j].cast<double>(), inl[j]});
          }
          bar.update(++done, s->name);
        }
      }
    }
    bar.finish();
    if (corr) corr->flush();
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
