// `reloc_trainer submit`: sends one TrainJobRequest and follows its TrainJobStatus with a progress
// bar until the job ends. Exit: 0 done, 1 failed, 130 cancelled (Ctrl-C sends a cancel), 4 no
// service answered.
#include <CLI/CLI.hpp>
#include <Training.h>
#include <TrainingPubSubTypes.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <iostream>
#include <memory>
#include <random>
#include <sstream>
#include <thread>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <spdlog/spdlog.h>

#include "commands.hpp"
#include "reloc/io/config.hpp"
#include "reloc/io/progress.hpp"
#include "reloc/dds/participant.hpp"

namespace reloc::trainer {

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
volatile std::sig_atomic_t g_interrupt = 0;

struct SubmitArgs {
  dds::DdsConfig dds;
  std::string job_id, stage = "all", dataset, scene, output_dir, config_json, config_file, requester;
  std::string from_job, stage1_bundle;  // stage 2: what it builds on (config_json's stage1_job / stage1_bundle)
  double wait_s = 15, timeout_s = 0;
  bool no_progress = false;
};

const char* state_name(msg::JobState s) {
  switch (s) {
    case msg::JOB_QUEUED: return "queued";
    case msg::JOB_RUNNING: return "running";
    case msg::JOB_DONE: return "done";
    case msg::JOB_FAILED: return "failed";
    case msg::JOB_CANCELLED: return "cancelled";
  }
  return "?";
}

int submit(SubmitArgs a) {
  if (a.dataset.empty()) {
    spdlog::error("--dataset is required");
    return 2;
  }
  if (!a.config_file.empty()) {
    try {
      a.config_json = load_json_file(a.config_file).dump();
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 2;
    }
  }
  if (!a.from_job.empty() || !a.stage1_bundle.empty()) {
    if (a.stage != "2") {
      spdlog::error("--from-job and --stage1-bundle are for --stage 2 jobs");
      return 2;
    }
    try {
      nlohmann::json ov =
          a.config_json.empty() ? nlohmann::json::object() : parse_json_text(a.config_json, "--config-json");
      if (!ov.is_object()) throw std::invalid_argument("--config-json must be a JSON object");
      if (!a.from_job.empty()) ov["stage1_job"] = a.from_job;
      if (!a.stage1_bundle.empty()) ov["stage1_bundle"] = a.stage1_bundle;
      a.config_json = ov.dump();
    } catch (const std::exception& e) {
      spdlog::error("{}", e.what());
      return 2;
    }
  }
  if (a.job_id.empty()) {
    std::random_device rd;
    std::ostringstream s;
    s << (a.scene.empty() ? "job" : a.scene) << "-" << std::hex << rd() << rd();
    a.job_id = s.str();
  }
  try {
    dds::Participant part(dds::resolve_dds_config(a.dds), "reloc_trainer_submit");
    auto* req_w =
        part.writer(part.topic<msg::TrainJobRequestPubSubType>(dds::kTrainJobRequestTopic), dds::kRequestWriterQos);
    auto* cancel_w =
        part.writer(part.topic<msg::TrainJobCancelPubSubType>(dds::kTrainJobCancelTopic), dds::kEventWriterQos);
    auto* status_r =
        part.reader(part.topic<msg::TrainJobStatusPubSubType>(dds::kTrainJobStatusTopic), dds::kStatusReaderQos);
    // Requests are volatile: wait until a service's reader is matched before writing.
    const auto t0 = std::chrono::steady_clock::now();
    fdds::PublicationMatchedStatus pm;
    while (true) {
      req_w->get_publication_matched_status(pm);
      if (pm.current_count > 0) break;
      if (std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(a.wait_s)) {
        spdlog::error("no trainer service on domain {} after {} s", part.config().domain, a.wait_s);
        return 4;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    msg::TrainJobRequest req;
    req.job_id(a.job_id);
    req.requester(a.requester.empty() ? std::string(getenv("USER") ? getenv("USER") : "unknown") : a.requester);
    req.stage(a.stage);
    req.dataset(a.dataset);
    req.scene(a.scene);
    req.output_dir(a.output_dir);
    req.config_json(a.config_json);
    req_w->write(&req);
    spdlog::info("submitted job {}", a.job_id);
    std::signal(SIGINT, [](int) { g_interrupt = 1; });

    std::unique_ptr<ProgressBar> bar;
    std::string bar_key;
    bool cancel_sent = false;
    while (true) {
      if (g_interrupt && !cancel_sent) {
        msg::TrainJobCancel c;
        c.job_id(a.job_id);
        cancel_w->write(&c);
        cancel_sent = true;
        spdlog::warn("cancel sent for job {}", a.job_id);
      }
      if (a.timeout_s > 0 && std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(a.timeout_s)) {
        spdlog::error("no end of job {} after {} s", a.job_id, a.timeout_s);
        return 5;
      }
      msg::TrainJobStatus st;
      fdds::SampleInfo info;
      bool got = false;
      while (status_r->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data || st.job_id() != a.job_id) continue;
        got = true;
        const msg::JobState s = st.state();
        if (s == msg::JOB_RUNNING && st.steps() > 0) {
          const std::string key = st.stage() + "/" + std::to_string(st.epoch()) + "/" + st.message();
          if (key != bar_key) {
            if (bar) bar->finish();
            bar_key = key;
            const std::string label =
                st.message() == "training"
                    ? "stage " + st.stage() + " epoch " + std::to_string(st.epoch()) + "/" + std::to_string(st.epochs())
                    : "stage " + st.stage() + " " + st.message();
            bar = std::make_unique<ProgressBar>(label, static_cast<long>(st.steps()), !a.no_progress);
            // Without a bar (logs, CI) a line per stage/epoch still shows the job is running.
            if (a.no_progress) spdlog::info("job {}: running {}", a.job_id, label);
          }
          std::ostringstream sfx;
          sfx.precision(4);
          sfx << "loss " << st.loss() << " eta " << static_cast<long>(st.eta_s()) << "s";
          bar->update(static_cast<long>(st.step()), sfx.str());
        } else if (s == msg::JOB_QUEUED || s == msg::JOB_RUNNING) {
          spdlog::info("job {}: {} {}", a.job_id, state_name(s), st.message());
        }
        if (s == msg::JOB_DONE || s == msg::JOB_FAILED || s == msg::JOB_CANCELLED) {
          if (bar) bar->finish();
          spdlog::log(s == msg::JOB_DONE ? spdlog::level::info : spdlog::level::err, "job {}: {}: {}", a.job_id,
                      state_name(s), st.message());
          if (s == msg::JOB_DONE) std::cout << st.output() << "\n";
          return s == msg::JOB_DONE ? 0 : s == msg::JOB_FAILED ? 1 : 130;
        }
      }
      if (!got) status_r->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000));
    }
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}

}  // namespace

