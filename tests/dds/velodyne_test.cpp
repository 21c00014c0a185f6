// Velodyne decoder on packets built here in the documented byte layout.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "dds_test_util.hpp"  // make_velodyne_packet
#include "reloc/client/velodyne.hpp"
#include "reloc/io/io_error.hpp"

using namespace reloc::client;
using reloc::test::make_velodyne_packet;
using reloc::test::put16;

TEST(Velodyne, Hdl32eGeometry) {
  // Only block 0, channel 15 (elevation 0) and channel 0 (-30.67) return, at 10 m.
  auto pkt = make_velodyne_packet(kProductHdl32e, 9000, 20, [](int blk, int c) -> uint16_t {
    return (blk == 0 && (c == 15 || c == 0)) ? 5000 : 0;
  });
  VelodynePacket p = decode_velodyne_packet(pkt.data(), pkt.size(), VelodyneModel::kHdl32e);
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.timestamp_us, 123456u);
  EXPECT_EQ(p.product_id, kProductHdl32e);
  EXPECT_EQ(p.return_mode, 0x37);
  EXPECT_EQ(p.bad_blocks, 0);
  ASSERT_EQ(p.points.size(), 2u);
  // Channel 0 first (packet order): elevation -30.67 deg, azimuth 90 deg -> -y.
  const double el = -30.67 * M_PI / 180;
  EXPECT_NEAR(p.points[0].x, 0.0, 1e-4);
  EXPECT_NEAR(p.points[0].y, -10.0 * std::cos(el), 1e-4);
  EXPECT_NEAR(p.points[0].z, 10.0 * std::sin(el), 1e-4);
  EXPECT_EQ(p.points[0].laser, 0);
  EXPECT_NEAR(p.points[1].y, -10.0, 1e-4);
  EXPECT_NEAR(p.points[1].z, 0.0, 1e-4);
  EXPECT_EQ(p.points[1].intensity, 15.f);
  EXPECT_EQ(p.first_azimuth, 9000);
  EXPECT_EQ(p.last_azimuth, 9000 + 11 * 20);
}

TEST(Velodyne, Vlp16SecondFiringIsInterpolated) {
  // Block 3, channel 1 (laser 1, +1 deg) and channel 17 (laser 1 again, second firing).
  auto pkt = make_velodyne_packet(kProductVlp16, 0, 40, [](int blk, int c) -> uint16_t {
    return (blk == 3 && (c == 1 || c == 17)) ? 2500 : 0;  // 5 m
  });
  VelodynePacket p = decode_velodyne_packet(pkt.data(), pkt.size(), VelodyneModel::kVlp16);
  ASSERT_TRUE(p.ok);
  ASSERT_EQ(p.points.size(), 2u);
  EXPECT_EQ(p.points[0].laser, 1);
  EXPECT_EQ(p.points[1].laser, 1);
  EXPECT_EQ(p.points[0].azimuth, 120);
  EXPECT_EQ(p.points[1].azimuth, 140);  // half-way to block 4 (160)
  const double el = 1.0 * M_PI / 180, az = 1.2 * M_PI / 180;
  EXPECT_NEAR(p.points[0].x, 5 * std::cos(el) * std::cos(az), 1e-4);
  EXPECT_NEAR(p.points[0].y, -5 * std::cos(el) * std::sin(az), 1e-4);
  EXPECT_NEAR(p.points[0].z, 5 * std::sin(el), 1e-4);
  EXPECT_EQ(velodyne_model_from_product(kProductVlp16), VelodyneModel::kVlp16);
  EXPECT_EQ(velodyne_model_from_product(0x99), std::nullopt);
}

TEST(Velodyne, RejectsWrongSizeAndBadBlocks) {
  auto pkt = make_velodyne_packet(kProductHdl32e, 0, 20, [](int, int) -> uint16_t { return 1000; });
  EXPECT_FALSE(decode_velodyne_packet(pkt.data(), 1205, VelodyneModel::kHdl32e).ok);
  EXPECT_FALSE(decode_velodyne_packet(nullptr, 1206, VelodyneModel::kHdl32e).ok);
  EXPECT_FALSE(decode_velodyne_packet(pkt.data(), 512, VelodyneModel::kHdl32e).ok);
  pkt[0] = 0x00;  // block 0 flag broken
  put16(pkt, 102, 40000);  // block 1 azimuth out of range
  VelodynePacket p = decode_velodyne_packet(pkt.data(), pkt.size(), VelodyneModel::kHdl32e);
  ASSERT_TRUE(p.ok);
  EXPECT_EQ(p.bad_blocks, 2);
  EXPECT_EQ(p.points.size(), 10u * 32u);
}

