#include "reloc/sim/walk.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gen_internal.hpp"
#include "reloc/sim/rng.hpp"

namespace reloc::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kStep = 0.1;  // path sampling, metres

Eigen::Vector2d right_of(const Eigen::Vector2d& t) { return {t.y(), -t.x()}; }

Eigen::Vector2d polyline_at(const std::vector<Eigen::Vector2d>& pts, const std::vector<double>& s, double q) {
  if (q <= s.front()) return pts.front();
  if (q >= s.back()) return pts.back();
  const std::size_t i = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), q) - s.begin());
  const double a = (q - s[i - 1]) / std::max(1e-12, s[i] - s[i - 1]);
  return pts[i - 1] + a * (pts[i] - pts[i - 1]);
}

// Walking path: legs along the loop at a wandering lateral offset; a U-turn is a half circle at
// least 0.6 m across (people turn nearly on the spot), then the walk goes on at an offset within
// the same +-0.6 m.
std::vector<Eigen::Vector2d> walk_path(const Loop& loop, const TraversalSpec& spec, double walk_len, double turn_at,
                                       Rng& rng) {
  const double wander = rng.uniform(0.12, 0.25), wave = rng.uniform(7.0, 14.0), phase = rng.uniform(0, 2 * kPi);
  double travelled = 0;
  const auto offset = [&](double base) { return base + wander * std::sin(2 * kPi * travelled / wave + phase); };
  std::vector<Eigen::Vector2d> path;
  const auto leg = [&](double s0, int dir, double len, double base) {
    const int n = static_cast<int>(len / kStep);
    for (int q = 0; q <= n; ++q) {
      Eigen::Vector2d t;
      const Eigen::Vector2d c = loop.at(s0 + dir * q * kStep, &t);
      path.push_back(c + offset(base) * right_of(t * dir));
      travelled += kStep;
    }
    return s0 + dir * n * kStep;
  };
  const double o1 = spec.lane_offset;
  switch (spec.kind) {
    case RouteKind::kForward: leg(spec.start_s, 1, walk_len, o1); break;
    case RouteKind::kReverse: leg(spec.start_s, -1, walk_len, o1); break;
    case RouteKind::kUTurn: {
      const double s_turn = leg(spec.start_s, 1, turn_at, o1);
      const double o2 = o1 >= 0 ? std::max(o1, 0.6 - o1) : std::min(o1, -0.6 - o1);
      Eigen::Vector2d t;
      const Eigen::Vector2d c = loop.at(s_turn, &t);
      const Eigen::Vector2d a = path.back(), b = c + offset(o2) * right_of(-t);
      const Eigen::Vector2d m = 0.5 * (a + b);
      const double rho = 0.5 * (b - a).norm();
      const Eigen::Vector2d e = (a - m) / std::max(1e-9, rho);
      const int na = std::max(8, static_cast<int>(kPi * rho / kStep));
      for (int q = 1; q < na; ++q) {
        const double th = kPi * q / na;
        path.push_back(m + rho * (std::cos(th) * e + std::sin(th) * t));
      }
      leg(s_turn, -1, walk_len, o2);
      break;
    }
  }
  return path;
}

}  // namespace

Loop make_walk_loop(const World& world) {
  if (world.walkway.size() < 8) throw std::runtime_error("world has no walking loop (not a site?)");
  Loop loop;
  loop.pts = world.walkway;
  loop.s.assign(loop.pts.size(), 0.0);
  for (std::size_t i = 1; i < loop.pts.size(); ++i) loop.s[i] = loop.s[i - 1] + (loop.pts[i] - loop.pts[i - 1]).norm();
  loop.length = loop.s.back() + (loop.pts.front() - loop.pts.back()).norm();
  return loop;
}

