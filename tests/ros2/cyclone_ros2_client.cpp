// A ROS 2 robot as rmw_cyclonedds_cpp puts it on the wire, on Eclipse Cyclone DDS only (C API,
// types from Cyclone's idlc on idl/Ros2.idl; no Fast DDS code): publishes a dataset sequence as
// sensor_msgs/PointCloud2 with SensorDataQoS (best effort, keep last 5, volatile) in a layout a
// driver uses (padded points, intensity first, organized 2 x N/2 with NaN fill), odd scans through
// a second publisher with ROS 2's default reliable QoS (the server must match both), then
// malformed clouds; reads geometry_msgs/PoseWithCovarianceStamped and
// diagnostic_msgs/DiagnosticArray with ROS 2's default subscription QoS (reliable, volatile, keep
// last). One cloud in flight at a time.
// Writes one line per answer to --out; exits 0 when every cloud got exactly one diagnostic and
// every published pose matched a cloud once, else 1 (reasons on stderr).
//
// usage: cyclone_ros2_client DOMAIN NS DATASET_ROOT SEQUENCE MAX_SCANS OUT_FILE TIMEOUT_S [driver|packed]
// (the cloud layout, default driver); scan lines end with the round trip and the server's total, queue,
// voxelize, network and solver ms.
#include <dds/dds.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "Ros2.h"
#include "reloc/io/dataset.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Answer {
  int diagnostics = 0, poses = 0;
  uint8_t level = 255;
  std::string message, status;
  std::map<std::string, std::string> values;
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose{};
  std::string frame;
};

std::map<uint64_t, Answer> answers;  // by stamp (sec * 1e9 + nanosec)
int stray = 0;  // answers for stamps never sent

uint64_t key(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<uint64_t>(t.sec) * 1000000000ull + t.nanosec;
}

void take_all(dds_entity_t pose_reader, dds_entity_t diag_reader, const std::string& ns) {
  void* samples[16] = {nullptr};
  dds_sample_info_t infos[16];
  int n = dds_take(pose_reader, samples, infos, 16, 16);
  for (int i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto* p = static_cast<geometry_msgs_msg_dds__PoseWithCovarianceStamped_*>(samples[i]);
    auto it = answers.find(key(p->header.stamp));
    if (it == answers.end()) {
      ++stray;
      continue;
    }
    it->second.poses++;
    it->second.pose = *p;
    it->second.pose.header.frame_id = nullptr;  // borrowed from the loan
    it->second.frame = p->header.frame_id ? p->header.frame_id : "";
  }
  if (n > 0) dds_return_loan(pose_reader, samples, n);
  std::memset(samples, 0, sizeof(samples));
  n = dds_take(diag_reader, samples, infos, 16, 16);
  for (int i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto* a = static_cast<diagnostic_msgs_msg_dds__DiagnosticArray_*>(samples[i]);
    for (uint32_t s = 0; s < a->status._length; ++s) {
      const auto& st = a->status._buffer[s];
      if (!st.hardware_id || ns != st.hardware_id) continue;  // another robot's
      auto it = answers.find(key(a->header.stamp));
      if (it == answers.end()) {
        ++stray;
        continue;
      }
      Answer& ans = it->second;
      ans.diagnostics++;
      ans.level = st.level;
      ans.message = st.message ? st.message : "";
      for (uint32_t k = 0; k < st.values._length; ++k)
        ans.values[st.values._buffer[k].key] = st.values._buffer[k].value;
      ans.status = ans.values["status"];
    }
  }
  if (n > 0) dds_return_loan(diag_reader, samples, n);
}

// The cloud as a driver lays it out: intensity@0, x@4, y@8, z@12 float32, 16 bytes padding
// (point_step 32), organized in 2 rows of ceil(n/2) (the odd one out a NaN point), row padding 8.
// `packed`: x@0 y@4 z@8 intensity@12, point_step 16, one row (as few bytes as the native path
// sends). The field list keeps the order intensity, x, y, z either way.
struct Cloud {
  std::vector<sensor_msgs_msg_dds__PointField_> fields;
  std::vector<uint8_t> data;
  sensor_msgs_msg_dds__PointCloud2_ msg{};
};

bool g_packed = false;

