// The reloc_sim executable: help, bad flags (clear message + non-zero exit), unwritable output,
// the preview JSON, and a killed run that must not leave a manifest.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "sim_test_util.hpp"

namespace fs = std::filesystem;

namespace {
std::string exe() {
  const char* b = std::getenv("RELOC_BUILD_DIR");
  return std::string(b ? b : ".") + "/tools/sim/reloc_sim";
}

// Runs a shell command, returns (exit code, stdout+stderr).
std::pair<int, std::string> run(const std::string& args) {
  const std::string cmd = exe() + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {-1, ""};
  std::string out;
  std::array<char, 512> buf{};
  while (fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

class SimCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(exe())) GTEST_SKIP() << "reloc_sim not built at " << exe();
  }
};
}  // namespace

TEST_F(SimCli, HelpDocumentsSubcommandsAndFlags) {
  auto [rc, out] = run("--help");
  EXPECT_EQ(rc, 0);
  EXPECT_NE(out.find("generate"), std::string::npos);
  EXPECT_NE(out.find("preview"), std::string::npos);
  std::tie(rc, out) = run("generate --help");
  EXPECT_EQ(rc, 0);
  for (const char* flag :
       {"--preset", "--seed", "--train", "--test", "--scans", "--sensor", "--beams", "--az-res", "--out"})
    EXPECT_NE(out.find(flag), std::string::npos) << flag;
}

TEST_F(SimCli, BadFlagsGiveAMessageAndNonZeroExit) {
  const std::string dir = reloc::sim::testing::temp_dir("cli_bad");
  const struct {
    std::string args, expect;
  } cases[] = {
      {"generate --preset tiny --scans -3 --out " + dir, "--scans"},
      {"generate --preset tiny --train -1 --out " + dir, "--train"},
      {"generate --preset nope --out " + dir, "unknown preset"},
      {"generate --preset tiny --sensor ouster --out " + dir, "unknown sensor"},
      {"generate --preset tiny --az-res 0 --out " + dir, "--az-res"},
      {"generate --preset tiny --scans lots --out " + dir, "scans"},
      {"generate --preset tiny", "--out"},
      {"frobnicate", "subcommand"},
  };
  for (const auto& c : cases) {
    const auto [rc, out] = run(c.args);
    EXPECT_NE(rc, 0) << c.args;
    EXPECT_NE(out.find(c.expect), std::string::npos) << c.args << " said: " << out;
  }
  EXPECT_FALSE(fs::exists(fs::path(dir) / "dataset.json"));
  fs::remove_all(dir);
}

TEST_F(SimCli, UnwritableOutputDirectory) {
  const std::string dir = reloc::sim::testing::temp_dir("cli_ro");
  const fs::path file = fs::path(dir) / "a_file";
  std::ofstream(file) << "x";
  auto [rc, out] = run("generate --preset tiny --scans 2 --no-progress --out " + (file / "sub").string());
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("cannot create output directory"), std::string::npos) << out;
  std::tie(rc, out) = run("generate --preset tiny --scans 2 --no-progress --out /proc/reloc_sim_test");
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("error"), std::string::npos) << out;
  fs::remove_all(dir);
}

