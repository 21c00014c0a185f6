// reloc_load: K robots x R Hz x T s against the servers on a domain. Prints requests sent,
// replies by status, lost (no reply by the timeout), duplicates (a second reply for an id),
// latency p50/p99 and, with --server-pid, the server's RSS over time; --json writes the same.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "reloc/client/client.hpp"
#include "reloc/io/cloud_io.hpp"
#include "reloc/io/log.hpp"

using Clock = std::chrono::steady_clock;

namespace {

long rss_kib(int pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

// A street-like synthetic scan (ground, facades, poles) when no --scan file is given.
reloc::PointCloud synthetic_scan(int n) {
  reloc::PointCloud c;
  unsigned s = 7;
  auto rnd = [&s] {
    s = s * 1664525u + 1013904223u;
    return (s >> 8) / float(1u << 24);
  };
  for (int i = 0; i < n; ++i) {
    const float u = rnd() * 60.f - 30.f;
    switch (i % 3) {
      case 0: c.xyz.emplace_back(u, rnd() * 20.f - 10.f, -1.8f); break;
      case 1: c.xyz.emplace_back(u, 8.f, -1.8f + rnd() * 8.f); break;
      default: c.xyz.emplace_back(u, -9.f, -1.8f + rnd() * 6.f); break;
    }
  }
  return c;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())) - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ReLoc load test: K clients x R Hz x T s against the servers of a DDS domain"};
  int clients = 8, server_pid = 0, points = 20000;
  double rate = 10, seconds = 60, timeout = 10;
  std::string scene = "town", scan_file, json_out, log_level = "warn";
  reloc::dds::DdsConfig dds;
  app.add_option("--clients,-k", clients, "robots (one DDS participant each)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--rate,-r", rate, "requests per second per robot")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 1000.0));
  app.add_option("--seconds,-t", seconds, "duration")->capture_default_str()->check(CLI::Range(0.1, 86400.0));
  app.add_option("--scene", scene, "scene to localize in")->capture_default_str();
  app.add_option("--scan", scan_file, "scan file (PCD/PLY/KITTI .bin); default a synthetic street");
  app.add_option("--points", points, "points of the synthetic scan")->capture_default_str();
  app.add_option("--timeout", timeout, "a request without reply by then is lost")->capture_default_str();
  app.add_option("--server-pid", server_pid, "sample this process's RSS every second");
  app.add_option("--json", json_out, "write the report as JSON");
  app.add_option("--log-level", log_level)->capture_default_str();
  reloc::dds::add_dds_options(app, dds);
  CLI11_PARSE(app, argc, argv);
  reloc::setup_logging(log_level, "reloc_load");
  try {
    const reloc::PointCloud scan = scan_file.empty() ? synthetic_scan(points) : reloc::read_cloud(scan_file);
    std::vector<std::unique_ptr<reloc::client::Client>> robots;
    for (int k = 0; k < clients; ++k) {
      reloc::client::ClientOptions o;
      o.dds = dds;
      o.robot_id = "load_robot_" + std::to_string(k);
      o.timeout_s = timeout;
      // Re-sends would hide losses: a request not answered the first time counts as lost.
      o.retry_interval_s = 0;
      o.max_retries = 0;
      robots.push_back(std::make_unique<reloc::client::Client>(o));
    }
    for (auto& r : robots)
      if (!r->wait_for_scene(scene, 30)) throw std::runtime_error("no server declared scene '" + scene + "' in 30 s");

    std::mutex mutex;
    std::map<std::string, uint64_t> statuses;
    std::vector<double> latencies;
    std::atomic<uint64_t> sent{0};
    std::vector<std::pair<double, long>> rss;
    std::atomic<bool> running{true};
    const auto t0 = Clock::now();
    std::thread sampler([&] {
      while (running && server_pid > 0) {
        rss.emplace_back(std::chrono::duration<double>(Clock::now() - t0).count(), rss_kib(server_pid));
        for (int i = 0; i < 50 && running; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
    std::vector<std::thread> threads;
    for (auto& robot : robots) {
      threads.emplace_back([&, c = robot.get()] {
        std::deque<std::future<reloc::client::ClientResult>> flight;
        auto collect = [&](bool all) {
          while (!flight.empty() &&
                 (all || flight.front().wait_for(std::chrono::seconds(0)) == std::future_status::ready)) {
            auto r = flight.front().get();
            flight.pop_front();
            std::lock_guard<std::mutex> lock(mutex);
            ++statuses[r.status];
            if (r.replied) latencies.push_back(r.latency_ms);
          }
        };
        const auto period = std::chrono::duration<double>(1.0 / rate);
        const auto n = static_cast<long>(std::floor(seconds * rate));
        for (long i = 0; i < n; ++i) {
          std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(period * i));
          flight.push_back(c->localize(scan, scene));
          ++sent;
          collect(false);
        }
        collect(true);
      });
    }
    for (auto& t : threads) t.join();
    running = false;
    sampler.join();
    uint64_t dup = 0, foreign = 0;
    for (auto& r : robots) {
      dup += r->unmatched_replies();
      foreign += r->foreign_replies();
    }
    nlohmann::json rep;
    rep["clients"] = clients;
    rep["rate_hz"] = rate;
    rep["seconds"] = seconds;
    rep["sent"] = sent.load();
    rep["statuses"] = statuses;
    uint64_t replied = 0;
    for (const auto& [s, n] : statuses)
      if (s != "timeout" && s != "send_failed" && s != "cancelled") replied += n;
    rep["replied"] = replied;
    rep["lost"] = sent.load() - replied;
    rep["duplicates"] = dup;
    rep["foreign_replies"] = foreign;
    rep["latency_ms"] = {
        {"p50", percentile(latencies, 0.5)}, {"p99", percentile(latencies, 0.99)}, {"max", percentile(latencies, 1.0)}};
    rep["wall_s"] = std::chrono::duration<double>(Clock::now() - t0).count();
    nlohmann::json r = nlohmann::json::array();
    for (const auto& [t, k] : rss) r.push_back({std::round(t * 10) / 10, k});
    rep["server_rss_kib"] = r;
    std::printf("%s\n", rep.dump().c_str());
    if (!json_out.empty()) std::ofstream(json_out) << rep.dump(2) << "\n";
    return (rep["lost"].get<uint64_t>() == 0 && dup == 0 && foreign == 0) ? 0 : 1;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 2;
  }
}
