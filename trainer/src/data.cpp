#include "data.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "reloc/trainer/job.hpp"

namespace reloc::trainer {

namespace fs = std::filesystem;

TrainSet load_train_set(const std::string& root, int scan_step, int max_scans) {
  if (root.empty()) throw JobError("no dataset given (--dataset DIR)");
  if (!fs::is_directory(root)) throw JobError("dataset '" + root + "' does not exist or is not a directory");
  TrainSet t;
  t.root = root;
  try {
    t.dataset = std::make_shared<Dataset>(load_dataset(root));
  } catch (const std::exception& e) {
    throw JobError("dataset '" + root + "': " + e.what());
  }
  t.name = t.dataset->name.empty() ? fs::path(root).filename().string() : t.dataset->name;
  t.sequences = t.dataset->with_role("train");
  if (t.sequences.empty()) throw JobError("dataset '" + root + "' has no sequence with role \"train\"");
  std::vector<ScanRef, Eigen::aligned_allocator<ScanRef>> all;
  for (std::size_t s = 0; s < t.sequences.size(); ++s) {
    const Sequence& seq = *t.sequences[s];
    for (std::size_t i = 0; i < seq.size(); i += static_cast<std::size_t>(scan_step))
      all.push_back({static_cast<int>(s), i, seq.T_world_lidar.at(i)});
  }
  if (all.empty()) throw JobError("dataset '" + root + "': its train sequences hold no scans");
  if (max_scans > 0 && all.size() > static_cast<std::size_t>(max_scans)) {
    // Evenly spread so every sequence keeps its share.
    for (int k = 0; k < max_scans; ++k)
      t.scans.push_back(all[static_cast<std::size_t>(k) * all.size() / static_cast<std::size_t>(max_scans)]);
  } else {
    t.scans = std::move(all);
  }
  for (const auto& s : t.scans) t.coord_mean += s.T_world_lidar.translation();
  t.coord_mean /= static_cast<double>(t.scans.size());
  return t;
}

TrainSet heldout_set(const TrainSet& train, int max_scans) {
  TrainSet t;
  t.root = train.root;
  t.name = train.name;
  t.dataset = train.dataset;
  t.coord_mean = train.coord_mean;
  t.sequences = t.dataset->with_role("test");
  std::vector<ScanRef, Eigen::aligned_allocator<ScanRef>> all;
  for (std::size_t s = 0; s < t.sequences.size(); ++s)
    for (std::size_t i = 0; i < t.sequences[s]->size(); ++i)
      all.push_back({static_cast<int>(s), i, t.sequences[s]->T_world_lidar.at(i)});
  const std::size_t keep = std::min(all.size(), static_cast<std::size_t>(std::max(0, max_scans)));
  for (std::size_t k = 0; k < keep; ++k) t.scans.push_back(all[k * all.size() / keep]);
  return t;
}

nlohmann::json TrainSet::summary() const {
  nlohmann::json seqs = nlohmann::json::array();
  for (const Sequence* s : sequences) seqs.push_back({{"name", s->name}, {"scans", s->size()}});
  // As given (relative to where the trainer ran): a manifest that ships carries no machine's paths.
  return {{"root", fs::path(root).lexically_normal().string()},
          {"name", name},
          {"train_sequences", seqs},
          {"training_scans", scans.size()},
          {"seed", dataset->manifest.value("seed", nlohmann::json())}};
}

Augmentation sample_augmentation(const AugmentConfig& a, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0), u11(-1.0, 1.0);
  Augmentation g;
  constexpr double kPi = 3.14159265358979323846;
  if (u01(rng) < a.p_yaw) g.yaw = u11(rng) * a.yaw_deg * kPi / 180.0;
  if (u01(rng) < a.p_shift) g.dx = u11(rng) * a.shift_m;
  if (u01(rng) < a.p_shift) g.dy = u11(rng) * a.shift_m;
  return g;
}

PreparedScan prepare_scan(const PointCloud& cloud, const Pose& pose, const Eigen::Vector3d& mean, float voxel_size,
                          const Augmentation& aug) {
  PreparedScan out;
  const Eigen::Matrix3f r = pose.rotation().cast<float>();
  const Eigen::Vector3f t = (pose.translation() - mean).cast<float>();
  if (aug.identity()) {
    out.grid = voxelize(cloud.xyz, voxel_size);
    std::vector<Eigen::Vector3f> world(out.grid.size());
    for (std::size_t v = 0; v < world.size(); ++v) world[v] = r * out.grid.mean[v] + t;
    const PooledCells cells = pool_to_stride(out.grid.coords, 8);
    out.labels = pool_mean(cells, world);
    out.cell_xyz = pool_mean(cells, out.grid.mean);
    return out;
  }
  // Labels from the un-augmented points, then the points move: per voxel of the augmented grid
  // the label is the mean world coordinate of the points that fell into it.
  const Eigen::Matrix3f ra =
      Eigen::AngleAxisf(static_cast<float>(aug.yaw), Eigen::Vector3f::UnitZ()).toRotationMatrix();
  const Eigen::Vector3f ta(static_cast<float>(aug.dx), static_cast<float>(aug.dy), 0.f);
  std::vector<Eigen::Vector3f> moved(cloud.xyz.size());
  for (std::size_t i = 0; i < moved.size(); ++i) moved[i] = ra * cloud.xyz[i] + ta;
  out.grid = voxelize(moved, voxel_size);
  std::vector<Eigen::Vector3f> world(out.grid.size(), Eigen::Vector3f::Zero());
  std::vector<int> n(out.grid.size(), 0);
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const int v = out.grid.point_to_voxel[i];
    if (v < 0) continue;
    world[v] += r * cloud.xyz[i] + t;
    ++n[v];
  }
  for (std::size_t v = 0; v < world.size(); ++v) world[v] /= static_cast<float>(std::max(1, n[v]));
  const PooledCells cells = pool_to_stride(out.grid.coords, 8);
  out.labels = pool_mean(cells, world);
  out.cell_xyz = pool_mean(cells, out.grid.mean);
  return out;
}

