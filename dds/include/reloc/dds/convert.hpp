#pragma once
// Conversions between the wire types and the in-process types, and the structural checks a
// server runs on a ScanRequest before any compute.
#include <Localization.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "reloc/core/point_cloud.hpp"
#include "reloc/core/localize_result.hpp"

namespace reloc::dds {

// "ok", "unknown_scene", "bad_input", "low_confidence", "overloaded", "internal", "duplicate"
// (the status column of the results CSV).
const char* status_name(msg::ReplyStatus status);
const char* layout_name(msg::PointLayout layout);
// Floats per point for a known layout, 0 for an unknown value.
int layout_stride(msg::PointLayout layout);

// Fills layout, voxel_size, num_points and points of `req`. voxel_size > 0 voxelizes first
// (LAYOUT_VOXELS_XYZ_F32, one mean point per voxel); else raw points, XYZI when the cloud has
// intensities and with_intensity is set, XYZ otherwise.
void fill_scan_points(const PointCloud& cloud, float voxel_size, bool with_intensity, msg::ScanRequest& req);
// The request's points as a cloud (assumes validate_scan_request passed).
PointCloud scan_request_to_cloud(const msg::ScanRequest& req);

struct ScanLimits {
  uint32_t min_points = 100;
  uint32_t max_points = 2'000'000;
  float max_abs_coordinate = 1e4f;  // metres; beyond is a unit or corruption error
  uint32_t max_scene_name = 128;
  uint32_t max_robot_id = 128;  // characters; the server remembers robot ids (duplicates, fair share)
  uint32_t max_frame_id = 256;
  float voxel_tolerance = 1e-4f;  // |declared - model| allowed for voxelized requests
};

struct ValidationError {
  msg::ReplyStatus status;
  std::string message;
};

// Checks in order of cost; the scene lookup returns the model's voxel size or nullopt when the
// scene is not loaded. Counts are checked from num_points and the sequence length before the
// points are read. Returns nullopt when the request may be localized.
std::optional<ValidationError> validate_scan_request(
    const msg::ScanRequest& req, const ScanLimits& limits,
    const std::function<std::optional<float>(const std::string&)>& scene_voxel_size);

// Fills the pose/counts/timings fields of `reply` from a Localizer result. Status is left to the
// caller (confidence thresholds are a server policy).
void result_to_reply(const LocalizeResult& result, msg::PoseReply& reply);
// The inverse, for clients and tests: ok is true for STATUS_OK only (status kOk; low_confidence is
// kNoPose, statuses without a localization result are kInternal).
LocalizeResult reply_to_result(const msg::PoseReply& reply);

}  // namespace reloc::dds
