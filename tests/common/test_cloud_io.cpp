#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "reloc/io/cloud_io.hpp"
#include "reloc/io/io_error.hpp"
#include "reloc/sim/point_class.hpp"
#include "test_util.hpp"

using namespace reloc;
namespace fs = std::filesystem;

namespace {
PointCloud sample_cloud() {
  PointCloud c;
  c.push_back({1.5f, -2.25f, 0.5f}, 7.f);
  c.push_back({-30.f, 12.f, 3.f}, 200.f);
  c.push_back({0.f, 0.f, -1.75f}, 0.f);
  return c;
}
void expect_same(const PointCloud& a, const PointCloud& b, float tol) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(a.xyz[i].isApprox(b.xyz[i], tol) || (a.xyz[i] - b.xyz[i]).norm() < tol) << i;
    EXPECT_NEAR(a.intensity[i], b.intensity[i], 1e-3) << i;
  }
}
void write_raw(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }
}  // namespace

TEST(CloudIo, KittiBinRoundTripAndByteLayout) {
  test::TempDir d;
  write_kitti_bin(d.str("a.bin"), sample_cloud());
  EXPECT_EQ(fs::file_size(d.str("a.bin")), 3u * 16u);
  std::ifstream f(d.str("a.bin"), std::ios::binary);
  float first[4];
  f.read(reinterpret_cast<char*>(first), 16);
  EXPECT_FLOAT_EQ(first[0], 1.5f);
  EXPECT_FLOAT_EQ(first[3], 7.f);
  expect_same(read_kitti_bin(d.str("a.bin")), sample_cloud(), 1e-6f);
  expect_same(read_cloud(d.str("a.bin")), sample_cloud(), 1e-6f);
}

TEST(CloudIo, TruncatedBinNamesTheFile) {
  test::TempDir d;
  write_raw(d.str("t.bin"), std::string(37, '\0'));
  try {
    read_kitti_bin(d.str("t.bin"));
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("t.bin"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos);
  }
  EXPECT_THROW(read_kitti_bin(d.str("missing.bin")), IoError);
  EXPECT_THROW(read_nclt_bin(d.str("t.bin")), IoError);  // 37 % 8 != 0
}

TEST(CloudIo, NcltLayoutScalesAndOffsets) {
  test::TempDir d;
  // One point: x = 20000 -> 0 m, y = 20200 -> 1 m, z = 0 -> -100 m, intensity 9, laser 3.
  const uint16_t v[3] = {20000, 20200, 0};
  std::string bytes(reinterpret_cast<const char*>(v), 6);
  bytes += char(9);
  bytes += char(3);
  write_raw(d.str("n.bin"), bytes);
  const PointCloud c = read_nclt_bin(d.str("n.bin"));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_NEAR(c.xyz[0].x(), 0.f, 1e-4);
  EXPECT_NEAR(c.xyz[0].y(), 1.f, 1e-4);
  EXPECT_NEAR(c.xyz[0].z(), -100.f, 1e-4);
  EXPECT_FLOAT_EQ(c.intensity[0], 9.f);
  write_nclt_bin(d.str("n2.bin"), sample_cloud());
  expect_same(read_nclt_bin(d.str("n2.bin")), sample_cloud(), 0.003f);
}

