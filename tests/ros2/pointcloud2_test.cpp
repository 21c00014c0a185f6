// decode_pointcloud2: layouts robots send, and each malformed kind answered with its fault.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "reloc/io/pointcloud2.hpp"

namespace reloc {
namespace {

constexpr uint8_t F32 = 7, F64 = 8, U16 = 4;

// A message owning its bytes; `view()` points into them.
struct Msg {
  Pc2View v;
  std::vector<uint8_t> bytes;
  Pc2View view() {
    Pc2View out = v;
    out.data = bytes.data();
    out.data_size = bytes.size();
    return out;
  }
};

template <typename T>
void put(std::vector<uint8_t>& b, std::size_t at, T value, bool big) {
  uint8_t raw[sizeof(T)];
  std::memcpy(raw, &value, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) b[at + i] = big ? raw[sizeof(T) - 1 - i] : raw[i];
}

// Points (x, y, z, i) in a layout: field order i, z, x, y with padding, as some drivers do.
Msg make(const std::vector<Eigen::Vector4d>& pts, uint32_t width, uint32_t height, uint8_t xyz_type, bool big = false,
         uint32_t row_pad = 0) {
  Msg m;
  const uint32_t s = xyz_type == F64 ? 8 : 4;
  m.v.fields = {
      {"intensity", 0, F32, 1}, {"z", 8, xyz_type, 1}, {"x", 8 + s, xyz_type, 1}, {"y", 8 + 2 * s, xyz_type, 1}};
  m.v.point_step = 8 + 3 * s + 4;  // 4 bytes of trailing padding
  m.v.width = width;
  m.v.height = height;
  m.v.row_step = width * m.v.point_step + row_pad;
  m.v.is_bigendian = big;
  m.bytes.assign(static_cast<std::size_t>(m.v.row_step) * height, 0xAB);
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const std::size_t at = (k / width) * m.v.row_step + (k % width) * m.v.point_step;
    put<float>(m.bytes, at, static_cast<float>(pts[k][3]), big);
    for (int a = 0; a < 3; ++a) {
      const std::size_t off = at + (a == 2 ? 8 : a == 0 ? 8 + s : 8 + 2 * s);
      if (xyz_type == F64)
        put<double>(m.bytes, off, pts[k][a], big);
      else
        put<float>(m.bytes, off, static_cast<float>(pts[k][a]), big);
    }
  }
  return m;
}

std::vector<Eigen::Vector4d> sample(std::size_t n) {
  std::vector<Eigen::Vector4d> p;
  for (std::size_t i = 0; i < n; ++i) p.emplace_back(0.5 * i, -1.25 * i, 0.1 + i, static_cast<double>(i % 5));
  return p;
}

void expect_same(const Pc2Decoded& d, const std::vector<Eigen::Vector4d>& pts) {
  ASSERT_EQ(d.cloud.size(), pts.size());
  ASSERT_EQ(d.cloud.intensity.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_FLOAT_EQ(d.cloud.xyz[i].x(), static_cast<float>(pts[i][0]));
    EXPECT_FLOAT_EQ(d.cloud.xyz[i].y(), static_cast<float>(pts[i][1]));
    EXPECT_FLOAT_EQ(d.cloud.xyz[i].z(), static_cast<float>(pts[i][2]));
    EXPECT_FLOAT_EQ(d.cloud.intensity[i], static_cast<float>(pts[i][3]));
  }
}

TEST(PointCloud2, ReordersFieldsAndSkipsPadding) {
  auto pts = sample(7);
  Msg m = make(pts, 7, 1, F32);
  std::string err;
  auto d = decode_pointcloud2(m.view(), err);
  ASSERT_TRUE(d) << err;
  EXPECT_TRUE(d->has_intensity);
  expect_same(*d, pts);
}

TEST(PointCloud2, Float64AndBigEndian) {
  auto pts = sample(5);
  for (bool big : {false, true})
    for (uint8_t t : {F32, F64}) {
      Msg m = make(pts, 5, 1, t, big);
      std::string err;
      auto d = decode_pointcloud2(m.view(), err);
      ASSERT_TRUE(d) << err << " big=" << big << " type=" << int(t);
      expect_same(*d, pts);
    }
}

TEST(PointCloud2, XyzOnlyPackedHasNoIntensity) {
  Msg m;
  m.v.fields = {{"x", 0, F32, 1}, {"y", 4, F32, 1}, {"z", 8, F32, 1}};
  m.v.point_step = 12;
  m.v.width = 2;
  m.v.height = 1;
  m.v.row_step = 24;
  m.bytes.resize(24);
  const float v[6] = {1, 2, 3, 4, 5, 6};
  std::memcpy(m.bytes.data(), v, 24);
  std::string err;
  auto d = decode_pointcloud2(m.view(), err);
  ASSERT_TRUE(d) << err;
  EXPECT_FALSE(d->has_intensity);
  EXPECT_TRUE(d->cloud.intensity.empty());
  ASSERT_EQ(d->cloud.size(), 2u);
  EXPECT_EQ(d->cloud.xyz[1], Eigen::Vector3f(4, 5, 6));
}

TEST(PointCloud2, OrganizedWithRowPaddingAndNaNs) {
  auto pts = sample(12);  // 4 x 3
  const double nan = std::numeric_limits<double>::quiet_NaN();
  pts[1][0] = nan;
  pts[6][2] = nan;
  pts[11][1] = std::numeric_limits<double>::infinity();
  Msg m = make(pts, 4, 3, F32, false, 16);
  std::string err;
  auto d = decode_pointcloud2(m.view(), err);
  ASSERT_TRUE(d) << err;
  EXPECT_EQ(d->skipped, 3u);
  std::vector<Eigen::Vector4d> finite;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (i != 1 && i != 6 && i != 11) finite.push_back(pts[i]);
  expect_same(*d, finite);
}

TEST(PointCloud2, Uint16IntensityIsRead) {
  Msg m;
  m.v.fields = {{"x", 0, F32, 1}, {"y", 4, F32, 1}, {"z", 8, F32, 1}, {"intensity", 12, U16, 1}};
  m.v.point_step = 16;
  m.v.width = 1;
  m.v.height = 1;
  m.v.row_step = 16;
  m.bytes.assign(16, 0);
  put<uint16_t>(m.bytes, 12, 700, false);
  std::string err;
  auto d = decode_pointcloud2(m.view(), err);
  ASSERT_TRUE(d) << err;
  EXPECT_FLOAT_EQ(d->cloud.intensity[0], 700.f);
}

// Each malformed kind: a mutation of a valid message and a word the error must contain.
struct Bad {
  const char* name;
  void (*mutate)(Msg&);
  const char* expect;
};

TEST(PointCloud2, MalformedCloudsNameTheirFault) {
  const Bad kinds[] = {
      {"zero width", [](Msg& m) { m.v.width = 0; }, "empty cloud"},
      {"zero height", [](Msg& m) { m.v.height = 0; }, "empty cloud"},
      {"absurd size",
       [](Msg& m) {
         m.v.width = 100000;
         m.v.height = 100000;
       },
       "exceeds the limit"},
      {"zero point_step", [](Msg& m) { m.v.point_step = 0; }, "point_step 0"},
      {"huge point_step", [](Msg& m) { m.v.point_step = 1 << 20; }, "point_step"},
      {"row_step too small", [](Msg& m) { m.v.row_step = m.v.point_step * m.v.width - 1; }, "row_step"},
      {"data short", [](Msg& m) { m.bytes.resize(m.bytes.size() - 1); }, "bytes, row_step * height needs"},
      {"no data", [](Msg& m) { m.bytes.clear(); }, "data has 0 bytes"},
      {"missing x", [](Msg& m) { m.v.fields[2].name = "u"; }, "missing field 'x'"},
      {"missing z", [](Msg& m) { m.v.fields.erase(m.v.fields.begin() + 1); }, "missing field 'z'"},
      {"duplicate y", [](Msg& m) { m.v.fields.push_back(m.v.fields[3]); }, "appears twice"},
      {"offset outside point_step", [](Msg& m) { m.v.fields[3].offset = m.v.point_step - 2; }, "outside point_step"},
      {"offset overflow", [](Msg& m) { m.v.fields[2].offset = 0xFFFFFFFFu; }, "outside point_step"},
      {"unsupported datatype", [](Msg& m) { m.v.fields[2].datatype = 9; }, "unsupported datatype 9"},
      {"integer coordinate", [](Msg& m) { m.v.fields[1].datatype = 5; }, "must be FLOAT32 or FLOAT64"},
      {"count != 1", [](Msg& m) { m.v.fields[3].count = 3; }, "count 3"},
      {"bad intensity", [](Msg& m) { m.v.fields[0].offset = 1000; }, "'intensity'"},
  };
  int checked = 0;
  for (const Bad& b : kinds) {
    Msg m = make(sample(6), 3, 2, F32);
    b.mutate(m);
    std::string err;
    auto d = decode_pointcloud2(m.view(), err);
    EXPECT_FALSE(d) << b.name;
    EXPECT_NE(err.find(b.expect), std::string::npos) << b.name << ": '" << err << "'";
    ++checked;
  }
  EXPECT_GE(checked, 10);
}

}  // namespace
}  // namespace reloc
