// FairQueue: capacity, a fair share per robot, room made for a robot under its share.
#include <gtest/gtest.h>

#include "reloc/server/work_queue.hpp"

using reloc::server::FairQueue;
using Push = FairQueue<int>::PushResult;

namespace {
Push push(FairQueue<int>& q, const std::string& robot, int value) { return q.try_push(robot, value); }
std::vector<int> drain(FairQueue<int>& q) { return q.pop_batch(100, std::chrono::milliseconds(0)); }
}  // namespace

TEST(FairQueue, OneRobotMayFillTheWholeQueueThenIsRefused) {
  FairQueue<int> q(4);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(push(q, "a", i).outcome, Push::kQueued) << i;
  const Push r = push(q, "a", 4);
  EXPECT_EQ(r.outcome, Push::kOverShare);
  EXPECT_EQ(r.held, 4u);
  EXPECT_EQ(r.share, 4u);
  EXPECT_EQ(drain(q), (std::vector<int>{0, 1, 2, 3}));  // oldest first, the refused one absent
  EXPECT_EQ(q.active_keys(), 0u);
}

TEST(FairQueue, AFullQueueMakesRoomForARobotUnderItsShare) {
  FairQueue<int> q(4);
  for (int i = 0; i < 4; ++i) push(q, "flood", i);
  // Two robots now: a share of 2 each. The flooder's newest request makes room.
  Push r = push(q, "polite", 100);
  ASSERT_EQ(r.outcome, Push::kQueued);
  ASSERT_TRUE(r.displaced.has_value());
  EXPECT_EQ(*r.displaced, 3);
  EXPECT_EQ(r.share, 2u);
  // The flooder, holding 3 of a share of 2, is refused; so is the polite robot at its share.
  EXPECT_EQ(push(q, "flood", 4).outcome, Push::kOverShare);
  r = push(q, "polite", 101);
  ASSERT_EQ(r.outcome, Push::kQueued);
  EXPECT_EQ(*r.displaced, 2);
  r = push(q, "polite", 102);
  EXPECT_EQ(r.outcome, Push::kOverShare);
  EXPECT_EQ(r.held, 2u);
  EXPECT_EQ(drain(q), (std::vector<int>{0, 1, 100, 101}));
}

TEST(FairQueue, ShareIsCapacityOverActiveRobotsAtLeastOne) {
  FairQueue<int> q(2);
  EXPECT_EQ(push(q, "a", 1).outcome, Push::kQueued);
  EXPECT_EQ(push(q, "b", 2).outcome, Push::kQueued);
  // A third robot: 2 / 3 rounds to 0, the share is 1; a and b hold exactly one each, so nobody is
  // over the share to make room: the queue is simply full.
  Push r = push(q, "c", 3);
  EXPECT_EQ(r.share, 1u);
  EXPECT_EQ(r.outcome, Push::kFull);
  EXPECT_FALSE(r.displaced.has_value());
  EXPECT_EQ(drain(q), (std::vector<int>{1, 2}));
  r = push(q, "c", 3);
  EXPECT_EQ(r.outcome, Push::kQueued);
  EXPECT_EQ(r.share, 2u);
}

TEST(FairQueue, RobotsLeaveTheShareCountWhenTheirRequestsAreTaken) {
  FairQueue<int> q(4);
  push(q, "a", 1);
  push(q, "b", 2);
  EXPECT_EQ(q.active_keys(), 2u);
  EXPECT_EQ(q.pop_batch(1, std::chrono::milliseconds(0)), std::vector<int>{1});
  EXPECT_EQ(q.active_keys(), 1u);
  // b alone: its share is the whole queue again.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(push(q, "b", 10 + i).outcome, Push::kQueued);
  EXPECT_EQ(push(q, "b", 99).outcome, Push::kOverShare);
}

TEST(FairQueue, ClosedQueueRefusesAndDrains) {
  FairQueue<int> q(4);
  push(q, "a", 1);
  q.close();
  EXPECT_EQ(push(q, "a", 2).outcome, Push::kClosed);
  EXPECT_EQ(drain(q), std::vector<int>{1});
  EXPECT_TRUE(drain(q).empty());
  EXPECT_TRUE(q.closed());
}
