// Bundles: save -> load gives identical outputs; every kind of corruption or mismatch is rejected
// with a message that says what is wrong; the decoder survives arbitrary bytes.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "reloc/models/model_io.hpp"

using namespace reloc::models;
using reloc::BundleError;

namespace {

std::string tmpdir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("reloc_models_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d.string();
}

std::vector<uint8_t> slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}
void dump(const std::string& p, const std::vector<uint8_t>& b) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

// Expects a BundleError whose message contains `needle`.
template <typename F>
void expect_error(F f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no BundleError (wanted '" << needle << "')";
  } catch (const BundleError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

reloc::VoxelGrid scan() {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-15.f, 15.f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 4000; ++i) pts.emplace_back(u(rng), u(rng), -1.5f + 0.05f * u(rng));
  return reloc::voxelize(pts, 0.25f);
}

}  // namespace

TEST(Bundle, SaveLoadGivesIdenticalOutputs) {
  const std::string dir = tmpdir("roundtrip");
  const Profile p = Profile::builtin("tiny");
  const InitPaths paths = init_random_bundles(p, dir, "town", 42);
  BackboneBundle bb = load_backbone(paths.backbone);
  SceneBundle sb = load_scene(paths.scene, bb.manifest);
  EXPECT_EQ(sb.manifest.scene, "town");
  EXPECT_EQ(sb.manifest.profile.to_json(), p.to_json());
  EXPECT_GT(bb.bytes, 0u);

  // Reference: the same seed gives the same freshly built modules.
  torch::manual_seed(42);
  Backbone ref_bb(p);
  SceneModel ref_sm(p, "reloc", true, 0);
  ref_bb->eval();
  ref_sm->eval();
  const auto grid = scan();
  torch::NoGradGuard ng;
  const SparseTensor x = make_input({&grid}, torch::kCPU);
  const SparseTensor f1 = bb.net->forward(x), f2 = ref_bb->forward(x);
  EXPECT_TRUE(torch::equal(f1.feats, f2.feats));
  const auto off = f1.offsets();
  const torch::Tensor cx = torch::randn({f1.feats.size(0), 3});
  EXPECT_TRUE(torch::equal(sb.net->forward(f1.feats, off, cx), ref_sm->forward(f2.feats, off, cx)));

  // Save the loaded model again: byte-identical file.
  BundleManifest m = sb.manifest;
  save_module(dir + "/again.safetensors", *sb.net, m);
  EXPECT_EQ(slurp(dir + "/again.safetensors"), slurp(paths.scene));
  std::filesystem::remove_all(dir);
}

TEST(Bundle, CorruptAndMismatchedBundlesAreRejected) {
  const std::string dir = tmpdir("corrupt");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 1);
  const BundleManifest bbm = read_manifest(paths.backbone);
  const std::vector<uint8_t> good = slurp(paths.scene);
  const std::string bad = dir + "/bad.safetensors";

  dump(bad, std::vector<uint8_t>(good.begin(), good.begin() + long(good.size() / 2)));
  expect_error([&] { load_scene(bad, bbm); }, "truncated");
  dump(bad, std::vector<uint8_t>(good.begin(), good.begin() + 5));
  expect_error([&] { load_scene(bad, bbm); }, "truncated");

  std::vector<uint8_t> b = good;
  b[8] = '[';  // header starts "{" -> now invalid JSON
  dump(bad, b);
  expect_error([&] { load_scene(bad, bbm); }, "not valid JSON");

  b = good;
  b.back() ^= 0x5a;  // flip bits in the last tensor's data
  dump(bad, b);
  expect_error([&] { load_scene(bad, bbm); }, "checksum mismatch");

  expect_error([&] { load_scene(dir + "/missing.safetensors", bbm); }, "cannot open");
  expect_error([&] { load_scene(paths.backbone, bbm); }, "expected scene");

  // Wrong shape: a network with a different regressor width saved under the tiny manifest.
  {
    Profile wide = Profile::builtin("tiny");
    wide.regressor_width = 48;
    SceneModel sm(wide, "reloc", true, 0);
    BundleManifest m = read_manifest(paths.scene);
    save_module(bad, *sm, m);
    expect_error([&] { load_scene(bad, bbm); }, "expected shape");
  }
  // Wrong dtype: relabel one F32 tensor as I32 (same byte size), checksum unchanged -> dtype error.
  {
    SafetensorsFile f = read_safetensors(paths.scene);
    f.tensors.at("regressor.head3.bias").dtype = DType::kI32;
    write_safetensors(bad, f);
    expect_error([&] { load_scene(bad, bbm); }, "expected dtype F32, got I32");
  }
  // Profile mismatch: a cpu-profile scene against the tiny backbone.
  {
    const InitPaths other = init_random_bundles(Profile::builtin("cpu"), dir + "/cpu", "town", 2);
    expect_error([&] { load_scene(other.scene, bbm); }, "profile mismatch");
  }
  // Not a ReLoc bundle: valid safetensors without a manifest.
  {
    SafetensorsFile f = read_safetensors(paths.scene);
    f.metadata.clear();
    write_safetensors(bad, f);
    expect_error([&] { load_scene(bad, bbm); }, "no manifest");
  }
  std::filesystem::remove_all(dir);
}

TEST(Bundle, DecoderSurvivesArbitraryBytes) {
  const std::string dir = tmpdir("fuzz");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 3);
  const std::vector<uint8_t> good = slurp(paths.scene);
  std::mt19937 rng(9);
  int accepted = 0;
  for (int it = 0; it < 3000; ++it) {
    std::vector<uint8_t> b;
    if (it % 3 == 0) {  // pure noise with a plausible length prefix
      b.resize(rng() % 256);
      for (auto& c : b) c = uint8_t(rng());
      if (b.size() >= 8) {
        const uint64_t hl = rng() % (b.size() + 4);
        for (int i = 0; i < 8; ++i) b[i] = uint8_t(hl >> (8 * i));
      }
    } else {  // mutate bytes of the header region of a real bundle
      b = good;
      const int flips = 1 + int(rng() % 4);
      for (int k = 0; k < flips; ++k) b[rng() % std::min<std::size_t>(b.size(), 4096)] = uint8_t(rng());
      if (it % 7 == 0) b.resize(rng() % b.size());
    }
    try {
      const SafetensorsFile f = decode_safetensors(b.data(), b.size(), "fuzz");
      manifest_of(f, "fuzz");
      ++accepted;
    } catch (const BundleError&) {
    }
  }
  EXPECT_LT(accepted, 3000);
  std::filesystem::remove_all(dir);
}
