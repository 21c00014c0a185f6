#include "ros2_front.hpp"

#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cstdio>
#include <functional>

namespace reloc::server {

using eprosima::fastrtps::types::ReturnCode_t;
namespace ros_sensor = sensor_msgs::msg::dds_;
namespace ros_geom = geometry_msgs::msg::dds_;
namespace ros_diag = diagnostic_msgs::msg::dds_;

namespace {
constexpr uint8_t kDiagOk = 0, kDiagWarn = 1, kDiagError = 2;

// A reply's pose (PoseReply or TrackReply: stamp, position, orientation, covariance) as ROS has it.
template <class Reply>
ros_geom::PoseWithCovarianceStamped_ ros2_pose(const Reply& rep, const std::string& frame) {
  ros_geom::PoseWithCovarianceStamped_ out;
  out.header().stamp().sec(rep.stamp().sec());
  out.header().stamp().nanosec(rep.stamp().nanosec());
  out.header().frame_id(frame);
  auto& p = out.pose().pose();
  p.position().x(rep.position()[0]);
  p.position().y(rep.position()[1]);
  p.position().z(rep.position()[2]);
  p.orientation().x(rep.orientation()[0]);
  p.orientation().y(rep.orientation()[1]);
  p.orientation().z(rep.orientation()[2]);
  p.orientation().w(rep.orientation()[3]);
  ros2_covariance(rep.covariance().data(), rep.orientation().data(), out.pose().covariance().data());
  return out;
}

std::string fmt_num(double v) {
  char b[64];
  std::snprintf(b, sizeof(b), "%.6g", v);
  return b;
}
}  // namespace

std::string normalize_ros2_namespace(const std::string& in) {
  std::size_t a = 0, b = in.size();
  while (a < b && in[a] == '/') ++a;
  while (b > a && in[b - 1] == '/') --b;
  const std::string ns = in.substr(a, b - a);
  if (ns.empty()) return {};
  bool token_start = true;
  for (std::size_t i = 0; i < ns.size(); ++i) {
    const char c = ns[i];
    if (c == '/') {
      if (token_start) return {};  // "//"
      token_start = true;
      continue;
    }
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return {};
    if (token_start && std::isdigit(static_cast<unsigned char>(c))) return {};
    token_start = false;
  }
  return ns;
}

namespace {
std::vector<std::string> split_topic(const std::string& name) {
  std::vector<std::string> tokens;
  std::size_t a = name.empty() || name[0] != '/' ? 0 : 1;
  while (a <= name.size()) {
    const std::size_t b = std::min(name.find('/', a), name.size());
    tokens.push_back(name.substr(a, b - a));
    a = b + 1;
  }
  return tokens;
}

bool is_wildcard(const std::string& t) { return t == "*" || t == "**"; }

// tokens[i..] against pattern[j..]: '*' takes one token, '**' one or more.
bool match_tokens(const std::vector<std::string>& pat, std::size_t j, const std::vector<std::string>& top,
                  std::size_t i) {
  if (j == pat.size()) return i == top.size();
  if (i == top.size()) return false;
  if (pat[j] == "**") {
    for (std::size_t k = i + 1; k <= top.size(); ++k)
      if (match_tokens(pat, j + 1, top, k)) return true;
    return false;
  }
  return (pat[j] == "*" || pat[j] == top[i]) && match_tokens(pat, j + 1, top, i + 1);
}
}  // namespace

std::string validate_ros2_topic_pattern(const std::string& pattern) {
  const auto tokens = split_topic(pattern);
  if (tokens.size() < 2) return "needs a namespace and a topic name, e.g. '/*/points'";
  for (const std::string& t : tokens) {
    if (t.empty()) return "empty token (a '//' or a trailing '/')";
    if (!is_wildcard(t) && normalize_ros2_namespace(t) != t)
      return "token '" + t + "' is neither a ROS 2 name nor '*' or '**'";
  }
  if (is_wildcard(tokens.back())) return "the last token (the topic's name) must be literal";
  return {};
}

std::string ros2_namespace_for_topic(const std::string& pattern, const std::string& topic) {
  const auto pat = split_topic(pattern), top = split_topic(topic);
  if (!validate_ros2_topic_pattern(pattern).empty() || !match_tokens(pat, 0, top, 0)) return {};
  std::string ns;
  for (std::size_t i = 0; i + 1 < top.size(); ++i) ns += (i ? "/" : "") + top[i];
  return normalize_ros2_namespace(ns) == ns ? ns : std::string();
}

void ros2_covariance(const double rot_trans[36], const double q[4], double out[36]) {
  // T·exp([w; v]) = exp([R w; R v] about the world axes at the pose's position)·T to first order
  // (position perturbation R v, orientation perturbation R w), so C_ros = A C A^T with
  // A = [[0, R], [R, 0]] mapping [w; v] to [R v; R w].
  Eigen::Matrix<double, 6, 6> c;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) c(i, j) = rot_trans[i * 6 + j];
  const Eigen::Matrix3d R = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  A.block<3, 3>(0, 3) = R;
  A.block<3, 3>(3, 0) = R;
  const Eigen::Matrix<double, 6, 6> r = A * c * A.transpose();
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) out[i * 6 + j] = r(i, j);
}

