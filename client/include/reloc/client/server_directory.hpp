#pragma once
// The client's view of the live localization servers, built from their ServerStatus heartbeats:
// which servers are up, which scenes each serves, how loaded each is. The client addresses every
// request to one server that serves its scene (ScanRequest.target_server) and, when that server
// stops sending heartbeats, re-sends the request to another one (failover).
//
// Not thread-safe: the owner (Client) calls it under its own mutex.
#include <Localization.h>
#include <fastdds/rtps/common/InstanceHandle.h>

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace reloc::client {

struct ServerEntry {
  std::string server_id;
  std::vector<std::string> scenes;
  uint32_t queue_depth = 0, queue_capacity = 0;
  uint64_t seq = 0;  // last heartbeat counter seen
  std::chrono::steady_clock::time_point last_seen;  // local receive time (no cross-host clocks)
  bool gone = false;  // its status writer went away (clean stop)
  double age_s = 0;  // filled by ServerDirectory::servers()
  bool alive = false;  // ditto
};

class ServerDirectory {
 public:
  using Clock = std::chrono::steady_clock;
  using Handle = eprosima::fastrtps::rtps::InstanceHandle_t;

  // timeout_s: a server with no heartbeat for this long is gone. salt: spreads the first choice of
  // many clients over equally loaded servers (rendezvous hash of salt + server id).
  ServerDirectory(double timeout_s, std::string salt);

  // A heartbeat arrived (instance handle of its sample, for writer_lost).
  void update(const msg::ServerStatus& status, const Handle& handle, Clock::time_point now);
  // The status instance lost its writer (server stopped or its participant was dropped).
  void writer_lost(const Handle& handle);

  bool alive(const std::string& server_id, Clock::time_point now) const;
  // Alive and lists the scene.
  bool usable(const std::string& server_id, const std::string& scene, Clock::time_point now) const;
  // The server for a request: the scene's current choice while usable (sticky, so a robot's
  // requests stay on one server), else the usable server with the lowest queue fill, ties broken
  // by the rendezvous hash. Empty when no live server serves the scene.
  std::string choose(const std::string& scene, Clock::time_point now);
  std::vector<ServerEntry> servers(Clock::time_point now) const;
  double timeout_s() const { return timeout_s_; }

 private:
  double timeout_s_;
  std::string salt_;
  std::map<std::string, ServerEntry> servers_;  // by server_id
  std::map<Handle, std::string> handles_;
  std::map<std::string, std::string> current_;  // scene -> chosen server_id
};

}  // namespace reloc::client
