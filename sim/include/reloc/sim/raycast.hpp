#pragma once
// Ray casting against the world: a uniform 2D grid over the ground cells holds the static
// primitives (with a per-cell height bound so rays above everything skip cells), the terrain is
// intersected exactly per cell (two triangles + curb steps), and the few dynamic primitives of a
// scan are binned by azimuth around the sensor.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "reloc/sim/world.hpp"

namespace reloc::sim {

struct Hit {
  double t = 0;
  int prim = -1;  // static index, or -2 - dynamic index; -1 = ground
  Eigen::Vector3d normal{0, 0, 1};
  Material material = Material::kAsphalt;
  PointClass cls = PointClass::kGround;
  uint16_t flags = 0;
  float reflect = 1;
};

// The dynamic primitives visible from one sensor position, binned by world azimuth.
class DynamicScene {
 public:
  DynamicScene() = default;
  DynamicScene(std::vector<Primitive> prims, const Eigen::Vector3d& origin, double max_range, int bins = 720);
  const std::vector<Primitive>& prims() const { return prims_; }
  // Candidates for a ray with horizontal direction (dx, dy).
  void candidates(double dx, double dy, const int** begin, const int** end) const;

 private:
  std::vector<Primitive> prims_;
  int bins_ = 0;
  std::vector<int> offsets_, ids_;
};

// Intersection of one primitive (entry distance and outward normal); false if missed or the
// origin is inside it.
bool intersect(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tmax, double* t_entry,
               double* t_exit, Eigen::Vector3d* normal);

class Raycaster {
 public:
  explicit Raycaster(const World& world);
  // Nearest hit along o + t d (|d| = 1) within (t_min, t_max]. group_on[g] switches group g;
  // ray_key seeds the porosity decisions so they are reproducible.
  bool cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max,
            const std::vector<uint8_t>& group_on, const DynamicScene* dynamic, uint64_t ray_key, Hit* hit) const;
  const World& world() const { return world_; }
  std::size_t cell_refs() const { return ids_.size(); }

 private:
  bool ground_in_cell(int i, int j, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0, double t1,
                      double* prev_f, Hit* hit) const;
  bool test_prim(const Primitive& p, int index, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                 double best, uint64_t ray_key, Hit* hit) const;

  const World& world_;
  int nx_, ny_;
  double x0_, y0_, cell_;
  std::vector<int> offsets_, ids_;  // CSR: primitives per cell
  std::vector<float> cell_zmax_;  // highest surface in the cell (ground or primitive)
  std::vector<float> ground_zmax_;  // highest ground (with curb) in the cell
  double global_zmax_ = 0;
};

}  // namespace reloc::sim
