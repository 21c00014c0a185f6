// reloc_client status: exits 0 once a server's heartbeat is seen advancing on the domain.
// The container health check (scripts/healthcheck) and deploy scripts use it. One sample is not
// enough: the status topic is TRANSIENT_LOCAL, so a server whose heartbeat thread hung would still
// hand out its last sample; two different seq numbers prove the heartbeat is alive.
#include <LocalizationPubSubTypes.h>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "cli.hpp"

namespace reloc::client::cli {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

CLI::App* add_status_command(CLI::App& app, StatusOptions& o) {
  auto* cmd = app.add_subcommand("status", "wait for a live server heartbeat (exit 0) or time out (exit 1)");
  cmd->add_option("--server-id", o.server_id, "only this server (default: any)");
  cmd->add_option("--server-prefix", o.server_prefix, "only servers whose id starts with this (e.g. $(hostname)-)");
  cmd->add_option("--scene", o.scene, "the server must also serve this scene");
  cmd->add_option("--timeout", o.timeout_s, "seconds to wait")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--json", o.json, "print the matching heartbeats as JSON lines");
  dds::add_dds_options(*cmd, o.dds);
  return cmd;
}

namespace {

bool wanted(const StatusOptions& o, const msg::ServerStatus& st) {
  if (!o.server_id.empty() && st.server_id() != o.server_id) return false;
  if (!o.server_prefix.empty() && st.server_id().rfind(o.server_prefix, 0) != 0) return false;
  if (o.scene.empty()) return true;
  return std::any_of(st.scenes().begin(), st.scenes().end(),
                     [&](const msg::SceneEntry& e) { return e.scene() == o.scene; });
}

nlohmann::json to_json(const msg::ServerStatus& st) {
  nlohmann::json j;
  j["server_id"] = st.server_id();
  j["seq"] = st.seq();
  j["queue_depth"] = st.queue_depth();
  j["queue_capacity"] = st.queue_capacity();
  j["requests_total"] = st.requests_total();
  j["errors_total"] = st.errors_total();
  j["latency_p50_ms"] = st.latency_p50_ms();
  nlohmann::json scenes = nlohmann::json::array();
  for (const auto& e : st.scenes())
    scenes.push_back({{"scene", e.scene()}, {"version", e.version()}, {"voxel_size", e.voxel_size()}});
  j["scenes"] = scenes;
  return j;
}

}  // namespace

int run_status(const StatusOptions& o) {
  dds::Participant participant(o.dds, "reloc_client/status");
  auto* topic = participant.topic<msg::ServerStatusPubSubType>(dds::kServerStatusTopic);
  fdds::DataReader* reader = participant.reader(topic, dds::kStatusReaderQos);
  std::map<std::string, uint64_t> first_seq;
  const auto end = Clock::now() + std::chrono::duration<double>(o.timeout_s);
  std::string seen;  // servers heard that did not match, for the error message
  while (Clock::now() < end) {
    msg::ServerStatus st;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&st, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (!wanted(o, st)) {
        if (seen.find(st.server_id()) == std::string::npos) seen += " " + st.server_id();
        continue;
      }
      auto [it, fresh] = first_seq.emplace(st.server_id(), st.seq());
      if (fresh || it->second == st.seq()) continue;
      if (o.json)
        std::printf("%s\n", to_json(st).dump().c_str());
      else
        std::printf("healthy: server %s heartbeat %llu, %zu scene(s), queue %u/%u\n", st.server_id().c_str(),
                    static_cast<unsigned long long>(st.seq()), st.scenes().size(), st.queue_depth(),
                    st.queue_capacity());
      std::fflush(stdout);
      participant.shutdown();
      return 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  participant.shutdown();
  spdlog::error("no live heartbeat{}{}{} on domain {} within {} s{}", o.server_id.empty() ? "" : " from " + o.server_id,
                o.server_prefix.empty() ? "" : " from " + o.server_prefix + "*",
                o.scene.empty() ? "" : " serving " + o.scene, participant.config().domain, o.timeout_s,
                seen.empty() ? std::string() : " (heard:" + seen + ")");
  return 1;
}

}  // namespace reloc::client::cli
