#include "reloc/dds/convert.hpp"

#include <cmath>

#include "reloc/core/voxelize.hpp"

namespace reloc::dds {

const char* status_name(msg::ReplyStatus status) {
  switch (status) {
    case msg::STATUS_OK: return "ok";
    case msg::STATUS_UNKNOWN_SCENE: return "unknown_scene";
    case msg::STATUS_BAD_INPUT: return "bad_input";
    case msg::STATUS_LOW_CONFIDENCE: return "low_confidence";
    case msg::STATUS_OVERLOADED: return "overloaded";
    case msg::STATUS_INTERNAL: return "internal";
    case msg::STATUS_DUPLICATE: return "duplicate";
  }
  return "unknown_status";
}

const char* layout_name(msg::PointLayout layout) {
  switch (layout) {
    case msg::LAYOUT_XYZ_F32: return "xyz_f32";
    case msg::LAYOUT_XYZI_F32: return "xyzi_f32";
    case msg::LAYOUT_VOXELS_XYZ_F32: return "voxels_xyz_f32";
  }
  return "unknown";
}

int layout_stride(msg::PointLayout layout) {
  switch (layout) {
    case msg::LAYOUT_XYZ_F32:
    case msg::LAYOUT_VOXELS_XYZ_F32: return 3;
    case msg::LAYOUT_XYZI_F32: return 4;
  }
  return 0;
}

void fill_scan_points(const PointCloud& cloud, float voxel_size, bool with_intensity, msg::ScanRequest& req) {
  std::vector<float>& out = req.points();
  out.clear();
  if (voxel_size > 0) {
    VoxelGrid grid = voxelize(cloud, voxel_size);
    req.layout(msg::LAYOUT_VOXELS_XYZ_F32);
    req.voxel_size(voxel_size);
    out.reserve(grid.size() * 3);
    for (const auto& p : grid.mean) out.insert(out.end(), {p.x(), p.y(), p.z()});
    req.num_points(static_cast<uint32_t>(grid.size()));
    return;
  }
  const bool xyzi = with_intensity && cloud.intensity.size() == cloud.size();
  req.layout(xyzi ? msg::LAYOUT_XYZI_F32 : msg::LAYOUT_XYZ_F32);
  req.voxel_size(0.f);
  out.reserve(cloud.size() * (xyzi ? 4 : 3));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud.xyz[i];
    out.insert(out.end(), {p.x(), p.y(), p.z()});
    if (xyzi) out.push_back(cloud.intensity[i]);
  }
  req.num_points(static_cast<uint32_t>(cloud.size()));
}

PointCloud scan_request_to_cloud(const msg::ScanRequest& req) {
  PointCloud cloud;
  const int stride = layout_stride(req.layout());
  if (stride == 0) return cloud;
  const std::vector<float>& v = req.points();
  const std::size_t n = v.size() / static_cast<std::size_t>(stride);
  cloud.xyz.resize(n);
  if (stride == 4) cloud.intensity.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &v[i * stride];
    cloud.xyz[i] = Eigen::Vector3f(p[0], p[1], p[2]);
    if (stride == 4) cloud.intensity[i] = p[3];
  }
  return cloud;
}

std::optional<ValidationError> validate_scan_request(
    const msg::ScanRequest& req, const ScanLimits& limits,
    const std::function<std::optional<float>(const std::string&)>& scene_voxel_size) {
  auto bad = [](std::string m) { return ValidationError{msg::STATUS_BAD_INPUT, std::move(m)}; };
  // Strings first: the server keeps robot ids and copies the others into logs and replies.
  if (req.robot_id().size() > limits.max_robot_id)
    return bad("robot id of " + std::to_string(req.robot_id().size()) + " characters (max " +
               std::to_string(limits.max_robot_id) + ")");
  if (req.frame_id().size() > limits.max_frame_id)
    return bad("frame_id of " + std::to_string(req.frame_id().size()) + " characters (max " +
               std::to_string(limits.max_frame_id) + ")");
  if (req.scene().empty()) return bad("empty scene name");
  if (req.scene().size() > limits.max_scene_name)
    return bad("scene name of " + std::to_string(req.scene().size()) + " characters (max " +
               std::to_string(limits.max_scene_name) + ")");
  const int stride = layout_stride(req.layout());
  if (stride == 0) return bad("unknown point layout " + std::to_string(static_cast<int>(req.layout())));
  // Counts first: both the declared count and the sequence length, before touching the data.
  const std::size_t floats = req.points().size();
  const std::size_t n = floats / static_cast<std::size_t>(stride);
  const std::size_t declared = req.num_points();
  if (declared > limits.max_points || n > limits.max_points)
    return bad("too many points: " + std::to_string(std::max(declared, n)) + " (max " +
               std::to_string(limits.max_points) + ")");
  if (floats % static_cast<std::size_t>(stride) != 0 || n != declared)
    return bad(std::to_string(floats) + " floats inconsistent with layout " + layout_name(req.layout()) +
               " and num_points " + std::to_string(declared));
  if (n == 0) return bad("empty scan");
  if (n < limits.min_points)
    return bad("too few points: " + std::to_string(n) + " (min " + std::to_string(limits.min_points) + ")");
  const bool voxels = req.layout() == msg::LAYOUT_VOXELS_XYZ_F32;
  if (voxels && !(req.voxel_size() > 0))
    return bad("voxelized layout with voxel_size " + std::to_string(req.voxel_size()));
  if (!voxels && req.voxel_size() != 0.f)
    return bad("raw layout " + std::string(layout_name(req.layout())) + " must declare voxel_size 0, got " +
               std::to_string(req.voxel_size()));
  std::optional<float> model_voxel = scene_voxel_size(req.scene());
  if (!model_voxel) return ValidationError{msg::STATUS_UNKNOWN_SCENE, "unknown scene '" + req.scene() + "'"};
  if (voxels && std::fabs(req.voxel_size() - *model_voxel) > limits.voxel_tolerance)
    return bad("voxel size mismatch: request " + std::to_string(req.voxel_size()) + " m, scene '" + req.scene() +
               "' model " + std::to_string(*model_voxel) + " m");
  const float* p = req.points().data();
  for (std::size_t i = 0; i < n; ++i, p += stride) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(p[k])) return bad("non-finite coordinate at point " + std::to_string(i));
      if (std::fabs(p[k]) > limits.max_abs_coordinate)
        return bad("absurd coordinate " + std::to_string(p[k]) + " m at point " + std::to_string(i) + " (limit " +
                   std::to_string(limits.max_abs_coordinate) + " m)");
    }
  }
  return std::nullopt;
}

