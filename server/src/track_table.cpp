#include "reloc/server/track_table.hpp"

#include <stdexcept>

namespace reloc::server {

struct TrackTable::Entry {
  std::mutex busy;  // held by the Step being localized; before mutex_ when both are taken
  // Under busy:
  PoseTracker tracker;
  std::string scene;
  uint64_t last_request = 0;  // the latest request fed to the tracker (0: none)
  // Under the table's mutex_:
  std::map<uint64_t, dds::MotionCheck> hints;  // by request id
  std::deque<uint64_t> hint_order;  // arrival order, oldest first
  Clock::time_point last_seen;
  std::list<std::string>::iterator recency;
  explicit Entry(const TrackerParams& p) : tracker(p) {}
};

std::string TrackTableParams::validate() const {
  if (max_robots == 0) return "max_robots must be > 0";
  if (!(max_idle_s > 0)) return "max_idle_s must be > 0";
  if (hints_per_robot == 0) return "hints_per_robot must be > 0";
  if (!(hint_wait_s >= 0)) return "hint_wait_s must be >= 0";
  return tracker.validate();
}

TrackTable::TrackTable(TrackTableParams params) : params_(std::move(params)) {
  if (const std::string bad = params_.validate(); !bad.empty()) throw std::invalid_argument("track table: " + bad);
}
TrackTable::~TrackTable() = default;

void TrackTable::touch(const std::string& robot, Entry& e, Clock::time_point now) {
  e.last_seen = now;
  recency_.erase(e.recency);
  recency_.push_front(robot);
  e.recency = recency_.begin();
}

void TrackTable::expire(Clock::time_point now) {
  const auto idle = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(params_.max_idle_s));
  while (!recency_.empty()) {
    const auto it = robots_.find(recency_.back());
    if (now - it->second->last_seen < idle) break;
    robots_.erase(it);
    recency_.pop_back();
  }
}

void TrackTable::add_hint(const std::string& robot, uint64_t request_id, dds::MotionCheck hint, Clock::time_point now) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    expire(now);
    auto it = robots_.find(robot);
    if (it == robots_.end()) {
      if (robots_.size() >= params_.max_robots) {
        robots_.erase(recency_.back());
        recency_.pop_back();
      }
      auto entry = std::make_shared<Entry>(params_.tracker);
      recency_.push_front(robot);
      entry->recency = recency_.begin();
      it = robots_.emplace(robot, std::move(entry)).first;
    }
    Entry& e = *it->second;
    if (e.hints.count(request_id) == 0) e.hint_order.push_back(request_id);  // a re-sent hint replaces its first
    e.hints[request_id] = std::move(hint);
    while (e.hint_order.size() > params_.hints_per_robot) {
      e.hints.erase(e.hint_order.front());
      e.hint_order.pop_front();
    }
    touch(robot, e, now);
  }
  hint_arrived_.notify_all();
}

bool TrackTable::knows(const std::string& robot) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return robots_.count(robot) > 0;
}

std::size_t TrackTable::robots() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return robots_.size();
}

namespace {
// Removes and returns the hint of `id` (mutex_ held).
std::optional<dds::MotionCheck> take_hint(std::map<uint64_t, dds::MotionCheck>& hints, std::deque<uint64_t>& order,
                                          uint64_t id) {
  const auto it = hints.find(id);
  if (it == hints.end()) return std::nullopt;
  dds::MotionCheck h = std::move(it->second);
  hints.erase(it);
  for (auto o = order.begin(); o != order.end(); ++o)
    if (*o == id) {
      order.erase(o);
      break;
    }
  return h;
}
}  // namespace

TrackTable::Step TrackTable::begin(const std::string& robot, uint64_t request_id, const std::string& scene,
                                   Clock::time_point now) {
  Step step;
  step.robot = robot;
  step.request_id = request_id;
  std::optional<dds::MotionCheck> hint;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto it = robots_.find(robot);
    if (it == robots_.end()) return step;  // a robot that sends no hints: served alone
    std::shared_ptr<Entry> entry = it->second;
    const auto wait = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(params_.hint_wait_s));
    hint_arrived_.wait_for(lock, wait, [&] { return entry->hints.count(request_id) > 0; });
    hint = take_hint(entry->hints, entry->hint_order, request_id);
    if (!hint) return step;  // no hint for this scan (yet): served alone, the track untouched
    step.entry = std::move(entry);
  }
  step.tracked = true;
  if (!hint->input) {
    step.error = "motion hint refused: " + hint->error;
    return step;
  }
  step.lock = std::unique_lock<std::mutex>(step.entry->busy);
  Entry& e = *step.entry;
  const dds::MotionInput& in = *hint->input;
  if (e.scene != scene) {  // another mapped area: the old track means nothing here
    e.tracker.reset();
    e.scene = scene;
  }
  if (in.initial_pose) {
    e.tracker.reset();
    e.tracker.set_pose(*in.initial_pose);
  } else {
    // The motion since the track's latest scan: this hint's, chained backwards over the hints of
    // requests that never reached the tracker, until it starts at the track's latest request.
    std::optional<OdometryStep> motion = in.motion;
    uint64_t since = in.since_request_id;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (std::size_t hops = 0; motion && since != e.last_request && hops < params_.hints_per_robot; ++hops) {
        const auto before = take_hint(e.hints, e.hint_order, since);
        if (!before || !before->input || !before->input->motion) {
          motion.reset();  // a gap: the motion since the track's scan is unknown
          break;
        }
        motion = compose_odometry(*before->input->motion, *motion);
        since = before->input->since_request_id;
      }
    }
    if (motion && (since != e.last_request || e.last_request == 0)) motion.reset();
    step.motion_used = motion.has_value() && e.tracker.tracking();
    e.tracker.predict(motion);  // none: the track starts again from this scan
  }
  step.prior = e.tracker.prior();
  return step;
}

TrackUpdate TrackTable::finish(Step& step, const std::optional<ScanPose>& scan, Clock::time_point now) {
  if (!step.tracked || !step.lock.owns_lock()) throw std::logic_error("track step not begun");
  Entry& e = *step.entry;
  const TrackUpdate u = e.tracker.correct(scan);
  e.last_request = step.request_id;
  step.lock.unlock();
  std::lock_guard<std::mutex> lock(mutex_);
  if (const auto it = robots_.find(step.robot); it != robots_.end() && it->second == step.entry)
    touch(step.robot, e, now);
  return u;
}

}  // namespace reloc::server
