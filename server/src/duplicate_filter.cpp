#include "reloc/server/duplicate_filter.hpp"

#include <algorithm>

namespace reloc::server {

DuplicateFilter::DuplicateFilter(std::size_t max_robots, std::size_t ids_per_robot)
    : max_robots_(std::max<std::size_t>(1, max_robots)), ids_per_robot_(std::max<std::size_t>(1, ids_per_robot)) {}

bool DuplicateFilter::seen(const std::string& robot, uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = robots_.find(robot);
  if (it == robots_.end()) {
    if (robots_.size() >= max_robots_) {
      robots_.erase(recency_.back());
      recency_.pop_back();
    }
    recency_.push_front(robot);
    it = robots_.emplace(robot, Robot{}).first;
    it->second.recency = recency_.begin();
  } else {
    recency_.splice(recency_.begin(), recency_, it->second.recency);
  }
  Robot& r = it->second;
  if (!r.ids.insert(id).second) return true;
  r.order.push_back(id);
  if (r.order.size() > ids_per_robot_) {
    r.ids.erase(r.order.front());
    r.order.pop_front();
  }
  return false;
}

std::size_t DuplicateFilter::robots() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return robots_.size();
}

}  // namespace reloc::server