Ros2Front::~Ros2Front() { stop(); }

void Ros2Front::start() {
  for (const Ros2Discovery& d : s_.opt.ros2_discover) {
    const std::string why = validate_ros2_topic_pattern(d.pattern);
    if (!why.empty()) throw dds::DdsError("invalid ROS 2 discovery pattern '" + d.pattern + "': " + why);
  }
  dds::Participant& p = *s_.participant;
  auto* diag_t = p.topic<ros_diag::DiagnosticArray_PubSubType>(kRos2DiagnosticsTopic);
  diag_writer_ = p.writer(diag_t, kRos2DiagnosticsWriterQos);
  {
    std::unique_lock lock(robots_mutex_);
    for (const Ros2Robot& r : s_.opt.ros2_robots) {
      const std::string ns = normalize_ros2_namespace(r.ns);
      if (ns.empty()) throw dds::DdsError("invalid ROS 2 namespace '" + r.ns + "'");
      if (robots_.count(ns)) throw dds::DdsError("ROS 2 namespace '" + ns + "' given twice");
      add_robot(ns, r.scene, "rt/" + ns + "/points");
    }
  }
  if (s_.opt.ros2_discover.empty()) return;
  discovery_thread_ = std::thread([this] { discovery_loop(); });
  // Mask none: only the discovery callbacks (which no mask gates); with data statuses the
  // participant's listener would take data_on_readers from every reader.
  p.get()->set_listener(&discovery_, fdds::StatusMask::none());
  for (const Ros2Discovery& d : s_.opt.ros2_discover)
    spdlog::info("ROS 2 discovery: PointCloud2 topics matching '{}' are served (scene {})", d.pattern,
                 d.scene.empty() ? "default" : d.scene);
}

