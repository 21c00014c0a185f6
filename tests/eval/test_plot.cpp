#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "eval_test_util.hpp"
#include "reloc/eval/plots.hpp"
#include "reloc/plot/plot.hpp"

namespace pl = reloc::plot;

namespace {

// Decodes the file with libpng's low-level reader (independently of reloc::plot::read_png):
// checks the signature, reads every row, returns the IHDR size; false when it is not a PNG.
bool decode_png(const std::string& path, int& w, int& h) {
  FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) return false;
  unsigned char sig[8];
  if (std::fread(sig, 1, 8, fp) != 8 || png_sig_cmp(sig, 0, 8) != 0) {
    std::fclose(fp);
    return false;
  }
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(fp);
    return false;
  }
  png_init_io(png, fp);
  png_set_sig_bytes(png, 8);
  png_read_png(png, info, PNG_TRANSFORM_IDENTITY, nullptr);
  w = int(png_get_image_width(png, info));
  h = int(png_get_image_height(png, info));
  png_destroy_read_struct(&png, &info, nullptr);
  std::fclose(fp);
  return true;
}

}  // namespace

TEST(Canvas, LineDotAndRectTouchTheRightPixels) {
  pl::Canvas c(50, 40);
  c.line(5, 10, 45, 10, pl::kBlack, 1.0);
  EXPECT_EQ(c.get(25, 10), pl::kBlack);
  EXPECT_EQ(c.get(25, 14), pl::kWhite);
  EXPECT_EQ(c.get(2, 10), pl::kWhite);  // stops at the end point
  c.dot(20, 30, 3, pl::kRed);
  EXPECT_EQ(c.get(20, 30), pl::kRed);
  EXPECT_EQ(c.get(20, 36), pl::kWhite);
  c.fill_rect(48, 38, 60, 60, pl::kGrey);  // clipped, no crash
  EXPECT_EQ(c.get(49, 39), pl::kGrey);
  c.line(NAN, 0, 10, 10, pl::kBlack);  // ignored
  c.line(-1e9, -1e9, 1e9, 1e9, pl::kBlack, 1.0);  // clipped to the canvas
  EXPECT_EQ(c.get(1, 1), pl::kBlack);
  EXPECT_THROW(c.get(50, 0), std::out_of_range);
  EXPECT_THROW(pl::Canvas(0, 10), std::invalid_argument);
}

TEST(Canvas, TickTextDrawsDigits) {
  pl::Canvas c(40, 10);
  EXPECT_EQ(c.text(1, 1, "10.5", pl::kBlack), pl::Canvas::text_width("10.5"));
  int dark = 0;
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 40; ++x) dark += c.get(x, y) == pl::kBlack;
  EXPECT_GT(dark, 10);
}

TEST(Png, WriteReadRoundTripKeepsPixelsAndSize) {
  const auto dir = reloc::eval::testing::temp_dir("png");
  pl::Canvas c(17, 9, pl::Rgb{1, 2, 3});
  c.set(16, 8, pl::Rgb{200, 100, 50});
  pl::write_png(dir + "/a.png", c);
  int w = 0, h = 0;
  ASSERT_TRUE(decode_png(dir + "/a.png", w, h));
  EXPECT_EQ(w, 17);
  EXPECT_EQ(h, 9);
  const pl::Canvas r = pl::read_png(dir + "/a.png");
  EXPECT_EQ(r.pixels(), c.pixels());
  // Not a PNG / missing file: clear errors.
  std::ofstream(dir + "/bad.png") << "not a png";
  EXPECT_THROW(pl::read_png(dir + "/bad.png"), std::runtime_error);
  EXPECT_THROW(pl::read_png(dir + "/missing.png"), std::runtime_error);
  EXPECT_THROW(pl::write_png("/nonexistent-dir/a.png", c), std::runtime_error);
}

TEST(Colormap, HeatMapEndsAndCap) {
  const pl::Rgb lo = pl::heat_color(0, 5), hi = pl::heat_color(5, 5);
  EXPECT_GT(lo.b, 200);
  EXPECT_LT(lo.r, 30);
  EXPECT_GT(hi.r, 200);
  EXPECT_LT(hi.b, 30);
  EXPECT_EQ(pl::heat_color(50, 5), hi);  // capped
  EXPECT_EQ(pl::heat_color(-1, 5), lo);
  EXPECT_EQ(pl::heat_color(NAN, 5), pl::kGrey);
  EXPECT_EQ(pl::to_hex(pl::Rgb{255, 0, 16}), "#ff0010");
}

