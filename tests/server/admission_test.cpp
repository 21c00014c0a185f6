// What decides whether a request or a model gets in: the duplicate filter's bounds (ids per
// robot, robots by recency) and the order of model versions (no rollback by ModelReady).
#include <gtest/gtest.h>

#include "reloc/server/duplicate_filter.hpp"
#include "reloc/server/versions.hpp"

using reloc::server::compare_versions;
using reloc::server::DuplicateFilter;

TEST(DuplicateFilter, RemembersTheLatestIdsPerRobot) {
  DuplicateFilter f(8, 3);
  EXPECT_FALSE(f.seen("a", 1));
  EXPECT_TRUE(f.seen("a", 1));
  EXPECT_FALSE(f.seen("b", 1)) << "ids are per robot";
  for (uint64_t id : {2, 3, 4}) EXPECT_FALSE(f.seen("a", id));
  EXPECT_FALSE(f.seen("a", 1)) << "id 1 fell out of a window of 3";
  EXPECT_TRUE(f.seen("a", 4));
}

TEST(DuplicateFilter, ForgetsTheLeastRecentlySeenRobotNotEveryone) {
  DuplicateFilter f(3, 16);
  f.seen("a", 1);
  f.seen("b", 1);
  f.seen("c", 1);
  EXPECT_TRUE(f.seen("a", 1));  // a is now the most recently seen; b the least
  EXPECT_FALSE(f.seen("d", 1));  // a fourth robot: b is forgotten
  EXPECT_EQ(f.robots(), 3u);
  EXPECT_TRUE(f.seen("a", 1));
  EXPECT_TRUE(f.seen("c", 1));
  EXPECT_TRUE(f.seen("d", 1));
  EXPECT_FALSE(f.seen("b", 1)) << "b was forgotten";
  EXPECT_EQ(f.robots(), 3u);
}

TEST(DuplicateFilter, AFloodOfMadeUpRobotsStaysBounded) {
  DuplicateFilter f(100, 4);
  f.seen("real", 7);
  for (int i = 0; i < 10000; ++i) {
    f.seen("flooder" + std::to_string(i), 1);
    if (i % 50 == 0) f.seen("real", 8);  // an active robot keeps its place
  }
  EXPECT_EQ(f.robots(), 100u);
  EXPECT_TRUE(f.seen("real", 7));
}

TEST(Versions, SameFormComparesNumberByNumber) {
  EXPECT_EQ(compare_versions("random-seed-9", "random-seed-10"), -1);
  EXPECT_EQ(compare_versions("random-seed-10", "random-seed-9"), 1);
  EXPECT_EQ(compare_versions("random-seed-2", "random-seed-2"), 0);
  EXPECT_EQ(compare_versions("v007", "v7"), 0);
  EXPECT_EQ(compare_versions("20261218T225600Z", "20261218T225601Z"), -1);
  EXPECT_EQ(compare_versions("20261218T235959Z", "20261219T000000Z"), -1);
  EXPECT_EQ(compare_versions("v2.0", "v1.9"), 1) << "the first number that differs decides";
}

TEST(Versions, DifferentFormsHaveNoOrder) {
  EXPECT_FALSE(compare_versions("random-seed-1", "20261218T225600Z").has_value());
  EXPECT_FALSE(compare_versions("v1", "v1.1").has_value());
  EXPECT_FALSE(compare_versions("", "v1").has_value());
  EXPECT_FALSE(compare_versions("a", "b").has_value());
  EXPECT_FALSE(compare_versions("1a", "a1").has_value());
}