Ros2Front::Robot& Ros2Front::add_robot(const std::string& ns, const std::string& scene,
                                       const std::string& points_topic) {
  dds::Participant& p = *s_.participant;
  auto robot = std::make_unique<Robot>();
  robot->ns = ns;
  robot->scene = scene;
  robot->points_topic = points_topic;
  auto* pose_t = p.topic<ros_geom::PoseWithCovarianceStamped_PubSubType>("rt/" + ns + "/reloc/pose");
  robot->pose_writer = p.writer(pose_t, kRos2PoseWriterQos);
  auto* pts_t = p.topic<ros_sensor::PointCloud2_PubSubType>(points_topic);
  if (!s_.opt.ros2_odometry_topic.empty()) {
    auto* tracked_t = p.topic<ros_geom::PoseWithCovarianceStamped_PubSubType>("rt/" + ns + "/reloc/tracked_pose");
    robot->tracked_pose_writer = p.writer(tracked_t, kRos2PoseWriterQos);
    robot->odometry = std::make_unique<dds::OdometryFollower>(s_.opt.ros2_odometry);
    auto* odom_t = p.topic<nav_msgs::msg::dds_::Odometry_PubSubType>("rt/" + ns + "/" + s_.opt.ros2_odometry_topic);
    robot->odometry_reader = p.reader(odom_t, kRos2OdometryReaderQos, this, fdds::StatusMask::data_available());
    by_odometry_reader_[robot->odometry_reader] = robot.get();
    spdlog::info("ROS 2 robot '{}': tracked with its odometry on /{}/{} -> /{}/reloc/tracked_pose", ns, ns,
                 s_.opt.ros2_odometry_topic, ns);
  }
  robot->reader = p.reader(pts_t, kRos2PointsReaderQos, this, fdds::StatusMask::data_available());
  by_reader_[robot->reader] = robot.get();
  spdlog::info(
      "ROS 2 robot '{}': PointCloud2 on {} -> PoseWithCovarianceStamped on /{}/reloc/pose "
      "(scene {}), /diagnostics",
      ns, points_topic.substr(2), ns, scene.empty() ? "default" : scene);
  Robot& r = *robot;
  robots_[ns] = std::move(robot);
  return r;
}

void Ros2Front::DiscoveryListener::on_publisher_discovery(fdds::DomainParticipant*,
                                                          eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) {
  if (info.status != eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) return;
  if (info.info.typeName() != kRos2PointCloud2Type) return;
  const std::string topic = info.info.topicName().to_string();
  if (topic.rfind("rt/", 0) != 0) return;
  {
    std::lock_guard lock(front.discovery_mutex_);
    if (front.discovery_stop_ || front.discovered_topics_.size() >= 4096) return;  // a flood is dropped
    front.discovered_topics_.push_back(topic);
  }
  front.discovery_cv_.notify_one();
}

void Ros2Front::discovery_loop() {
  std::unique_lock lock(discovery_mutex_);
  while (true) {
    discovery_cv_.wait(lock, [this] { return discovery_stop_ || !discovered_topics_.empty(); });
    if (discovery_stop_) return;
    const std::string topic = std::move(discovered_topics_.front());
    discovered_topics_.pop_front();
    lock.unlock();
    try {
      discovered(topic);
    } catch (const std::exception& e) {
      spdlog::warn("ROS 2 discovery: could not serve {}: {}", topic.substr(2), e.what());
    }
    lock.lock();
  }
}

void Ros2Front::discovered(const std::string& dds_topic) {
  const std::string ros_topic = dds_topic.substr(2);  // "rt/a/b" -> "/a/b"
  for (const Ros2Discovery& d : s_.opt.ros2_discover) {
    const std::string ns = ros2_namespace_for_topic(d.pattern, ros_topic);
    if (ns.empty()) continue;
    std::unique_lock lock(robots_mutex_);
    auto it = robots_.find(ns);
    if (it != robots_.end()) {  // a second publisher of a known robot, or another topic of its namespace
      if (it->second->points_topic != dds_topic)
        spdlog::warn("ROS 2 discovery: {} ignored, robot '{}' is served on {}", ros_topic, ns,
                     it->second->points_topic.substr(2));
      return;
    }
    if (robots_.size() >= s_.opt.ros2_max_robots) {
      spdlog::warn("ROS 2 discovery: {} ignored, already serving {} robots (--ros2-max-robots)", ros_topic,
                   robots_.size());
      return;
    }
    add_robot(ns, d.scene, dds_topic);
    return;
  }
}