std::vector<TraversalSpec> plan_walks(const Loop& loop, uint64_t seed, int train, int test, int scans, double speed_min,
                                      double speed_max, double rate_hz, bool train_reverse) {
  Rng rng(hash_keys(seed, 0x57414C4BULL));  // "WALK"
  const double D = scans * 0.5 * (speed_min + speed_max) / rate_hz;  // nominal metres per walk
  const double P = loop.length;
  const bool full = D >= 0.9 * P;  // walks go all the way round: start anywhere
  const double base = rng.uniform(0, P);
  const int season0 = rng.integer(0, kNumSeasons - 1);
  const auto common = [&](TraversalSpec& s) {
    s.scans = scans;
    s.lane_offset = rng.uniform(-0.6, 0.6);
    s.speed = rng.uniform(speed_min, speed_max);
    s.occupancy = rng.uniform(0.4, 0.8);  // movable furniture present
  };
  const auto two = [](int k) { return std::string(k < 10 ? "0" : "") + std::to_string(k); };
  std::vector<TraversalSpec> specs;
  for (int k = 0; k < train; ++k) {
    TraversalSpec s;
    s.role = "train";
    s.index = k;
    s.name = "train_" + two(k);
    const bool reverse = train_reverse && k % 2 == 1;
    s.kind = reverse ? RouteKind::kReverse : RouteKind::kForward;
    const double jitter = rng.uniform(0, 0.15);
    s.start_s = full ? base + P * (static_cast<double>(k) / std::max(1, train) + jitter)
                     : base + jitter * D + (reverse ? D : 0.0);
    s.season = (season0 + k) % kNumSeasons;
    common(s);
    specs.push_back(s);
  }
  const RouteKind patterns[4] = {RouteKind::kForward, RouteKind::kReverse, RouteKind::kUTurn, RouteKind::kReverse};
  for (int k = 0; k < test; ++k) {
    TraversalSpec s;
    s.role = "test";
    s.index = train + k;
    s.name = "test_" + two(k);
    s.kind = patterns[k % 4];
    const double u = rng.uniform(0, 1);
    switch (s.kind) {
      case RouteKind::kForward: s.start_s = base + (full ? u * P : (0.05 + 0.1 * u) * D); break;
      case RouteKind::kReverse: s.start_s = base + (full ? u * P : (0.95 - 0.1 * u) * D); break;
      case RouteKind::kUTurn: s.start_s = base + (full ? u * P : 0.05 * D); break;
    }
    s.season = (season0 + 1 + k) % kNumSeasons;
    common(s);
    specs.push_back(s);
  }
  return specs;
}

