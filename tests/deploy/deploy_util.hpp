#pragma once
// Shared fixtures of the deploy tests: a tiny random model (reloc_model init) and a tiny simulated
// dataset with two test traversals (reloc_sim generate), built once per test binary.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "../dds/dds_test_util.hpp"
#include "reloc/io/dataset.hpp"

namespace reloc::deploy_test {

namespace fs = std::filesystem;
using reloc::test::Process;

inline std::string bin(const std::string& rel) {
  return (fs::path(reloc::test::env_or("RELOC_BUILD_DIR", ".")) / rel).string();
}

inline int run(const std::vector<std::string>& args, const fs::path& log, double timeout_s = 300) {
  Process p(args, log.string());
  const int rc = p.wait(timeout_s);
  if (rc != 0) ADD_FAILURE() << args[0] << " failed (" << rc << "):\n" << p.log();
  return rc;
}

struct World {
  fs::path dir, models, scenes, data;
  std::vector<std::string> sequences;  // the test traversals
  std::vector<std::size_t> scans;
};

// models/backbone.safetensors + scenes/town.safetensors (the layout compose mounts at /models).
inline const World& world() {
  static World world_ = [] {
    World w;
    w.dir = reloc::test::make_temp_dir("deploy");
    w.models = w.dir / "models";
    w.scenes = w.models / "scenes";
    run({bin("tools/model/reloc_model"), "init", "--profile", "tiny", "--out", w.models.string(), "--scene", "town",
         "--seed", "1"},
        w.dir / "init.log");
    fs::create_directories(w.scenes);
    fs::rename(w.models / "town.safetensors", w.scenes / "town.safetensors");
    w.data = w.dir / "data" / "town";
    run({bin("tools/sim/reloc_sim"), "generate", "--preset", "tiny", "--out", w.data.string(), "--train", "0", "--test",
         "2", "--scans", "10"},
        w.dir / "sim.log");
    for (const auto& s : reloc::load_dataset(w.data.string()).sequences) {
      w.sequences.push_back(s.name);
      w.scans.push_back(s.size());
    }
    return w;
  }();
  return world_;
}

inline std::unique_ptr<Process> start_server(int domain, const std::string& id, const fs::path& log) {
  const World& w = world();
  auto p = std::make_unique<Process>(
      std::vector<std::string>{bin("server/reloc_server"), "--backbone", (w.models / "backbone.safetensors").string(),
                               "--scenes", w.scenes.string(), "--domain", std::to_string(domain), "--server-id", id,
                               "--heartbeat", "0.25", "--workers", "1", "--dds-profile", "udp"},
      log.string());
  EXPECT_TRUE(p->wait_for_log("ready", 90)) << p->log();
  return p;
}

inline nlohmann::json summary_of(const std::string& log) {
  const auto at = log.rfind("summary: ");
  if (at == std::string::npos) return {};
  return nlohmann::json::parse(log.substr(at + 9, log.find('\n', at) - at - 9));
}

}  // namespace reloc::deploy_test
