// Native dataset layout: dataset.json + SEQ/{velodyne/*.bin, poses.txt, times.txt, labels/*.label,
// odometry.txt}.
#include "reloc/io/dataset.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "reloc/io/config.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/io/text_parse.hpp"

namespace fs = std::filesystem;

namespace reloc {
namespace {

std::ifstream open_text(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw IoError(path, 0, "cannot open file");
  return f;
}

std::vector<std::string> sorted_files(const fs::path& dir, const std::string& ext) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ext) out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Calls fn(numbers, line) for every line of numbers; blank lines (and '#' comments where allowed)
// are skipped. parse_numbers throws IoError naming file:line for anything else.
template <typename Fn>
void for_each_number_line(const std::string& path, bool comments, Fn&& fn) {
  auto f = open_text(path);
  std::string line;
  long lineno = 0;
  while (std::getline(f, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || (comments && line[first] == '#')) continue;
    fn(detail::parse_numbers(line, path, lineno), lineno);
  }
}

}  // namespace

std::vector<OdometryStep> read_odometry(const std::string& path) {
  std::vector<OdometryStep> steps;
  for_each_number_line(path, true, [&](const std::vector<double>& v, long lineno) {
    if (v.size() != 14)
      throw IoError(path, lineno,
                    "expected 14 numbers (3x4 relative pose, sigma_r, sigma_t), got " + std::to_string(v.size()));
    for (double x : v)
      if (!std::isfinite(x)) throw IoError(path, lineno, "non-finite value in odometry");
    if (v[12] < 0 || v[13] < 0) throw IoError(path, lineno, "negative odometry sigma");
    OdometryStep s;
    s.T_prev_curr = pose_from_kitti_row(v.data());
    for (int i = 0; i < 6; ++i) s.covariance(i, i) = i < 3 ? v[12] * v[12] : v[13] * v[13];
    steps.push_back(s);
  });
  return steps;
}

void write_odometry(const std::string& path, const std::vector<OdometryStep>& steps, const std::string& comment) {
  std::ostringstream s;
  s << std::setprecision(9);
  if (!comment.empty()) s << "# " << comment << "\n";
  for (const auto& step : steps) {
    double r[12];
    pose_to_kitti_row(step.T_prev_curr, r);
    for (int i = 0; i < 12; ++i) s << (i ? " " : "") << r[i];
    const Eigen::Matrix<double, 6, 1> d = step.covariance.diagonal();
    s << ' ' << std::sqrt(std::max(0.0, d.head<3>().maxCoeff())) << ' '
      << std::sqrt(std::max(0.0, d.tail<3>().maxCoeff())) << "\n";
  }
  write_file_atomic(path, s.str());
}

std::vector<Pose, Eigen::aligned_allocator<Pose>> read_kitti_poses(const std::string& path) {
  std::vector<Pose, Eigen::aligned_allocator<Pose>> poses;
  for_each_number_line(path, false, [&](const std::vector<double>& v, long lineno) {
    if (v.size() != 12) throw IoError(path, lineno, "expected 12 numbers (3x4 pose), got " + std::to_string(v.size()));
    for (double x : v)
      if (!std::isfinite(x)) throw IoError(path, lineno, "non-finite value in pose");
    poses.push_back(pose_from_kitti_row(v.data()));
  });
  return poses;
}

void write_kitti_poses(const std::string& path, const std::vector<Pose, Eigen::aligned_allocator<Pose>>& poses) {
  std::ostringstream s;
  s << std::setprecision(9);
  for (const auto& p : poses) {
    double r[12];
    pose_to_kitti_row(p, r);
    for (int i = 0; i < 12; ++i) s << (i ? " " : "") << r[i];
    s << "\n";
  }
  write_file_atomic(path, s.str());
}

std::vector<double> read_times(const std::string& path) {
  std::vector<double> t;
  for_each_number_line(path, false, [&](const std::vector<double>& v, long lineno) {
    if (v.size() != 1 || !std::isfinite(v[0])) throw IoError(path, lineno, "expected one finite timestamp per line");
    t.push_back(v[0]);
  });
  return t;
}

void write_times(const std::string& path, const std::vector<double>& times) {
  std::ostringstream s;
  s << std::setprecision(15);
  for (double t : times) s << t << "\n";
  write_file_atomic(path, s.str());
}

