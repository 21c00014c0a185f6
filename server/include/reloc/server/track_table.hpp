#pragma once
// Per-robot tracks of the localization service (issue #16). A robot that sends MotionHints gets a
// PoseTracker here, fed its requests in order: begin() predicts with the hint's motion and hands
// the solver the prediction as a prior, finish() corrects with the scan's pose. Bounded both ways:
// at most `max_robots` tracks (a new robot drops the least recently seen one), and a track idle
// for `max_idle_s` expires (the robot went silent; its next scan starts from nothing).
//
// A robot's hints wait here (the latest `hints_per_robot`) until its scan is localized. The hints
// of requests that were never localized (refused as overloaded, lost) still hold motion: the next
// scan's motion is chained over them, so a refused request does not break the track.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

#include "reloc/core/pose_tracker.hpp"
#include "reloc/dds/motion.hpp"

namespace reloc::server {

struct TrackTableParams {
  std::size_t max_robots = 256;  // tracks kept; the least recently seen robot is dropped beyond
  double max_idle_s = 30.0;  // a track with no hint or scan for this long expires
  std::size_t hints_per_robot = 64;  // hints waiting for their scan, per robot (oldest dropped)
  // Hints and scans travel on separate topics: a scan of a robot that sends hints waits this long
  // for its own before it is served alone (untracked).
  double hint_wait_s = 0.05;
  TrackerParams tracker;
  std::string validate() const;  // empty when valid, else the bad field
};

class TrackTable {
 public:
  using Clock = std::chrono::steady_clock;
  struct Entry;

  // One request's pass through its robot's track, from begin() to finish(). Holds the robot's
  // track (other requests of that robot wait) until finished or destroyed.
  struct Step {
    bool tracked = false;  // the request had a hint: answer a TrackReply
    std::string error;  // the hint was refused: answer bad_input, the track is untouched
    std::optional<PosePrior> prior;  // the prediction, for the solver
    bool motion_used = false;  // the prediction came from the hint's motion (chained or not)
    std::string robot;
    uint64_t request_id = 0;
    std::shared_ptr<Entry> entry;
    std::unique_lock<std::mutex> lock;  // entry->busy
  };

  explicit TrackTable(TrackTableParams params);  // throws std::invalid_argument
  ~TrackTable();

  // A hint arrived (the DDS thread); a refused one is kept with its error for its request.
  void add_hint(const std::string& robot, uint64_t request_id, dds::MotionCheck hint, Clock::time_point now);
  // Whether the robot has a track entry (it sent a hint that has not expired).
  bool knows(const std::string& robot) const;
  // Finds the request's hint (waiting up to hint_wait_s when the robot sends hints), holds the
  // robot's track and predicts. Without a hint the step is untracked: the scan is served alone.
  Step begin(const std::string& robot, uint64_t request_id, const std::string& scene, Clock::time_point now);
  // The scan's pose (none: the scan gave none, or localization failed) into the track.
  TrackUpdate finish(Step& step, const std::optional<ScanPose>& scan, Clock::time_point now);
  std::size_t robots() const;

 private:
  void touch(const std::string& robot, Entry& entry, Clock::time_point now);  // with mutex_ held
  void expire(Clock::time_point now);  // with mutex_ held

  const TrackTableParams params_;
  mutable std::mutex mutex_;
  std::condition_variable hint_arrived_;
  std::list<std::string> recency_;  // most recently seen first
  std::unordered_map<std::string, std::shared_ptr<Entry>> robots_;
};

}  // namespace reloc::server
