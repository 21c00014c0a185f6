// `reloc_trainer serve`: the DDS front of the job queue. Requests and cancels arrive on their
// topics; every status change is published (keyed by job id, transient-local so late joiners see
// the latest), and a ModelReady event announces each new scene bundle.
#include <CLI/CLI.hpp>
#include <Training.h>
#include <TrainingPubSubTypes.h>

#include <csignal>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include "commands.hpp"
#include "job_queue.hpp"
#include "reloc/dds/participant.hpp"

namespace reloc::trainer {

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
volatile std::sig_atomic_t g_stop = 0;

msg::JobState to_wire(JobStateKind k) {
  switch (k) {
    case JobStateKind::kQueued: return msg::JOB_QUEUED;
    case JobStateKind::kRunning: return msg::JOB_RUNNING;
    case JobStateKind::kDone: return msg::JOB_DONE;
    case JobStateKind::kFailed: return msg::JOB_FAILED;
    case JobStateKind::kCancelled: return msg::JOB_CANCELLED;
  }
  return msg::JOB_FAILED;
}

struct ServeArgs {
  dds::DdsConfig dds;
  std::string data_root, model_root;
  QueueLimits limits;
};

class RequestListener : public fdds::DataReaderListener {
 public:
  explicit RequestListener(std::function<void(fdds::DataReader*)> fn) : fn_(std::move(fn)) {}
  void on_data_available(fdds::DataReader* r) override { fn_(r); }

 private:
  std::function<void(fdds::DataReader*)> fn_;
};

int serve(const ServeArgs& a) {
  namespace fs = std::filesystem;
  using RootName = std::pair<std::string, const char*>;
  for (const auto& [root, what] :
       std::initializer_list<RootName>{{a.data_root, "--data-root"}, {a.model_root, "--model-root"}})
    if (!fs::is_directory(root)) {
      spdlog::error("{} '{}' is not a directory", what, root);
      return 2;
    }
  try {
    dds::Participant part(dds::resolve_dds_config(a.dds), "reloc_trainer");
    auto* status_w =
        part.writer(part.topic<msg::TrainJobStatusPubSubType>(dds::kTrainJobStatusTopic), dds::kStatusWriterQos);
    auto* ready_w = part.writer(part.topic<msg::ModelReadyPubSubType>(dds::kModelReadyTopic), dds::kEventWriterQos);
    std::mutex write_mu;
    auto publish = [&](const JobStatusData& s) {
      msg::TrainJobStatus m;
      m.job_id(s.job_id);
      m.state(to_wire(s.state));
      m.stage(s.stage);
      m.epoch(static_cast<uint32_t>(s.epoch));
      m.epochs(static_cast<uint32_t>(s.epochs));
      m.step(static_cast<uint32_t>(s.step));
      m.steps(static_cast<uint32_t>(s.steps));
      m.loss(static_cast<float>(s.loss));
      m.eta_s(static_cast<float>(s.eta_s));
      m.message(s.message);
      m.output(s.output);
      m.queue_position(static_cast<uint32_t>(s.queue_position));
      std::lock_guard<std::mutex> lock(write_mu);
      status_w->write(&m);
    };
    auto ready = [&](const ModelReadyData& d) {
      msg::ModelReady m;
      m.scene(d.scene);
      m.version(d.version);
      m.path(d.path);
      m.backbone_path(d.backbone_path);
      m.sha256(d.sha256);
      std::lock_guard<std::mutex> lock(write_mu);
      ready_w->write(&m);
      spdlog::info("model ready: scene {} version {} at {}", d.scene, d.version, d.path);
    };
    std::mutex queue_mu;  // listeners vs. shutdown
    auto queue = std::make_unique<JobQueue>(
        ServiceRoots{fs::absolute(a.data_root).string(), fs::absolute(a.model_root).string()}, publish, ready,
        a.limits);

    RequestListener req_l([&](fdds::DataReader* r) {
      msg::TrainJobRequest m;
      fdds::SampleInfo info;
      while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        std::lock_guard<std::mutex> lock(queue_mu);
        if (queue)
          queue->submit(
              {m.job_id(), m.requester(), m.stage(), m.dataset(), m.scene(), m.output_dir(), m.config_json()});
      }
    });
    RequestListener cancel_l([&](fdds::DataReader* r) {
      msg::TrainJobCancel m;
      fdds::SampleInfo info;
      while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
        std::lock_guard<std::mutex> lock(queue_mu);
        if (info.valid_data && queue && !queue->cancel(m.job_id()))
          spdlog::info("cancel for unknown job {}", m.job_id());
      }
    });
    part.reader(part.topic<msg::TrainJobRequestPubSubType>(dds::kTrainJobRequestTopic), dds::kRequestReaderQos, &req_l,
                fdds::StatusMask::data_available());
    part.reader(part.topic<msg::TrainJobCancelPubSubType>(dds::kTrainJobCancelTopic), dds::kEventReaderQos, &cancel_l,
                fdds::StatusMask::data_available());
    std::signal(SIGINT, [](int) { g_stop = 1; });
    std::signal(SIGTERM, [](int) { g_stop = 1; });
    spdlog::info("trainer service on domain {} (data root {}, model root {})", part.config().domain, a.data_root,
                 a.model_root);
    std::cout << "reloc_trainer serve: ready" << std::endl;
    while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    spdlog::info("stopping");
    std::unique_ptr<JobQueue> q;
    {
      std::lock_guard<std::mutex> lock(queue_mu);
      q = std::move(queue);  // listeners now see no queue
    }
    q.reset();  // cancels a running job; its last status still goes out
    part.shutdown();
    return 0;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}

}  // namespace

Command add_serve_command(CLI::App& app) {
  auto a = std::make_shared<ServeArgs>();
  CLI::App* c = app.add_subcommand("serve", "DDS training service: queue jobs, publish status and model-ready");
  dds::add_dds_options(*c, a->dds);
  c->add_option("--data-root", a->data_root, "datasets are resolved under this directory")->required();
  c->add_option("--model-root", a->model_root, "bundles are written under this directory")->required();
  c->add_option("--max-queued-jobs", a->limits.max_queued, "jobs waiting at most; more are refused (failed status)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  c->add_option("--max-queued-per-requester", a->limits.max_queued_per_requester,
                "jobs one requester may have waiting at most")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  return {c, [a] { return serve(*a); }};
}

}  // namespace reloc::trainer
