#include "reloc/client/server_directory.hpp"

#include <algorithm>
#include <stdexcept>

namespace reloc::client {

namespace {

// FNV-1a: stable across processes and builds (std::hash is not), so a fleet's spread is repeatable.
uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

ServerDirectory::ServerDirectory(double timeout_s, std::string salt) : timeout_s_(timeout_s), salt_(std::move(salt)) {
  if (!(timeout_s_ > 0)) throw std::invalid_argument("server timeout must be > 0 s");
}

void ServerDirectory::update(const msg::ServerStatus& st, const Handle& handle, Clock::time_point now) {
  ServerEntry& e = servers_[st.server_id()];
  e.server_id = st.server_id();
  e.scenes.clear();
  for (const auto& s : st.scenes()) e.scenes.push_back(s.scene());
  e.queue_depth = st.queue_depth();
  e.queue_capacity = st.queue_capacity();
  e.seq = st.seq();
  e.last_seen = now;
  e.gone = false;
  handles_[handle] = st.server_id();
}

void ServerDirectory::writer_lost(const Handle& handle) {
  auto it = handles_.find(handle);
  if (it == handles_.end()) return;
  auto s = servers_.find(it->second);
  if (s != servers_.end()) s->second.gone = true;
}

bool ServerDirectory::alive(const std::string& id, Clock::time_point now) const {
  auto it = servers_.find(id);
  if (it == servers_.end() || it->second.gone) return false;
  return std::chrono::duration<double>(now - it->second.last_seen).count() <= timeout_s_;
}

bool ServerDirectory::usable(const std::string& id, const std::string& scene, Clock::time_point now) const {
  if (!alive(id, now)) return false;
  const auto& scenes = servers_.at(id).scenes;
  return std::find(scenes.begin(), scenes.end(), scene) != scenes.end();
}

std::string ServerDirectory::choose(const std::string& scene, Clock::time_point now) {
  auto cur = current_.find(scene);
  if (cur != current_.end() && usable(cur->second, scene, now)) return cur->second;
  const ServerEntry* best = nullptr;
  double best_fill = 0;
  uint64_t best_hash = 0;
  for (const auto& [id, e] : servers_) {
    if (!usable(id, scene, now)) continue;
    const double fill = e.queue_capacity ? static_cast<double>(e.queue_depth) / e.queue_capacity : 0.0;
    const uint64_t h = fnv1a(salt_ + "/" + id);
    if (!best || fill < best_fill || (fill == best_fill && h > best_hash)) {
      best = &e;
      best_fill = fill;
      best_hash = h;
    }
  }
  if (!best) {
    current_.erase(scene);
    return {};
  }
  current_[scene] = best->server_id;
  return best->server_id;
}

std::vector<ServerEntry> ServerDirectory::servers(Clock::time_point now) const {
  std::vector<ServerEntry> out;
  for (const auto& [id, e] : servers_) {
    ServerEntry c = e;
    c.age_s = std::chrono::duration<double>(now - e.last_seen).count();
    c.alive = alive(id, now);
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace reloc::client
