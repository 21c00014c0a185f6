// ServerDirectory: which server a request goes to, and when a server counts as gone.
#include <gtest/gtest.h>

#include <set>

#include "reloc/client/server_directory.hpp"

namespace {

using reloc::client::ServerDirectory;
using Clock = ServerDirectory::Clock;
using namespace std::chrono_literals;

reloc::msg::ServerStatus status(const std::string& id, std::vector<std::string> scenes, uint32_t depth = 0,
                                uint32_t capacity = 64) {
  reloc::msg::ServerStatus st;
  st.server_id(id);
  for (const auto& s : scenes) {
    reloc::msg::SceneEntry e;
    e.scene(s);
    st.scenes().push_back(e);
  }
  st.queue_depth(depth);
  st.queue_capacity(capacity);
  return st;
}

ServerDirectory::Handle handle(uint8_t b) {
  ServerDirectory::Handle h;
  h.value[0] = b;
  return h;
}

TEST(ServerDirectory, ChoosesOnlyLiveServersOfTheScene) {
  ServerDirectory d(1.0, "robot1");
  const auto t = Clock::now();
  EXPECT_EQ(d.choose("town", t), "");  // nobody yet
  d.update(status("a", {"harbour"}), handle(1), t);
  EXPECT_EQ(d.choose("town", t), "");  // alive but not serving the scene
  d.update(status("b", {"town", "harbour"}), handle(2), t);
  EXPECT_EQ(d.choose("town", t), "b");
  EXPECT_TRUE(d.usable("b", "town", t));
  EXPECT_FALSE(d.usable("a", "town", t));
  EXPECT_FALSE(d.alive("zzz", t));
}

TEST(ServerDirectory, StickyUntilTheServerIsGoneThenFailsOver) {
  ServerDirectory d(1.0, "robot1");
  const auto t = Clock::now();
  d.update(status("a", {"town"}), handle(1), t);
  d.update(status("b", {"town"}), handle(2), t);
  const std::string first = d.choose("town", t);
  const std::string other = first == "a" ? "b" : "a";
  // The other server becomes idler: the choice still sticks (a robot's requests stay together).
  d.update(status(first, {"town"}, 40), handle(first == "a" ? 1 : 2), t + 500ms);
  d.update(status(other, {"town"}, 0), handle(first == "a" ? 2 : 1), t + 500ms);
  EXPECT_EQ(d.choose("town", t + 600ms), first);
  // Only `other` keeps sending heartbeats: after the timeout `first` is gone.
  d.update(status(other, {"town"}), handle(first == "a" ? 2 : 1), t + 1400ms);
  EXPECT_TRUE(d.alive(first, t + 1400ms));
  EXPECT_FALSE(d.alive(first, t + 1600ms));
  EXPECT_EQ(d.choose("town", t + 1600ms), other);
  // Back again: the choice stays on `other` (no flapping).
  d.update(status(first, {"town"}), handle(first == "a" ? 1 : 2), t + 1700ms);
  EXPECT_EQ(d.choose("town", t + 1700ms), other);
}

TEST(ServerDirectory, WriterLostMeansGoneAtOnce) {
  ServerDirectory d(10.0, "robot1");
  const auto t = Clock::now();
  d.update(status("a", {"town"}), handle(1), t);
  d.update(status("b", {"town"}), handle(2), t);
  const std::string first = d.choose("town", t);
  d.writer_lost(handle(first == "a" ? 1 : 2));
  EXPECT_FALSE(d.alive(first, t));
  EXPECT_NE(d.choose("town", t), first);
  d.writer_lost(handle(9));  // unknown handle: ignored
  EXPECT_EQ(d.servers(t).size(), 2u);
}

TEST(ServerDirectory, PrefersTheLessLoadedAndDropsScenesNoLongerServed) {
  ServerDirectory d(5.0, "robot1");
  const auto t = Clock::now();
  d.update(status("a", {"town"}, 60), handle(1), t);
  d.update(status("b", {"town"}, 2), handle(2), t);
  EXPECT_EQ(d.choose("town", t), "b");
  d.update(status("b", {"harbour"}, 2), handle(2), t + 10ms);  // b unloaded the scene
  EXPECT_EQ(d.choose("town", t + 20ms), "a");
}

TEST(ServerDirectory, SpreadsAFleetOverEquallyLoadedServers) {
  std::set<std::string> chosen;
  const auto t = Clock::now();
  for (int r = 0; r < 32; ++r) {
    ServerDirectory d(5.0, "robot" + std::to_string(r));
    for (uint8_t s = 0; s < 4; ++s) d.update(status("s" + std::to_string(s), {"town"}), handle(s), t);
    chosen.insert(d.choose("town", t));
  }
  EXPECT_GE(chosen.size(), 3u);  // 32 robots over 4 servers: all four, or nearly, get robots
}

TEST(ServerDirectory, RejectsANonPositiveTimeout) { EXPECT_THROW(ServerDirectory(0.0, "r"), std::invalid_argument); }

}  // namespace
