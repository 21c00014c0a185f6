#include "reloc/eval/per_class.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include "reloc/io/cloud_io.hpp"
#include "reloc/core/geometry.hpp"
#include "reloc/core/voxelize.hpp"

namespace reloc::eval {

CellClassifier::CellClassifier(const PointCloud& cloud, const std::vector<PointLabel>& labels, float voxel_size,
                               int stride)
    : voxel_size_(voxel_size), stride_(stride) {
  if (labels.size() != cloud.size())
    throw std::invalid_argument("CellClassifier: " + std::to_string(labels.size()) + " labels for " +
                                std::to_string(cloud.size()) + " points");
  if (!(voxel_size > 0) || stride < 1)
    throw std::invalid_argument("CellClassifier: voxel size must be > 0 and stride >= 1");
  const VoxelGrid grid = voxelize(cloud.xyz, voxel_size);
  const PooledCells pooled = pool_to_stride(grid.coords, stride);
  std::vector<std::map<uint16_t, int>> class_counts(pooled.coords.size());
  std::vector<int> dynamic_counts(pooled.coords.size(), 0), point_counts(pooled.coords.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int v = grid.point_to_voxel[i];
    if (v < 0) continue;  // non-finite point
    const int c = pooled.fine_to_coarse[std::size_t(v)];
    ++class_counts[std::size_t(c)][labels[i].cls];
    dynamic_counts[std::size_t(c)] += labels[i].dynamic() ? 1 : 0;
    ++point_counts[std::size_t(c)];
  }
  for (std::size_t c = 0; c < pooled.coords.size(); ++c) {
    CellLabel l;
    int best = -1;
    for (const auto& [cls, n] : class_counts[c])  // ascending id: ties go to the smaller id
      if (n > best) best = n, l.cls = PointClass(cls);
    l.points = point_counts[c];
    l.dynamic = 2 * dynamic_counts[c] > point_counts[c];
    cells_.emplace(pooled.coords[c], l);
  }
}

const CellLabel* CellClassifier::classify(const Eigen::Vector3d& p) const {
  if (!p.allFinite()) return nullptr;
  const Eigen::Vector3i fine = (p / double(voxel_size_)).array().floor().cast<int>();
  const Eigen::Vector3i cell = coarse_coord(fine, stride_);
  if (auto it = cells_.find(cell); it != cells_.end()) return &it->second;
  const double size = double(voxel_size_) * stride_;
  const CellLabel* best = nullptr;
  double best_d = double(voxel_size_);
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const Eigen::Vector3i n = cell + Eigen::Vector3i(dx, dy, dz);
        auto it = cells_.find(n);
        if (it == cells_.end()) continue;
        // Distance from p to the neighbour's box.
        const Eigen::Vector3d lo = n.cast<double>() * size, hi = lo.array() + size;
        const Eigen::Vector3d d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
        if (d.norm() <= best_d) best_d = d.norm(), best = &it->second;
      }
  return best;
}

std::vector<ClassifiedCorrespondence> classify_records(const std::vector<CorrespondenceRecord>& records,
                                                       const CellClassifier& cells, const Pose& gt) {
  std::vector<ClassifiedCorrespondence> out;
  out.reserve(records.size());
  for (const auto& r : records) {
    ClassifiedCorrespondence c;
    c.inlier = r.inlier;
    c.error = (r.pred - gt * r.cell).norm();
    if (const CellLabel* l = cells.classify(r.cell)) {
      c.matched = true;
      c.cls = l->cls;
      c.dynamic = l->dynamic;
    }
    out.push_back(c);
  }
  return out;
}

std::vector<ClassStats> class_stats(const std::vector<ClassifiedCorrespondence>& cs) {
  struct Acc {
    std::vector<double> err;
    int inliers = 0;
  };
  std::map<uint16_t, Acc> by_class;
  Acc stat, dyn, all;
  for (const auto& c : cs) {
    if (!c.matched) continue;
    for (Acc* a : {&by_class[uint16_t(c.cls)], c.dynamic ? &dyn : &stat, &all}) {
      a->err.push_back(c.error);
      a->inliers += c.inlier ? 1 : 0;
    }
  }
  auto row = [](const std::string& name, const Acc& a) {
    ClassStats s;
    s.name = name;
    s.count = int(a.err.size());
    s.median_error = a.err.empty() ? std::numeric_limits<double>::quiet_NaN() : median(a.err);
    s.inlier_ratio =
        a.err.empty() ? std::numeric_limits<double>::quiet_NaN() : double(a.inliers) / double(a.err.size());
    return s;
  };
  std::vector<ClassStats> out;
  for (const auto& [cls, a] : by_class) out.push_back(row(point_class_name(PointClass(cls)), a));
  out.push_back(row("static", stat));
  out.push_back(row("dynamic", dyn));
  out.push_back(row("all", all));
  return out;
}

PerClassResult evaluate_per_class(const std::vector<CorrespondenceRecord>& records, const Dataset& dataset,
                                  float voxel_size, int stride) {
  std::map<std::pair<std::string, int>, std::vector<CorrespondenceRecord>> by_scan;
  for (const auto& r : records) by_scan[{r.sequence, r.index}].push_back(r);
  PerClassResult res;
  res.records = records.size();
  std::vector<ClassifiedCorrespondence> all;
  for (const auto& [key, recs] : by_scan) {
    const auto& [name, index] = key;
    auto it = std::find_if(dataset.sequences.begin(), dataset.sequences.end(),
                           [&](const Sequence& s) { return s.name == name; });
    if (it == dataset.sequences.end())
      throw std::runtime_error("correspondences: sequence '" + name + "' is not in the dataset");
    const Sequence& seq = *it;
    if (index < 0 || std::size_t(index) >= seq.size() || std::size_t(index) >= seq.T_world_lidar.size())
      throw std::runtime_error("correspondences: " + name + " index " + std::to_string(index) + " out of range");
    if (seq.label_paths.size() != seq.size())
      throw std::runtime_error("correspondences: sequence " + name + " has no per-point labels (labels/NNNNNN.label)");
    const PointCloud cloud = seq.scan(std::size_t(index));
    const auto labels = read_labels(seq.label_paths[std::size_t(index)]);
    if (labels.size() != cloud.size())
      throw std::runtime_error(seq.label_paths[std::size_t(index)] + ": " + std::to_string(labels.size()) +
                               " labels for " + std::to_string(cloud.size()) + " points in " +
                               seq.scan_paths[std::size_t(index)]);
    const CellClassifier cells(cloud, labels, voxel_size, stride);
    auto cs = classify_records(recs, cells, seq.T_world_lidar[std::size_t(index)]);
    for (const auto& c : cs) res.unmatched += c.matched ? 0 : 1;
    all.insert(all.end(), cs.begin(), cs.end());
    ++res.scans;
  }
  res.stats = class_stats(all);
  return res;
}

}  // namespace reloc::eval