Command add_submit_command(CLI::App& app) {
  auto a = std::make_shared<SubmitArgs>();
  CLI::App* c = app.add_subcommand("submit", "submit a job to `reloc_trainer serve` and follow it");
  dds::add_dds_options(*c, a->dds);
  c->add_option("--stage", a->stage, "0 | 1 | 2 | all")->check(CLI::IsMember({"0", "1", "2", "all"}));
  c->add_option("--dataset", a->dataset, "dataset, relative to the service's data root");
  c->add_option("--scene", a->scene, "scene name");
  c->add_option("--out", a->output_dir, "output dir relative to the model root (default SCENE/JOB_ID)");
  c->add_option("--config-json", a->config_json, "config overrides as a JSON object");
  c->add_option("--config", a->config_file, "config overrides from a JSON file");
  c->add_option("--from-job", a->from_job, "stage 2: build on the stage-1 bundle of this earlier job of the service");
  c->add_option("--stage1-bundle", a->stage1_bundle,
                "stage 2: build on this stage-1 bundle (relative to the model root)")
      ->excludes("--from-job");
  c->add_option("--job-id", a->job_id, "job id (default: generated)");
  c->add_option("--requester", a->requester, "who asks (default $USER)");
  c->add_option("--wait", a->wait_s, "seconds to wait for a service");
  c->add_option("--timeout", a->timeout_s, "give up after this many seconds (0 = never)");
  c->add_flag("--no-progress", a->no_progress, "no progress bar");
  return {c, [a] { return submit(*a); }};
}

}  // namespace reloc::trainer
