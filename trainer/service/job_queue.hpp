#pragma once
// The trainer service's core without DDS: turns a request into a JobConfig (paths confined to the
// data/model roots), runs queued jobs one at a time on a worker thread, reports status changes.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "reloc/trainer/job.hpp"

namespace reloc::trainer {

enum class JobStateKind { kQueued, kRunning, kDone, kFailed, kCancelled };

struct JobRequestData {
  std::string job_id, requester, stage, dataset, scene, output_dir, config_json;
};

struct JobStatusData {
  std::string job_id;
  JobStateKind state = JobStateKind::kQueued;
  std::string stage, message, output;
  int epoch = 0, epochs = 0;
  long step = 0, steps = 0;
  double loss = 0, eta_s = 0;
  int queue_position = 0;
};

struct ModelReadyData {
  std::string scene, version, path, backbone_path;
  std::string sha256;  // of the bundle at path: what the servers check before they load it
};

struct ServiceRoots {
  std::string data_root, model_root;
};

// What one service holds at most: a flood of requests is refused with a status, not queued.
struct QueueLimits {
  std::size_t max_queued = 64;  // jobs waiting (the running one not counted)
  std::size_t max_queued_per_requester = 16;  // of those, from one requester
  std::size_t max_finished = 4096;  // finished jobs remembered for stage1_job (oldest dropped)
};

// Resolves `rel` under `root`; throws JobError for empty, absolute or ".."-containing paths.
std::string confined_path(const std::string& root, const std::string& rel, const std::string& what);
// Request -> config (profile defaults <- config_json overrides). Throws JobError with the reason.
// config_json's "stage1_bundle" is confined to the model root like "backbone"; its "stage1_job"
// (a stage-2 job builds on that job's stage-1 bundle) is not a config field: it is taken out and
// returned in `stage1_job` (the queue resolves it when the job starts).
JobConfig config_from_request(const JobRequestData& r, const ServiceRoots& roots, std::string* stage1_job = nullptr);

class JobQueue {
 public:
  using StatusFn = std::function<void(const JobStatusData&)>;
  using ReadyFn = std::function<void(const ModelReadyData&)>;
  JobQueue(ServiceRoots roots, StatusFn on_status, ReadyFn on_ready, QueueLimits limits = {});
  ~JobQueue();  // cancels the running job and joins the worker
  // Validates and queues; a bad request is published as failed right away.
  void submit(const JobRequestData& r);
  // Queued: removed and reported cancelled; running: stops at its next step. False if unknown.
  bool cancel(const std::string& job_id);
  std::size_t pending() const;

 private:
  struct Item {
    JobRequestData req;
    JobConfig cfg;
    std::string stage1_job;  // builds on this job's stage-1 bundle
  };
  struct Finished {
    JobStateKind state;
    std::string stage1_path;  // done and ran stage 1: its bundle
  };
  void worker();
  void publish_positions();  // caller holds mu_
  bool known(const std::string& job_id) const;  // queued, running or finished; caller holds mu_
  // The stage-1 bundle of a finished job; throws JobError naming why there is none.
  std::string stage1_of(const std::string& job_id) const;

  void remember_finished(const std::string& job_id, Finished f);  // caller holds mu_

  ServiceRoots roots_;
  QueueLimits limits_;
  StatusFn on_status_;
  ReadyFn on_ready_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  std::string running_id_;
  std::map<std::string, Finished> finished_;  // since the service started, at most limits_.max_finished
  std::deque<std::string> finished_order_;  // oldest first
  std::atomic<bool> cancel_running_{false};
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace reloc::trainer
