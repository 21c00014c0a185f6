#pragma once
// Wire <-> in-process types for continuous localization (issue #16): a robot's MotionHint (its
// odometry since its previous scan and/or its own estimate of its pose) and the server's
// TrackReply (the fused pose and the track's state).
#include <Localization.h>

#include <cstdint>
#include <optional>
#include <string>

#include "reloc/core/pose_tracker.hpp"

namespace reloc::dds {

// A MotionHint as the tracker takes it.
struct MotionInput {
  uint64_t request_id = 0;
  uint64_t since_request_id = 0;  // the robot's previous request; 0: none
  std::optional<OdometryStep> motion;  // T_prev_curr since since_request_id
  std::optional<ScanPose> initial_pose;  // the robot's own T_world_lidar now
};

// Bounds a hint must respect; beyond them it is corruption or a unit error, not odometry.
struct MotionLimits {
  double max_motion_m = 100.0;  // between two scans of one robot
  double max_abs_coordinate = 1e6;  // of an initial pose (m)
  double quaternion_tolerance = 1e-3;  // | |q| - 1 | allowed (the quaternion is then normalized)
};

struct MotionCheck {
  std::optional<MotionInput> input;  // set when the hint is usable
  std::string error;  // else why not: which field, what is wrong with it
};
// Checks every number the hint carries (finite, unit quaternion, symmetric positive definite
// covariance, bounded motion) and converts it.
MotionCheck motion_from_hint(const msg::MotionHint& hint, const MotionLimits& limits = {});

// Fills everything but robot_id (the client sets it) and request_id.
void fill_motion_hint(uint64_t since_request_id, const std::optional<OdometryStep>& motion,
                      const std::optional<ScanPose>& initial_pose, msg::MotionHint& hint);

msg::TrackStatus track_status(TrackState state);
// "none", "global", "tracking", "lost", "bad_hint".
const char* track_status_name(msg::TrackStatus status);
// Fills state, flags, pose and covariance of `reply` from a tracker update.
void fill_track_reply(const TrackUpdate& update, msg::TrackReply& reply);
// The fused pose and covariance of a reply (for clients).
ScanPose track_reply_pose(const msg::TrackReply& reply);

}  // namespace reloc::dds
