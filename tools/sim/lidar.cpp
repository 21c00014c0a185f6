#include "lidar.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "rng.hpp"

namespace reloc::sim {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) v[k] = n == 1 ? a : a + (b - a) * k / (n - 1);
  return v;
}
}  // namespace

int SensorModel::az_steps() const {
  return std::max(1, static_cast<int>(std::lround(360.0 / az_res_deg)));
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
  } else {
    throw std::invalid_argument("unknown sensor '" + name + "' (expected hdl32, vlp16 or hdl64)");
  }
  return s;
}

void set_beam_count(SensorModel* sensor, int beams) {
  if (beams < 1 || beams > 512) throw std::invalid_argument("beam count must be in 1..512");
  const double lo = sensor->elevations_deg.front(), hi = sensor->elevations_deg.back();
  sensor->elevations_deg = linspace(lo, hi, beams);
}

Scan simulate_scan(const Raycaster& caster, const SensorModel& sensor, const Pose& pose,
                   const std::vector<uint8_t>& group_on, const DynamicScene* dynamic,
                   uint64_t scan_key) {
  const int nb = sensor.beams(), na = sensor.az_steps();
  const std::size_t nrays = static_cast<std::size_t>(nb) * na;
  std::vector<float> range(nrays, -1.f), inten(nrays, 0.f);
  std::vector<PointLabel> lab(nrays);
  std::vector<double> cos_el(nb), sin_el(nb);
  for (int b = 0; b < nb; ++b) {
    cos_el[b] = std::cos(sensor.elevations_deg[b] * kDeg);
    sin_el[b] = std::sin(sensor.elevations_deg[b] * kDeg);
  }
  const Eigen::Matrix3d R = pose.linear();
  const Eigen::Vector3d origin = pose.translation();
  const double az_step = 2.0 * 3.14159265358979323846 / na;

#pragma omp parallel for schedule(dynamic, 8)
  for (int a = 0; a < na; ++a) {
    const double ca = std::cos(a * az_step), sa = std::sin(a * az_step);
    for (int b = 0; b < nb; ++b) {
      const std::size_t r = static_cast<std::size_t>(a) * nb + b;
      const uint64_t key = hash_keys(scan_key, r);
      const Eigen::Vector3d dl(cos_el[b] * ca, cos_el[b] * sa, sin_el[b]);
      const Eigen::Vector3d dw = R * dl;
      Hit hit;
      if (!caster.cast(origin, dw, sensor.min_range, sensor.max_range, group_on, dynamic, key, &hit))
        continue;
      const double cos_inc = std::min(1.0, std::abs(hit.normal.dot(dw)));
      // Dropouts: base rate, specular/dark materials, grazing incidence.
      const double p_drop = sensor.dropout + material_dropout(hit.material) +
                            (cos_inc < 0.15 ? 0.5 * (1.0 - cos_inc / 0.15) : 0.0);
      const uint64_t k1 = splitmix64(key), k2 = splitmix64(k1), k3 = splitmix64(k2);
      if (u01_from_bits(k1) < p_drop) continue;
      double u1 = u01_from_bits(k2);
      if (u1 < 1e-300) u1 = 1e-300;
      const double gauss = std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u01_from_bits(k3));
      const double rng_m = hit.t + sensor.range_noise * gauss;
      if (rng_m < sensor.min_range || rng_m > sensor.max_range) continue;
      const double refl = std::min(1.0, material_reflectivity(hit.material) * hit.reflect);
      const double noise_i = 0.04 * (u01_from_bits(splitmix64(k3)) - 0.5);
      range[r] = static_cast<float>(rng_m);
      inten[r] = static_cast<float>(std::clamp(refl * (0.25 + 0.75 * cos_inc) + noise_i, 0.0, 1.0));
      lab[r].cls = static_cast<uint16_t>(hit.cls);
      lab[r].flags = hit.flags;
    }
  }

  Scan scan;
  std::size_t n = 0;
  for (float v : range) n += v > 0 ? 1 : 0;
  scan.cloud.reserve(n);
  scan.labels.reserve(n);
  for (int a = 0; a < na; ++a) {
    const double ca = std::cos(a * az_step), sa = std::sin(a * az_step);
    for (int b = 0; b < nb; ++b) {
      const std::size_t r = static_cast<std::size_t>(a) * nb + b;
      if (!(range[r] > 0)) continue;
      const double rr = range[r];
      scan.cloud.push_back(Eigen::Vector3f(static_cast<float>(rr * cos_el[b] * ca),
                                           static_cast<float>(rr * cos_el[b] * sa),
                                           static_cast<float>(rr * sin_el[b])),
                           inten[r]);
      scan.labels.push_back(lab[r]);
    }
  }
  return scan;
}

}  // namespace reloc::sim
