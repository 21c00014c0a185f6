#include "reloc/server/stats.hpp"

#include <algorithm>

namespace reloc::server {

void ServerStats::record(msg::ReplyStatus status, double latency_ms) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto s = static_cast<std::size_t>(status);
  if (s < 8) ++per_status_[s];
  ++total_;
  // Only answered work says something about latency; rejections are immediate.
  if (status == msg::STATUS_OK || status == msg::STATUS_LOW_CONFIDENCE) {
    if (latencies_.size() < window_)
      latencies_.push_back(static_cast<float>(latency_ms));
    else
      latencies_[next_] = static_cast<float>(latency_ms);
    next_ = (next_ + 1) % window_;
  }
}

uint64_t ServerStats::count(msg::ReplyStatus status) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto s = static_cast<std::size_t>(status);
  return s < 8 ? per_status_[s] : 0;
}

StatsSnapshot ServerStats::snapshot() {
  std::lock_guard<std::mutex> lock(mutex_);
  StatsSnapshot out;
  out.requests_total = total_;
  out.overloaded_total = per_status_[msg::STATUS_OVERLOADED];
  out.errors_total = per_status_[msg::STATUS_BAD_INPUT] + per_status_[msg::STATUS_UNKNOWN_SCENE] +
                     per_status_[msg::STATUS_INTERNAL] + per_status_[msg::STATUS_DUPLICATE];
  const auto now = std::chrono::steady_clock::now();
  const double dt = std::chrono::duration<double>(now - last_time_).count();
  if (dt > 0) out.requests_per_s = static_cast<double>(total_ - last_total_) / dt;
  last_total_ = total_;
  last_time_ = now;
  if (!latencies_.empty()) {
    std::vector<float> v = latencies_;
    auto pct = [&](double p) {
      const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
      std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
      return v[k];
    };
    out.latency_p50_ms = pct(0.5);
    out.latency_p99_ms = pct(0.99);
  }
  return out;
}

}  // namespace reloc::server
