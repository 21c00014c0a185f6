#include "reloc/sim/traversal.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gen_internal.hpp"
#include "reloc/sim/rng.hpp"

namespace reloc::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kStep = 0.5;  // path sampling, metres

Eigen::Vector2d left_of(const Eigen::Vector2d& t) { return {-t.y(), t.x()}; }
Eigen::Vector2d right_of(const Eigen::Vector2d& t) { return {t.y(), -t.x()}; }

// Interpolates a polyline with cumulative arclength s (clamped at the ends).
Eigen::Vector2d polyline_at(const std::vector<Eigen::Vector2d>& pts, const std::vector<double>& s, double q) {
  if (q <= s.front()) return pts.front();
  if (q >= s.back()) return pts.back();
  const auto it = std::upper_bound(s.begin(), s.end(), q);
  const std::size_t i = static_cast<std::size_t>(it - s.begin());
  const double a = (q - s[i - 1]) / std::max(1e-12, s[i] - s[i - 1]);
  return pts[i - 1] + a * (pts[i] - pts[i - 1]);
}

double wrap(double v, double lo, double hi) {
  const double span = hi - lo;
  double r = std::fmod(v - lo, span);
  if (r < 0) r += span;
  return lo + r;
}

}  // namespace

const char* route_kind_name(RouteKind k) {
  switch (k) {
    case RouteKind::kForward: return "forward";
    case RouteKind::kReverse: return "reverse";
    case RouteKind::kUTurn: return "uturn";
  }
  return "?";
}

Eigen::Vector2d Loop::at(double q, Eigen::Vector2d* tangent) const {
  q = wrap(q, 0.0, length);
  const auto it = std::upper_bound(s.begin(), s.end(), q);
  const std::size_t i = static_cast<std::size_t>(it - s.begin());  // s[i-1] <= q < s[i]
  const std::size_t n = pts.size();
  const Eigen::Vector2d& a = pts[(i - 1) % n];
  const Eigen::Vector2d& b = pts[i % n];
  const double s1 = i < s.size() ? s[i] : length;
  const double f = (q - s[i - 1]) / std::max(1e-12, s1 - s[i - 1]);
  if (tangent) *tangent = (b - a).normalized();
  return a + f * (b - a);
}

Loop make_loop(const World& world, double target_length) {
  const auto& rx = world.road_x;
  const auto& ry = world.road_y;
  if (rx.size() < 2 || ry.size() < 2) throw std::runtime_error("world has fewer than 2x2 roads: no loop");
  double best = 1e18;
  std::size_t bi0 = 0, bi1 = 1, bj0 = 0, bj1 = 1;
  const double size = world.x_max - world.x_min;
  for (std::size_t i0 = 0; i0 < rx.size(); ++i0)
    for (std::size_t i1 = i0 + 1; i1 < rx.size(); ++i1)
      for (std::size_t j0 = 0; j0 < ry.size(); ++j0)
        for (std::size_t j1 = j0 + 1; j1 < ry.size(); ++j1) {
          const double per = 2 * ((rx[i1] - rx[i0]) + (ry[j1] - ry[j0]));
          const double cx = 0.5 * (rx[i0] + rx[i1]), cy = 0.5 * (ry[j0] + ry[j1]);
          // Length ratio (log: too long and too short weigh alike) plus a pull to the centre,
          // where the sensor sees the most world.
          const double score = std::abs(std::log(per / std::max(target_length, 1.0))) + 3.0 * std::hypot(cx, cy) / size;
          if (score < best) {
            best = score;
            bi0 = i0, bi1 = i1, bj0 = j0, bj1 = j1;
          }
        }
  const Eigen::Vector2d corners[4] = {{rx[bi0], ry[bj0]}, {rx[bi1], ry[bj0]}, {rx[bi1], ry[bj1]}, {rx[bi0], ry[bj1]}};
  const double side_min = std::min(rx[bi1] - rx[bi0], ry[bj1] - ry[bj0]);
  const double R = std::min(10.0, 0.3 * side_min);
  Loop loop;
  for (int k = 0; k < 4; ++k) {  // counter-clockwise: straight, then a left arc
    const Eigen::Vector2d c0 = corners[k], c1 = corners[(k + 1) % 4];
    const Eigen::Vector2d dir = (c1 - c0).normalized(), nl = left_of(dir);
    const Eigen::Vector2d a = c0 + R * dir, b = c1 - R * dir;
    const int ns = std::max(1, static_cast<int>((b - a).norm() / kStep));
    for (int q = 0; q < ns; ++q) loop.pts.push_back(a + (b - a) * (static_cast<double>(q) / ns));
    const Eigen::Vector2d C = b + R * nl;
    const int na = std::max(2, static_cast<int>(0.5 * kPi * R / kStep));
    for (int q = 0; q < na; ++q) {
      const double th = 0.5 * kPi * q / na;
      loop.pts.push_back(C - R * std::cos(th) * nl + R * std::sin(th) * dir);
    }
  }
  loop.s.resize(loop.pts.size());
  loop.s[0] = 0;
  for (std::size_t i = 1; i < loop.pts.size(); ++i) loop.s[i] = loop.s[i - 1] + (loop.pts[i] - loop.pts[i - 1]).norm();
  loop.length = loop.s.back() + (loop.pts.front() - loop.pts.back()).norm();
  return loop;
}

