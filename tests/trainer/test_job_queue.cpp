// The trainer service's queue without DDS: while one job runs, waiting jobs are capped in all and
// per requester; a request over a cap gets a failed status that says why, and the jobs already
// queued stay (a re-delivered request is not counted twice).
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>

#include "job_queue.hpp"
#include "synthetic_scene.hpp"
#include "test_util.hpp"

namespace reloc::trainer {
namespace {

class Statuses {
 public:
  void on(const JobStatusData& s) {
    std::lock_guard<std::mutex> lock(mu_);
    last_[s.job_id] = s;
    cv_.notify_all();
  }
  // The job's latest status once it is `state` (false after the timeout).
  bool wait(const std::string& id, JobStateKind state, JobStatusData* out = nullptr) {
    std::unique_lock<std::mutex> lock(mu_);
    const bool ok = cv_.wait_for(lock, std::chrono::seconds(60), [&] {
      const auto it = last_.find(id);
      return it != last_.end() && it->second.state == state;
    });
    if (ok && out) *out = last_.at(id);
    return ok;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, JobStatusData> last_;
};

TEST(TrainerJobQueue, RefusesWhatIsOverTheCapsAndKeepsWhatItQueued) {
  test::TempDir tmp("job-queue");
  test::write_synthetic_dataset(tmp.str("data/town"), 41, 1, 6);
  Statuses st;
  QueueLimits limits;
  limits.max_queued = 3;
  limits.max_queued_per_requester = 2;
  JobQueue q(
      {tmp.str("data"), tmp.str("models")}, [&](const JobStatusData& s) { st.on(s); }, [](const ModelReadyData&) {},
      limits);
  // A stage-0 job long enough to hold the worker while the test queues behind it (cancelled by
  // the queue's destructor).
  q.submit({"long", "ops", "0", "town", "town", "", R"({"profile": "tiny", "stage0": {"epochs": 100000}})"});
  ASSERT_TRUE(st.wait("long", JobStateKind::kRunning));

  const std::string job = R"({"profile": "tiny"})";
  q.submit({"a1", "robot-a", "1", "town", "town", "", job});
  q.submit({"a2", "robot-a", "1", "town", "town", "", job});
  q.submit({"a2", "robot-a", "1", "town", "town", "", job});  // re-delivered: ignored, not refused
  JobStatusData s;
  ASSERT_TRUE(st.wait("a2", JobStateKind::kQueued, &s));
  EXPECT_EQ(s.queue_position, 3);
  q.submit({"a3", "robot-a", "1", "town", "town", "", job});
  ASSERT_TRUE(st.wait("a3", JobStateKind::kFailed, &s));
  EXPECT_NE(s.message.find("requester 'robot-a' has 2 jobs waiting"), std::string::npos) << s.message;

  q.submit({"b1", "robot-b", "1", "town", "town", "", job});  // another requester still gets in
  ASSERT_TRUE(st.wait("b1", JobStateKind::kQueued));
  q.submit({"b2", "robot-b", "1", "town", "town", "", job});
  ASSERT_TRUE(st.wait("b2", JobStateKind::kFailed, &s));
  EXPECT_NE(s.message.find("the queue is full (3 jobs waiting)"), std::string::npos) << s.message;
  EXPECT_EQ(q.pending(), 4u);  // the running job and a1, a2, b1

  EXPECT_TRUE(q.cancel("a1"));  // room again
  q.submit({"b2", "robot-b", "1", "town", "town", "", job});
  EXPECT_TRUE(st.wait("b2", JobStateKind::kQueued));
  EXPECT_EQ(q.pending(), 4u);
}

}  // namespace
}  // namespace reloc::trainer