void Ros2Front::stop() {
  if (stopped_.exchange(true)) return;
  {
    std::lock_guard lock(discovery_mutex_);
    discovery_stop_ = true;
  }
  discovery_cv_.notify_all();
  // After a participant shutdown its entities are gone and no callback comes any more.
  fdds::DomainParticipant* participant = s_.participant ? s_.participant->get() : nullptr;
  if (discovery_thread_.joinable()) {
    if (participant) participant->set_listener(nullptr);
    discovery_thread_.join();
  }
  if (!participant) return;
  std::shared_lock lock(robots_mutex_);
  for (auto& [r, robot] : by_reader_) r->set_listener(nullptr);
  for (auto& [r, robot] : by_odometry_reader_) r->set_listener(nullptr);
}

std::string Ros2Front::scene_for(const Robot& robot) const {
  if (!robot.scene.empty()) return robot.scene;
  if (!s_.opt.ros2_default_scene.empty()) return s_.opt.ros2_default_scene;
  const auto scenes = s_.localizer->scenes();
  return scenes.size() == 1 ? scenes.front().scene : std::string();
}

std::string Ros2Front::map_frame(const std::string& scene) const {
  std::string f = s_.opt.ros2_map_frame;
  const auto at = f.find("{scene}");
  if (at != std::string::npos) f.replace(at, 7, scene);
  return f;
}

void Ros2Front::on_data_available(fdds::DataReader* reader) {
  Robot* robot = nullptr;
  Robot* odometry_of = nullptr;
  {
    std::shared_lock lock(robots_mutex_);
    if (auto it = by_reader_.find(reader); it != by_reader_.end()) robot = it->second;
    if (auto it = by_odometry_reader_.find(reader); it != by_odometry_reader_.end()) odometry_of = it->second;
  }  // robots are never removed while the front runs
  if (odometry_of) {
    nav_msgs::msg::dds_::Odometry_ m;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data && !odometry_of->odometry->add(m, Clock::now()))
        spdlog::debug("ROS 2 robot {}: odometry message refused (non-finite pose or non-unit quaternion)",
                      odometry_of->ns);
    return;
  }
  if (!robot) return;
  ros_sensor::PointCloud2_ cloud;
  fdds::SampleInfo info;
  while (reader->take_next_sample(&cloud, &info) == ReturnCode_t::RETCODE_OK)
    if (info.valid_data) take_cloud(*robot, cloud);
}

// DDS receive thread: decode (linear in the cloud), then the native intake.
void Ros2Front::take_cloud(Robot& robot, ros_sensor::PointCloud2_& m) {
  const auto received = Clock::now();
  Pc2View view;
  view.height = m.height();
  view.width = m.width();
  view.is_bigendian = m.is_bigendian();
  view.point_step = m.point_step();
  view.row_step = m.row_step();
  view.data = m.data().data();
  view.data_size = m.data().size();
  view.fields.reserve(m.fields().size());
  for (const auto& f : m.fields()) view.fields.push_back({f.name(), f.offset(), f.datatype(), f.count()});
  Pc2Limits limits;
  limits.max_points = s_.opt.limits.max_points;
  std::string error;
  auto decoded = decode_pointcloud2(view, error, limits);
  const uint64_t id = next_id_++;
  if (!decoded) {
    spdlog::debug("ROS 2 robot {}: cloud refused: {}", robot.ns, error);
    publish_diagnostic(robot, kDiagError, "bad_input: " + error, m.header().stamp(), {},
                       {{"status", "bad_input"}, {"request_id", std::to_string(id)}});
    s_.stats.record(msg::STATUS_BAD_INPUT, std::chrono::duration<double, std::milli>(Clock::now() - received).count());
    return;
  }
  msg::ScanRequest req;
  req.robot_id(kRos2RobotPrefix + robot.ns);
  req.request_id(id);
  req.scene(scene_for(robot));
  req.stamp().sec(m.header().stamp().sec());
  req.stamp().nanosec(m.header().stamp().nanosec());
  req.frame_id(m.header().frame_id());
  dds::fill_scan_points(decoded->cloud, 0.f, decoded->has_intensity, req);
  if (robot.odometry) hint_track(robot, req.robot_id(), id, received);
  s_.intake(req, true);
}

