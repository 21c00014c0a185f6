#pragma once
// A 5 Hz stream of one scan through a Client, collecting each request's send time and result as it
// resolves (fault_test.cpp, netem_test.cpp). One worker on a shared 2-core machine does not keep up
// with 10 Hz (the queue fills and 'overloaded' replies follow): that is not the fault under test.
#include <chrono>
#include <deque>
#include <future>
#include <thread>
#include <utility>
#include <vector>

#include "reloc/client/client.hpp"

namespace reloc::test {

class RequestStream {
 public:
  using Clock = std::chrono::steady_clock;
  RequestStream(client::Client& c, PointCloud scan, std::string scene)
      : client_(c), scan_(std::move(scan)), scene_(std::move(scene)) {}

  // Sends for `seconds`, collecting what resolved meanwhile.
  void pump(double seconds) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end) {
      sent_.push_back({Clock::now(), client_.localize(scan_, scene_)});
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      while (!sent_.empty() && sent_.front().fut.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
        done.emplace_back(sent_.front().at, sent_.front().fut.get());
        sent_.pop_front();
      }
    }
  }
  // Waits for every request still pending (each future resolves: a reply or its time-out).
  void finish() {
    for (auto& s : sent_) done.emplace_back(s.at, s.fut.get());
    sent_.clear();
  }
  std::size_t pending() const { return sent_.size(); }

  std::vector<std::pair<Clock::time_point, client::ClientResult>> done;  // (sent at, result)

 private:
  struct Sent {
    Clock::time_point at;
    std::future<client::ClientResult> fut;
  };
  client::Client& client_;
  PointCloud scan_;
  std::string scene_;
  std::deque<Sent> sent_;
};

}  // namespace reloc::test
