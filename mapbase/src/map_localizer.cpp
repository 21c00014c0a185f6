#include "reloc/mapbase/map_localizer.hpp"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>
#include <pcl/search/kdtree.h>

#include <chrono>

#include "reloc/io/io_error.hpp"

namespace reloc::mapbase {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Normals = pcl::PointCloud<pcl::Normal>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

namespace {

Cloud::Ptr downsample(const Cloud::ConstPtr& in, float leaf) {
  Cloud::Ptr out(new Cloud);
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(in);
  vg.setLeafSize(leaf, leaf, leaf);
  vg.filter(*out);
  return out;
}

Features::Ptr fpfh(const Cloud::ConstPtr& c, const MapParams& p) {
  Normals::Ptr normals(new Normals);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  ne.setInputCloud(c);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(p.normal_radius);
  ne.setViewPoint(0, 0, 1000);  // outdoor scans: orient normals up, consistently across scans
  ne.compute(*normals);
  Features::Ptr f(new Features);
  pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe;
  fe.setInputCloud(c);
  fe.setInputNormals(normals);
  fe.setSearchMethod(tree);
  fe.setRadiusSearch(p.feature_radius);
  fe.compute(*f);
  return f;
}

Cloud::Ptr to_cloud(const PointCloud& scan) {
  Cloud::Ptr c(new Cloud);
  c->reserve(scan.size());
  for (const auto& p : scan.xyz)
    if (p.allFinite()) c->push_back({p.x(), p.y(), p.z()});
  return c;
}

}  // namespace

struct MapLocalizer::Impl {
  MapParams params;
  Cloud::Ptr map;
  Features::Ptr features;
};

MapLocalizer::MapLocalizer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MapLocalizer::~MapLocalizer() = default;

std::unique_ptr<MapLocalizer> MapLocalizer::build(const Dataset& ds, const MapParams& p, int stride) {
  Cloud::Ptr all(new Cloud);
  for (const Sequence* s : ds.with_role("train")) {
    for (std::size_t i = 0; i < s->size(); i += std::max(1, stride)) {
      const PointCloud scan = s->scan(i);
      const Eigen::Isometry3f T = s->T_world_lidar[i].cast<float>();
      for (const auto& q : scan.xyz) {
        if (!q.allFinite()) continue;
        const Eigen::Vector3f w = T * q;
        all->push_back({w.x(), w.y(), w.z()});
      }
    }
    // Downsample per sequence so the raw accumulation stays bounded.
    all = downsample(all, p.map_voxel);
  }
  if (all->empty()) throw std::invalid_argument("map baseline: dataset has no train scans");
  auto impl = std::make_unique<Impl>();
  impl->params = p;
  impl->map = downsample(all, p.map_voxel);
  impl->features = fpfh(impl->map, p);
  return std::unique_ptr<MapLocalizer>(new MapLocalizer(std::move(impl)));
}

std::unique_ptr<MapLocalizer> MapLocalizer::load(const std::string& path, const MapParams& p) {
  auto impl = std::make_unique<Impl>();
  impl->params = p;
  impl->map.reset(new Cloud);
  if (pcl::io::loadPCDFile(path, *impl->map) != 0 || impl->map->empty()) throw IoError(path, 0, "cannot read map PCD");
  impl->features = fpfh(impl->map, p);
  return std::unique_ptr<MapLocalizer>(new MapLocalizer(std::move(impl)));
}

void MapLocalizer::save(const std::string& path) const {
  if (pcl::io::savePCDFileBinary(path, *impl_->map) != 0) throw IoError(path, 0, "cannot write map PCD");
}

std::size_t MapLocalizer::map_points() const { return impl_->map->size(); }

MapResult MapLocalizer::localize(const PointCloud& scan) const {
  const auto t0 = std::chrono::steady_clock::now();
  const MapParams& p = impl_->params;
  MapResult r;
  Cloud::Ptr q = downsample(to_cloud(scan), p.query_voxel);
  r.query_points = static_cast<int>(q->size());
  if (q->size() < 50) {
    r.reason = "too few query points after downsampling";
    return r;
  }
  Features::Ptr qf = fpfh(q, p);
  pcl::SampleConsensusPrerejective<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> sac;
  sac.setInputSource(q);
  sac.setSourceFeatures(qf);
  sac.setInputTarget(impl_->map);
  sac.setTargetFeatures(impl_->features);
  sac.setMaximumIterations(p.ransac_iterations);
  sac.setNumberOfSamples(3);
  sac.setCorrespondenceRandomness(p.correspondence_randomness);
  sac.setSimilarityThreshold(p.similarity_threshold);
  sac.setMaxCorrespondenceDistance(p.inlier_distance);
  sac.setInlierFraction(p.inlier_fraction);
  Cloud aligned;
  std::srand(p.seed);  // PCL's sample consensus draws from rand()
  sac.align(aligned);
  if (!sac.hasConverged()) {
    r.reason = "RANSAC found no pose explaining enough of the scan";
  } else {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(q);
    icp.setInputTarget(impl_->map);
    icp.setMaxCorrespondenceDistance(p.icp_max_distance);
    icp.setMaximumIterations(p.icp_iterations);
    icp.align(aligned, sac.getFinalTransformation());
    const Eigen::Matrix4f T = icp.hasConverged() ? icp.getFinalTransformation() : sac.getFinalTransformation();
    r.T_world_lidar.matrix() = T.cast<double>();
    r.fitness = icp.getFitnessScore(p.icp_max_distance);
    r.valid = true;
  }
  r.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace reloc::mapbase