TEST(Velodyne, ArbitraryBytesNeverCrash) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int i = 0; i < 3000; ++i) {
    const std::size_t n = (i % 3 == 0) ? kVelodynePacketSize : static_cast<std::size_t>(rng() % 2000);
    std::vector<uint8_t> b(n);
    for (auto& x : b) x = static_cast<uint8_t>(byte(rng));
    if (n == kVelodynePacketSize && i % 2 == 0)
      for (int blk = 0; blk < 12; ++blk) put16(b, blk * 100, 0xEEFF);
    VelodynePacket p =
        decode_velodyne_packet(b.data(), b.size(), i % 2 ? VelodyneModel::kVlp16 : VelodyneModel::kHdl32e);
    for (const auto& pt : p.points) {
      ASSERT_TRUE(std::isfinite(pt.x) && std::isfinite(pt.y) && std::isfinite(pt.z));
      ASSERT_LT(std::sqrt(pt.x * pt.x + pt.y * pt.y + pt.z * pt.z), 131.1f);  // 65535 * 2 mm
    }
  }
}

TEST(Velodyne, RevolutionsSplitAtAzimuthWrap) {
  RevolutionAssembler rev;
  int completed = 0;
  std::size_t first_size = 0;
  // 2.5 turns of packets, 12 blocks x 0.2 deg each = 2.4 deg per packet.
  for (int az = 0; az < 36000 * 5 / 2; az += 240) {
    auto pkt =
        make_velodyne_packet(kProductHdl32e, az % 36000, 20, [](int, int c) -> uint16_t { return c == 15 ? 5000 : 0; });
    auto out = rev.add(decode_velodyne_packet(pkt.data(), pkt.size(), VelodyneModel::kHdl32e));
    if (out) {
      if (completed == 0) first_size = out->size();
      ++completed;
    }
  }
  EXPECT_EQ(completed, 2);
  EXPECT_EQ(first_size, 36000u / 20u);  // one point per block over a full turn
  auto tail = rev.flush();
  ASSERT_TRUE(tail.has_value());
  EXPECT_EQ(tail->size(), 36000u / 20u / 2u);
  EXPECT_EQ(rev.revolutions(), 3u);
}

TEST(Velodyne, PcapReaderFindsUdpPayloads) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("reloc_velodyne_" + std::to_string(::getpid()) + ".pcap")).string();
  auto pkt = make_velodyne_packet(kProductVlp16, 100, 40, [](int, int) -> uint16_t { return 3000; });
  {
    std::ofstream f(path, std::ios::binary);
    auto w32 = [&](uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
    auto w16 = [&](uint16_t v) { f.write(reinterpret_cast<const char*>(&v), 2); };
    w32(0xa1b2c3d4);
    w16(2);
    w16(4);
    w32(0);
    w32(0);
    w32(65535);
    w32(1);  // Ethernet
    for (int i = 0; i < 3; ++i) {
      std::vector<uint8_t> frame(14 + 20 + 8 + pkt.size(), 0);
      frame[12] = 0x08;
      frame[13] = 0x00;  // IPv4
      frame[14] = 0x45;
      frame[14 + 9] = 17;  // IHL 5, UDP
      const uint16_t dport = i == 1 ? 2369 : 2368;  // one for another port
      frame[34 + 2] = dport >> 8;
      frame[34 + 3] = dport & 0xFF;
      const uint16_t ulen = static_cast<uint16_t>(8 + pkt.size());
      frame[34 + 4] = ulen >> 8;
      frame[34 + 5] = ulen & 0xFF;
      std::copy(pkt.begin(), pkt.end(), frame.begin() + 42);
      w32(0);
      w32(0);
      w32(static_cast<uint32_t>(frame.size()));
      w32(static_cast<uint32_t>(frame.size()));
      f.write(reinterpret_cast<const char*>(frame.data()), static_cast<std::streamsize>(frame.size()));
    }
    w32(0);
    w32(0);
    w32(5000);
    w32(5000);  // truncated last record
    f.write("xx", 2);
  }
  int found = 0;
  PcapStats st = read_pcap_udp(path, 2368, [&](const uint8_t* d, std::size_t n) {
    ASSERT_EQ(n, kVelodynePacketSize);
    EXPECT_TRUE(decode_velodyne_packet(d, n, VelodyneModel::kVlp16).ok);
    ++found;
  });
  EXPECT_EQ(found, 2);
  EXPECT_EQ(st.records, 3u);
  EXPECT_EQ(st.skipped, 1u);
  {
    std::ofstream f(path, std::ios::binary);
    f << "this is not a capture file at all";
  }
  EXPECT_THROW(read_pcap_udp(path, 0, [](const uint8_t*, std::size_t) {}), reloc::IoError);
  std::filesystem::remove(path);
}
