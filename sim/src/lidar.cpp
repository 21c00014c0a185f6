#include "reloc/sim/lidar.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "reloc/sim/rng.hpp"

namespace reloc::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) v[k] = n == 1 ? a : a + (b - a) * k / (n - 1);
  return v;
}
}  // namespace

int SensorModel::az_steps() const { return std::max(1, static_cast<int>(std::lround(360.0 / az_res_deg))); }

int SensorModel::rays_per_scan() const {
  return pattern == ScanPattern::kRosette ? points_per_scan : beams() * az_steps();
}

const std::vector<std::string>& sensor_names() {
  static const std::vector<std::string> names = {"hdl32", "vlp16", "hdl64", "livox"};
  return names;
}

SensorModel sensor_preset(const std::string& name) {
  SensorModel s;
  if (name == "hdl32" || name == "HDL-32E") {
    s.model = "HDL-32E";
    s.elevations_deg = linspace(-30.67, 10.67, 32);
    s.az_res_deg = 0.2;
  } else if (name == "vlp16" || name == "VLP-16") {
    s.model = "VLP-16";
    s.elevations_deg = linspace(-15.0, 15.0, 16);
    s.az_res_deg = 0.2;
  } else if (name == "hdl64" || name == "HDL-64E") {
    // Two laser blocks: the upper one at 1/3 deg spacing, the lower one at 1/2 deg.
    s.model = "HDL-64E";
    s.elevations_deg = linspace(-24.33, -8.83, 32);
    const auto upper = linspace(-8.33, 2.0, 32);
    s.elevations_deg.insert(s.elevations_deg.end(), upper.begin(), upper.end());
    s.az_res_deg = 0.17;
    s.max_range = 120;
    s.mount_height = 1.73;
  } else if (name == "livox" || name == "Livox-Mid70") {
    // Mid-70-like: 70.4 deg circular FOV, 50k points/s here (the real one: 100k), 40 m at the
    // reflectivities of a courtyard, 2 cm noise. Prism rates near the Mid-40's (about 4660 and
    // -7300 rpm) but irrational, 48 * golden ratio and -86 * sqrt(2) Hz: about 20 petals per
    // 0.1 s frame, the rosette turning 2.2 times per frame.
    s.model = "Livox-Mid70";
    s.pattern = ScanPattern::kRosette;
    s.elevations_deg.clear();
    s.fov_deg = 70.4;
    s.points_per_scan = 5000;
    s.prism_hz = {48.0 * 1.6180339887498949, -86.0 * 1.4142135623730951};
    s.max_range = 40;
    s.min_range = 0.3;
    s.range_noise = 0.02;
    s.dropout = 0.02;
    s.mount_height = 1.4;
  } else {
    throw std::invalid_argument("unknown sensor '" + name + "' (expected hdl32, vlp16, hdl64 or livox)");
  }
  return s;
}

void set_beam_count(SensorModel* sensor, int beams) {
  if (sensor->pattern != ScanPattern::kSpinning)
    throw std::invalid_argument("--beams applies to spinning sensors only (" + sensor->model + " has a rosette)");
  if (beams < 1 || beams > 512) throw std::invalid_argument("beam count must be in 1..512");
  const double lo = sensor->elevations_deg.front(), hi = sensor->elevations_deg.back();
  sensor->elevations_deg = linspace(lo, hi, beams);
}

Eigen::Vector3d rosette_direction(const SensorModel& sensor, double t) {
  const double half = 0.5 * sensor.fov_deg * kDeg;
  const double r1 = sensor.prism_share * half, r2 = half - r1;
  const double a1 = 2 * kPi * sensor.prism_hz[0] * t, a2 = 2 * kPi * sensor.prism_hz[1] * t;
  const double dy = r1 * std::cos(a1) + r2 * std::cos(a2), dz = r1 * std::sin(a1) + r2 * std::sin(a2);
  const double off = std::hypot(dy, dz);  // angle from the x axis
  if (off < 1e-12) return Eigen::Vector3d::UnitX();
  const double s = std::sin(off) / off;
  return Eigen::Vector3d(std::cos(off), s * dy, s * dz);
}

namespace {

struct Return {
  float range = -1.f, intensity = 0.f;
  PointLabel label;
};

// One ray in the world frame: the nearest hit, then dropouts (base rate, specular/dark materials,
// grazing incidence), gaussian range noise and intensity. Returns false when no return.
bool shade_ray(const Raycaster& caster, const SensorModel& sensor, const Eigen::Vector3d& origin,
               const Eigen::Vector3d& dw, const std::vector<uint8_t>& group_on, const DynamicScene* dynamic,
               uint64_t key, Return* out) {
  Hit hit;
  if (!caster.cast(origin, dw, sensor.min_range, sensor.max_range, group_on, dynamic, key, &hit)) return false;
  const double cos_inc = std::min(1.0, std::abs(hit.normal.dot(dw)));
  const double p_drop =
      sensor.dropout + material_dropout(hit.material) + (cos_inc < 0.15 ? 0.5 * (1.0 - cos_inc / 0.15) : 0.0);
  const uint64_t k1 = splitmix64(key), k2 = splitmix64(k1), k3 = splitmix64(k2);
  if (u01_from_bits(k1) < p_drop) return false;
  double u1 = u01_from_bits(k2);
  if (u1 < 1e-300) u1 = 1e-300;
  const double gauss = std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u01_from_bits(k3));
  const double rng_m = hit.t + sensor.range_noise * gauss;
  if (rng_m < sensor.min_range || rng_m > sensor.max_range) return false;
  const double refl = std::min(1.0, material_reflectivity(hit.material) * hit.reflect);
  const double noise_i = 0.04 * (u01_from_bits(splitmix64(k3)) - 0.5);
  out->range = static_cast<float>(rng_m);
  out->intensity = static_cast<float>(std::clamp(refl * (0.25 + 0.75 * cos_inc) + noise_i, 0.0, 1.0));
  out->label.cls = static_cast<uint16_t>(hit.cls);
  out->label.flags = hit.flags;
  return true;
}