TEST(CloudIo, OxfordIsPlanar) {
  test::TempDir d;
  // 2 points planar: x0 x1 y0 y1 z0 z1 i0 i1
  const float v[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  write_raw(d.str("o.bin"), std::string(reinterpret_cast<const char*>(v), sizeof v));
  const PointCloud c = read_oxford_bin(d.str("o.bin"));
  ASSERT_EQ(c.size(), 2u);
  EXPECT_TRUE(c.xyz[0].isApprox(Eigen::Vector3f(1, 3, 5)));
  EXPECT_TRUE(c.xyz[1].isApprox(Eigen::Vector3f(2, 4, 6)));
  EXPECT_FLOAT_EQ(c.intensity[1], 8.f);
  write_oxford_bin(d.str("o2.bin"), sample_cloud());
  expect_same(read_oxford_bin(d.str("o2.bin")), sample_cloud(), 1e-6f);
}

TEST(CloudIo, PcdAndPlyRoundTrip) {
  test::TempDir d;
  write_pcd(d.str("a.pcd"), sample_cloud(), true);
  expect_same(read_pcd(d.str("a.pcd")), sample_cloud(), 1e-6f);
  write_pcd(d.str("b.pcd"), sample_cloud(), false);
  expect_same(read_cloud(d.str("b.pcd")), sample_cloud(), 1e-4f);
  write_ply(d.str("a.ply"), sample_cloud());
  expect_same(read_ply(d.str("a.ply")), sample_cloud(), 1e-6f);
}

TEST(CloudIo, PcdWithWrongHeaderIsRejected) {
  test::TempDir d;
  write_raw(d.str("bad.pcd"),
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
            "WIDTH 5\nHEIGHT 1\nPOINTS 5\nDATA ascii\n1 2 3\n");
  try {
    read_pcd(d.str("bad.pcd"));
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pcd"), std::string::npos);
  }
  write_raw(d.str("garbage.pcd"), "hello world\n");
  EXPECT_THROW(read_pcd(d.str("garbage.pcd")), IoError);
  write_raw(d.str("noxyz.pcd"),
            "VERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n");
  EXPECT_THROW(read_pcd(d.str("noxyz.pcd")), IoError);
  EXPECT_THROW(read_cloud(d.str("x.xyz")), IoError);
}

TEST(CloudIo, PlyWithOverstatedCountIsRejectedBeforeAllocating) {
  // Found by fuzz_ply: PCL sized its buffer from the header's count and ran out of memory.
  test::TempDir d;
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 999999993\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n";
  write_raw(d.str("huge.ply"), header + std::string(24, '\0'));
  try {
    read_ply(d.str("huge.ply"));
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("huge.ply"), std::string::npos);
  }
  write_raw(d.str("short.ply"),
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n1 2 3\n");
  EXPECT_THROW(read_ply(d.str("short.ply")), IoError);
  write_raw(d.str("notply.ply"), "hello\n");
  EXPECT_THROW(read_ply(d.str("notply.ply")), IoError);
  // The smallest honest ascii file, last newline missing, still reads.
  write_raw(d.str("ok.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n1 2 3\n4 5 6");
  EXPECT_EQ(read_ply(d.str("ok.ply")).size(), 2u);
}

TEST(CloudIo, RealHdl64Scans) {
  const fs::path dir = fs::path(test::shared_data()) / "kitti-raw-hdl64";
  if (!fs::is_directory(dir)) GTEST_SKIP() << "shared data not found at " << dir;
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".pcd") continue;
    const PointCloud c = read_pcd(e.path().string());
    EXPECT_GT(c.size(), 100000u) << e.path();
    EXPECT_LT(c.size(), 140000u) << e.path();
    float max_r = 0;
    for (const auto& p : c.xyz) max_r = std::max(max_r, p.norm());
    EXPECT_GT(max_r, 30.f);
    EXPECT_LT(max_r, 130.f);
    ++n;
  }
  EXPECT_EQ(n, 22);
}

TEST(CloudIo, LabelsRoundTrip) {
  test::TempDir d;
  std::vector<PointLabel> l = {{1, 0}, {6, kLabelDynamicFlag}, {3, 0}};
  write_labels(d.str("a.label"), l);
  EXPECT_EQ(fs::file_size(d.str("a.label")), 12u);
  const auto r = read_labels(d.str("a.label"));
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[1].cls, 6);
  EXPECT_TRUE(r[1].dynamic());
  EXPECT_FALSE(r[0].dynamic());
  EXPECT_STREQ(point_class_name(PointClass::kMovingCar), "moving_car");
}
