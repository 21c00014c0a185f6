// reloc_mapbase: the map-based baseline (FPFH + RANSAC + ICP on a map of the training scans).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "reloc/io/log.hpp"
#include "reloc/io/progress.hpp"
#include "reloc/io/results_csv.hpp"
#include "reloc/mapbase/map_localizer.hpp"

using namespace reloc;

int main(int argc, char** argv) {
  CLI::App app{"Map-based localization baseline: map from training scans, FPFH+RANSAC+ICP queries"};
  std::string dataset, map_path, out, sequence, log_level;
  int stride = 1, every = 1;
  mapbase::MapParams p;
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error");
  auto* build = app.add_subcommand("build", "build the map PCD from the dataset's train sequences");
  build->add_option("--dataset", dataset, "native dataset root")->required()->check(CLI::ExistingDirectory);
  build->add_option("--out", map_path, "output map .pcd")->required();
  build->add_option("--stride", stride, "use every N-th training scan")->check(CLI::PositiveNumber);
  build->add_option("--map-voxel", p.map_voxel, "map voxel (m)")->check(CLI::PositiveNumber);
  auto* loc = app.add_subcommand("localize", "localize test scans against a map; writes a results CSV");
  loc->add_option("--dataset", dataset, "native dataset root")->required()->check(CLI::ExistingDirectory);
  loc->add_option("--map", map_path, "map .pcd from 'build'")->required()->check(CLI::ExistingFile);
  loc->add_option("--sequence", sequence, "one test sequence (default: all test sequences)");
  loc->add_option("--every", every, "localize every N-th scan")->check(CLI::PositiveNumber);
  loc->add_option("--out", out, "results CSV")->required();
  loc->add_option("--iterations", p.ransac_iterations, "RANSAC iterations")->check(CLI::PositiveNumber);
  app.require_subcommand(1);
  CLI11_PARSE(app, argc, argv);
  setup_logging(log_level, "mapbase");
  try {
    const Dataset ds = load_dataset(dataset);
    if (build->parsed()) {
      auto m = mapbase::MapLocalizer::build(ds, p, stride);
      m->save(map_path);
      spdlog::info("map: {} points, {} bytes -> {}", m->map_points(), std::filesystem::file_size(map_path), map_path);
      return 0;
    }
    auto m = mapbase::MapLocalizer::load(map_path, p);
    std::filesystem::remove(out);
    std::vector<const Sequence*> seqs;
    if (!sequence.empty())
      seqs.push_back(&ds.sequence(sequence));
    else
      seqs = ds.with_role("test");
    long total = 0;
    for (auto* s : seqs) total += (static_cast<long>(s->size()) + every - 1) / every;
    ProgressBar bar("mapbase", total);
    long done = 0;
    for (const Sequence* s : seqs) {
      for (std::size_t i = 0; i < s->size(); i += every) {
        const mapbase::MapResult r = m->localize(s->scan(i));
        ResultRow row;
        row.sequence = s->name;
        row.index = static_cast<int>(i);
        row.timestamp = s->times[i];
        row.status = r.valid ? "ok" : "failed";
        if (r.valid) {
          row.t = r.T_world_lidar.translation();
          row.q = Eigen::Quaterniond(r.T_world_lidar.linear());
        }
        row.latency_ms = r.time_ms;
        append_result_row(out, row);
        bar.update(++done, s->name);
      }
    }
    bar.finish();
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