Sequence load_native_sequence(const std::string& dir, const std::string& name, const std::string& role) {
  const fs::path d(dir);
  if (!fs::is_directory(d)) throw IoError(dir, 0, "sequence directory does not exist");
  if (!fs::is_directory(d / "velodyne")) throw IoError((d / "velodyne").string(), 0, "missing scan directory");
  Sequence s;
  s.name = name;
  s.role = role;
  s.format = CloudFormat::kKittiBin;
  s.scan_paths = sorted_files(d / "velodyne", ".bin");
  s.T_world_lidar = read_kitti_poses((d / "poses.txt").string());
  if (s.T_world_lidar.size() != s.scan_paths.size())
    throw IoError((d / "poses.txt").string(), 0,
                  std::to_string(s.T_world_lidar.size()) + " poses for " + std::to_string(s.scan_paths.size()) +
                      " scans in " + (d / "velodyne").string());
  if (fs::exists(d / "times.txt")) {
    s.times = read_times((d / "times.txt").string());
    if (s.times.size() != s.scan_paths.size())
      throw IoError((d / "times.txt").string(), 0,
                    std::to_string(s.times.size()) + " times for " + std::to_string(s.scan_paths.size()) + " scans");
  } else {
    for (std::size_t i = 0; i < s.size(); ++i) s.times.push_back(0.1 * i);
  }
  if (fs::exists(d / "odometry.txt")) {
    s.odometry = read_odometry((d / "odometry.txt").string());
    if (s.odometry.size() != s.scan_paths.size())
      throw IoError(
          (d / "odometry.txt").string(), 0,
          std::to_string(s.odometry.size()) + " odometry steps for " + std::to_string(s.scan_paths.size()) + " scans");
  }
  if (fs::is_directory(d / "labels")) {
    s.label_paths = sorted_files(d / "labels", ".label");
    if (s.label_paths.size() != s.scan_paths.size())
      throw IoError(
          (d / "labels").string(), 0,
          std::to_string(s.label_paths.size()) + " label files for " + std::to_string(s.scan_paths.size()) + " scans");
  }
  return s;
}

Dataset load_dataset(const std::string& root) {
  const fs::path r(root);
  if (!fs::is_directory(r)) throw IoError(root, 0, "dataset directory does not exist");
  Dataset ds;
  ds.root = root;
  ds.manifest = load_json_file((r / "dataset.json").string());
  const std::string mpath = (r / "dataset.json").string();
  if (!ds.manifest.is_object() || !ds.manifest.contains("sequences") || !ds.manifest["sequences"].is_array())
    throw IoError(mpath, 0, "manifest needs a 'sequences' array");
  ds.name = ds.manifest.value("name", r.filename().string());
  for (const auto& sj : ds.manifest["sequences"]) {
    if (!sj.is_object() || !sj.contains("name") || !sj["name"].is_string())
      throw IoError(mpath, 0, "every sequence needs a string 'name'");
    const std::string name = sj["name"];
    const std::string role = sj.value("role", "train");
    if (role != "train" && role != "test")
      throw IoError(mpath, 0, "sequence '" + name + "': role must be train or test, got '" + role + "'");
    if (name.find("..") != std::string::npos || name.find('/') != std::string::npos)
      throw IoError(mpath, 0, "sequence name '" + name + "' must not contain '/' or '..'");
    Sequence s = load_native_sequence((r / name).string(), name, role);
    if (sj.contains("scans") && sj["scans"].get<std::size_t>() != s.size())
      throw IoError(
          mpath, 0,
          "sequence '" + name + "' declares " + sj["scans"].dump() + " scans, found " + std::to_string(s.size()));
    ds.sequences.push_back(std::move(s));
  }
  return ds;
}

void write_manifest(const std::string& root, const nlohmann::json& manifest) {
  write_file_atomic((fs::path(root) / "dataset.json").string(), manifest.dump(2) + "\n");
}

std::vector<const Sequence*> Dataset::with_role(const std::string& role) const {
  std::vector<const Sequence*> out;
  for (const auto& s : sequences)
    if (s.role == role) out.push_back(&s);
  return out;
}

const Sequence& Dataset::sequence(const std::string& n) const {
  for (const auto& s : sequences)
    if (s.name == n) return s;
  throw std::out_of_range("dataset '" + name + "' has no sequence '" + n + "'");
}

}  // namespace reloc
