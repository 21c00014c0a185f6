#pragma once
// Dataset generation: presets, the generation loop and its native-layout output.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reloc/sim/lidar.hpp"
#include "reloc/sim/odometry.hpp"
#include "reloc/sim/traversal.hpp"
#include "reloc/sim/walk.hpp"
#include "reloc/sim/world.hpp"

namespace reloc::sim {

struct GenConfig {
  std::string preset = "tiny";
  uint64_t seed = 1;
  int train = 2, test = 1, scans = 30;
  SensorModel sensor = sensor_preset("hdl32");
  std::string sensor_name = "hdl32";
  WorldParams world;
  TrafficParams traffic;
  double speed_min = 8, speed_max = 12;  // m/s
  // Every second training drive goes the loop the other way (in the other lane), as a fleet drives
  // its streets both ways; otherwise a reversed test drive sees views no training scan had.
  bool train_reverse = false;
  // Training drives reach every stretch the test drives see, in each heading (more scans per
  // training drive where needed); without it a test scan can lie outside the mapped area.
  bool train_cover = false;
  OdometryNoise odometry;  // SEQ/odometry.txt: the drives' odometry with this drift
  std::string out;
  bool progress = true;
};

// "tiny" | "demo" | "bench" (streets, spinning LiDAR on a car) | "site" (a courtyard walked with a
// hand-held Livox-like sensor); throws std::invalid_argument otherwise.
GenConfig preset_config(const std::string& name);
const std::vector<std::string>& preset_names();
// Throws std::invalid_argument with a message naming the bad field.
void validate(const GenConfig& cfg);

// Everything about a configuration that does not need ray casting: world, loop, drives (the
// walks, for a site).
struct Plan {
  World world;
  Loop loop;
  std::vector<Drive> drives;
};
Plan make_plan(const GenConfig& cfg);

// Called after each scan with (done, total); return false to stop (the run then throws
// std::runtime_error("generation aborted") and leaves no dataset.json).
using ScanCallback = std::function<bool(long done, long total)>;

// Writes cfg.out: per-sequence velodyne/ + labels/ + poses.txt + times.txt + odometry.txt, then dataset.json
// last (atomically). A dataset.json left by an earlier run is removed first.
nlohmann::json generate_dataset(const GenConfig& cfg, const ScanCallback& on_scan = {});

// Seed of the random stream of scan k of a drive (used by tests / benchmarks for a single scan).
uint64_t scan_key(uint64_t seed, int drive_index, int scan);
// The sensor's clock at scan k of a drive: the drive's time plus a per-drive power-on offset, so
// that a rosette's prisms start each drive at other angles.
double sensor_time(uint64_t seed, const Drive& drive, std::size_t k);

// One simulated scan to include in the preview: its points, world <- lidar pose and a name
// ("SEQUENCE:INDEX").
struct PreviewScan {
  const Scan& scan;
  const Pose& pose;
  std::string name;
};

// The top view of the world as JSON (format "reloc_sim preview", version 1): bounds, roads, the
// footprint of every static primitive (class, height, polygon or circle), every traversal's
// positions, and optionally one scan's points in the world frame with their classes.
// tools/plot/reloc-plot `world` draws it. Throws std::runtime_error when it cannot write.
void write_preview(const Plan& plan, const std::string& path, const std::string& title,
                   const PreviewScan* scan = nullptr);

}  // namespace reloc::sim
