#include "reloc/sim/generate.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "reloc/io/cloud_io.hpp"
#include "reloc/io/dataset.hpp"
#include "reloc/io/progress.hpp"
#include "reloc/sim/rng.hpp"

namespace reloc::sim {
namespace fs = std::filesystem;

GenConfig preset_config(const std::string& name) {
  GenConfig c;
  c.preset = name;
  if (name == "tiny") {  // for tests: seconds to generate
    c.train = 2, c.test = 1, c.scans = 30;
    c.world.size = 160, c.world.block_min = 48, c.world.block_max = 62;
    c.sensor.az_res_deg = 0.4;
  } else if (name == "demo") {
    c.train = 2, c.test = 1, c.scans = 70;
    c.world.size = 250, c.world.block_min = 45, c.world.block_max = 75;
    c.train_reverse = true;
    c.train_cover = true;  // ablation row 11: queries outside every training view were most misses
  } else if (name == "bench") {  // the benchmark scene (DESIGN.md section 7)
    c.train = 4, c.test = 4, c.scans = 300;
    c.world.size = 400, c.world.block_min = 55, c.world.block_max = 95;
    c.train_reverse = true;
    c.train_cover = true;
  } else if (name == "site") {  // the second benchmark scene: a courtyard walked hand-held
    c.train = 2, c.test = 2, c.scans = 250;
    c.world.kind = WorldKind::kSite;
    c.world.size = 16;
    c.sensor = sensor_preset("livox");
    c.sensor_name = "livox";
    c.speed_min = 1.0, c.speed_max = 1.5;
    c.traffic.pedestrian_spacing = 20;  // metres of courtyard perimeter per pedestrian
    c.train_reverse = true;
  } else {
    throw std::invalid_argument("unknown preset '" + name + "' (expected tiny, demo, bench or site)");
  }
  return c;
}

const std::vector<std::string>& preset_names() {
  static const std::vector<std::string> names = {"tiny", "demo", "bench", "site"};
  return names;
}

void validate(const GenConfig& c) {
  const auto fail = [](const std::string& m) { throw std::invalid_argument(m); };
  if (c.train < 0) fail("--train must be >= 0");
  if (c.test < 0) fail("--test must be >= 0");
  if (c.train + c.test < 1) fail("need at least one sequence (--train + --test >= 1)");
  if (c.scans < 1) fail("--scans must be >= 1");
  if (const std::string e = c.odometry.validate(); !e.empty()) fail(e);
  if (c.scans > 100000) fail("--scans must be <= 100000");
  const bool rosette = c.sensor.pattern == ScanPattern::kRosette;
  if (!rosette && !(c.sensor.az_res_deg >= 0.01 && c.sensor.az_res_deg <= 10))
    fail("--az-res must be in [0.01, 10] deg");
  if (rosette && !(c.sensor.points_per_scan >= 100 && c.sensor.points_per_scan <= 1000000))
    fail("--points must be in [100, 1000000]");
  if (rosette && !(c.sensor.fov_deg > 1 && c.sensor.fov_deg < 180)) fail("--fov must be in (1, 180) deg");
  if (!(c.sensor.rate_hz > 0 && c.sensor.rate_hz <= 100)) fail("--rate must be in (0, 100] Hz");
  if (!(c.sensor.max_range > c.sensor.min_range && c.sensor.max_range <= 500))
    fail("--max-range must be in (min range, 500] m");
  if (!(c.sensor.range_noise >= 0 && c.sensor.range_noise < 1)) fail("--noise must be in [0, 1) m");
  if (!(c.sensor.dropout >= 0 && c.sensor.dropout < 1)) fail("--dropout must be in [0, 1)");
  if (!rosette && c.sensor.beams() < 1) fail("--beams must be >= 1");
  if (c.world.kind == WorldKind::kSite) {
    if (!(c.world.size >= 10 && c.world.size <= 60)) fail("--world-size must be in [10, 60] m for a site");
  } else if (!(c.world.size >= 100 && c.world.size <= 5000)) {
    fail("--world-size must be in [100, 5000] m");
  }
  if (!(c.speed_min > 0 && c.speed_max >= c.speed_min && c.speed_max <= 40))
    fail("speeds must satisfy 0 < min <= max <= 40 m/s");
  if (!(c.traffic.car_spacing >= 5)) fail("--car-spacing must be >= 5 m");
  if (!(c.traffic.pedestrian_spacing >= 2)) fail("--pedestrian-spacing must be >= 2 m");
  if (c.traffic.lead_cars < 0 || c.traffic.lead_cars > 10) fail("--lead-cars must be in 0..10");
}

Plan make_plan(const GenConfig& cfg) {
  validate(cfg);
  Plan plan;
  WorldParams wp = cfg.world;
  wp.seed = cfg.seed;
  plan.world = build_world(wp);
  if (wp.kind == WorldKind::kSite) {
    plan.loop = make_walk_loop(plan.world);
    for (const TraversalSpec& s : plan_walks(plan.loop, cfg.seed, cfg.train, cfg.test, cfg.scans, cfg.speed_min,
                                             cfg.speed_max, cfg.sensor.rate_hz, cfg.train_reverse))
      plan.drives.push_back(
          make_walk(plan.world, plan.loop, s, cfg.seed, cfg.sensor.rate_hz, cfg.sensor.mount_height, cfg.traffic));
    return plan;
  }
  const double drive = cfg.scans * 0.5 * (cfg.speed_min + cfg.speed_max) / cfg.sensor.rate_hz;
  plan.loop = make_loop(plan.world, drive);
  std::vector<TraversalSpec> specs =
      plan_traversals(plan.world, plan.loop, cfg.seed, cfg.train, cfg.test, cfg.scans, cfg.speed_min, cfg.speed_max,
                      cfg.sensor.rate_hz, cfg.train_reverse);
  const auto build = [&](const TraversalSpec& s) {
    return make_drive(plan.world, plan.loop, s, cfg.seed, cfg.sensor.rate_hz, cfg.sensor.mount_height, cfg.traffic);
  };
  // Test drives first: with train_cover the training drives are stretched over them. Also when the
  // nominal drive is nearly a loop long: drives at a drawn speed fall short of it (the bench
  // preset's 300 scans drove 204-247 m of a 302 m loop, and 18 % of its test scans had no training
  // scan of their heading within 3 m).
  std::vector<Drive> tests;
  for (const TraversalSpec& s : specs)
    if (s.role == "test") tests.push_back(build(s));
  if (cfg.train_cover) cover_tests(tests, cfg.seed, cfg.sensor.rate_hz, plan.loop.length, &specs);
  std::size_t next_test = 0;
  for (const TraversalSpec& s : specs)
    plan.drives.push_back(s.role == "test" ? std::move(tests[next_test++]) : build(s));
  return plan;
}

uint64_t scan_key(uint64_t seed, int drive_index, int scan) {
  return hash_keys(seed, 0x5343414EULL, static_cast<uint64_t>(drive_index), static_cast<uint64_t>(scan));
}

double sensor_time(uint64_t seed, const Drive& drive, std::size_t k) {
  const uint64_t h = hash_keys(seed, 0x45504F43ULL, static_cast<uint64_t>(drive.spec.index));  // "EPOC"
  return 1000.0 * u01_from_bits(h) + drive.times.at(k);
}

namespace {

std::string scan_name(int k) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06d", k);
  return buf;
}

nlohmann::json sensor_json(const SensorModel& s, const std::string& name) {
  nlohmann::json j = {{"model", s.model},           {"preset", name},
                      {"rate_hz", s.rate_hz},       {"max_range_m", s.max_range},
                      {"min_range_m", s.min_range}, {"range_noise_m", s.range_noise},
                      {"dropout", s.dropout},       {"mount_height_m", s.mount_height}};
  if (s.pattern == ScanPattern::kRosette) {
    j.update({{"pattern", "rosette"},
              {"fov_deg", s.fov_deg},
              {"points_per_scan", s.points_per_scan},
              {"prism_hz", s.prism_hz},
              {"prism_share", s.prism_share},
              {"frame", "x forward (the cone's axis), y left, z up"},
              {"point_format", "float32 x y z intensity (intensity in [0, 1]), in firing order"}});
  } else {
    j.update({{"pattern", "spinning"},
              {"beams", s.beams()},
              {"elevations_deg", s.elevations_deg},
              {"azimuth_resolution_deg", s.az_res_deg},
              {"azimuth_steps", s.az_steps()},
              {"frame", "x forward, y left, z up"},
              {"point_format", "float32 x y z intensity (intensity in [0, 1])"}});
  }
  return j;
}

// Fails early, with the path in the message, if the output directory cannot be written.
void prepare_out_dir(const std::string& out) {
  if (out.empty()) throw std::invalid_argument("--out is required");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out))
    throw std::runtime_error("cannot create output directory '" + out +
                             "': " + (ec ? ec.message() : "not a directory"));
  const fs::path probe = fs::path(out) / ".reloc_sim_write_test";
  {
    std::ofstream f(probe);
    if (!f || !(f << "ok") || !f.flush()) throw std::runtime_error("output directory '" + out + "' is not writable");
  }
  fs::remove(probe, ec);
  // A manifest from an earlier run would describe scans this run is about to overwrite.
  fs::remove(fs::path(out) / "dataset.json", ec);
  if (fs::exists(fs::path(out) / "dataset.json"))
    throw std::runtime_error("cannot remove the old '" + out + "/dataset.json'");
}

}  // namespace

