// NCLT and Oxford Radar RobotCar sequences: scans named by timestamp, poses from a CSV matched to
// each scan by nearest timestamp.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "reloc/io/dataset.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/io/text_parse.hpp"

namespace fs = std::filesystem;

namespace reloc {
namespace {

struct StampedPose {
  double t;
  Pose pose;
  bool valid;
};
using StampedPoses = std::vector<StampedPose, Eigen::aligned_allocator<StampedPose>>;

// Scans DIR/<subdir>/<integer timestamp>.bin, sorted by time.
std::vector<std::pair<int64_t, std::string>> stamped_scans(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw IoError(dir.string(), 0, "scan directory does not exist");
  std::vector<std::pair<int64_t, std::string>> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".bin") continue;
    const std::string stem = e.path().stem().string();
    char* end = nullptr;
    const long long ts = std::strtoll(stem.c_str(), &end, 10);
    if (end == stem.c_str() || *end != '\0')
      throw IoError(e.path().string(), 0, "scan file name is not an integer timestamp");
    out.emplace_back(ts, e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Header lines (a first token that is not a number) are skipped; `columns` numbers per data line.
template <typename RowFn>
void read_csv(const std::string& path, std::size_t columns, RowFn fn) {
  std::ifstream f(path);
  if (!f) throw IoError(path, 0, "cannot open file");
  std::string line;
  long lineno = 0;
  while (std::getline(f, line)) {
    ++lineno;
    if (detail::blank(line)) continue;
    if (lineno == 1 && !(std::isdigit(static_cast<unsigned char>(line[0])) || line[0] == '-')) continue;
    // NaN is legal here (NCLT has NaN rows); strtod parses "nan".
    const auto v = detail::parse_numbers(line, path, lineno, ',');
    if (v.size() != columns)
      throw IoError(path, lineno, "expected " + std::to_string(columns) + " columns, got " + std::to_string(v.size()));
    fn(v);
  }
}

Sequence match(const std::vector<std::pair<int64_t, std::string>>& scans, const StampedPoses& gt, double ts_to_s,
               const std::string& name, const std::string& role, CloudFormat fmt, double max_dt_s,
               const std::string& csv) {
  if (gt.empty()) throw IoError(csv, 0, "no pose rows");
  Sequence s;
  s.name = name;
  s.role = role;
  s.format = fmt;
  for (const auto& [ts, path] : scans) {
    const double t = ts * ts_to_s;
    auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const StampedPose& p, double x) { return p.t < x; });
    const StampedPose* best = nullptr;
    if (it != gt.end()) best = &*it;
    if (it != gt.begin() && (!best || t - std::prev(it)->t < best->t - t)) best = &*std::prev(it);
    if (!best || !best->valid || std::abs(best->t - t) > max_dt_s) continue;  // NaN row or gap
    s.scan_paths.push_back(path);
    s.T_world_lidar.push_back(best->pose);
    s.times.push_back(t);
  }
  return s;
}

}  // namespace

Sequence load_nclt_sequence(const std::string& dir, const std::string& csv, const std::string& role, double max_dt_s) {
  StampedPoses gt;
  read_csv(csv, 7, [&](const std::vector<double>& v) {
    bool ok = true;
    for (double x : v) ok = ok && std::isfinite(x);
    Pose p = Pose::Identity();
    if (ok) {
      p.linear() = rotation_from_rpy(v[4], v[5], v[6]);
      p.translation() << v[1], v[2], v[3];
    }
    gt.push_back({v[0] * 1e-6, p, ok});
  });
  std::sort(gt.begin(), gt.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  const auto scans = stamped_scans(fs::path(dir) / "velodyne_sync");
  return match(scans, gt, 1e-6, fs::path(dir).filename().string(), role, CloudFormat::kNcltBin, max_dt_s, csv);
}

Sequence load_oxford_sequence(const std::string& dir, const std::string& csv, const std::string& role,
                              double max_dt_s) {
  StampedPoses gt;
  read_csv(csv, 8, [&](const std::vector<double>& v) {
    bool ok = true;
    for (double x : v) ok = ok && std::isfinite(x);
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    ok = ok && q.norm() > 1e-6;
    gt.push_back({v[0] * 1e-6, ok ? make_pose(q, {v[1], v[2], v[3]}) : Pose::Identity(), ok});
  });
  std::sort(gt.begin(), gt.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
  const auto scans = stamped_scans(fs::path(dir) / "velodyne_left");
  return match(scans, gt, 1e-6, fs::path(dir).filename().string(), role, CloudFormat::kOxfordBin, max_dt_s, csv);
}

}  // namespace reloc
