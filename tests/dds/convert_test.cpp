// ScanRequest <-> PointCloud conversion and the server's pre-compute validation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "reloc/dds/convert.hpp"
#include "reloc/dds/participant.hpp"

using namespace reloc;
using reloc::dds::ScanLimits;

namespace {

PointCloud grid_cloud(int n) {
  PointCloud c;
  for (int i = 0; i < n; ++i) c.push_back(Eigen::Vector3f(0.1f * (i % 50), 0.3f * (i / 50), 1.0f), 0.5f);
  return c;
}

msg::ScanRequest good_request(int n = 500) {
  msg::ScanRequest r;
  r.robot_id("r1");
  r.request_id(1);
  r.scene("town");
  reloc::dds::fill_scan_points(grid_cloud(n), 0.f, false, r);
  return r;
}

auto scenes = [](const std::string& s) -> std::optional<float> {
  if (s == "town") return 0.25f;
  return std::nullopt;
};

msg::ReplyStatus status_of(const msg::ScanRequest& r, const ScanLimits& lim = {}) {
  auto e = reloc::dds::validate_scan_request(r, lim, scenes);
  return e ? e->status : msg::STATUS_OK;
}

}  // namespace

TEST(DdsConvert, RawRoundTrip) {
  PointCloud c = grid_cloud(300);
  msg::ScanRequest r;
  reloc::dds::fill_scan_points(c, 0.f, true, r);
  EXPECT_EQ(r.layout(), msg::LAYOUT_XYZI_F32);
  EXPECT_EQ(r.num_points(), 300u);
  EXPECT_EQ(r.points().size(), 1200u);
  PointCloud back = reloc::dds::scan_request_to_cloud(r);
  ASSERT_EQ(back.size(), c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(back.xyz[i], c.xyz[i]);
    EXPECT_EQ(back.intensity[i], c.intensity[i]);
  }
  reloc::dds::fill_scan_points(c, 0.f, false, r);
  EXPECT_EQ(r.layout(), msg::LAYOUT_XYZ_F32);
  EXPECT_EQ(r.points().size(), 900u);
}

TEST(DdsConvert, VoxelizedRequestHasOneMeanPerVoxel) {
  PointCloud c;
  // 4 points in voxel (0,0,0) and 2 in voxel (4,0,0) at 0.25 m.
  for (float x : {0.01f, 0.02f, 0.03f, 0.04f}) c.push_back(Eigen::Vector3f(x, 0.1f, 0.1f));
  for (float x : {1.01f, 1.03f}) c.push_back(Eigen::Vector3f(x, 0.1f, 0.1f));
  msg::ScanRequest r;
  reloc::dds::fill_scan_points(c, 0.25f, false, r);
  EXPECT_EQ(r.layout(), msg::LAYOUT_VOXELS_XYZ_F32);
  EXPECT_FLOAT_EQ(r.voxel_size(), 0.25f);
  ASSERT_EQ(r.num_points(), 2u);
  EXPECT_NEAR(r.points()[0], 0.025f, 1e-6);
  EXPECT_NEAR(r.points()[3], 1.02f, 1e-6);
}

TEST(DdsValidate, AcceptsGoodRequests) {
  EXPECT_EQ(status_of(good_request()), msg::STATUS_OK);
  msg::ScanRequest v;
  v.scene("town");
  reloc::dds::fill_scan_points(grid_cloud(2000), 0.25f, false, v);
  EXPECT_EQ(status_of(v), msg::STATUS_OK);
}