std::vector<TraversalSpec> plan_traversals(const World& world, const Loop& loop, uint64_t seed, int train, int test,
                                           int scans, double speed_min, double speed_max, double rate_hz,
                                           bool train_reverse) {
  Rng rng(hash_keys(seed, 0x504C414EULL));  // "PLAN"
  const double D = scans * 0.5 * (speed_min + speed_max) / rate_hz;  // nominal metres per drive
  const double P = loop.length;
  const bool full = D >= 0.9 * P;  // drives go all the way round: start anywhere
  const double base = rng.uniform(0, P);
  const int season0 = rng.integer(0, kNumSeasons - 1);
  std::vector<TraversalSpec> specs;
  const double lane_max = std::min(2.5, world.road_half_width - 3.2);
  const auto common = [&](TraversalSpec& s) {
    s.scans = scans;
    s.lane_offset = rng.uniform(1.3, std::max(1.4, lane_max));
    s.speed = rng.uniform(speed_min, speed_max);
    s.occupancy = rng.uniform(0.45, 0.8);
  };
  for (int k = 0; k < train; ++k) {
    TraversalSpec s;
    s.role = "train";
    s.index = k;
    s.name = "train_" + std::string(k < 10 ? "0" : "") + std::to_string(k);
    const bool reverse = train_reverse && k % 2 == 1;
    s.kind = reverse ? RouteKind::kReverse : RouteKind::kForward;
    // A reversed drive starts at the far end of the stretch (same draws either way, so the other
    // drives of a seed do not change with the flag).
    s.start_s = base + (full ? rng.uniform(0, P) : rng.uniform(0, 0.2 * D)) + (reverse && !full ? D : 0.0);
    s.season = (season0 + k) % kNumSeasons;
    common(s);
    specs.push_back(s);
  }
  // Test patterns: same direction, a U-turn (half of it against the training heading),
  // the whole drive reversed, and again the same direction.
  const RouteKind patterns[4] = {RouteKind::kForward, RouteKind::kUTurn, RouteKind::kReverse, RouteKind::kForward};
  for (int k = 0; k < test; ++k) {
    TraversalSpec s;
    s.role = "test";
    s.index = train + k;
    s.name = "test_" + std::string(k < 10 ? "0" : "") + std::to_string(k);
    s.kind = patterns[k % 4];
    switch (s.kind) {
      case RouteKind::kForward: s.start_s = base + (full ? rng.uniform(0, P) : rng.uniform(0.05, 0.15) * D); break;
      case RouteKind::kUTurn: s.start_s = base + 0.05 * D; break;
      case RouteKind::kReverse: s.start_s = base + D; break;
    }
    s.season = (season0 + 1 + k) % kNumSeasons;
    common(s);
    specs.push_back(s);
  }
  return specs;
}