std::vector<std::vector<int>> positive_groups(const TrainSet& set, int positives) {
  const int n = static_cast<int>(set.scans.size());
  const int nseq = static_cast<int>(set.sequences.size());
  std::vector<std::vector<int>> groups(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = set.scans[i].T_world_lidar.translation();
    std::vector<std::pair<double, int>> best(nseq, {std::numeric_limits<double>::infinity(), -1});
    for (int j = 0; j < n; ++j) {
      const int s = set.scans[j].seq;
      if (s == set.scans[i].seq) continue;
      const double d = (set.scans[j].T_world_lidar.translation() - p).squaredNorm();
      if (d < best[s].first) best[s] = {d, j};
    }
    std::sort(best.begin(), best.end());
    groups[i].push_back(i);
    for (const auto& [d, j] : best)
      if (j >= 0 && static_cast<int>(groups[i].size()) <= positives) groups[i].push_back(j);
  }
  return groups;
}

int nearest_centre(const KMeans& km, const Eigen::Vector3d& p) {
  int best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < km.centres.size(); ++c) {
    const double d = (p - km.centres[c]).squaredNorm();
    if (d < bd) bd = d, best = static_cast<int>(c);
  }
  return best;
}

KMeans kmeans(const std::vector<Eigen::Vector3d>& pts, int k, uint64_t seed, int iterations) {
  KMeans km;
  if (pts.empty()) return km;
  k = std::min<int>(k, static_cast<int>(pts.size()));
  std::mt19937_64 rng(seed);
  // k-means++ seeding: each next centre drawn with probability ~ squared distance.
  std::vector<double> d2(pts.size(), std::numeric_limits<double>::infinity());
  km.centres.push_back(pts[std::uniform_int_distribution<std::size_t>(0, pts.size() - 1)(rng)]);
  while (static_cast<int>(km.centres.size()) < k) {
    double total = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      d2[i] = std::min(d2[i], (pts[i] - km.centres.back()).squaredNorm());
      total += d2[i];
    }
    if (total <= 0) break;  // fewer distinct points than k
    double r = std::uniform_real_distribution<double>(0, total)(rng);
    std::size_t pick = 0;
    for (; pick + 1 < pts.size(); ++pick) {
      r -= d2[pick];
      if (r <= 0) break;
    }
    km.centres.push_back(pts[pick]);
  }
  km.labels.assign(pts.size(), 0);
  for (int it = 0; it < iterations; ++it) {
    bool changed = false;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const int best = nearest_centre(km, pts[i]);
      if (best != km.labels[i]) {
        km.labels[i] = best;
        changed = true;
      }
    }
    std::vector<Eigen::Vector3d> sum(km.centres.size(), Eigen::Vector3d::Zero());
    std::vector<int> cnt(km.centres.size(), 0);
    for (std::size_t i = 0; i < pts.size(); ++i) sum[km.labels[i]] += pts[i], ++cnt[km.labels[i]];
    for (std::size_t c = 0; c < km.centres.size(); ++c)
      if (cnt[c]) km.centres[c] = sum[c] / cnt[c];
    if (!changed && it > 0) break;
  }
  return km;
}

std::mt19937_64 make_rng(uint64_t seed, uint64_t stream, uint64_t index) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32), static_cast<uint32_t>(stream),
                    static_cast<uint32_t>(index), static_cast<uint32_t>(index >> 32)};
  return std::mt19937_64(seq);
}

Segments segment_scans(const TrainSet& set, double segment_m, uint64_t seed) {
  Segments out;
  out.of_scan.assign(set.scans.size(), 0);
  for (std::size_t q = 0; q < set.sequences.size(); ++q) {
    std::vector<std::size_t> idx;
    std::vector<Eigen::Vector3d> pos;
    double path = 0;
    for (std::size_t i = 0; i < set.scans.size(); ++i) {
      if (set.scans[i].seq != static_cast<int>(q)) continue;
      if (!pos.empty()) path += (set.scans[i].T_world_lidar.translation() - pos.back()).norm();
      idx.push_back(i);
      pos.push_back(set.scans[i].T_world_lidar.translation());
    }
    if (pos.empty()) continue;
    int k = segment_m > 0 ? static_cast<int>(std::lround(path / segment_m)) : 1;
    k = std::clamp(k, 1, std::min<int>(64, static_cast<int>(pos.size())));
    const KMeans km = kmeans(pos, k, seed + q);
    const int base = static_cast<int>(out.centre.size());
    out.centre.insert(out.centre.end(), km.centres.begin(), km.centres.end());
    for (std::size_t j = 0; j < idx.size(); ++j) out.of_scan[idx[j]] = base + km.labels[j];
  }
  return out;
}

}  // namespace reloc::trainer
