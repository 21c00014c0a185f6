// ScanRequest <-> PointCloud conversion and the server's pre-compute validation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include <unistd.h>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "LocalizationPubSubTypes.h"
#include "TrainingPubSubTypes.h"
#include "reloc/dds/checked_type.hpp"
#include "reloc/dds/convert.hpp"
#include "reloc/dds/participant.hpp"
#include "reloc/io/confined_path.hpp"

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

namespace {
// A sample's CDR bytes through the generated deserializer, as the server's DataReader (and
// fuzz_scan_request) get them.
bool from_cdr(const std::vector<uint8_t>& bytes, msg::ScanRequest& out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes.size()));
  std::copy(bytes.begin(), bytes.end(), payload.data);
  payload.length = static_cast<uint32_t>(bytes.size());
  reloc::dds::CheckedPubSubType<msg::ScanRequestPubSubType> type;
  return type.deserialize(&payload, &out);
}

std::vector<uint8_t> fuzz_seed(const std::string& name, const std::string& target = "scan_request") {
  const char* src = std::getenv("RELOC_SOURCE_DIR");
  std::ifstream f(std::string(src ? src : ".") + "/tests/fuzz/corpus/" + target + "/" + name, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
}  // namespace

// The ScanRequest fuzz target's seeds are what a real writer puts on the wire: a request survives
// the CDR round trip, the valid seeds pass the server's validation and the broken ones get the
// status they were written to get (so the fuzzer starts past the deserializer).
TEST(DdsValidate, FuzzSeedsAreTheSamplesAWriterSends) {
  msg::ScanRequestPubSubType type;
  msg::ScanRequest sent = good_request(), back;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sent)());
  ASSERT_TRUE(type.serialize(&sent, &payload));
  ASSERT_TRUE(from_cdr(std::vector<uint8_t>(payload.data, payload.data + payload.length), back));
  EXPECT_EQ(back.points(), sent.points());
  EXPECT_EQ(back.robot_id(), "r1");

  ScanLimits limits;
  limits.min_points = 1;
  for (const char* seed : {"seed_valid_xyz", "seed_valid_voxels", "seed_valid_xyzi"}) {
    const std::vector<uint8_t> bytes = fuzz_seed(seed);
    ASSERT_FALSE(bytes.empty()) << seed;
    msg::ScanRequest r;
    ASSERT_TRUE(from_cdr(bytes, r)) << seed;
    const auto err = reloc::dds::validate_scan_request(r, limits, scenes);
    EXPECT_FALSE(err) << seed << ": " << err->message;
  }
  const std::pair<const char*, const char*> broken[] = {{"seed_count_mismatch", "inconsistent"},
                                                        {"seed_unknown_scene", "unknown scene"},
                                                        {"seed_nan_point", "non-finite"}};
  for (const auto& [seed, why] : broken) {
    msg::ScanRequest r;
    ASSERT_TRUE(from_cdr(fuzz_seed(seed), r)) << seed;
    const auto err = reloc::dds::validate_scan_request(r, limits, scenes);
    ASSERT_TRUE(err) << seed;
    EXPECT_NE(err->message.find(why), std::string::npos) << seed << ": " << err->message;
  }
  msg::ScanRequest r;
  std::vector<uint8_t> cut = fuzz_seed("seed_valid_xyz");
  cut.resize(cut.size() / 2);
  EXPECT_FALSE(from_cdr(cut, r));  // a truncated sample is refused by the deserializer
  std::vector<uint8_t> bad = fuzz_seed("seed_valid_xyz");
  bad[0] = 0x7f;  // not a CDR encapsulation: the generated code throws, the checked type drops it
  eprosima::fastrtps::rtps::SerializedPayload_t raw(static_cast<uint32_t>(bad.size()));
  std::copy(bad.begin(), bad.end(), raw.data);
  raw.length = static_cast<uint32_t>(bad.size());
  EXPECT_THROW(msg::ScanRequestPubSubType().deserialize(&raw, &r), std::exception);
  EXPECT_FALSE(from_cdr(bad, r));
}

// The ModelReady fuzz target's seeds: the valid one is byte for byte what the generated type writes
// for the trainer's announcement, and the server's model-root check accepts only the path that
// stays inside the root (no '..', no absolute path elsewhere, no symlink out of it).
TEST(DdsValidate, ModelReadySeedsAreWhatATrainerSendsAndOnlyPathsInsideTheRootPass) {
  msg::ModelReady sent;
  sent.scene("town");
  sent.version("20261223T000000Z");
  sent.path("town/town.safetensors");
  sent.backbone_path("models/backbone.safetensors");
  std::string sha;
  for (int i = 0; i < 32; ++i) sha += "ab";
  sent.sha256(sha);
  msg::ModelReadyPubSubType plain;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(plain.getSerializedSizeProvider(&sent)());
  ASSERT_TRUE(plain.serialize(&sent, &payload));
  EXPECT_EQ(std::vector<uint8_t>(payload.data, payload.data + payload.length), fuzz_seed("seed_valid", "model_ready"));

  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("reloc_model_root_test_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "town");
  fs::create_directory_symlink("/", root / "escape");
  fs::create_directory_symlink("..", root / "up");
  const std::pair<const char*, bool> seeds[] = {{"seed_valid", true},
                                                {"seed_absolute_outside", false},
                                                {"seed_dotdot", false},
                                                {"seed_symlink_to_slash", false},
                                                {"seed_symlink_to_parent", false},
                                                {"seed_root_itself", false},
                                                {"seed_empty_path", false}};
  for (const auto& [seed, inside] : seeds) {
    const std::vector<uint8_t> bytes = fuzz_seed(seed, "model_ready");
    ASSERT_FALSE(bytes.empty()) << seed;
    eprosima::fastrtps::rtps::SerializedPayload_t p(static_cast<uint32_t>(bytes.size()));
    std::copy(bytes.begin(), bytes.end(), p.data);
    p.length = static_cast<uint32_t>(bytes.size());
    msg::ModelReady ev;
    ASSERT_TRUE(reloc::dds::CheckedPubSubType<msg::ModelReadyPubSubType>().deserialize(&p, &ev)) << seed;
    std::string why;
    const std::string got = reloc::confine_to_root(root.string(), ev.path(), why);
    if (inside) {
      EXPECT_EQ(got, (fs::weakly_canonical(root) / "town/town.safetensors").string()) << why;
    } else {
      EXPECT_TRUE(got.empty()) << seed << " passed as " << got;
      EXPECT_FALSE(why.empty()) << seed;
    }
  }
  fs::remove_all(root);
}