namespace {

// Lane path of a drive: legs along the loop (direction +-1), joined by U-turn half circles.
void build_path(const Loop& loop, const TraversalSpec& spec, double drive_len, Rng& rng,
                std::vector<Eigen::Vector2d>* path) {
  struct Leg {
    double s0;
    int dir;
    double len;
  };
  std::vector<Leg> legs;
  const double total = drive_len * 1.4 + 60.0;
  switch (spec.kind) {
    case RouteKind::kForward: legs.push_back({spec.start_s, 1, total}); break;
    case RouteKind::kReverse: legs.push_back({spec.start_s, -1, total}); break;
    case RouteKind::kUTurn:
      legs.push_back({spec.start_s, 1, 0.5 * drive_len});
      legs.push_back({spec.start_s + 0.5 * drive_len, -1, total});
      break;
  }
  const double wobble_phase = rng.uniform(0, 2 * kPi);
  double travelled = 0;
  const auto offset = [&]() { return spec.lane_offset + 0.15 * std::sin(travelled / 37.0 + wobble_phase); };
  for (std::size_t l = 0; l < legs.size(); ++l) {
    const Leg& leg = legs[l];
    const int n = static_cast<int>(leg.len / kStep);
    for (int q = 0; q <= n; ++q) {
      Eigen::Vector2d t;
      const Eigen::Vector2d c = loop.at(leg.s0 + leg.dir * q * kStep, &t);
      path->push_back(c + offset() * right_of(t * leg.dir));
      travelled += kStep;
    }
    if (l + 1 < legs.size()) {  // U-turn around the centre line point
      Eigen::Vector2d t;
      const Eigen::Vector2d c = loop.at(leg.s0 + leg.dir * n * kStep, &t);
      t *= leg.dir;
      const double r = offset();
      const int na = std::max(6, static_cast<int>(kPi * r / kStep));
      for (int q = 1; q < na; ++q) {
        const double th = kPi * q / na;
        path->push_back(c + r * (std::cos(th) * right_of(t) + std::sin(th) * t));
      }
    }
  }
}

// Loop arclength stretch [lo, hi] a drive sees in one heading; empty while lo > hi.
struct Stretch {
  double lo = 1e300, hi = -1e300;
  std::vector<std::pair<double, double>> arcs;  // as added
  void add(double a, double b) {
    lo = std::min({lo, a, b});
    hi = std::max({hi, a, b});
    arcs.emplace_back(std::min(a, b), std::max(a, b));
  }
  // When the unwrapped span [lo, hi] reaches round the loop, the shortest arc of the loop that
  // holds every added stretch: the loop minus its largest gap (the whole loop when none is left).
  void wrap(double loop_length) {
    const double P = loop_length;
    if (!(P > 0) || hi - lo < P) return;  // fits in one pass: kept as it is
    std::vector<std::pair<double, double>> on_loop;  // starts in [0, P)
    for (const auto& [a, b] : arcs) {
      if (b - a >= P) return;  // one stretch is a whole loop: [lo, hi] already is too
      const double a0 = a - P * std::floor(a / P);
      on_loop.emplace_back(a0, a0 + (b - a));
    }
    std::sort(on_loop.begin(), on_loop.end());
    double best_gap = 0, gap_end = on_loop.front().first, reach = on_loop.front().second;
    for (std::size_t i = 1; i < on_loop.size(); ++i) {
      if (on_loop[i].first - reach > best_gap) {
        best_gap = on_loop[i].first - reach;
        gap_end = on_loop[i].first;
      }
      reach = std::max(reach, on_loop[i].second);
    }
    if (on_loop.front().first + P - reach > best_gap) {  // the gap across the loop's seam
      best_gap = on_loop.front().first + P - reach;
      gap_end = on_loop.front().first;
    }
    lo = gap_end;
    hi = gap_end + P - std::max(0.0, best_gap);
  }
};

}  // namespace