nlohmann::json generate_dataset(const GenConfig& cfg, const ScanCallback& on_scan) {
  validate(cfg);
  prepare_out_dir(cfg.out);
  const Plan plan = make_plan(cfg);
  const Raycaster caster(plan.world);
  long total = 0, done = 0;
  for (const Drive& d : plan.drives) total += static_cast<long>(d.T_world_lidar.size());
  ProgressBar bar("reloc_sim " + cfg.preset, total, cfg.progress);
  nlohmann::json seqs = nlohmann::json::array();
  long points = 0;
  for (std::size_t k_drive = 0; k_drive < plan.drives.size(); ++k_drive) {
    const Drive& d = plan.drives[k_drive];
    const fs::path dir = fs::path(cfg.out) / d.spec.name;
    // Scans left by an earlier, longer run would not match this run's poses.txt.
    fs::remove_all(dir / "velodyne");
    fs::remove_all(dir / "labels");
    fs::remove(dir / "poses.txt");
    fs::remove(dir / "times.txt");
    fs::create_directories(dir / "velodyne");
    fs::create_directories(dir / "labels");
    for (std::size_t k = 0; k < d.T_world_lidar.size(); ++k) {
      const DynamicScene dyn(dynamic_prims(plan.world, d, k), d.T_world_lidar[k].translation(), cfg.sensor.max_range);
      const Scan scan =
          simulate_scan(caster, cfg.sensor, d.T_world_lidar[k], d.group_on, &dyn,
                        scan_key(cfg.seed, d.spec.index, static_cast<int>(k)), sensor_time(cfg.seed, d, k));
      write_kitti_bin((dir / "velodyne" / (scan_name(static_cast<int>(k)) + ".bin")).string(), scan.cloud);
      write_labels((dir / "labels" / (scan_name(static_cast<int>(k)) + ".label")).string(), scan.labels);
      points += static_cast<long>(scan.cloud.size());
      ++done;
      bar.update(done, d.spec.name);
      if (on_scan && !on_scan(done, total)) throw std::runtime_error("generation aborted");
    }
    write_kitti_poses((dir / "poses.txt").string(), d.T_world_lidar);
    write_times((dir / "times.txt").string(), d.times);
    // The stream write_dataset_odometry gives the k-th sequence: `reloc_sim odometry` redraws it.
    const uint64_t odo_seed = hash_keys(cfg.seed, static_cast<uint64_t>(k_drive));
    write_odometry((dir / "odometry.txt").string(), simulate_odometry(d.T_world_lidar, cfg.odometry, odo_seed),
                   odometry_comment(cfg.odometry, odo_seed));
    seqs.push_back({{"name", d.spec.name},
                    {"role", d.spec.role},
                    {"scans", d.T_world_lidar.size()},
                    {"route", route_kind_name(d.spec.kind)},
                    {"season", d.spec.season},
                    {"lane_offset_m", d.spec.lane_offset},
                    {"speed_mps", d.spec.speed},
                    {"length_m", d.length},
                    {"parking_occupancy", d.spec.occupancy},
                    {"agents", d.agents.size() + d.lead.size()}});
  }
  bar.finish(std::to_string(points / std::max(1L, done)) + " pts/scan");

  nlohmann::json classes = nlohmann::json::object();
  for (int c = 0; c <= static_cast<int>(PointClass::kWall); ++c)
    classes[std::to_string(c)] = point_class_name(static_cast<PointClass>(c));
  const World& w = plan.world;
  nlohmann::json manifest = {{"name", "reloc_sim_" + cfg.preset + "_seed" + std::to_string(cfg.seed)},
                             {"generator", "reloc_sim"},
                             {"format", "kitti"},
                             {"seed", cfg.seed},
                             {"preset", cfg.preset},
                             {"sensor", sensor_json(cfg.sensor, cfg.sensor_name)},
                             {"world",
                              {{"kind", w.params.kind == WorldKind::kSite ? "site" : "city"},
                               {"size_m", w.params.size},
                               {"bounds", {w.x_min, w.y_min, w.x_max, w.y_max}},
                               {"roads_x", w.road_x},
                               {"roads_y", w.road_y},
                               {"primitives", w.prims.size()},
                               {"buildings", w.num_buildings},
                               {"trees", w.trees.size()},
                               {"parking_slots", w.parking.size()},
                               {"loop_length_m", plan.loop.length}}},
                             {"label_classes", classes},
                             {"label_flags",
                              {{"1", "dynamic (moving car, pedestrian)"},
                               {"2", "transient (parked car, seasonal foliage, movable furniture)"}}},
                             {"sequences", seqs},
                             {"points_per_scan_mean", points / std::max(1L, done)}};
  if (w.params.kind == WorldKind::kSite)
    manifest["world"]["walkable"] = {w.walk_lo.x(), w.walk_lo.y(), w.walk_hi.x(), w.walk_hi.y()};
  write_manifest(cfg.out, manifest);
  return manifest;
}

}  // namespace reloc::sim
