#pragma once
// Bounded multi-producer multi-consumer queue with a fair share per key (a robot): producers never
// block (a full queue or a robot over its share is the back-pressure signal), consumers take what
// arrived together, oldest first, up to a batch size. One robot flooding the server fills at most
// its share; when the queue is full, a robot under its share still gets in, in place of the newest
// request of the robot furthest over its share.
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

namespace reloc::server {

template <typename T>
class FairQueue {
 public:
  struct PushResult {
    // kFull: full, and no other key over its share (more keys than capacity) to make room.
    enum Outcome { kQueued, kOverShare, kFull, kClosed } outcome = kClosed;
    std::size_t held = 0;  // items this key had queued before the push
    std::size_t share = 0;  // its share: capacity / keys with queued items (itself included), >= 1
    std::optional<T> displaced;  // another key's newest item that made room (kQueued only)
  };

  explicit FairQueue(std::size_t capacity) : capacity_(capacity) {}

  // `item` is moved from only when queued.
  PushResult try_push(const std::string& key, T& item) {
    PushResult r;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) return r;
      auto it = held_.find(key);
      r.held = it == held_.end() ? 0 : it->second;
      const std::size_t keys = held_.size() + (r.held == 0 ? 1 : 0);
      r.share = std::max<std::size_t>(1, capacity_ / keys);
      if (r.held >= r.share) {
        r.outcome = PushResult::kOverShare;
        return r;
      }
      // Full with this key under its share: the newest item of the key furthest over the same
      // share goes (one exists unless the share was rounded up to 1).
      if (items_.size() >= capacity_) {
        const auto heaviest = heaviest_key();
        if (heaviest->second <= r.share) {
          r.outcome = PushResult::kFull;
          return r;
        }
        r.displaced = take_newest_of(heaviest->first);
      }
      items_.push_back({key, std::move(item)});
      ++held_[key];
      r.outcome = PushResult::kQueued;
    }
    cv_.notify_one();
    return r;
  }

  // Waits up to `wait` for a first item, then takes up to max_batch of those queued.
  // Empty result: timeout or closed and drained.
  std::vector<T> pop_batch(std::size_t max_batch, std::chrono::milliseconds wait) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, wait, [&] { return closed_ || !items_.empty(); });
    std::vector<T> out;
    while (!items_.empty() && out.size() < max_batch) {
      release(items_.front().key);
      out.push_back(std::move(items_.front().item));
      items_.pop_front();
    }
    return out;
  }

  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  bool closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }
  // Keys with at least one queued item.
  std::size_t active_keys() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return held_.size();
  }
  std::size_t capacity() const { return capacity_; }

 private:
  struct Entry {
    std::string key;
    T item;
  };

  typename std::unordered_map<std::string, std::size_t>::const_iterator heaviest_key() const {
    auto best = held_.begin();
    for (auto it = held_.begin(); it != held_.end(); ++it)
      if (it->second > best->second) best = it;
    return best;
  }
  T take_newest_of(std::string key) {  // a copy: releasing may erase the map entry it came from
    auto it = std::find_if(items_.rbegin(), items_.rend(), [&](const Entry& e) { return e.key == key; });
    T out = std::move(it->item);
    items_.erase(std::next(it).base());
    release(key);
    return out;
  }
  void release(const std::string& key) {
    auto it = held_.find(key);
    if (--it->second == 0) held_.erase(it);
  }

  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Entry> items_;
  std::unordered_map<std::string, std::size_t> held_;  // queued items per key (none: absent)
  bool closed_ = false;
};

}  // namespace reloc::server