TEST(DdsValidate, EachBadInputHasItsStatusAndMessage) {
  ScanLimits lim;
  lim.max_points = 1000;
  auto expect = [&](msg::ScanRequest r, msg::ReplyStatus want, const std::string& word) {
    auto e = reloc::dds::validate_scan_request(r, lim, scenes);
    ASSERT_TRUE(e.has_value()) << "expected failure containing '" << word << "'";
    EXPECT_EQ(e->status, want) << e->message;
    EXPECT_NE(e->message.find(word), std::string::npos) << e->message;
  };
  auto r = good_request();
  r.scene("nowhere");
  expect(r, msg::STATUS_UNKNOWN_SCENE, "unknown scene");
  r = good_request();
  r.scene("");
  expect(r, msg::STATUS_BAD_INPUT, "empty scene");
  r.scene(std::string(500, 'x'));
  expect(r, msg::STATUS_BAD_INPUT, "scene name");
  r = good_request();
  r.robot_id(std::string(lim.max_robot_id, 'r'));
  EXPECT_FALSE(reloc::dds::validate_scan_request(r, lim, scenes).has_value()) << "at the limit";
  r.robot_id(std::string(lim.max_robot_id + 1, 'r'));
  expect(r, msg::STATUS_BAD_INPUT, "robot id of 129 characters (max 128)");
  r = good_request();
  r.frame_id(std::string(1 << 16, 'f'));
  expect(r, msg::STATUS_BAD_INPUT, "frame_id of 65536 characters (max 256)");
  r = good_request();
  r.points().clear();
  r.num_points(0);
  expect(r, msg::STATUS_BAD_INPUT, "empty scan");
  expect(good_request(20), msg::STATUS_BAD_INPUT, "too few");
  r = good_request();
  r.num_points(5'000'000);  // declared count checked before the data
  expect(r, msg::STATUS_BAD_INPUT, "too many");
  expect(good_request(1500), msg::STATUS_BAD_INPUT, "too many");
  r = good_request();
  r.points()[7] = std::numeric_limits<float>::quiet_NaN();
  expect(r, msg::STATUS_BAD_INPUT, "non-finite");
  r = good_request();
  r.points()[5] = std::numeric_limits<float>::infinity();
  expect(r, msg::STATUS_BAD_INPUT, "non-finite");
  r = good_request();
  r.points()[3] = 2e4f;
  expect(r, msg::STATUS_BAD_INPUT, "absurd");
  r = good_request();
  r.layout(static_cast<msg::PointLayout>(9));
  expect(r, msg::STATUS_BAD_INPUT, "unknown point layout");
  r = good_request();
  r.points().pop_back();
  expect(r, msg::STATUS_BAD_INPUT, "inconsistent");
  r = good_request();
  r.num_points(r.num_points() - 1);
  expect(r, msg::STATUS_BAD_INPUT, "inconsistent");
  r = good_request();
  r.layout(msg::LAYOUT_VOXELS_XYZ_F32);
  r.voxel_size(0.5f);
  expect(r, msg::STATUS_BAD_INPUT, "voxel size mismatch");
  r.voxel_size(0.f);
  expect(r, msg::STATUS_BAD_INPUT, "voxel_size");
  r = good_request();
  r.voxel_size(0.25f);  // raw layout declaring a voxel size
  expect(r, msg::STATUS_BAD_INPUT, "voxel_size 0");
}

TEST(DdsConvert, ResultReplyRoundTrip) {
  LocalizeResult r;
  r.ok = true;
  r.solve.valid = true;
  r.solve.T_world_lidar = Eigen::Translation3d(1, 2, 3) * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ());
  r.solve.num_inliers = 40;
  r.solve.inlier_ratio = 0.5;
  r.solve.covariance(2, 3) = 0.125;
  r.num_correspondences = 80;
  r.timings.backbone_ms = 12.5;
  r.scene = "town";
  r.model_version = "v3";
  msg::PoseReply rep;
  reloc::dds::result_to_reply(r, rep);
  rep.status(msg::STATUS_OK);
  LocalizeResult back = reloc::dds::reply_to_result(rep);
  EXPECT_TRUE(back.ok);
  EXPECT_TRUE(back.solve.T_world_lidar.isApprox(r.solve.T_world_lidar, 1e-12));
  EXPECT_EQ(back.solve.num_inliers, 40);
  EXPECT_DOUBLE_EQ(back.solve.covariance(2, 3), 0.125);
  EXPECT_EQ(back.num_correspondences, 80);
  EXPECT_FLOAT_EQ(static_cast<float>(back.timings.backbone_ms), 12.5f);
  EXPECT_EQ(back.model_version, "v3");
  EXPECT_STREQ(reloc::dds::status_name(msg::STATUS_LOW_CONFIDENCE), "low_confidence");
  EXPECT_EQ(back.status, LocalizeStatus::kOk);
  rep.status(msg::STATUS_LOW_CONFIDENCE);
  EXPECT_EQ(reloc::dds::reply_to_result(rep).status, LocalizeStatus::kNoPose);
  rep.status(msg::STATUS_BAD_INPUT);
  EXPECT_EQ(reloc::dds::reply_to_result(rep).status, LocalizeStatus::kBadInput);
  rep.status(msg::STATUS_INTERNAL);
  EXPECT_EQ(reloc::dds::reply_to_result(rep).status, LocalizeStatus::kInternal);
  EXPECT_FALSE(reloc::dds::reply_to_result(rep).ok);
}

TEST(DdsConfig, ProfileSelection) {
  reloc::dds::DdsConfig c;
  c.profile = "udp";
  EXPECT_EQ(reloc::dds::resolve_dds_config(c).profile, "udp");
  c.profile = "tcp";
  EXPECT_THROW(reloc::dds::resolve_dds_config(c), reloc::dds::DdsError);
  c.profile = "shm";
  c.domain = 300;
  EXPECT_THROW(reloc::dds::resolve_dds_config(c), reloc::dds::DdsError);
  c.domain = 1;
  c.profiles_file = "/nonexistent/profiles.xml";
  EXPECT_THROW(reloc::dds::resolve_dds_config(c), reloc::dds::DdsError);
}