void result_to_reply(const LocalizeResult& r, msg::PoseReply& reply) {
  const Eigen::Isometry3d& T = r.solve.T_world_lidar;
  const Eigen::Vector3d t = T.translation();
  const Eigen::Quaterniond q(T.rotation());
  reply.position({t.x(), t.y(), t.z()});
  reply.orientation({q.x(), q.y(), q.z(), q.w()});
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) reply.covariance()[i * 6 + j] = r.solve.covariance(i, j);
  reply.num_points(static_cast<uint32_t>(std::max(0, r.num_points)));
  reply.num_voxels(static_cast<uint32_t>(std::max(0, r.num_voxels)));
  reply.num_correspondences(static_cast<uint32_t>(std::max(0, r.num_correspondences)));
  reply.num_inliers(static_cast<uint32_t>(std::max(0, r.solve.num_inliers)));
  reply.inlier_ratio(static_cast<float>(r.solve.inlier_ratio));
  reply.mean_residual(static_cast<float>(r.solve.mean_residual));
  msg::PhaseTimes& pt = reply.timings();
  pt.voxelize_ms(static_cast<float>(r.timings.voxelize_ms));
  pt.backbone_ms(static_cast<float>(r.timings.backbone_ms));
  pt.global_ms(static_cast<float>(r.timings.global_ms));
  pt.lfe_ms(static_cast<float>(r.timings.lfe_ms));
  pt.regressor_ms(static_cast<float>(r.timings.regressor_ms));
  pt.solver_ms(static_cast<float>(r.timings.solver_ms));
  pt.total_ms(static_cast<float>(r.timings.total_ms));
  reply.scene(r.scene);
  reply.model_version(r.model_version);
}

LocalizeResult reply_to_result(const msg::PoseReply& reply) {
  LocalizeResult r;
  r.ok = reply.status() == msg::STATUS_OK;
  switch (reply.status()) {
    case msg::STATUS_OK: r.status = LocalizeStatus::kOk; break;
    case msg::STATUS_LOW_CONFIDENCE: r.status = LocalizeStatus::kNoPose; break;  // no pose accepted
    case msg::STATUS_BAD_INPUT: r.status = LocalizeStatus::kBadInput; break;
    case msg::STATUS_UNKNOWN_SCENE: r.status = LocalizeStatus::kUnknownScene; break;
    default: r.status = LocalizeStatus::kInternal; break;  // overloaded, duplicate, internal: no result
  }
  if (!r.ok) r.error = std::string(status_name(reply.status())) + ": " + reply.message();
  const auto& p = reply.position();
  const auto& o = reply.orientation();
  Eigen::Quaterniond q(o[3], o[0], o[1], o[2]);
  r.solve.T_world_lidar = Eigen::Isometry3d::Identity();
  if (q.norm() > 0) r.solve.T_world_lidar.linear() = q.normalized().toRotationMatrix();
  r.solve.T_world_lidar.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  r.solve.valid = reply.status() == msg::STATUS_OK || reply.status() == msg::STATUS_LOW_CONFIDENCE;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) r.solve.covariance(i, j) = reply.covariance()[i * 6 + j];
  r.num_points = static_cast<int>(reply.num_points());
  r.num_voxels = static_cast<int>(reply.num_voxels());
  r.num_correspondences = static_cast<int>(reply.num_correspondences());
  r.solve.num_correspondences = r.num_correspondences;
  r.solve.num_inliers = static_cast<int>(reply.num_inliers());
  r.solve.inlier_ratio = reply.inlier_ratio();
  r.solve.mean_residual = reply.mean_residual();
  const auto& pt = reply.timings();
  r.timings.voxelize_ms = pt.voxelize_ms();
  r.timings.backbone_ms = pt.backbone_ms();
  r.timings.global_ms = pt.global_ms();
  r.timings.lfe_ms = pt.lfe_ms();
  r.timings.regressor_ms = pt.regressor_ms();
  r.timings.solver_ms = pt.solver_ms();
  r.timings.total_ms = pt.total_ms();
  r.scene = reply.scene();
  r.model_version = reply.model_version();
  return r;
}

}  // namespace reloc::dds
