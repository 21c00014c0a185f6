// reloc_sim: the synthetic LiDAR world. `generate` writes a native-layout dataset, `preview`
// writes the world's top-view geometry and traversals as JSON (drawn by tools/plot/reloc-plot world),
// `odometry` adds simulated odometry to an existing dataset.
// Exit codes: 0 ok, 1 runtime failure, 2 bad flags.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <iostream>

#include "reloc/io/dataset.hpp"
#include "reloc/sim/generate.hpp"
#include "reloc/io/log.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

struct Flags {
  std::string preset = "tiny";
  long long seed = 1;
  int train = 0, test = 0, scans = 0, beams = 0, threads = 0, lead_cars = 0, points = 0;
  std::string sensor = "hdl32", out, log_level;
  double az_res = 0, rate = 0, max_range = 0, noise = 0, dropout = 0, world_size = 0, speed_min = 0, speed_max = 0,
         car_spacing = 0, ped_spacing = 0, mount = 0, odom_drift = 0, odom_rot_drift = 0;
  bool no_progress = false;
  int train_reverse = -1;
  int train_cover = -1;
};

void add_common(CLI::App* cmd, Flags& f, std::vector<CLI::Option*>* opts) {
  const auto add = [&](CLI::Option* o) { opts->push_back(o); };
  cmd->add_option("--preset,-p", f.preset, "tiny | demo | bench (streets) | site (courtyard, hand-held livox)")
      ->capture_default_str();
  add(cmd->add_option("--seed", f.seed, "world + traversal seed (other seeds = other scenes)"));
  add(cmd->add_option("--train", f.train, "number of training traversals"));
  add(cmd->add_option("--test", f.test, "number of test traversals"));
  add(cmd->add_option("--scans", f.scans, "scans per traversal"));
  add(cmd->add_option("--sensor", f.sensor, "hdl32 | vlp16 | hdl64 (spinning) | livox (rosette, 70 deg cone)"));
  add(cmd->add_option("--beams", f.beams, "override the beam count (spread over the sensor's span)"));
  add(cmd->add_option("--points", f.points, "points per scan of a rosette sensor (livox)"));
  add(cmd->add_option("--az-res", f.az_res, "azimuth resolution, degrees"));
  add(cmd->add_option("--rate", f.rate, "rotation rate, Hz (scan spacing = speed / rate)"));
  add(cmd->add_option("--max-range", f.max_range, "maximum range, m"));
  add(cmd->add_option("--noise", f.noise, "gaussian range noise sigma, m"));
  add(cmd->add_option("--dropout", f.dropout, "base dropout probability"));
  add(cmd->add_option("--mount-height", f.mount, "sensor height above the road (site: mean hand-held height), m"));
  add(cmd->add_option("--world-size", f.world_size, "world extent, m (square; site: courtyard width)"));
  add(cmd->add_option("--speed-min", f.speed_min, "slowest cruise speed, m/s"));
  add(cmd->add_option("--speed-max", f.speed_max, "fastest cruise speed, m/s"));
  add(cmd->add_option("--car-spacing", f.car_spacing, "metres of road per moving car"));
  add(cmd->add_option("--pedestrian-spacing", f.ped_spacing, "metres of sidewalk per pedestrian"));
  add(cmd->add_option("--lead-cars", f.lead_cars, "cars driving ahead/behind on the ego route"));
  add(cmd->add_option("--train-reverse", f.train_reverse,
                      "1: every second training drive reversed (demo/bench presets), 0: all forward"));
  add(cmd->add_option("--train-cover", f.train_cover,
                      "1: training drives reach every stretch the test drives see, in each heading "
                      "(demo/bench presets), 0: every drive gets --scans"));
  add(cmd->add_option("--odom-drift", f.odom_drift,
                      "odometry drift, fraction of the distance driven (scale error and white noise; default 0.01)"));
  add(cmd->add_option("--odom-rot-drift", f.odom_rot_drift,
                      "odometry rotation noise per metre, rad/m (default 0.001)"));
  cmd->add_option("--log-level", f.log_level, "trace | debug | info | warn | error");
}

bool given(const std::vector<CLI::Option*>& opts, const std::string& name) {
  for (const CLI::Option* o : opts)
    if (o->check_lname(name)) return o->count() > 0;
  return false;
}

