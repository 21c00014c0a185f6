#include "reloc/client/odometry_topic.hpp"

#include <Ros2PubSubTypes.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace reloc::client {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

std::string OdometryTopicOptions::validate() const {
  if (topic.empty() || topic[0] != '/') return "topic must be a ROS 2 name starting with '/', e.g. /robot1/odom";
  for (double v : {sigma_t_per_m, sigma_r_per_m, sigma_r_per_rad, min_sigma_t, min_sigma_r})
    if (!(v >= 0) || !std::isfinite(v)) return "odometry sigmas must be finite and >= 0";
  if (!(min_sigma_t > 0) || !(min_sigma_r > 0)) return "the odometry sigma floors must be > 0";
  if (!(max_age_s > 0)) return "odometry max age must be > 0";
  return {};
}

Eigen::Isometry3d parse_extrinsic(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (tok.empty() || *end != '\0' || !std::isfinite(x))
      throw std::invalid_argument("extrinsic '" + text + "': '" + tok + "' is not a number");
    v.push_back(x);
  }
  if (v.size() != 6) throw std::invalid_argument("extrinsic '" + text + "': give x,y,z,roll,pitch,yaw (m, rad)");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}

Matrix6d odometry_step_covariance(const OdometryTopicOptions& o, const Eigen::Isometry3d& T_prev_curr) {
  const double d = T_prev_curr.translation().norm();
  const double a = Eigen::AngleAxisd(T_prev_curr.linear()).angle();
  const double st = std::max(o.min_sigma_t, o.sigma_t_per_m * d);
  const double sr = std::max(o.min_sigma_r, o.sigma_r_per_m * d + o.sigma_r_per_rad * a);
  Vector6d diag;
  diag << sr * sr, sr * sr, sr * sr, st * st, st * st, st * st;
  return diag.asDiagonal();
}

struct OdometryTopic::Impl : fdds::DataReaderListener {
  OdometryTopicOptions opt;
  std::unique_ptr<dds::Participant> participant;
  fdds::DataReader* reader = nullptr;
  std::mutex mutex;
  std::optional<std::pair<Eigen::Isometry3d, Clock::time_point>> latest;  // T_odom_base, arrival
  std::optional<Eigen::Isometry3d> at_last_scan;  // T_odom_base the previous call used
  std::atomic<uint64_t> messages{0}, refused{0};

  void on_data_available(fdds::DataReader* r) override {
    nav_msgs::msg::dds_::Odometry_ m;
    fdds::SampleInfo info;
    while (r->take_next_sample(&m, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ++messages;
      const auto& p = m.pose().pose().position();
      const auto& q = m.pose().pose().orientation();
      const Eigen::Quaterniond quat(q.w(), q.x(), q.y(), q.z());
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()) || !quat.coeffs().allFinite() ||
          std::abs(quat.norm() - 1.0) > 1e-3) {
        ++refused;
        continue;
      }
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = quat.normalized().toRotationMatrix();
      T.translation() = Eigen::Vector3d(p.x(), p.y(), p.z());
      std::lock_guard<std::mutex> lock(mutex);
      latest = std::make_pair(T, Clock::now());
    }
  }
};

OdometryTopic::OdometryTopic(const dds::DdsConfig& dds, OdometryTopicOptions options)
    : impl_(std::make_unique<Impl>()) {
  if (const std::string bad = options.validate(); !bad.empty()) throw std::invalid_argument("odometry: " + bad);
  impl_->opt = std::move(options);
  impl_->participant = std::make_unique<dds::Participant>(dds, "reloc_client/odometry");
  auto* topic = impl_->participant->topic<nav_msgs::msg::dds_::Odometry_PubSubType>("rt" + impl_->opt.topic);
  // Best effort, volatile, keep last 1: matches any ROS 2 publisher's QoS.
  impl_->reader = impl_->participant->reader(topic, "ros2_odometry_reader", impl_.get());
  spdlog::info("odometry from ROS 2 topic {} (nav_msgs/Odometry)", impl_->opt.topic);
}

OdometryTopic::~OdometryTopic() {
  if (impl_ && impl_->reader) impl_->reader->set_listener(nullptr);
  if (impl_ && impl_->participant) impl_->participant->shutdown();
}

std::optional<OdometryStep> OdometryTopic::motion_since_last_scan() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const auto max_age = std::chrono::duration<double>(impl_->opt.max_age_s);
  if (!impl_->latest || Clock::now() - impl_->latest->second > max_age) {
    impl_->at_last_scan.reset();  // stale: the next scan measures from a fresh message
    return std::nullopt;
  }
  const Eigen::Isometry3d now = impl_->latest->first;
  std::optional<OdometryStep> out;
  if (impl_->at_last_scan) {
    const Eigen::Isometry3d& X = impl_->opt.T_base_lidar;
    OdometryStep step;
    step.T_prev_curr = X.inverse() * impl_->at_last_scan->inverse() * now * X;
    step.covariance = odometry_step_covariance(impl_->opt, step.T_prev_curr);
    out = step;
  }
  impl_->at_last_scan = now;
  return out;
}

uint64_t OdometryTopic::messages() const { return impl_->messages.load(); }
uint64_t OdometryTopic::refused() const { return impl_->refused.load(); }

}  // namespace reloc::client