void cover_tests(const std::vector<Drive>& tests, uint64_t seed, double rate_hz, double loop_length,
                 std::vector<TraversalSpec>* specs) {
  constexpr double kMargin = 4.0;  // metres beyond the tests' stretch at each end (up to twice)
  Stretch fwd, rev;
  for (const Drive& d : tests) {
    const TraversalSpec& t = d.spec;
    switch (t.kind) {  // path arclength ~ loop arclength: the lane offsets fit in the margin
      case RouteKind::kForward: fwd.add(t.start_s, t.start_s + d.length); break;
      case RouteKind::kReverse: rev.add(t.start_s - d.length, t.start_s); break;
      case RouteKind::kUTurn: {  // out along the first leg, round a half circle, back
        const double leg = 0.5 * 1.15 * t.scans * t.speed / rate_hz;  // as build_path lays it
        const double out = std::min(d.length, leg);
        const double back = d.length - leg - kPi * t.lane_offset;
        fwd.add(t.start_s, t.start_s + out);
        if (back > 0) rev.add(t.start_s + leg - back, t.start_s + leg);
        break;
      }
    }
  }
  fwd.wrap(loop_length);
  rev.wrap(loop_length);
  if (fwd.lo > fwd.hi) fwd = rev;  // tests of one heading only: training of both covers it
  if (rev.lo > rev.hi) rev = fwd;
  if (fwd.lo > fwd.hi) return;  // no tests
  for (TraversalSpec& s : *specs) {
    if (s.role != "train") continue;
    Rng rng(hash_keys(seed, 0x434F5652ULL, static_cast<uint64_t>(s.index)));  // "COVR"
    const bool reverse = s.kind == RouteKind::kReverse;
    const Stretch& st = reverse ? rev : fwd;
    const double lo = st.lo - kMargin * (1 + rng.uniform()), hi = st.hi + kMargin * (1 + rng.uniform());
    s.start_s = reverse ? hi : lo;
    s.cover_m = hi - lo;
    // At cruise speed; the drive adds scans until it has driven cover_m (slower in curves).
    s.scans = std::max(1, static_cast<int>(std::ceil(s.cover_m * rate_hz / s.speed)));
  }
}

