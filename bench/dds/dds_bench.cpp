// DDS round-trip overhead of the localization topics: a ping client (reloc_client_lib) sends
// ScanRequests of N points to an echo process that answers each with a PoseReply and no compute.
//   reloc_dds_bench                      # both roles, sizes 10k,30k,120k, profiles shm,udp
//   reloc_dds_bench --role echo --domain 7 --dds-profile udp   # the echo side alone
#include <CLI/CLI.hpp>
#include <LocalizationPubSubTypes.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <random>
#include <sstream>
#include <thread>

#include "reloc/client/client.hpp"
#include "reloc/io/log.hpp"

using namespace reloc;
namespace fdds = eprosima::fastdds::dds;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

struct Echo : fdds::DataReaderListener {
  fdds::DataWriter* writer = nullptr;
  std::atomic<uint64_t> count{0};
  void on_data_available(fdds::DataReader* r) override {
    msg::ScanRequest req;
    fdds::SampleInfo info;
    while (r->take_next_sample(&req, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      msg::PoseReply rep;
      rep.robot_id(req.robot_id());
      rep.request_id(req.request_id());
      rep.status(msg::STATUS_OK);
      rep.scene(req.scene());
      rep.server_id("echo");
      rep.num_points(req.num_points());
      rep.orientation({0, 0, 0, 1});
      writer->write(&rep);
      ++count;
    }
  }
};

int run_echo(const reloc::dds::DdsConfig& cfg) {
  reloc::dds::Participant p(cfg, "reloc_dds_bench/echo");
  Echo echo;
  auto* req_t = p.topic<msg::ScanRequestPubSubType>(reloc::dds::kScanRequestTopic);
  auto* rep_t = p.topic<msg::PoseReplyPubSubType>(reloc::dds::kPoseReplyTopic);
  echo.writer = p.writer(rep_t, reloc::dds::kReplyWriterQos);
  p.reader(req_t, reloc::dds::kRequestReaderQos, &echo, fdds::StatusMask::data_available());
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  p.shutdown();
  spdlog::info("echo answered {} request(s)", echo.count.load());
  return 0;
}

struct Row {
  std::string profile;
  int points;
  std::size_t bytes;
  double median, p90, p99, mean;
  int n, failed;
};

double pct(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))];
}

std::vector<Row> run_ping(const reloc::dds::DdsConfig& cfg, const std::vector<int>& sizes, int iters, int warmup) {
  client::ClientOptions co;
  co.dds = cfg;
  co.robot_id = "bench";
  co.timeout_s = 5;
  client::Client c(co);
  if (!c.wait_for_server(15)) throw std::runtime_error("echo side never matched");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // let the reply route match too
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  std::vector<Row> rows;
  for (int n : sizes) {
    msg::ScanRequest req;
    req.scene("bench");
    req.layout(msg::LAYOUT_XYZ_F32);
    req.num_points(static_cast<uint32_t>(n));
    req.points().resize(static_cast<std::size_t>(n) * 3);
    for (auto& f : req.points()) f = u(rng);
    std::vector<double> lat;
    int failed = 0;
    for (int i = 0; i < warmup + iters; ++i) {
      client::ClientResult r = c.send(req).get();
      if (!r.replied) {
        ++failed;
        continue;
      }
      if (i >= warmup) lat.push_back(r.latency_ms);
    }
    if (lat.empty()) throw std::runtime_error("no replies at " + std::to_string(n) + " points");
    double mean = 0;
    for (double v : lat) mean += v;
    mean /= lat.size();
    rows.push_back({cfg.profile, n, static_cast<std::size_t>(n) * 12, pct(lat, 0.5), pct(lat, 0.9), pct(lat, 0.99),
                    mean, static_cast<int>(lat.size()), failed});
    spdlog::info("{} {} points: median {:.3f} ms p99 {:.3f} ms ({} failed)", cfg.profile, n, rows.back().median,
                 rows.back().p99, failed);
  }
  return rows;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');)
    if (!t.empty()) out.push_back(t);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DDS round-trip overhead of ScanRequest -> PoseReply (no compute)"};
  reloc::dds::DdsConfig cfg;
  cfg.domain = 150;
  std::string role = "both", profiles = "shm,udp", sizes_s = "10000,30000,120000", log_level;
  int iters = 200, warmup = 20;
  app.add_option("--role", role, "both | echo | ping")->capture_default_str();
  app.add_option("--profiles", profiles, "profiles to measure (role both)")->capture_default_str();
  app.add_option("--sizes", sizes_s, "points per scan (XYZ float32, 12 bytes each)")->capture_default_str();
  app.add_option("--iterations", iters, "timed round trips per size")->capture_default_str();
  app.add_option("--warmup", warmup, "untimed round trips first")->capture_default_str();
  app.add_option("--log-level", log_level, "log level");
  reloc::dds::add_dds_options(app, cfg);
  CLI11_PARSE(app, argc, argv);
  setup_logging(log_level, "reloc_dds_bench");
  try {
    if (role == "echo") return run_echo(cfg);
    std::vector<int> sizes;
    for (const auto& s : split(sizes_s)) sizes.push_back(std::stoi(s));
    std::vector<Row> rows;
    if (role == "ping") {
      rows = run_ping(cfg, sizes, iters, warmup);
    } else {
      for (const auto& prof : split(profiles)) {
        reloc::dds::DdsConfig pc = cfg;
        pc.profile = prof;
        pid_t child = fork();
        if (child == 0) {
          std::string dom = std::to_string(pc.domain);
          std::vector<std::string> args = {argv[0], "--role", "echo", "--domain", dom, "--dds-profile", prof};
          if (!cfg.profiles_file.empty()) {
            args.push_back("--dds-profiles-file");
            args.push_back(cfg.profiles_file);
          }
          std::vector<char*> cargs;
          for (auto& a : args) cargs.push_back(a.data());
          cargs.push_back(nullptr);
          execv("/proc/self/exe", cargs.data());
          _exit(127);
        }
        try {
          auto r = run_ping(pc, sizes, iters, warmup);
          rows.insert(rows.end(), r.begin(), r.end());
        } catch (...) {
          kill(child, SIGTERM);
          waitpid(child, nullptr, 0);
          throw;
        }
        kill(child, SIGTERM);
        waitpid(child, nullptr, 0);
      }
    }
    std::printf("| profile | points | request bytes | median ms | p90 ms | p99 ms | mean ms | n | failed |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& r : rows)
      std::printf("| %s | %d | %zu | %.3f | %.3f | %.3f | %.3f | %d | %d |\n", r.profile.c_str(), r.points, r.bytes,
                  r.median, r.p90, r.p99, r.mean, r.n, r.failed);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
