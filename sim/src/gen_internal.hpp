#pragma once
// Helpers shared by the world generator and the traversal code (object models).
#include <Eigen/Core>
#include <vector>

#include "reloc/sim/rng.hpp"
#include "reloc/sim/world.hpp"

namespace reloc::sim {

// A 2D frame on the ground: u along a street side, w into the block.
struct Frame2 {
  Eigen::Vector2d o{0, 0};
  double yaw = 0;
  Eigen::Vector2d to_world(double u, double w) const {
    const double c = std::cos(yaw), s = std::sin(yaw);
    return o + Eigen::Vector2d(c * u - s * w, s * u + c * w);
  }
};

// A box in a frame: (u, w) centre, half extents along u / w, z from z0 to z1.
Primitive frame_box(const Frame2& f, double u, double w, double hu, double hw, double z0, double z1, Material m,
                    PointClass cls);

// Building with footprint [u0, u0 + frontage] x [setback, setback + depth] in the frame, with
// facade relief on the street side (w = setback).
void add_building(World& world, Rng& rng, const Frame2& f, double u0, double frontage, double setback, double depth);
void add_wall(World& world, Rng& rng, const Eigen::Vector2d& a, const Eigen::Vector2d& b, bool fence);
void add_tree(World& world, Rng& rng, const Eigen::Vector2d& xy, double scale);
void add_hedge(World& world, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double height);
void add_street_light(World& world, Rng& rng, const Eigen::Vector2d& xy, double yaw_to_road);
void add_sign(World& world, Rng& rng, const Eigen::Vector2d& xy, double yaw_to_road);
void add_traffic_light(World& world, const Eigen::Vector2d& xy, double yaw_to_road);

// Vehicle and pedestrian models (kind 0 sedan, 1 SUV, 2 van). ground_z = road height under it.
void add_car(std::vector<Primitive>& out, const Eigen::Vector2d& xy, double ground_z, double yaw, int kind,
             double paint_reflectivity_jitter, PointClass cls, uint16_t flags, int group);
void add_pedestrian(std::vector<Primitive>& out, const Eigen::Vector2d& xy, double ground_z, double height,
                    uint16_t flags);

// Season groups (global: one switch each for all leaf-on / autumn / leaf-off crowns).
constexpr int kNumSeasons = 3;
constexpr int kSeasonGroup0 = 0;  // groups 0..2 are the seasons; parking groups follow

}  // namespace reloc::sim