Drive make_drive(const World& world, const Loop& loop, const TraversalSpec& spec, uint64_t seed, double rate_hz,
                 double mount_height, const TrafficParams& traffic) {
  if (spec.scans < 1) throw std::invalid_argument("a traversal needs at least one scan");
  Drive drive;
  drive.spec = spec;
  Rng rng(hash_keys(seed, 0x44524956ULL, static_cast<uint64_t>(spec.index)));  // "DRIV"
  const double dt = 1.0 / rate_hz;
  const double drive_len = spec.scans * spec.speed * 1.15 * dt;
  build_path(loop, spec, drive_len, rng, &drive.path);
  auto& P = drive.path;
  auto& S = drive.path_s;
  S.assign(P.size(), 0.0);
  for (std::size_t i = 1; i < P.size(); ++i) S[i] = S[i - 1] + (P[i] - P[i - 1]).norm();

  // Speed profile: cruise with slow variation, capped by lateral acceleration in curves, with
  // acceleration / braking limits.
  const std::size_t n = P.size();
  std::vector<double> v(n, spec.speed);
  const double ph = rng.uniform(0, 2 * kPi), lam = rng.uniform(120, 250);
  for (std::size_t i = 0; i < n; ++i) {
    v[i] = spec.speed * (1.0 + 0.1 * std::sin(2 * kPi * S[i] / lam + ph));
    if (i > 0 && i + 1 < n) {
      const Eigen::Vector2d a = P[i] - P[i - 1], b = P[i + 1] - P[i];
      const double ang = std::abs(std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b)));
      const double kappa = ang / std::max(1e-6, 0.5 * (a.norm() + b.norm()));
      if (kappa > 1e-4) v[i] = std::min(v[i], std::max(1.5, std::sqrt(3.0 / kappa)));
    }
  }
  for (std::size_t i = n - 1; i-- > 0;)
    v[i] = std::min(v[i], std::sqrt(v[i + 1] * v[i + 1] + 2 * 2.5 * (S[i + 1] - S[i])));
  for (std::size_t i = 1; i < n; ++i)
    v[i] = std::min(v[i], std::sqrt(v[i - 1] * v[i - 1] + 2 * 2.0 * (S[i] - S[i - 1])));

  const double vib_p[4] = {rng.uniform(0, 6.3), rng.uniform(0, 6.3), rng.uniform(0, 6.3), rng.uniform(0, 6.3)};
  double s = 0;
  for (int k = 0; spec.cover_m > 0 ? s < spec.cover_m : k < spec.scans; ++k) {
    if (s > S.back() - 3.0) throw std::runtime_error("internal: drive path too short");
    const double t = k * dt;
    drive.scan_s.push_back(s);
    drive.times.push_back(t);
    // Vehicle frame from the terrain under the four wheels.
    const Eigen::Vector2d xy = polyline_at(P, S, s);
    const Eigen::Vector2d f2 = (polyline_at(P, S, s + 1.0) - polyline_at(P, S, s - 1.0)).normalized();
    const Eigen::Vector2d l2 = left_of(f2);
    const auto g3 = [&](const Eigen::Vector2d& q) {
      return Eigen::Vector3d(q.x(), q.y(), world.ground.terrain(q.x(), q.y()));
    };
    const Eigen::Vector3d fv = g3(xy + 1.4 * f2) - g3(xy - 1.4 * f2);
    const Eigen::Vector3d lv = g3(xy + 0.8 * l2) - g3(xy - 0.8 * l2);
    const Eigen::Vector3d z = fv.cross(lv).normalized();
    const Eigen::Vector3d x = (fv - fv.dot(z) * z).normalized();
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = z.cross(x);
    R.col(2) = z;
    // Suspension / road vibration: a few tenths of a degree.
    const double roll =
        0.0035 * std::sin(2 * kPi * 1.3 * t + vib_p[0]) + 0.002 * std::sin(2 * kPi * 3.1 * t + vib_p[1]);
    const double pitch =
        0.003 * std::sin(2 * kPi * 0.9 * t + vib_p[2]) + 0.002 * std::sin(2 * kPi * 2.7 * t + vib_p[3]);
    R = R * rotation_from_rpy(roll, pitch, 0.0);
    Pose pose = Pose::Identity();
    pose.linear() = R;
    pose.translation() = g3(xy) + z * mount_height;
    drive.T_world_lidar.push_back(pose);
    // Advance with the local speed.
    const auto it = std::upper_bound(S.begin(), S.end(), s);
    const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(it - S.begin()), n - 1);
    s += v[i] * dt;
  }
  drive.length = drive.scan_s.back();
  drive.spec.scans = static_cast<int>(drive.T_world_lidar.size());

  // Which transient objects are there: the season's crowns, a subset of parked cars.
  drive.group_on.assign(static_cast<std::size_t>(world.num_groups), 0);
  drive.group_on[static_cast<std::size_t>(kSeasonGroup0 + spec.season)] = 1;
  for (const ParkingSlot& slot : world.parking)
    if (rng.chance(spec.occupancy))
      drive.group_on[static_cast<std::size_t>(slot.group + (rng.chance(0.5) ? 0 : 1))] = 1;

  // Moving cars on every road, pedestrians on every sidewalk; different in every traversal.
  for (const Road& road : world.ground.roads()) {
    const double lo = road.along_x ? world.x_min : world.y_min;
    const double hi = road.along_x ? world.x_max : world.y_max;
    const double len = hi - lo;
    const int ncars = static_cast<int>(len / traffic.car_spacing * rng.uniform(0.6, 1.4));
    for (int c = 0; c < ncars; ++c) {
      Agent a;
      a.car = true;
      a.along_x = road.along_x;
      const int dir = rng.chance(0.5) ? 1 : -1;
      // Right-hand traffic: +x traffic keeps to -y, and so on.
      const double lane = rng.uniform(1.5, 2.2);
      a.across = road.centre + (road.along_x ? -dir : dir) * lane;
      a.v = dir * rng.uniform(6.0, 13.0);
      a.s0 = rng.uniform(lo, hi);
      a.lo = lo;
      a.hi = hi;
      const double kr = rng.uniform();
      a.kind = kr < 0.65 ? 0 : (kr < 0.9 ? 1 : 2);
      a.paint = rng.uniform(-0.6, 0.8);
      drive.agents.push_back(a);
    }
    for (int side : {-1, 1}) {
      const int nped = static_cast<int>(len / traffic.pedestrian_spacing * rng.uniform(0.5, 1.5));
      for (int q = 0; q < nped; ++q) {
        Agent a;
        a.car = false;
        a.along_x = road.along_x;
        a.across = road.centre + side * (road.half_width + rng.uniform(1.0, 3.3));
        a.v = rng.chance(0.2) ? 0.0 : (rng.chance(0.5) ? 1 : -1) * rng.uniform(0.8, 1.6);
        a.s0 = rng.uniform(lo, hi);
        a.lo = lo;
        a.hi = hi;
        a.height = rng.uniform(1.5, 1.95);
        drive.agents.push_back(a);
      }
    }
  }
  for (int c = 0; c < traffic.lead_cars; ++c) {
    LeadCar l;
    l.gap = (rng.chance(0.6) ? 1 : -1) * rng.uniform(14.0, 30.0);
    l.swing = rng.uniform(1.0, 5.0);
    l.phase = rng.uniform(0, 2 * kPi);
    l.kind = rng.chance(0.7) ? 0 : 1;
    l.paint = rng.uniform(-0.6, 0.8);
    drive.lead.push_back(l);
  }
  return drive;
}

