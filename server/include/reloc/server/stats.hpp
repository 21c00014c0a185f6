#pragma once
// Server counters for the heartbeat: totals per status, request rate, latency percentiles over
// a sliding window of the latest replies.
#include <chrono>
#include <cstdint>
#include <mutex>
#include <vector>

#include <Localization.h>

namespace reloc::server {

struct StatsSnapshot {
  uint64_t requests_total = 0, errors_total = 0, overloaded_total = 0;
  double requests_per_s = 0;
  float latency_p50_ms = 0, latency_p99_ms = 0;
};

class ServerStats {
 public:
  explicit ServerStats(std::size_t window = 2048) : window_(window) {}
  // One reply sent: its status and request latency (receive -> reply).
  void record(msg::ReplyStatus status, double latency_ms);
  // Rate is computed since the previous snapshot.
  StatsSnapshot snapshot();
  uint64_t count(msg::ReplyStatus status) const;

 private:
  mutable std::mutex mutex_;
  std::size_t window_;
  std::vector<float> latencies_;  // ring buffer
  std::size_t next_ = 0;
  uint64_t per_status_[8] = {};
  uint64_t total_ = 0, last_total_ = 0;
  std::chrono::steady_clock::time_point last_time_ = std::chrono::steady_clock::now();
};

}  // namespace reloc::server
