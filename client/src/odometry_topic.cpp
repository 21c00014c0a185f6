#include "reloc/client/odometry_topic.hpp"

#include <Ros2PubSubTypes.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <stdexcept>

namespace reloc::client {

namespace fdds = eprosima::fastdds::dds;

std::string OdometryTopicOptions::validate() const {
  if (topic.empty() || topic[0] != '/') return "topic must be a ROS 2 name starting with '/', e.g. /robot1/odom";
  return OdometryModel::validate();
}

struct OdometryTopic::Impl : fdds::DataReaderListener {
  explicit Impl(const OdometryTopicOptions& o) : follower(o) {}
  dds::OdometryFollower follower;
  std::unique_ptr<dds::Participant> participant;
  fdds::DataReader* reader = nullptr;

  void on_data_available(fdds::DataReader* r) override {
    nav_msgs::msg::dds_::Odometry_ m;
    fdds::SampleInfo info;
    while (r->take_next_sample(&m, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      if (info.valid_data) follower.add(m, dds::OdometryFollower::Clock::now());
  }
};

OdometryTopic::OdometryTopic(const dds::DdsConfig& dds, OdometryTopicOptions options) {
  if (const std::string bad = options.validate(); !bad.empty()) throw std::invalid_argument("odometry: " + bad);
  impl_ = std::make_unique<Impl>(options);
  impl_->participant = std::make_unique<dds::Participant>(dds, "reloc_client/odometry");
  auto* topic = impl_->participant->topic<nav_msgs::msg::dds_::Odometry_PubSubType>("rt" + options.topic);
  // Best effort, volatile, keep last 1: matches any ROS 2 publisher's QoS.
  impl_->reader = impl_->participant->reader(topic, "ros2_odometry_reader", impl_.get());
  spdlog::info("odometry from ROS 2 topic {} (nav_msgs/Odometry)", options.topic);
}

OdometryTopic::~OdometryTopic() {
  if (impl_ && impl_->reader) impl_->reader->set_listener(nullptr);
  if (impl_ && impl_->participant) impl_->participant->shutdown();
}

std::optional<OdometryStep> OdometryTopic::motion_since_last_scan() {
  return impl_->follower.motion_since_last_scan(dds::OdometryFollower::Clock::now());
}

uint64_t OdometryTopic::messages() const { return impl_->follower.messages(); }
uint64_t OdometryTopic::refused() const { return impl_->follower.refused(); }

}  // namespace reloc::client