TEST_F(SimCli, GeneratesAndPreviews) {
  const std::string dir = reloc::sim::testing::temp_dir("cli_ok");
  auto [rc, out] =
      run("generate --preset tiny --scans 3 --train 1 --test 1 --seed 5 --no-progress --out " + dir + "/ds");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_TRUE(fs::exists(fs::path(dir) / "ds" / "dataset.json"));
  EXPECT_TRUE(fs::exists(fs::path(dir) / "ds" / "test_00" / "velodyne" / "000002.bin"));
  std::tie(rc, out) = run("preview --preset tiny --scans 5 --out " + dir + "/w.json");
  ASSERT_EQ(rc, 0) << out;
  const nlohmann::json w = nlohmann::json::parse(std::ifstream(dir + "/w.json"));
  EXPECT_EQ(w.at("format"), "reloc_sim preview");
  EXPECT_EQ(w.at("version"), 1);
  EXPECT_EQ(w.at("title"), "preset tiny, seed 1");
  EXPECT_LT(w.at("bounds_m").at("x_min").get<double>(), w.at("bounds_m").at("x_max").get<double>());
  EXPECT_FALSE(w.at("roads").empty());
  int buildings = 0;
  for (const auto& f : w.at("footprints")) {
    buildings += f.at("class") == "building";
    EXPECT_TRUE(f.contains("polygon") != f.contains("circle")) << f.dump();
    if (f.contains("polygon")) {
      EXPECT_EQ(f.at("polygon").size(), 4u);
    }
    if (f.contains("circle")) {
      EXPECT_GT(f.at("circle").at(2).get<double>(), 0.0);
    }
  }
  EXPECT_GT(buildings, 0);
  ASSERT_EQ(w.at("traversals").size(), 3u);  // tiny: 2 train + 1 test
  EXPECT_EQ(w.at("traversals")[0].at("name"), "train_00");
  EXPECT_EQ(w.at("traversals")[0].at("role"), "train");
  EXPECT_EQ(w.at("traversals")[2].at("role"), "test");
  EXPECT_EQ(w.at("traversals")[0].at("xy_m").size(), 5u);  // one position per scan
  EXPECT_GT(w.at("traversals")[0].at("length_m").get<double>(), 0.0);
  EXPECT_FALSE(w.contains("scan"));
  std::tie(rc, out) = run("preview --preset tiny --scan train_00:2 --out " + dir + "/w2.json");
  ASSERT_EQ(rc, 0) << out;
  const nlohmann::json ws = nlohmann::json::parse(std::ifstream(dir + "/w2.json"));
  const auto& scan = ws.at("scan");
  EXPECT_EQ(scan.at("name"), "train_00:2");
  EXPECT_GT(scan.at("x_m").size(), 1000u);
  EXPECT_EQ(scan.at("x_m").size(), scan.at("y_m").size());
  EXPECT_EQ(scan.at("x_m").size(), scan.at("class").size());
  // The pictures are no longer drawn here: an image path is refused with a pointer to the plotter.
  std::tie(rc, out) = run("preview --preset tiny --out " + dir + "/w.svg");
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("reloc-plot world"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/w.svg"));
  std::tie(rc, out) = run("preview --preset tiny --scan nope:2 --out " + dir + "/x.json");
  EXPECT_NE(rc, 0);
  fs::remove_all(dir);
}

TEST_F(SimCli, SitePresetGeneratesAndPreviews) {
  const std::string dir = reloc::sim::testing::temp_dir("cli_site");
  auto [rc, out] = run("generate --preset site --scans 3 --seed 4 --no-progress --out " + dir + "/ds");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_TRUE(fs::exists(fs::path(dir) / "ds" / "dataset.json"));
  EXPECT_TRUE(fs::exists(fs::path(dir) / "ds" / "test_01" / "velodyne" / "000002.bin"));
  EXPECT_TRUE(fs::exists(fs::path(dir) / "ds" / "test_01" / "labels" / "000002.label"));
  std::tie(rc, out) = run("preview --preset site --scan test_01:2 --out " + dir + "/s.json");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_FALSE(nlohmann::json::parse(std::ifstream(dir + "/s.json")).at("scan").at("class").empty());
  // Flags that do not fit the sensor are refused, with a message.
  std::tie(rc, out) = run("generate --preset site --beams 16 --out " + dir + "/x");
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("--beams"), std::string::npos) << out;
  std::tie(rc, out) = run("generate --preset tiny --points 100 --out " + dir + "/x");
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("--points"), std::string::npos) << out;
  fs::remove_all(dir);
}

TEST_F(SimCli, KilledRunLeavesNoManifest) {
  const std::string dir = reloc::sim::testing::temp_dir("cli_kill");
  // The bench preset takes minutes; killing it after a second interrupts it mid-way.
  const std::string cmd =
      "timeout -s KILL 1.5 " + exe() + " generate --preset bench --no-progress --out " + dir + " >/dev/null 2>&1";
  const int st = std::system(cmd.c_str());
  EXPECT_NE(st, 0);
  EXPECT_FALSE(fs::exists(fs::path(dir) / "dataset.json"));
  fs::remove_all(dir);
}
