#pragma once
// Traversals: drives along a loop of the street grid (the same area every time, like the
// repeated routes of QEOxford / NCLT) with per-sequence lane offset, direction, start point,
// speed profile and season, and the dynamic agents (moving cars, pedestrians) of that drive.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "reloc/core/geometry.hpp"
#include "reloc/sim/world.hpp"

namespace reloc::sim {

enum class RouteKind { kForward, kReverse, kUTurn };
const char* route_kind_name(RouteKind k);

struct TraversalSpec {
  std::string name;
  std::string role;  // "train" | "test"
  int index = 0;  // global sequence index (seeds everything about this traversal)
  int scans = 30;
  RouteKind kind = RouteKind::kForward;
  double start_s = 0;  // arclength on the loop where the drive starts
  double lane_offset = 1.8;  // right of the road centre
  double speed = 10;  // cruise speed, m/s
  int season = 0;
  double occupancy = 0.6;  // fraction of parking slots with a car
  double cover_m = 0;  // > 0: scans until the drive has gone this far (scans: an estimate)
};

struct TrafficParams {
  double car_spacing = 60;  // mean metres of road per moving car (both directions)
  double pedestrian_spacing = 30;  // mean metres of sidewalk per pedestrian
  int lead_cars = 1;  // cars driving ahead / behind on the ego route
};

// The closed centre-line loop (rounded corners) that every traversal follows.
struct Loop {
  std::vector<Eigen::Vector2d> pts;  // dense samples, closed (last != first)
  std::vector<double> s;  // arclength at each sample
  double length = 0;
  Eigen::Vector2d at(double s_query, Eigen::Vector2d* tangent) const;
};

// Picks the loop around a set of blocks near the centre whose perimeter is closest to
// `target_length` (at least one block).
Loop make_loop(const World& world, double target_length);

// Specs for `train` + `test` traversals of `scans` each (deterministic in seed). With
// train_reverse, training drives 1, 3, ... cover the same stretch driven the other way.
std::vector<TraversalSpec> plan_traversals(const World& world, const Loop& loop, uint64_t seed, int train, int test,
                                           int scans, double speed_min, double speed_max, double rate_hz,
                                           bool train_reverse = false);

struct Agent {  // a moving car or a pedestrian on a straight road / sidewalk line
  bool car = true;
  bool along_x = true;
  double across = 0;  // fixed coordinate across the road
  double s0 = 0, v = 0, lo = 0, hi = 0;  // position along at t = 0, signed speed, wrap range
  int kind = 0;
  double paint = 0, height = 1.7;
};

struct LeadCar {  // traffic on the ego route: gap(t) = gap + swing * sin(2 pi t / 25 + phase)
  double gap = 15, swing = 3, phase = 0;  // metres ahead (> 0) or behind (< 0)
  int kind = 0;
  double paint = 0;
};

struct Drive {
  TraversalSpec spec;
  std::vector<Eigen::Vector2d> path;  // lane path (xy), dense
  std::vector<double> path_s;
  std::vector<Pose, Eigen::aligned_allocator<Pose>> T_world_lidar;  // one per scan
  std::vector<double> times;
  std::vector<double> scan_s;  // arclength on `path` at each scan
  std::vector<uint8_t> group_on;
  std::vector<Agent> agents;
  std::vector<LeadCar> lead;
  double length = 0;  // metres driven
};

Drive make_drive(const World& world, const Loop& loop, const TraversalSpec& spec, uint64_t seed, double rate_hz,
                 double mount_height, const TrafficParams& traffic);

// Stretches the training specs (start and cover_m) so that the training drives of each heading see
// every stretch of the loop the built test drives see in that heading, a few metres beyond both
// ends: a test scan outside every training view is a query outside the mapped area. The scan
// spacing stays the same, so a stretched drive has more scans; the tests do not change. When the
// tests of a heading spread around the loop (`loop_length`), the cover is the shortest arc holding
// them all, not their unwrapped span (which can exceed a whole loop).
void cover_tests(const std::vector<Drive>& tests, uint64_t seed, double rate_hz, double loop_length,
                 std::vector<TraversalSpec>* specs);

// World-frame primitives of every dynamic agent at scan k of the drive.
std::vector<Primitive> dynamic_prims(const World& world, const Drive& drive, std::size_t k);

}  // namespace reloc::sim
