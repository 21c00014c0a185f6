#pragma once
// The synthetic world: a terrain heightfield with a street grid and curbs (or, for a site, a paved
// courtyard without roads), plus static primitives (boxes, vertical cylinders, ellipsoids).
// Primitives that change between traversals (parked cars, seasonal tree crowns, movable
// furniture) carry a group id that each traversal switches on or off.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "reloc/core/point_cloud.hpp"
#include "reloc/io/labels.hpp"
#include "reloc/sim/point_class.hpp"

namespace reloc::sim {

// Extra label flag (on top of kLabelDynamicFlag): the object is static but not persistent
// across traversals (parked cars, seasonal foliage). Documented in dataset.json "label_flags".
constexpr uint16_t kLabelTransientFlag = 2;

enum class Material : uint8_t {
  kAsphalt,
  kRoadMarking,
  kConcrete,
  kBrick,
  kPlaster,
  kGlass,
  kMetal,
  kBark,
  kFoliage,
  kCarPaint,
  kSign,
  kSkin,
  kCount
};
double material_reflectivity(Material m);  // 0..1, LiDAR (905 nm) reflectivity
double material_dropout(Material m);  // extra dropout probability (glass, dark paint)

enum class PrimType : uint8_t { kBox, kCylinder, kEllipsoid };

struct Primitive {
  PrimType type = PrimType::kBox;
  Material material = Material::kConcrete;
  PointClass cls = PointClass::kUnknown;
  uint16_t flags = 0;  // label flags for its points
  int32_t group = -1;  // -1 = always present, else index into a traversal's group switches
  Eigen::Vector3d c{0, 0, 0};  // centre (cylinder: x, y of the axis, z = middle)
  Eigen::Vector3d h{1, 1, 1};  // box half extents / ellipsoid radii / cylinder (r, r, half height)
  double cos_yaw = 1, sin_yaw = 0;  // boxes only: rotation about z
  // Porous objects (foliage, fences): a ray passes through with probability `porosity`, and a
  // return lands up to `depth` x (exit - entry) inside the volume, like real LiDAR in a crown.
  float porosity = 0, depth = 0;
  float reflect = 1;  // multiplier on the material reflectivity (paint colours, weathering)
  // Conservative axis-aligned bounds.
  Eigen::Vector3d lo() const;
  Eigen::Vector3d hi() const;
};

Primitive make_box(const Eigen::Vector3d& c, const Eigen::Vector3d& half, double yaw, Material m, PointClass cls);
Primitive make_cylinder(double x, double y, double z0, double z1, double r, Material m, PointClass cls);
Primitive make_ellipsoid(const Eigen::Vector3d& c, const Eigen::Vector3d& radii, Material m, PointClass cls);

// A straight road strip along one axis: along_x roads run in x at y = centre (and vice versa).
struct Road {
  bool along_x = true;
  double centre = 0;
  double half_width = 6;  // curb to centre
};

// Terrain + curbs. The terrain is triangulated on a regular grid (two triangles per cell) so that
// ray casting is exact and every consumer (poses, object placement) sees the same surface.
// Everything outside the road strips (sidewalks, blocks) is raised by the curb height.
class Ground {
 public:
  Ground() = default;
  Ground(double x0, double y0, double cell, int nx, int ny, std::vector<double> heights, std::vector<Road> roads,
         double curb_height);
  double terrain(double x, double y) const;  // without curbs (clamped to the grid)
  double height(double x, double y) const;  // with curbs
  bool on_road(double x, double y) const;
  // Road markings: centre dashes and edge lines, for intensity.
  Material material_at(double x, double y) const;
  double curb_height() const { return curb_; }
  const std::vector<Road>& roads() const { return roads_; }
  const std::vector<double>& curb_lines_x() const { return curb_x_; }  // sorted, x = const lines
  const std::vector<double>& curb_lines_y() const { return curb_y_; }
  double x0() const { return x0_; }
  double y0() const { return y0_; }
  double cell() const { return cell_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double vertex(int i, int j) const { return h_[static_cast<std::size_t>(j) * (nx_ + 1) + i]; }

 private:
  double x0_ = 0, y0_ = 0, cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<double> h_;  // (nx+1) x (ny+1) vertex heights, row-major in y
  std::vector<Road> roads_;
  std::vector<double> curb_x_, curb_y_;
  double curb_ = 0.15;
};

struct ParkingSlot {  // a curb-side place where a car may be parked in a traversal
  Eigen::Vector2d xy;
  double yaw = 0;
  int group = -1;  // the group its car's primitives use
};

// kCity: street grid for a car-mounted sensor. kSite: a small courtyard enclosed by buildings and
// walls, for a hand-held or small-robot sensor (site_gen.cpp).
enum class WorldKind : uint8_t { kCity, kSite };

struct WorldParams {
  uint64_t seed = 1;
  WorldKind kind = WorldKind::kCity;
  double size = 400;  // metres across (square); a site: the courtyard's nominal width
  double block_min = 55, block_max = 95;  // street spacing
  double building_density = 0.85;  // fraction of street frontage lined with buildings
};

struct World {
  WorldParams params;
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;
  Ground ground;
  std::vector<double> road_x;  // centres of roads running along y (x = const), sorted
  std::vector<double> road_y;  // centres of roads running along x (y = const), sorted
  double road_half_width = 6.5;
  std::vector<Primitive> prims;
  std::vector<ParkingSlot> parking;
  std::vector<Eigen::Vector2d> trees;  // trunk positions, for the preview
  int num_groups = 0;
  int num_buildings = 0;
  // Site only: the courtyard floor (walkable, inside the facades) and the closed centre line of
  // the walking loop, kept clear of everything below head height.
  Eigen::Vector2d walk_lo{0, 0}, walk_hi{0, 0};
  std::vector<Eigen::Vector2d> walkway;
  int new_group() { return num_groups++; }
};

// Builds the whole static world from params.seed (deterministic); dispatches on params.kind.
World build_world(const WorldParams& params);
World build_site(const WorldParams& params);

}  // namespace reloc::sim
