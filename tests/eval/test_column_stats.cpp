// reloc::eval::column_stats: the numbers the bench drivers print, and the errors of bad CSVs.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "eval_test_util.hpp"
#include "reloc/eval/column_stats.hpp"
#include "reloc/io/io_error.hpp"

namespace {

std::string write(const std::string& name, const std::string& text) {
  static const std::string dir = reloc::eval::testing::temp_dir("column_stats");  // once: it empties the dir
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(ColumnStats, PercentilesOverFilesAndNanCellsCountedApart) {
  const auto a = write("a.csv", "index,latency_ms\n0,1\n1,2\n2,nan\n");
  const auto b = write("b.csv", "latency_ms,index\n3,0\n4,1\n\n");  // the column elsewhere; a blank line
  const auto st = reloc::eval::column_stats({a, b}, "latency_ms");
  EXPECT_EQ(st.rows, 5u);
  EXPECT_EQ(st.n, 4u);
  EXPECT_DOUBLE_EQ(st.mean, 2.5);
  EXPECT_DOUBLE_EQ(st.p50, 2.5);  // interpolated between 2 and 3
  EXPECT_NEAR(st.p99, 3.97, 1e-12);
}

TEST(ColumnStats, NoValuesIsNanNotZero) {
  const auto a = write("a.csv", "x\nnan\n");
  const auto st = reloc::eval::column_stats({a}, "x");
  EXPECT_EQ(st.n, 0u);
  EXPECT_TRUE(std::isnan(st.mean));
  EXPECT_TRUE(std::isnan(st.p50));
}

TEST(ColumnStats, BadCellsAndMissingColumnsNameTheFileAndLine) {
  const auto bad = write("bad.csv", "x,y\n1,2\n1e,2\n");
  try {
    reloc::eval::column_stats({bad}, "x");
    FAIL() << "no error";
  } catch (const reloc::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:3"), std::string::npos) << e.what();
  }
  const auto short_row = write("short.csv", "x,y\n1\n");
  EXPECT_THROW(reloc::eval::column_stats({short_row}, "x"), reloc::IoError);
  EXPECT_THROW(reloc::eval::column_stats({bad}, "z"), reloc::IoError);
}