reloc::sim::GenConfig to_config(const Flags& f, const std::vector<CLI::Option*>& o) {
  reloc::sim::GenConfig c = reloc::sim::preset_config(f.preset);
  if (given(o, "seed")) {
    if (f.seed < 0) throw std::invalid_argument("--seed must be >= 0");
    c.seed = static_cast<uint64_t>(f.seed);
  }
  if (given(o, "sensor")) {
    const double az = c.sensor.az_res_deg;
    const double mount = c.sensor.mount_height;
    c.sensor = reloc::sim::sensor_preset(f.sensor);
    // A site is walked: the sensor stays at hand height whichever sensor it is.
    if (c.world.kind == reloc::sim::WorldKind::kSite) c.sensor.mount_height = mount;
    c.sensor_name = f.sensor;
    if (c.preset == "tiny") c.sensor.az_res_deg = std::max(az, c.sensor.az_res_deg);
  }
  if (given(o, "train")) c.train = f.train;
  if (given(o, "train-reverse")) {
    if (f.train_reverse != 0 && f.train_reverse != 1) throw std::invalid_argument("--train-reverse must be 0 or 1");
    c.train_reverse = f.train_reverse == 1;
  }
  if (given(o, "train-cover")) {
    if (f.train_cover != 0 && f.train_cover != 1) throw std::invalid_argument("--train-cover must be 0 or 1");
    c.train_cover = f.train_cover == 1;
  }
  if (given(o, "test")) c.test = f.test;
  if (given(o, "scans")) c.scans = f.scans;
  if (given(o, "beams")) {
    if (f.beams < 1) throw std::invalid_argument("--beams must be >= 1");
    reloc::sim::set_beam_count(&c.sensor, f.beams);
  }
  const bool rosette = c.sensor.pattern == reloc::sim::ScanPattern::kRosette;
  if (given(o, "az-res")) {
    if (rosette) throw std::invalid_argument("--az-res applies to spinning sensors only");
    c.sensor.az_res_deg = f.az_res;
  }
  if (given(o, "points")) {
    if (!rosette) throw std::invalid_argument("--points applies to rosette sensors (livox) only");
    c.sensor.points_per_scan = f.points;
  }
  if (given(o, "rate")) c.sensor.rate_hz = f.rate;
  if (given(o, "max-range")) c.sensor.max_range = f.max_range;
  if (given(o, "noise")) c.sensor.range_noise = f.noise;
  if (given(o, "dropout")) c.sensor.dropout = f.dropout;
  if (given(o, "mount-height")) {
    if (!(f.mount > 0.3 && f.mount < 10)) throw std::invalid_argument("--mount-height must be in (0.3, 10) m");
    c.sensor.mount_height = f.mount;
  }
  if (given(o, "world-size")) c.world.size = f.world_size;
  if (given(o, "speed-min")) c.speed_min = f.speed_min;
  if (given(o, "speed-max")) c.speed_max = f.speed_max;
  if (given(o, "car-spacing")) c.traffic.car_spacing = f.car_spacing;
  if (given(o, "pedestrian-spacing")) c.traffic.pedestrian_spacing = f.ped_spacing;
  if (given(o, "lead-cars")) c.traffic.lead_cars = f.lead_cars;
  if (given(o, "odom-drift")) c.odometry.drift = f.odom_drift;
  if (given(o, "odom-rot-drift")) c.odometry.rot_drift = f.odom_rot_drift;
  c.out = f.out;
  c.progress = !f.no_progress;
  reloc::sim::validate(c);
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "reloc_sim: seeded synthetic city + spinning LiDAR (HDL-32E / VLP-16 / HDL-64E), or a\n"
      "courtyard walked with a Livox-like solid-state LiDAR (--preset site).\n"
      "Writes datasets in the native layout (dataset.json, SEQ/velodyne/*.bin, poses.txt,\n"
      "times.txt, odometry.txt, labels/*.label) with train/test traversals of the same streets."};
  app.require_subcommand(1);
  Flags gen, pre;
  std::vector<CLI::Option*> gen_opts, pre_opts;
  CLI::App* g = app.add_subcommand("generate", "generate a dataset");
  add_common(g, gen, &gen_opts);
  g->add_option("--out,-o", gen.out, "output directory")->required();
  g->add_option("--threads", gen.threads, "OpenMP threads (0 = all cores)");
  g->add_flag("--no-progress", gen.no_progress, "no progress bar");
  CLI::App* p = app.add_subcommand(
      "preview", "write the world's top view and traversals as JSON (picture: tools/plot/reloc-plot world)");
  add_common(p, pre, &pre_opts);
  p->add_option("--out,-o", pre.out, "output file (.json)")->required();
  std::string show_scan;
  p->add_option("--scan", show_scan,
                "also simulate one scan and include its points, as SEQUENCE:INDEX (e.g. train_00:5)");

  CLI::App* od = app.add_subcommand(
      "odometry", "(re)write SEQ/odometry.txt for every sequence of an existing dataset, from its poses");
  std::string odo_dataset;
  reloc::sim::OdometryNoise odo_noise;
  long long odo_seed = -1;
  od->add_option("--dataset", odo_dataset, "native dataset root")->required();
  od->add_option("--drift", odo_noise.drift, "drift, fraction of the distance driven")->capture_default_str();
  od->add_option("--rot-drift", odo_noise.rot_drift, "rotation noise per metre, rad/m")->capture_default_str();
  od->add_option("--seed", odo_seed, "noise seed (default: the dataset's seed, as generate draws it)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (od->parsed()) {
    try {
      if (const std::string e = odo_noise.validate(); !e.empty()) throw std::invalid_argument(e);
      const reloc::Dataset ds = reloc::load_dataset(odo_dataset);
      const uint64_t seed = odo_seed >= 0 ? static_cast<uint64_t>(odo_seed) : ds.manifest.value("seed", uint64_t{1});
      const int n = reloc::sim::write_dataset_odometry(odo_dataset, odo_noise, seed);
      std::printf("reloc_sim: wrote odometry.txt for %d sequences of %s (drift %g, seed %llu)\n", n,
                  odo_dataset.c_str(), odo_noise.drift, static_cast<unsigned long long>(seed));
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "reloc_sim: error: %s\n", e.what());
      return 1;
    }
  }
  const Flags& f = g->parsed() ? gen : pre;
  reloc::setup_logging(f.log_level, "reloc_sim");
  reloc::sim::GenConfig cfg;
  try {
    cfg = to_config(f, g->parsed() ? gen_opts : pre_opts);
    if (f.threads < 0) throw std::invalid_argument("--threads must be >= 0");
    const bool json_out = cfg.out.size() >= 5 && cfg.out.compare(cfg.out.size() - 5, 5, ".json") == 0;
    if (p->parsed() && !json_out)
      throw std::invalid_argument("preview --out must name a .json file (draw it with tools/plot/reloc-plot world)");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reloc_sim: error: %s\n", e.what());
    return 2;
  }