TEST(Ticks, NiceStepsAndLabels) {
  const auto t = pl::nice_ticks(0, 10, 5);
  ASSERT_EQ(t.size(), 6u);
  EXPECT_DOUBLE_EQ(t[1], 2);
  EXPECT_DOUBLE_EQ(t.back(), 10);
  const auto u = pl::nice_ticks(-0.33, 0.61, 6);
  EXPECT_DOUBLE_EQ(u.front(), -0.2);
  EXPECT_EQ(pl::tick_label(0.30000000000000004, 0.1), "0.3");
  EXPECT_EQ(pl::tick_label(-1e-17, 0.1), "0.0");
  EXPECT_EQ(pl::tick_label(250, 50), "250");
  EXPECT_TRUE(pl::nice_ticks(NAN, 1).empty());
  EXPECT_EQ(pl::nice_ticks(3, 3).size(), 1u);
}

TEST(Chart, LineAndScatterChartsHaveRequestedSize) {
  const auto dir = reloc::eval::testing::temp_dir("chart");
  pl::Chart c;
  c.title = "loss";
  c.series.push_back(pl::line_series({0, 1, 2, 3}, {4, 2, NAN, 1}, pl::palette(0), "train"));
  c.series.push_back(pl::heat_scatter_series({0, 1, 2}, {1, 2, 3}, {0, 2.5, 9}, 5.0, "err"));
  c.colorbar_max = 5.0;
  pl::save_chart_png(dir + "/c.png", c, 640, 480);
  int w = 0, h = 0;
  ASSERT_TRUE(decode_png(dir + "/c.png", w, h));
  EXPECT_EQ(w, 640);
  EXPECT_EQ(h, 480);
  // Something was drawn in the series colour.
  const pl::Canvas img = pl::read_png(dir + "/c.png");
  bool has_blue = false;
  for (int y = 0; y < h && !has_blue; ++y)
    for (int x = 0; x < w && !has_blue; ++x) has_blue = img.get(x, y) == pl::palette(0);
  EXPECT_TRUE(has_blue);
  pl::save_chart_svg(dir + "/c.svg", c, 640, 480);
  std::ifstream f(dir + "/c.svg");
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find("<svg"), std::string::npos);
  EXPECT_NE(ss.str().find("<polyline"), std::string::npos);
  EXPECT_NE(ss.str().find(">loss</text>"), std::string::npos);
  EXPECT_NE(ss.str().find(">train</text>"), std::string::npos);
  // Empty chart and bar chart render without data.
  pl::save_chart_png(dir + "/empty.png", pl::Chart{}, 300, 200);
  pl::BarChart b;
  b.categories = {"a", "b"};
  b.series_labels = {"m"};
  b.values = {{1.0, NAN}};
  pl::save_bar_chart_png(dir + "/bars.png", b, 400, 300);
  ASSERT_TRUE(decode_png(dir + "/bars.png", w, h));
  EXPECT_EQ(w, 400);
}

TEST(EvalPlots, TrajectoryAndErrorPicturesAreValidPngsOfRequestedSize) {
  const auto dir = reloc::eval::testing::temp_dir("evalplots");
  reloc::Dataset ds;
  ds.sequences.push_back(reloc::eval::testing::straight_sequence("s", 20));
  std::vector<reloc::ResultRow> rows;
  for (int i = 0; i < 20; ++i)
    rows.push_back(reloc::eval::testing::result("s", i, 0.3 * i, 0.1 * i, i == 7 ? "timeout" : "ok"));
  const auto me = reloc::eval::evaluate_method("m", rows, ds);
  reloc::eval::PlotOptions opt;
  opt.width = 500;
  opt.height = 300;
  opt.svg = true;
  reloc::eval::plot_trajectory(dir + "/traj.png", "m - s", me.queries[0], ds.sequences[0], opt);
  reloc::eval::plot_errors_over_time(dir + "/err.png", "m - s", me.queries[0], opt);
  for (const char* name : {"/traj.png", "/err.png"}) {
    int w = 0, h = 0;
    ASSERT_TRUE(decode_png(dir + name, w, h)) << name;
    EXPECT_EQ(w, 500);
    EXPECT_EQ(h, 300);
  }
  // The estimate dots go from blue (small error) to red (capped at 5 m).
  const pl::Canvas img = pl::read_png(dir + "/traj.png");
  int red = 0, blue = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const auto p = img.get(x, y);
      red += p == pl::heat_color(5, 5);
      blue += p == pl::heat_color(0, 5);
    }
  EXPECT_GT(red, 0);
  EXPECT_GT(blue, 0);
  EXPECT_TRUE(std::ifstream(dir + "/traj.svg").good());
  EXPECT_EQ(reloc::eval::slug("ReLoc full (LFE)"), "reloc_full_lfe");
  EXPECT_EQ(reloc::eval::slug("///"), "unnamed");
}