Drive make_walk(const World& world, const Loop& loop, const TraversalSpec& spec, uint64_t seed, double rate_hz,
                double sensor_height, const TrafficParams& traffic) {
  if (spec.scans < 1) throw std::invalid_argument("a traversal needs at least one scan");
  Drive drive;
  drive.spec = spec;
  Rng rng(hash_keys(seed, 0x5354524FULL, static_cast<uint64_t>(spec.index)));  // "STRO"
  const double dt = 1.0 / rate_hz;
  const double nominal = spec.scans * spec.speed * dt;  // U-turns come half-way along it
  drive.path = walk_path(loop, spec, 1.15 * nominal + 6.0, 0.5 * nominal, rng);
  const auto& P = drive.path;
  auto& S = drive.path_s;
  S.assign(P.size(), 0.0);
  for (std::size_t i = 1; i < P.size(); ++i) S[i] = S[i - 1] + (P[i] - P[i - 1]).norm();

  // Speed: the walker's pace with slow variation, slower in tight turns (0.8 m/s^2 lateral),
  // +-0.5 m/s^2 to change pace.
  const std::size_t n = P.size();
  std::vector<double> v(n);
  const double vph = rng.uniform(0, 2 * kPi), vlam = rng.uniform(8, 16);
  for (std::size_t i = 0; i < n; ++i) {
    v[i] = spec.speed * (1.0 + 0.08 * std::sin(2 * kPi * S[i] / vlam + vph));
    if (i >= 3 && i + 3 < n) {
      const Eigen::Vector2d a = P[i] - P[i - 3], b = P[i + 3] - P[i];
      const double ang = std::abs(std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b)));
      const double kappa = ang / std::max(1e-6, 0.5 * (a.norm() + b.norm()));
      if (kappa > 1e-3) v[i] = std::min(v[i], std::max(0.5, std::sqrt(0.8 / kappa)));
    }
  }
  for (std::size_t i = n - 1; i-- > 0;)
    v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2 * 0.5 * (S[i + 1] - S[i])));
  for (std::size_t i = 1; i < n; ++i)
    v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2 * 0.5 * (S[i] - S[i - 1])));

  // Gait: bob and pitch at the step frequency, roll / yaw sway and sideways sway at the stride
  // frequency (half of it), slow drifts of the hand on top; the sensor looks slightly down.
  const double height = sensor_height + rng.uniform(-0.15, 0.15);
  const double step_len = rng.uniform(0.65, 0.78);
  const double bob = rng.uniform(0.015, 0.03), tilt = rng.uniform(3.0, 8.0) * kDeg;
  const double a_pitch = rng.uniform(0.8, 1.6) * kDeg, a_roll = rng.uniform(1.2, 2.5) * kDeg;
  const double a_yaw = rng.uniform(0.8, 1.8) * kDeg, a_look = rng.uniform(1.5, 4.0) * kDeg;
  double ph[7];
  for (double& p : ph) p = rng.uniform(0, 2 * kPi);
  const double t_pitch = rng.uniform(6, 12), t_roll = rng.uniform(7, 13), t_look = rng.uniform(8, 15);
  double s = 0, step_phase = ph[0];
  for (int k = 0; k < spec.scans; ++k) {
    if (s > S.back() - 2.0) throw std::runtime_error("internal: walk path too short");
    const double t = k * dt;
    drive.scan_s.push_back(s);
    drive.times.push_back(t);
    const Eigen::Vector2d f2 = (polyline_at(P, S, s + 0.4) - polyline_at(P, S, s - 0.4)).normalized();
    const double stride = 0.5 * step_phase;
    const Eigen::Vector2d xy = polyline_at(P, S, s) + 0.02 * std::sin(stride + ph[1]) * right_of(f2);
    const double yaw =
        std::atan2(f2.y(), f2.x()) + a_yaw * std::sin(stride + ph[2]) + a_look * std::sin(2 * kPi * t / t_look + ph[3]);
    const double pitch_down =
        tilt + a_pitch * std::sin(step_phase + ph[4]) + 1.0 * kDeg * std::sin(2 * kPi * t / t_pitch + ph[5]);
    const double roll = a_roll * std::sin(stride + ph[6]) + 0.6 * kDeg * std::sin(2 * kPi * t / t_roll);
    Pose T_world_lidar = Pose::Identity();
    // Positive pitch turns x (forward) down, towards -z.
    T_world_lidar.linear() = rotation_from_rpy(roll, pitch_down, yaw);
    T_world_lidar.translation() =
        Eigen::Vector3d(xy.x(), xy.y(), world.ground.terrain(xy.x(), xy.y()) + height + bob * std::sin(step_phase));
    drive.T_world_lidar.push_back(T_world_lidar);
    const auto at = static_cast<std::size_t>(std::upper_bound(S.begin(), S.end(), s) - S.begin());
    const std::size_t i = std::min(at, n - 1);
    s += v[i] * dt;
    step_phase += 2 * kPi * v[i] * dt / step_len;
  }
  drive.length = drive.scan_s.back();

  // The season's crowns and a subset of the movable furniture (groups after the seasons).
  drive.group_on.assign(static_cast<std::size_t>(world.num_groups), 0);
  drive.group_on[static_cast<std::size_t>(kSeasonGroup0 + spec.season)] = 1;
  for (int g = kSeasonGroup0 + kNumSeasons; g < world.num_groups; ++g)
    drive.group_on[static_cast<std::size_t>(g)] = rng.chance(spec.occupancy) ? 1 : 0;

  // Pedestrians crossing the courtyard on straight lines (or standing), different every walk.
  const Eigen::Vector2d lo = world.walk_lo, hi = world.walk_hi;
  const double perimeter = 2 * ((hi.x() - lo.x()) + (hi.y() - lo.y()));
  const double crowd = perimeter / traffic.pedestrian_spacing * rng.uniform(0.6, 1.4);
  const int nped = std::max(1, static_cast<int>(std::lround(crowd)));
  for (int q = 0; q < nped; ++q) {
    Agent a;
    a.car = false;
    a.along_x = rng.chance(0.5);
    const double c0 = a.along_x ? lo.y() : lo.x(), c1 = a.along_x ? hi.y() : hi.x();
    a.across = rng.uniform(c0 + 0.6, c1 - 0.6);
    a.lo = (a.along_x ? lo.x() : lo.y()) + 0.3;
    a.hi = (a.along_x ? hi.x() : hi.y()) - 0.3;
    if (!rng.chance(0.25)) {  // else standing
      const double dir = rng.chance(0.5) ? 1.0 : -1.0;
      a.v = dir * rng.uniform(0.8, 1.5);
    }
    a.s0 = rng.uniform(a.lo, a.hi);
    a.height = rng.uniform(1.5, 1.95);
    drive.agents.push_back(a);
  }
  return drive;
}

}  // namespace reloc::sim