// Rosette frame: one ray per sample time, points in time order like the real sensor's packets.
Scan simulate_rosette(const Raycaster& caster, const SensorModel& sensor, const Pose& T_world_lidar,
                      const std::vector<uint8_t>& group_on, const DynamicScene* dynamic, uint64_t scan_key, double t0) {
  const int n = sensor.points_per_scan;
  const double dt = 1.0 / (sensor.rate_hz * n);
  std::vector<Return> ret(static_cast<std::size_t>(n));
  std::vector<Eigen::Vector3d> dir_lidar(static_cast<std::size_t>(n));
  const Eigen::Matrix3d R_world_lidar = T_world_lidar.linear();
  const Eigen::Vector3d origin = T_world_lidar.translation();
#pragma omp parallel for schedule(dynamic, 64)
  for (int i = 0; i < n; ++i) {
    const std::size_t r = static_cast<std::size_t>(i);
    dir_lidar[r] = rosette_direction(sensor, t0 + i * dt);
    if (!shade_ray(caster, sensor, origin, R_world_lidar * dir_lidar[r], group_on, dynamic, hash_keys(scan_key, r),
                   &ret[r]))
      ret[r].range = -1.f;
  }
  Scan scan;
  for (std::size_t r = 0; r < ret.size(); ++r) {
    if (!(ret[r].range > 0)) continue;
    scan.cloud.push_back((ret[r].range * dir_lidar[r]).cast<float>(), ret[r].intensity);
    scan.labels.push_back(ret[r].label);
  }
  return scan;
}

}  // namespace

Scan simulate_scan(const Raycaster& caster, const SensorModel& sensor, const Pose& T_world_lidar,
                   const std::vector<uint8_t>& group_on, const DynamicScene* dynamic, uint64_t scan_key,
                   double sensor_time) {
  if (sensor.pattern == ScanPattern::kRosette)
    return simulate_rosette(caster, sensor, T_world_lidar, group_on, dynamic, scan_key, sensor_time);
  const int nb = sensor.beams(), na = sensor.az_steps();
  const std::size_t nrays = static_cast<std::size_t>(nb) * na;
  std::vector<Return> ret(nrays);
  std::vector<double> cos_el(nb), sin_el(nb);
  for (int b = 0; b < nb; ++b) {
    cos_el[b] = std::cos(sensor.elevations_deg[b] * kDeg);
    sin_el[b] = std::sin(sensor.elevations_deg[b] * kDeg);
  }
  const Eigen::Matrix3d R = T_world_lidar.linear();
  const Eigen::Vector3d origin = T_world_lidar.translation();
  const double az_step = 2.0 * kPi / na;

#pragma omp parallel for schedule(dynamic, 8)
  for (int a = 0; a < na; ++a) {
    const double ca = std::cos(a * az_step), sa = std::sin(a * az_step);
    for (int b = 0; b < nb; ++b) {
      const std::size_t r = static_cast<std::size_t>(a) * nb + b;
      const Eigen::Vector3d dl(cos_el[b] * ca, cos_el[b] * sa, sin_el[b]);
      if (!shade_ray(caster, sensor, origin, R * dl, group_on, dynamic, hash_keys(scan_key, r), &ret[r]))
        ret[r].range = -1.f;
    }
  }

  Scan scan;
  std::size_t n = 0;
  for (const Return& v : ret) n += v.range > 0 ? 1 : 0;
  scan.cloud.reserve(n);
  scan.labels.reserve(n);
  for (int a = 0; a < na; ++a) {
    const double ca = std::cos(a * az_step), sa = std::sin(a * az_step);
    for (int b = 0; b < nb; ++b) {
      const std::size_t r = static_cast<std::size_t>(a) * nb + b;
      if (!(ret[r].range > 0)) continue;
      const double rr = ret[r].range;
      scan.cloud.push_back(Eigen::Vector3f(static_cast<float>(rr * cos_el[b] * ca),
                                           static_cast<float>(rr * cos_el[b] * sa), static_cast<float>(rr * sin_el[b])),
                           ret[r].intensity);
      scan.labels.push_back(ret[r].label);
    }
  }
  return scan;
}

}  // namespace reloc::sim