// The DDS thread of the robot's clouds (one at a time per robot), before its intake: the hint is
// in the table when the request's track step looks for it.
void Ros2Front::hint_track(Robot& robot, const std::string& robot_id, uint64_t request_id, Clock::time_point received) {
  msg::MotionHint hint;
  hint.robot_id(robot_id);
  hint.request_id(request_id);
  // No motion on the first cloud or after stale odometry: the track takes the scan's pose as it is.
  const auto motion = robot.odometry->motion_since_last_scan(received);
  dds::fill_motion_hint(robot.last_tracked_id, robot.last_tracked_id != 0 ? motion : std::nullopt, std::nullopt, hint);
  dds::MotionCheck check = dds::motion_from_hint(hint);
  if (!check.input) {
    // Odometry the track cannot use (a reset that jumps far, a broken covariance): the cloud is
    // still served, and the track goes on from its scan alone.
    spdlog::warn("ROS 2 robot {}: odometry motion dropped ({}); the track takes the cloud alone", robot.ns,
                 check.error);
    dds::fill_motion_hint(robot.last_tracked_id, std::nullopt, std::nullopt, hint);
    check = dds::motion_from_hint(hint);
  }
  s_.tracks.add_hint(robot_id, request_id, std::move(check), received);
  robot.last_tracked_id = request_id;
}

const Ros2Front::Robot* Ros2Front::robot_of(const std::string& id) const {
  const std::size_t plen = std::char_traits<char>::length(kRos2RobotPrefix);
  if (id.compare(0, plen, kRos2RobotPrefix) != 0) return nullptr;
  std::shared_lock lock(robots_mutex_);
  auto it = robots_.find(id.substr(plen));
  return it == robots_.end() ? nullptr : it->second.get();
}

bool Ros2Front::answer_track(const msg::TrackReply& rep) {
  const Robot* robot = robot_of(rep.robot_id());
  if (!robot) return false;
  if (!robot->tracked_pose_writer) return true;  // a ROS 2 robot, untracked: nothing to publish
  const bool has_pose = rep.state() == msg::TRACK_GLOBAL || rep.state() == msg::TRACK_TRACKING;
  {
    std::lock_guard lock(robot->track_mutex);
    if (robot->track_values.size() >= 64) robot->track_values.erase(robot->track_values.begin());  // never answered
    robot->track_values[rep.request_id()] = {{"track_state", dds::track_status_name(rep.state())},
                                             {"track_scan_used", rep.scan_used() ? "true" : "false"},
                                             {"track_motion_used", rep.motion_used() ? "true" : "false"},
                                             {"track_relocalized", rep.relocalized() ? "true" : "false"},
                                             {"tracked_pose_published", has_pose ? "true" : "false"}};
  }
  if (!has_pose) {
    spdlog::debug("ROS 2 robot {}: track {} at request {}, no tracked pose", robot->ns,
                  dds::track_status_name(rep.state()), rep.request_id());
    return true;
  }
  auto out = ros2_pose(rep, map_frame(scene_for(*robot)));
  if (!robot->tracked_pose_writer->write(&out))
    spdlog::warn("ROS 2 tracked pose for {} could not be written", robot->ns);
  return true;
}

