// reloc_client live: Velodyne packets (UDP socket or pcap) -> revolutions -> localize each.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <deque>
#include <utility>

#include "cli.hpp"
#include "reloc/client/velodyne.hpp"
#include "reloc/dds/motion.hpp"

namespace reloc::client::cli {

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

using Clock = std::chrono::steady_clock;

struct LiveState {
  const CommonOptions& o;
  Client& client;
  std::string sequence;
  std::optional<VelodyneModel> model;  // nullopt: from each packet's factory byte
  int max_in_flight;
  bool drop_when_busy;  // a live sensor cannot wait; a pcap can
  OdometryTopic* odometry;  // null: untracked
  std::optional<ScanPose> initial_pose;  // sent with the first tracked revolution
  TrackCsv track_csv;
  RevolutionAssembler assembler;
  std::deque<std::pair<int, std::future<ClientResult>>> flight;
  Summary summary;
  int revolutions = 0, dropped = 0, bad_packets = 0;
  Clock::time_point t0 = Clock::now();

  LiveState(const CommonOptions& o_, Client& c, std::string seq, std::optional<VelodyneModel> m, int in_flight,
            bool drop, OdometryTopic* odo, std::optional<ScanPose> initial, const std::string& track_path)
      : o(o_),
        client(c),
        sequence(std::move(seq)),
        model(m),
        max_in_flight(in_flight),
        drop_when_busy(drop),
        odometry(odo),
        initial_pose(std::move(initial)),
        track_csv(track_path) {}

  void finish_ready(bool wait_all) {
    while (!flight.empty() &&
           (wait_all || flight.front().second.wait_for(std::chrono::seconds(0)) == std::future_status::ready)) {
      auto [idx, fut] = std::move(flight.front());
      flight.pop_front();
      ClientResult r = fut.get();
      summary.add(r);
      const double time = std::chrono::duration<double>(Clock::now() - t0).count();
      ResultRow row = to_row(r, sequence, idx, time);
      if (odometry) use_track_pose(r, row);
      if (!o.out_csv.empty()) append_result_row(o.out_csv, row);
      track_csv.write(r, static_cast<std::size_t>(idx), time);
      spdlog::info("revolution {}: {}{}{} ({:.2f}, {:.2f}, {:.2f}) {} inliers, {:.1f} ms", idx, r.status,
                   r.track ? " track " : "", r.track ? dds::track_status_name(r.track->state()) : "", row.t.x(),
                   row.t.y(), row.t.z(), r.result.solve.num_inliers, r.latency_ms);
    }
  }

  void localize(PointCloud&& rev) {
    const int idx = revolutions++;
    finish_ready(false);
    if (static_cast<int>(flight.size()) >= max_in_flight) {
      if (drop_when_busy) {
        ++dropped;
        return;
      }
      while (static_cast<int>(flight.size()) >= max_in_flight) {
        flight.front().second.wait();
        finish_ready(false);
      }
    }
    ScanOptions so;
    so.raw = o.raw;
    so.voxel_size = o.voxel_size;
    so.stamp = std::chrono::duration<double>(Clock::now() - t0).count();
    if (odometry) {
      so.track = true;
      so.motion = odometry->motion_since_last_scan();  // none: stale odometry, the track restarts
      so.initial_pose = std::exchange(initial_pose, std::nullopt);
    }
    flight.emplace_back(idx, client.localize(rev, o.scene, so));
  }

  void packet(const uint8_t* data, std::size_t size) {
    if (size != kVelodynePacketSize) return;  // position packets (512 B) and noise
    VelodyneModel m = VelodyneModel::kHdl32e;
    if (model)
      m = *model;
    else if (auto guess = velodyne_model_from_product(data[kVelodynePacketSize - 1]))
      m = *guess;
    VelodynePacket p = decode_velodyne_packet(data, size, m);
    if (!p.ok || p.bad_blocks == kVelodyneBlocks) {
      ++bad_packets;
      return;
    }
    if (auto rev = assembler.add(p)) localize(std::move(*rev));
  }
};

}  // namespace

int run_live(const CommonOptions& o, int port, const std::string& pcap, const std::string& model, int max_in_flight,
             const LiveTracking& tracking) {
  std::optional<VelodyneModel> m;
  if (model != "auto") m = parse_velodyne_model(model);
  auto client = connect(o);
  std::unique_ptr<OdometryTopic> odometry;
  if (!tracking.odometry.topic.empty()) odometry = std::make_unique<OdometryTopic>(o.client.dds, tracking.odometry);
  LiveState st(o, *client, pcap.empty() ? "live" : "pcap", m, max_in_flight, pcap.empty(), odometry.get(),
               tracking.initial_pose, tracking.track_csv);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!pcap.empty()) {
    PcapStats ps = read_pcap_udp(pcap, 0, [&](const uint8_t* d, std::size_t n) {
      if (!g_stop) st.packet(d, n);
    });
    spdlog::info("pcap: {} record(s), {} UDP payload(s), {} skipped", ps.records, ps.udp_payloads, ps.skipped);
  } else {
    int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) throw std::runtime_error("cannot create UDP socket");
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    int rcvbuf = 8 << 20;  // a revolution of HDL-32E is ~180 packets; absorb bursts
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof(rcvbuf));
    timeval tv{0, 200000};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
      ::close(fd);
      throw std::runtime_error("cannot bind UDP port " + std::to_string(port));
    }
    spdlog::info("listening for Velodyne packets on UDP {}", port);
    uint8_t buf[2048];
    while (!g_stop) {
      ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
      if (n > 0) st.packet(buf, static_cast<std::size_t>(n));
      st.finish_ready(false);
    }
    ::close(fd);
  }
  if (auto rev = st.assembler.flush(); rev && !g_stop) st.localize(std::move(*rev));
  st.finish_ready(true);
  spdlog::info("{} revolution(s), {} dropped (busy), {} bad packet(s)", st.revolutions, st.dropped, st.bad_packets);
  if (odometry)
    spdlog::info("odometry: {} message(s), {} refused (non-finite or non-unit quaternion)", odometry->messages(),
                 odometry->refused());
  st.summary.print(*client, std::chrono::duration<double>(Clock::now() - st.t0).count());
  return 0;
}

}  // namespace reloc::client::cli