std::vector<Primitive> dynamic_prims(const World& world, const Drive& drive, std::size_t k) {
  std::vector<Primitive> out;
  const double t = drive.times.at(k);
  const uint16_t dyn = kLabelDynamicFlag;
  const Eigen::Vector2d sensor_xy = drive.T_world_lidar.at(k).translation().head<2>();
  for (const Agent& a : drive.agents) {
    const double along = wrap(a.s0 + a.v * t, a.lo, a.hi);
    const Eigen::Vector2d xy = a.along_x ? Eigen::Vector2d(along, a.across) : Eigen::Vector2d(a.across, along);
    const double z = world.ground.height(xy.x(), xy.y());
    if (a.car) {
      const double yaw = a.along_x ? (a.v > 0 ? 0.0 : kPi) : (a.v > 0 ? 0.5 * kPi : -0.5 * kPi);
      add_car(out, xy, z, yaw, a.kind, a.paint, PointClass::kMovingCar, dyn, -1);
    } else if ((xy - sensor_xy).norm() > 0.8) {  // nobody walks through whoever carries the sensor
      add_pedestrian(out, xy, z, a.height, dyn);
    }
  }
  for (const LeadCar& l : drive.lead) {
    const double gap = l.gap + l.swing * std::sin(2 * kPi * t / 25.0 + l.phase);
    const double s = drive.scan_s.at(k) + gap;
    if (std::abs(gap) < 8.0 || s < drive.path_s.front() + 1.0 || s > drive.path_s.back() - 1.0) continue;
    const Eigen::Vector2d xy = polyline_at(drive.path, drive.path_s, s);
    const Eigen::Vector2d d =
        polyline_at(drive.path, drive.path_s, s + 1.0) - polyline_at(drive.path, drive.path_s, s - 1.0);
    add_car(out, xy, world.ground.terrain(xy.x(), xy.y()), std::atan2(d.y(), d.x()), l.kind, l.paint,
            PointClass::kMovingCar, dyn, -1);
  }
  return out;
}

}  // namespace reloc::sim
