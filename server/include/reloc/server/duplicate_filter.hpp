#pragma once
// Request ids seen per robot, for STATUS_DUPLICATE. Both dimensions are bounded: the latest
// `ids_per_robot` ids of each robot, and the `max_robots` robots seen most recently (the least
// recently seen one is forgotten when a new one arrives, so a flood of made-up robot ids costs the
// real robots nothing but their place in line).
#include <cstdint>
#include <deque>
#include <list>
#include <mutex>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace reloc::server {

class DuplicateFilter {
 public:
  DuplicateFilter(std::size_t max_robots, std::size_t ids_per_robot);
  // true if (robot, id) was seen before; records it otherwise. Either way the robot becomes the
  // most recently seen one.
  bool seen(const std::string& robot, uint64_t id);
  std::size_t robots() const;

 private:
  struct Robot {
    std::unordered_set<uint64_t> ids;
    std::deque<uint64_t> order;  // oldest first
    std::list<std::string>::iterator recency;  // its node in recency_
  };
  mutable std::mutex mutex_;
  const std::size_t max_robots_, ids_per_robot_;
  std::list<std::string> recency_;  // most recently seen first
  std::unordered_map<std::string, Robot> robots_;
};

}  // namespace reloc::server
