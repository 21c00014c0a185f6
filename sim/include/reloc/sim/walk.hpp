#pragma once
// Walking traversals through a site (WorldKind::kSite): a person or small robot carries the
// sensor round the site's walking loop at 1-1.5 m/s, with the gait's bob, sway and pitch, slow
// heading changes and pedestrians around; per traversal another start, speed, lateral offset,
// sensor height and direction (reverse walks, U-turns), like the street traversals.
#include <cstdint>
#include <vector>

#include "reloc/sim/traversal.hpp"

namespace reloc::sim {

// The site's walking loop (world.walkway) with its arclength.
Loop make_walk_loop(const World& world);

// Specs for `train` + `test` walks of `scans` each (deterministic in seed). lane_offset is the
// lateral offset (m, right of the walking direction) from the loop's centre line, within +-0.6.
// With train_reverse, training walks 1, 3, ... go the loop the other way; test walks are, in
// turn, forward, reverse, U-turn, reverse.
std::vector<TraversalSpec> plan_walks(const Loop& loop, uint64_t seed, int train, int test, int scans, double speed_min,
                                      double speed_max, double rate_hz, bool train_reverse);

// Poses T_world_lidar of a walk (the sensor held at sensor_height +- 0.15 m, looking 3-8 deg
// below the horizon), its pedestrians and which movable objects / season it sees.
Drive make_walk(const World& world, const Loop& loop, const TraversalSpec& spec, uint64_t seed, double rate_hz,
                double sensor_height, const TrafficParams& traffic);

}  // namespace reloc::sim
