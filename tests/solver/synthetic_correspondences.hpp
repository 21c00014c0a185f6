#pragma once
// Synthetic 3D-3D correspondence sets with a known pose, shared by the solver tests and the
// solver benchmark. Scene: a LiDAR-like box 100 m x 100 m x 13 m around the sensor; the pose puts
// it at large world coordinates. Inliers: dst = T src + N(0, sigma^2 I); outliers: dst = T r with
// r uniform in the same box (a wrong prediction somewhere in the scene).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace reloc::testing {

struct SyntheticSet {
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<char> is_inlier;
  Eigen::Isometry3d gt = Eigen::Isometry3d::Identity();
};

inline Eigen::Vector3d random_scene_point(std::mt19937& rng) {
  std::uniform_real_distribution<double> xy(-50, 50), z(-3, 10);
  return {xy(rng), xy(rng), z(rng)};
}

inline Eigen::Isometry3d random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> yaw(-M_PI, M_PI), tilt(-0.05, 0.05), pos(-500, 500);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      (Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  t.translation() = Eigen::Vector3d(pos(rng), pos(rng), 0.1 * pos(rng));
  return t;
}

// n correspondences, round(outlier_ratio * n) of them outliers at random positions in the list.
inline SyntheticSet make_synthetic(int n, double outlier_ratio, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  SyntheticSet s;
  s.gt = random_pose(rng);
  const int n_out = static_cast<int>(std::lround(outlier_ratio * n));
  s.is_inlier.assign(n, 1);
  std::fill(s.is_inlier.begin(), s.is_inlier.begin() + n_out, 0);
  std::shuffle(s.is_inlier.begin(), s.is_inlier.end(), rng);
  std::normal_distribution<double> noise(0, sigma > 0 ? sigma : 1);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = random_scene_point(rng);
    Eigen::Vector3d q;
    if (s.is_inlier[i]) {
      q = s.gt * p;
      if (sigma > 0) q += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    } else {
      q = s.gt * random_scene_point(rng);
    }
    s.src.push_back(p);
    s.dst.push_back(q);
  }
  return s;
}

inline double t_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

// Rotation angle of a^-1 b in degrees (clamped acos; fine above ~1e-6 deg).
inline double r_error_deg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Matrix3d d = a.linear().transpose() * b.linear();
  const double c = std::clamp((d.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

}  // namespace reloc::testing