#ifdef _OPENMP
  if (f.threads > 0) omp_set_num_threads(f.threads);
#endif
  try {
    const auto t0 = std::chrono::steady_clock::now();
    if (g->parsed()) {
      const auto m = reloc::sim::generate_dataset(cfg);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      spdlog::info("wrote {} ({} sequences, {} points/scan mean) in {:.1f} s", cfg.out, m["sequences"].size(),
                   m["points_per_scan_mean"].get<long>(), s);
    } else {
      const auto plan = reloc::sim::make_plan(cfg);
      const std::string title = "preset " + cfg.preset + ", seed " + std::to_string(cfg.seed);
      if (show_scan.empty()) {
        reloc::sim::write_preview(plan, cfg.out, title);
      } else {
        const auto colon = show_scan.rfind(':');
        const std::string seq = show_scan.substr(0, colon);
        const reloc::sim::Drive* drive = nullptr;
        for (const auto& d : plan.drives)
          if (d.spec.name == seq) drive = &d;
        long k = -1;
        if (colon != std::string::npos) k = std::strtol(show_scan.c_str() + colon + 1, nullptr, 10);
        if (!drive || k < 0 || k >= static_cast<long>(drive->T_world_lidar.size())) {
          std::fprintf(stderr, "reloc_sim: error: --scan '%s' names no scan (SEQUENCE:INDEX)\n", show_scan.c_str());
          return 2;
        }
        const auto ku = static_cast<std::size_t>(k);
        const reloc::sim::Raycaster caster(plan.world);
        const reloc::sim::DynamicScene dyn(reloc::sim::dynamic_prims(plan.world, *drive, ku),
                                           drive->T_world_lidar[ku].translation(), cfg.sensor.max_range);
        const auto scan =
            reloc::sim::simulate_scan(caster, cfg.sensor, drive->T_world_lidar[ku], drive->group_on, &dyn,
                                      reloc::sim::scan_key(cfg.seed, drive->spec.index, static_cast<int>(k)),
                                      reloc::sim::sensor_time(cfg.seed, *drive, ku));
        const reloc::sim::PreviewScan shown{scan, drive->T_world_lidar[ku], show_scan};
        reloc::sim::write_preview(plan, cfg.out, title, &shown);
        spdlog::info("scan {}: {} points", show_scan, scan.cloud.size());
      }
      spdlog::info("wrote {} ({} primitives, {} buildings, {} traversals)", cfg.out, plan.world.prims.size(),
                   plan.world.num_buildings, plan.drives.size());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reloc_sim: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