bool Ros2Front::answer(const msg::PoseReply& rep) {
  const Robot* found = robot_of(rep.robot_id());
  if (!found) return false;
  const Robot& robot = *found;
  builtin_interfaces::msg::dds_::Time_ stamp;
  stamp.sec(rep.stamp().sec());
  stamp.nanosec(rep.stamp().nanosec());
  const bool ok = rep.status() == msg::STATUS_OK;
  // low_confidence with a solved (weak) pose; "no pose" ones have nothing to publish.
  const bool low = rep.status() == msg::STATUS_LOW_CONFIDENCE && rep.message().rfind(kNoPoseMessage, 0) != 0;
  const bool pose = ok || (low && s_.opt.ros2_low_confidence_poses);
  if (pose) {
    auto out = ros2_pose(rep, map_frame(rep.scene()));
    if (!robot.pose_writer->write(&out)) spdlog::warn("ROS 2 pose for {} could not be written", robot.ns);
  }
  const char* status = dds::status_name(rep.status());
  std::string message = status;
  if (!rep.message().empty()) message += ": " + rep.message();
  if (low) message += pose ? " (pose published)" : " (no pose published)";
  const uint8_t level = ok ? kDiagOk : rep.status() == msg::STATUS_LOW_CONFIDENCE ? kDiagWarn : kDiagError;
  std::vector<std::pair<std::string, std::string>> track;
  {
    std::lock_guard lock(robot.track_mutex);
    if (auto it = robot.track_values.find(rep.request_id()); it != robot.track_values.end()) {
      track = std::move(it->second);
      robot.track_values.erase(it);
    }
  }
  publish_diagnostic(robot, level, message, stamp, track,
                     {{"status", status},
                      {"request_id", std::to_string(rep.request_id())},
                      {"pose_published", pose ? "true" : "false"},
                      {"scene", rep.scene()},
                      {"model_version", rep.model_version()},
                      {"server_id", rep.server_id()},
                      {"num_points", std::to_string(rep.num_points())},
                      {"num_voxels", std::to_string(rep.num_voxels())},
                      {"num_correspondences", std::to_string(rep.num_correspondences())},
                      {"num_inliers", std::to_string(rep.num_inliers())},
                      {"inlier_ratio", fmt_num(rep.inlier_ratio())},
                      {"mean_residual_m", fmt_num(rep.mean_residual())},
                      {"total_ms", fmt_num(rep.timings().total_ms())},
                      {"queue_ms", fmt_num(rep.timings().queue_ms())},
                      {"voxelize_ms", fmt_num(rep.timings().voxelize_ms())},
                      {"network_ms", fmt_num(rep.timings().backbone_ms() + rep.timings().global_ms() +
                                             rep.timings().lfe_ms() + rep.timings().regressor_ms())},
                      {"solver_ms", fmt_num(rep.timings().solver_ms())}});
  return true;
}

void Ros2Front::publish_diagnostic(const Robot& robot, uint8_t level, const std::string& message,
                                   const builtin_interfaces::msg::dds_::Time_& stamp,
                                   const std::vector<std::pair<std::string, std::string>>& extra,
                                   const std::vector<std::pair<std::string, std::string>>& values) {
  ros_diag::DiagnosticArray_ arr;
  arr.header().stamp(stamp);  // the scan's: a robot pairs the diagnostic with its cloud
  ros_diag::DiagnosticStatus_ st;
  st.level(level);
  st.name("reloc_server: /" + robot.ns);
  st.message(message);
  st.hardware_id(robot.ns);
  st.values().reserve(values.size() + extra.size() + 2);
  for (const auto& [k, v] : values) {
    ros_diag::KeyValue_ kv;
    kv.key(k);
    kv.value(v);
    st.values().push_back(std::move(kv));
  }
  for (const auto& [k, v] : extra) {
    ros_diag::KeyValue_ kv;
    kv.key(k);
    kv.value(v);
    st.values().push_back(std::move(kv));
  }
  ros_diag::KeyValue_ sec, nsec;
  sec.key("stamp_sec");
  sec.value(std::to_string(stamp.sec()));
  nsec.key("stamp_nanosec");
  nsec.value(std::to_string(stamp.nanosec()));
  st.values().push_back(sec);
  st.values().push_back(nsec);
  arr.status().push_back(std::move(st));
  if (!diag_writer_->write(&arr)) spdlog::warn("ROS 2 diagnostic for {} could not be written", robot.ns);
}

}  // namespace reloc::server