void make_packed_cloud(const reloc::PointCloud& pc, Cloud& c) {
  static char kI[] = "intensity", kX[] = "x", kY[] = "y", kZ[] = "z";
  c.fields = {{kI, 12, 7, 1}, {kX, 0, 7, 1}, {kY, 4, 7, 1}, {kZ, 8, 7, 1}};
  const uint32_t step = 16, width = static_cast<uint32_t>(pc.size());
  c.data.resize(static_cast<std::size_t>(width) * step);
  for (uint32_t k = 0; k < width; ++k) {
    const float v[4] = {pc.xyz[k].x(), pc.xyz[k].y(), pc.xyz[k].z(), pc.intensity.empty() ? 0.f : pc.intensity[k]};
    std::memcpy(c.data.data() + static_cast<std::size_t>(k) * step, v, sizeof(v));
  }
  c.msg.height = 1;
  c.msg.width = width;
  c.msg.point_step = step;
  c.msg.row_step = width * step;
  c.msg.is_bigendian = false;
  c.msg.is_dense = true;
}

void make_cloud(const reloc::PointCloud& pc, Cloud& c) {
  if (g_packed) return make_packed_cloud(pc, c);
  static char kI[] = "intensity", kX[] = "x", kY[] = "y", kZ[] = "z";
  c.fields = {{kI, 0, 7, 1}, {kX, 4, 7, 1}, {kY, 8, 7, 1}, {kZ, 12, 7, 1}};
  const uint32_t step = 32, width = static_cast<uint32_t>((pc.size() + 1) / 2), row = width * step + 8;
  c.data.assign(static_cast<std::size_t>(row) * 2, 0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (uint32_t k = 0; k < 2 * width; ++k) {
    uint8_t* p = c.data.data() + (k / width) * row + (k % width) * step;
    float v[4] = {0, nan, nan, nan};
    if (k < pc.size()) {
      v[0] = pc.intensity.empty() ? 0.f : pc.intensity[k];
      v[1] = pc.xyz[k].x();
      v[2] = pc.xyz[k].y();
      v[3] = pc.xyz[k].z();
    }
    std::memcpy(p, v, sizeof(v));
  }
  c.msg.height = 2;
  c.msg.width = width;
  c.msg.point_step = step;
  c.msg.row_step = row;
  c.msg.is_bigendian = false;
  c.msg.is_dense = false;
}

void bind(Cloud& c, int32_t sec, uint32_t nsec, char* frame) {
  c.msg.header.stamp.sec = sec;
  c.msg.header.stamp.nanosec = nsec;
  c.msg.header.frame_id = frame;
  c.msg.fields._buffer = c.fields.data();
  c.msg.fields._length = c.msg.fields._maximum = static_cast<uint32_t>(c.fields.size());
  c.msg.fields._release = false;
  c.msg.data._buffer = c.data.data();
  c.msg.data._length = c.msg.data._maximum = static_cast<uint32_t>(c.data.size());
  c.msg.data._release = false;
}

// Blocks on a waitset (the answer readers' data, status changes) between checks of `done`: no
// polling, so a client on a 2-core host takes no CPU from the server's network while it waits.
dds_entity_t g_waitset = 0;

bool wait_until(double timeout_s, const std::function<bool()>& done) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    if (done()) return true;
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(end - Clock::now()).count();
    // Wake on data, else every 50 ms for conditions no reader signals (matching).
    dds_waitset_wait(g_waitset, nullptr, 0, std::min<int64_t>(std::max<int64_t>(left, 0), DDS_MSECS(50)));
  }
  return done();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 8 && !(argc == 9 && (std::strcmp(argv[8], "driver") == 0 || std::strcmp(argv[8], "packed") == 0))) {
    std::fprintf(stderr, "usage: %s DOMAIN NS DATASET_ROOT SEQUENCE MAX_SCANS OUT_FILE TIMEOUT_S [driver|packed]\n",
                 argv[0]);
    return 2;
  }
  g_packed = argc == 9 && std::strcmp(argv[8], "packed") == 0;
  const dds_domainid_t domain = static_cast<dds_domainid_t>(std::atoi(argv[1]));
  const std::string ns = argv[2];
  const double timeout_s = std::atof(argv[7]);
  const reloc::Sequence seq = reloc::load_dataset(argv[3]).sequence(argv[4]);
  const std::size_t scans = std::min<std::size_t>(seq.size(), std::strtoul(argv[5], nullptr, 10));

  const dds_entity_t pp = dds_create_participant(domain, nullptr, nullptr);
  if (pp < 0) {
    std::fprintf(stderr, "dds_create_participant: %s\n", dds_strretcode(pp));
    return 1;
  }
  const dds_entity_t t_pts =
      dds_create_topic(pp, &sensor_msgs_msg_dds__PointCloud2__desc, ("rt/" + ns + "/points").c_str(), nullptr, nullptr);
  const dds_entity_t t_pose = dds_create_topic(pp, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                                               ("rt/" + ns + "/reloc/pose").c_str(), nullptr, nullptr);
  const dds_entity_t t_diag =
      dds_create_topic(pp, &diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics", nullptr, nullptr);
  dds_qos_t* sensor = dds_create_qos();  // rclcpp::SensorDataQoS
  dds_qset_reliability(sensor, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(sensor, DDS_HISTORY_KEEP_LAST, 5);
  dds_qset_durability(sensor, DDS_DURABILITY_VOLATILE);
  dds_qos_t* deflt = dds_create_qos();  // rclcpp default subscription QoS (depth: ours to choose)
  dds_qset_reliability(deflt, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(deflt, DDS_HISTORY_KEEP_LAST, 100);
  dds_qset_durability(deflt, DDS_DURABILITY_VOLATILE);
  const dds_entity_t w_pts = dds_create_writer(pp, t_pts, sensor, nullptr);
  // A second robot-side publisher with ROS 2's default (reliable) QoS: odd scans go through it.
  const dds_entity_t w_rel = dds_create_writer(pp, t_pts, deflt, nullptr);
  const dds_entity_t r_pose = dds_create_reader(pp, t_pose, deflt, nullptr);
  const dds_entity_t r_diag = dds_create_reader(pp, t_diag, deflt, nullptr);
  g_waitset = dds_create_waitset(pp);
  for (const dds_entity_t r : {r_pose, r_diag})
    dds_waitset_attach(g_waitset, dds_create_readcondition(r, DDS_ANY_STATE), r);
  dds_delete_qos(sensor);
  dds_delete_qos(deflt);
  if (t_pts < 0 || t_pose < 0 || t_diag < 0 || w_pts < 0 || w_rel < 0 || r_pose < 0 || r_diag < 0) {
    std::fprintf(stderr, "cannot create Cyclone DDS entities\n");
    return 1;
  }
  // Discovery: the server's PointCloud2 reader, pose writer and diagnostics writer.
  const bool matched = wait_until(timeout_s, [&] {
    dds_publication_matched_status_t pm, pr;
    dds_subscription_matched_status_t s1, s2;
    dds_get_publication_matched_status(w_pts, &pm);
    dds_get_publication_matched_status(w_rel, &pr);
    dds_get_subscription_matched_status(r_pose, &s1);
    dds_get_subscription_matched_status(r_diag, &s2);
    return pm.current_count > 0 && pr.current_count > 0 && s1.current_count > 0 && s2.current_count > 0;
  });
  if (!matched) {
    std::fprintf(stderr, "no match with the server (discovery)\n");
    return 1;
  }
  std::fprintf(stderr, "matched the server\n");

  std::ofstream out(argv[6]);
  int failures = 0;
  static char frame[] = "velodyne";
  double last_rtt_ms = 0;  // first write to the complete answer (pose and diagnostic)
  auto send_and_wait = [&](Cloud& c, int32_t sec, uint32_t nsec, bool want_pose_or_diag,
                           dds_entity_t writer) -> Answer* {
    const auto sent = Clock::now();
    bind(c, sec, nsec, frame);
    builtin_interfaces_msg_dds__Time_ t{sec, nsec};
    Answer& a = answers[key(t)];
    // Best effort: a lost cloud gets no answer; resend after a while (same stamp, so a second
    // answer would show up as a duplicate).
    for (int attempt = 0; attempt < 3 && a.diagnostics == 0; ++attempt) {
      if (dds_write(writer, &c.msg) != DDS_RETCODE_OK) std::fprintf(stderr, "dds_write failed\n");
      wait_until(timeout_s / 3, [&] {
        take_all(r_pose, r_diag, ns);
        return a.diagnostics > 0 && (!want_pose_or_diag || a.values["pose_published"] != "true" || a.poses > 0);
      });
    }
    last_rtt_ms = std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
    // Late duplicates have a moment to show up.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    take_all(r_pose, r_diag, ns);
    return &a;
  };

  for (std::size_t i = 0; i < scans; ++i) {
    Cloud c;
    make_cloud(seq.scan(i), c);
    const int32_t sec = 1700000000 + static_cast<int32_t>(i);
    const uint32_t nsec = 123456789u;
    Answer* a = send_and_wait(c, sec, nsec, true, i % 2 ? w_rel : w_pts);
    const bool published = a->values["pose_published"] == "true";
    if (a->diagnostics != 1) {
      std::fprintf(stderr, "scan %zu: %d diagnostics\n", i, a->diagnostics);
      ++failures;
    }
    if (a->poses != (published ? 1 : 0)) {
      std::fprintf(stderr, "scan %zu: %d poses (published=%d)\n", i, a->poses, published);
      ++failures;
    }
    const auto& p = a->pose.pose.pose;
    const auto ms = [&](const char* key) { return a->values[key].empty() ? "nan" : a->values[key].c_str(); };
    char line[1024];
    std::snprintf(line, sizeof(line),
                  "scan %zu %s %d %d %.9f %.9f %.9f %.12f %.12f %.12f %.12f %s %d %u %.9g %s %.3f %s %s %s %s %s\n", i,
                  a->status.empty() ? "none" : a->status.c_str(), a->level, a->poses, p.position.x, p.position.y,
                  p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w,
                  a->frame.empty() ? "-" : a->frame.c_str(), a->pose.header.stamp.sec, a->pose.header.stamp.nanosec,
                  a->pose.pose.covariance[0], a->values["num_inliers"].c_str(), last_rtt_ms, ms("total_ms"),
                  ms("queue_ms"), ms("voxelize_ms"), ms("network_ms"), ms("solver_ms"));
    out << line;
  }

  // A burst, back to back: the native back-pressure answers what the queue cannot take with
  // 'overloaded' at once; never two answers for one cloud (best effort may lose some clouds).
  {
    const int burst = 6;
    std::vector<Cloud> clouds(burst);
    for (int j = 0; j < burst; ++j) {
      make_cloud(seq.scan(static_cast<std::size_t>(j) % seq.size()), clouds[j]);
      bind(clouds[j], 1750000000 + j, 0, frame);
      answers[key({1750000000 + j, 0})];
    }
    for (int j = 0; j < burst; ++j) dds_write(w_pts, &clouds[j].msg);
    auto count = [&](const char* status) {
      int n = 0;
      for (int j = 0; j < burst; ++j) {
        const Answer& a = answers[key({1750000000 + j, 0})];
        n += status ? (a.diagnostics > 0 && a.status == status) : (a.diagnostics > 0);
      }
      return n;
    };
    wait_until(timeout_s / 3, [&] {
      take_all(r_pose, r_diag, ns);
      return count(nullptr) == burst;
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // stragglers and duplicates
    take_all(r_pose, r_diag, ns);
    int dup = 0;
    for (int j = 0; j < burst; ++j) {
      const Answer& a = answers[key({1750000000 + j, 0})];
      dup += a.diagnostics > 1 || a.poses > 1 || (a.poses == 1 && a.values.at("pose_published") != "true");
    }
    out << "burst sent " << burst << " answered " << count(nullptr) << " overloaded " << count("overloaded")
        << " duplicates " << dup << "\n";
    if (dup) {
      std::fprintf(stderr, "burst: %d clouds answered twice\n", dup);
      ++failures;
    }
  }

  // Malformed clouds: each must get one ERROR diagnostic naming its fault.
  struct Bad {
    const char* name;
    void (*mutate)(Cloud&);
  };
  static char kU[] = "u", kX[] = "x";
  const Bad bad[] = {
      {"missing_z", [](Cloud& c) { c.fields[3].name = kU; }},
      {"short_data", [](Cloud& c) { c.data.resize(c.data.size() / 2); }},
      {"offset_outside_point_step", [](Cloud& c) { c.fields[2].offset = 30; }},
      {"row_step_too_small", [](Cloud& c) { c.msg.row_step = 4; }},
      {"unsupported_datatype", [](Cloud& c) { c.fields[1].datatype = 42; }},
      {"zero_width", [](Cloud& c) { c.msg.width = 0; }},
      {"zero_height", [](Cloud& c) { c.msg.height = 0; }},
      {"count_not_one", [](Cloud& c) { c.fields[1].count = 3; }},
      {"integer_coordinate", [](Cloud& c) { c.fields[2].datatype = 5; }},  // INT32
      {"duplicate_field", [](Cloud& c) { c.fields[0].name = kX; }},  // intensity renamed x
      {"zero_point_step", [](Cloud& c) { c.msg.point_step = 0; }},
      {"too_many_points", [](Cloud& c) { c.msg.width = 100000000; }},
  };
  int k = 0;
  for (const Bad& b : bad) {
    Cloud c;
    make_cloud(seq.scan(0), c);
    b.mutate(c);
    Answer* a = send_and_wait(c, 1800000000 + k++, 0, false, w_pts);
    out << "malformed " << b.name << " " << (a->status.empty() ? "none" : a->status) << " " << int(a->level) << " "
        << a->diagnostics << " " << a->poses << " " << a->message << "\n";
    if (a->diagnostics != 1 || a->poses != 0 || a->level != 2) {
      std::fprintf(stderr, "malformed %s: %d diagnostics, %d poses, level %d\n", b.name, a->diagnostics, a->poses,
                   a->level);
      ++failures;
    }
  }
  if (stray) {
    std::fprintf(stderr, "%d answers for stamps never sent\n", stray);
    ++failures;
  }
  out.close();
  dds_delete(pp);
  std::fprintf(stderr, "done: %zu scans, %d failures\n", scans, failures);
  return failures == 0 ? 0 : 1;
}
