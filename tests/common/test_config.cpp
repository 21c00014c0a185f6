#include <gtest/gtest.h>

#include <fstream>

#include "reloc/io/config.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/io/results_csv.hpp"
#include "test_util.hpp"

using namespace reloc;

TEST(Config, UnknownKeysAreRejectedByName) {
  const auto j = nlohmann::json::parse(R"({"epochs": 3, "lr_max": 0.1, "epohcs": 5})");
  try {
    reject_unknown_keys(j, {"epochs", "lr_max"}, "train config");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'epohcs'"), std::string::npos);
  }
  int epochs = 0;
  get_if_present(j, "epochs", epochs, "cfg");
  EXPECT_EQ(epochs, 3);
  std::string s;
  EXPECT_THROW(get_if_present(j, "epochs", s, "cfg"), std::invalid_argument);
}

TEST(Config, NumbersAreReadStrictly) {
  const auto j =
      nlohmann::json::parse(R"({"half": 3.5, "neg": -1, "big": 1e300, "huge": 18446744073709551615, "i": 7, "f": 2})");
  int i = 0;
  get_if_present(j, "i", i, "cfg");
  EXPECT_EQ(i, 7);
  float f = 0;
  get_if_present(j, "f", f, "cfg");  // an integer is a fine float
  EXPECT_EQ(f, 2.0f);
  const auto refused = [&](auto value, const char* key) {
    try {
      get_if_present(j, key, value, "cfg");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refused(int{0}, "half"), "cfg: key 'half': expected an integer (got 3.5)");
  EXPECT_EQ(refused(uint64_t{0}, "neg"), "cfg: key 'neg': out of range (got -1)");
  EXPECT_EQ(refused(int{0}, "huge"), "cfg: key 'huge': out of range (got 18446744073709551615)");
  EXPECT_EQ(refused(uint64_t{0}, "huge"), "accepted");
  EXPECT_EQ(refused(float{0}, "big"), "cfg: key 'big': out of range (got 1e+300)");
  EXPECT_EQ(refused(double{0}, "big"), "accepted");
  EXPECT_EQ(refused(int8_t{0}, "i"), "accepted");
}

TEST(Config, JsonSyntaxErrorsGiveALine) {
  try {
    parse_json_text("{\n\"a\": 1,\n\"b\": ]\n}", "cfg.json");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_EQ(e.line(), 3);
  }
  EXPECT_THROW(load_json_file("/nonexistent/cfg.json"), IoError);
}

TEST(Config, AtomicWriteLeavesNoTempFile) {
  test::TempDir d;
  write_file_atomic(d.str("a.txt"), "hello");
  std::ifstream f(d.str("a.txt"));
  std::string s;
  f >> s;
  EXPECT_EQ(s, "hello");
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(d.path())) ++files;
  EXPECT_EQ(files, 1);
  EXPECT_THROW(write_file_atomic(d.str("no/such/dir/a.txt"), "x"), IoError);
}

TEST(ResultsCsv, RoundTripAndAppend) {
  test::TempDir d;
  ResultRow a;
  a.sequence = "test_0";
  a.index = 3;
  a.status = "ok";
  a.t = {1, 2, 3};
  a.q = Eigen::Quaterniond(1, 0, 0, 0);
  a.inliers = 100;
  a.latency_ms = 12.5;
  ResultRow b;  // no pose
  b.sequence = "test_0";
  b.index = 4;
  b.status = "timeout";
  append_result_row(d.str("r.csv"), a);
  append_result_row(d.str("r.csv"), b);
  const auto rows = read_results_csv(d.str("r.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_TRUE(rows[0].has_pose());
  EXPECT_FALSE(rows[1].has_pose());
  EXPECT_EQ(rows[1].status, "timeout");
  EXPECT_DOUBLE_EQ(rows[0].latency_ms, 12.5);
  std::ofstream(d.str("bad.csv")) << "sequence,index\n";
  EXPECT_THROW(read_results_csv(d.str("bad.csv")), IoError);
}
