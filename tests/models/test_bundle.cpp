// Bundles: save -> load gives identical outputs; every kind of corruption or mismatch is rejected
// with a message that says what is wrong; the decoder survives arbitrary bytes.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <cstdlib>
#include <sys/wait.h>

#include "reloc/io/io_error.hpp"
#include "reloc/io/sha256.hpp"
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

// A scene's head sizes are its own (stage 2's regressor_width): a wider regressor saved under a
// manifest that says so loads against the shared backbone and gives the saved network's output.
TEST(Bundle, SceneOfItsOwnRegressorWidthLoadsAgainstTheSharedBackbone) {
  const std::string dir = tmpdir("width");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 7);
  BackboneBundle bb = load_backbone(paths.backbone);
  Profile wide = Profile::builtin("tiny");
  wide.regressor_width = 96;
  torch::manual_seed(3);
  SceneModel sm(wide, "reloc", true, 0);
  sm->eval();
  BundleManifest m = read_manifest(paths.scene);
  m.profile = wide;
  save_module(dir + "/wide.safetensors", *sm, m);
  SceneBundle sb = load_scene(dir + "/wide.safetensors", bb.manifest);
  EXPECT_EQ(sb.manifest.profile.regressor_width, 96);
  const auto grid = scan();
  torch::NoGradGuard ng;
  const SparseTensor f = bb.net->forward(make_input({&grid}, torch::kCPU));
  const torch::Tensor cx = torch::randn({f.feats.size(0), 3});
  EXPECT_TRUE(torch::equal(sb.net->forward(f.feats, f.offsets(), cx), sm->forward(f.feats, f.offsets(), cx)));
  // The backbone's own sizes still have to agree: a scene with another feature width d is refused.
  Profile other_d = Profile::builtin("tiny");
  other_d.d = 48;
  other_d.lfe_heads = 4;
  SceneModel sd(other_d, "reloc", true, 0);
  m.profile = other_d;
  save_module(dir + "/other_d.safetensors", *sd, m);
  expect_error([&] { load_scene(dir + "/other_d.safetensors", bb.manifest); }, "profile mismatch");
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

// ---- scene geometry: a scene's own voxel size and solver thresholds -----------------------------

namespace {

// Copy of a bundle with its manifest JSON edited (the checksum covers the data, not the manifest).
std::string with_manifest(const std::string& src, const std::string& dst,
                          const std::function<void(nlohmann::json&)>& edit) {
  SafetensorsFile f = read_safetensors(src);
  nlohmann::json j = nlohmann::json::parse(f.metadata.at("manifest"));
  edit(j);
  f.metadata["manifest"] = j.dump();
  write_safetensors(dst, f);
  return dst;
}

}  // namespace

TEST(Bundle, SceneGeometryRoundTripsAndOldManifestsKeepTheirMeaning) {
  const std::string dir = tmpdir("geometry");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 4);
  const BundleManifest bbm = read_manifest(paths.backbone);

  // With the new fields: voxel size and thresholds survive to_json -> from_json.
  BundleManifest m = read_manifest(paths.scene);
  EXPECT_TRUE(m.solver.empty());
  EXPECT_FALSE(m.to_json().contains("solver"));  // no thresholds: no key (as before the field)
  m.voxel_size = 0.1f;
  m.solver = {0.8, 0.7, 0.6};
  const nlohmann::json j = m.to_json();
  const BundleManifest back = BundleManifest::from_json(j, "m.json");
  EXPECT_FLOAT_EQ(back.voxel_size, 0.1f);
  EXPECT_DOUBLE_EQ(back.solver.sc2pcr_d_thre, 0.8);
  EXPECT_DOUBLE_EQ(back.solver.sc2pcr_inlier_threshold, 0.7);
  EXPECT_DOUBLE_EQ(back.solver.ransac_inlier_threshold, 0.6);
  EXPECT_EQ(back.to_json(), j);
  // Only some thresholds set: the others stay unset (0), and are not written.
  m.solver = {};
  m.solver.ransac_inlier_threshold = 0.5;
  EXPECT_EQ(m.to_json()["solver"], (nlohmann::json{{"ransac_inlier_threshold", 0.5}}));
  EXPECT_EQ(BundleManifest::from_json(m.to_json(), "m.json").solver.sc2pcr_d_thre, 0.0);

  // A scene bundle at its own voxel size loads against a backbone of another one.
  const std::string fine = with_manifest(paths.scene, dir + "/fine.safetensors", [](nlohmann::json& x) {
    x["voxel_size"] = 0.1;
    x["solver"] = {{"sc2pcr_d_thre", 0.8}};
  });
  const SceneBundle sf = load_scene(fine, bbm);
  EXPECT_FLOAT_EQ(sf.manifest.voxel_size, 0.1f);
  EXPECT_DOUBLE_EQ(sf.manifest.solver.sc2pcr_d_thre, 0.8);
  // Without the fields (an old-style scene manifest): the backbone's voxel size, no thresholds.
  const std::string old = with_manifest(paths.scene, dir + "/old.safetensors", [](nlohmann::json& x) {
    x.erase("voxel_size");
    x.erase("solver");
  });
  EXPECT_FLOAT_EQ(read_manifest(old).voxel_size, 0.f);  // "unset" until loaded against a backbone
  const SceneBundle so = load_scene(old, bbm);
  EXPECT_FLOAT_EQ(so.manifest.voxel_size, bbm.voxel_size);
  EXPECT_TRUE(so.manifest.solver.empty());
  // A backbone still needs its voxel size.
  const std::string bb_novox =
      with_manifest(paths.backbone, dir + "/bb.safetensors", [](nlohmann::json& x) { x.erase("voxel_size"); });
  expect_error([&] { read_manifest(bb_novox); }, "'voxel_size' missing");
  std::filesystem::remove_all(dir);
}

TEST(Bundle, HostileSceneGeometryIsRejectedNamingTheField) {
  const std::string dir = tmpdir("hostile_geometry");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 5);
  const nlohmann::json good = read_manifest(paths.scene).to_json();
  auto expect_field = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& needle) {
    nlohmann::json j = good;
    edit(j);
    expect_error([&] { BundleManifest::from_json(j, "m.json"); }, needle);
  };
  for (const nlohmann::json& v : {nlohmann::json(-0.25), nlohmann::json(0), nlohmann::json(1e-9), nlohmann::json(1e30),
                                  nlohmann::json("0.25"), nlohmann::json(nullptr)})
    expect_field([&](nlohmann::json& j) { j["voxel_size"] = v; }, "'voxel_size' must be a number in [0.01, 10] m");
  for (const char* key : {"sc2pcr_d_thre", "sc2pcr_inlier_threshold", "ransac_inlier_threshold"})
    for (const nlohmann::json& v :
         {nlohmann::json(-1), nlohmann::json(0), nlohmann::json(1e6), nlohmann::json("2"), nlohmann::json::array()})
      expect_field(
          [&](nlohmann::json& j) {
            j["solver"] = {{key, v}};
          },
          std::string("'solver.") + key + "' must be a number in [0.001, 100] m");
  expect_field([](nlohmann::json& j) { j["solver"] = {{"d_thre", 1.0}}; }, "unknown manifest field 'solver.d_thre'");
  expect_field([](nlohmann::json& j) { j["solver"] = 2.0; }, "'solver' must be an object");
  // Through the file path too: the loader names the file and the field.
  const std::string bad = with_manifest(paths.scene, dir + "/bad.safetensors", [](nlohmann::json& j) {
    j["solver"] = {{"sc2pcr_d_thre", -3}};
  });
  expect_error([&] { load_scene(bad, read_manifest(paths.backbone)); },
               "bad.safetensors: manifest field 'solver.sc2pcr_d_thre'");
  std::filesystem::remove_all(dir);
}

// ---- backbone identity: a scene records its backbone's SHA-256 ----------------------------------

TEST(Bundle, BackboneHashRoundTripsIsValidatedAndOptional) {
  const std::string dir = tmpdir("backbone_hash");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 6);
  const std::string sha = reloc::sha256_file_hex(paths.backbone);
  ASSERT_EQ(sha.size(), 64u);
  // Content, not path: a byte copy elsewhere hashes the same, a different backbone does not.
  std::filesystem::create_directories(dir + "/elsewhere");
  std::filesystem::copy_file(paths.backbone, dir + "/elsewhere/copy.safetensors");
  EXPECT_EQ(reloc::sha256_file_hex(dir + "/elsewhere/copy.safetensors"), sha);
  const InitPaths other = init_random_bundles(Profile::builtin("tiny"), dir + "/other", "town", 7);
  EXPECT_NE(reloc::sha256_file_hex(other.backbone), sha);
  // SHA-256 of "abc" (FIPS 180-2 test vector): the helper is the standard digest.
  dump(dir + "/abc", {'a', 'b', 'c'});
  EXPECT_EQ(reloc::sha256_file_hex(dir + "/abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");

  // Untrained init scenes and old manifests have no hash, and no key is written for them.
  BundleManifest m = read_manifest(paths.scene);
  EXPECT_TRUE(m.backbone_sha256.empty());
  EXPECT_FALSE(m.to_json().contains("backbone_sha256"));
  m.backbone_sha256 = sha;
  EXPECT_EQ(BundleManifest::from_json(m.to_json(), "m.json").backbone_sha256, sha);
  // Through a file: recorded in the manifest, the bundle still loads.
  const std::string stamped =
      with_manifest(paths.scene, dir + "/stamped.safetensors", [&](nlohmann::json& j) { j["backbone_sha256"] = sha; });
  EXPECT_EQ(read_manifest(stamped).backbone_sha256, sha);
  EXPECT_EQ(load_scene(stamped, read_manifest(paths.backbone)).manifest.backbone_sha256, sha);
  // Anything but 64 lowercase hex digits is refused, naming the field.
  for (const nlohmann::json& v : {nlohmann::json(""), nlohmann::json(sha.substr(0, 63)), nlohmann::json(sha + "0"),
                                  nlohmann::json(std::string(64, 'G')), nlohmann::json(1), nlohmann::json(nullptr)}) {
    nlohmann::json j = m.to_json();
    j["backbone_sha256"] = v;
    expect_error([&] { BundleManifest::from_json(j, "m.json"); }, "'backbone_sha256' must be 64 lowercase hex digits");
  }
  EXPECT_THROW(reloc::sha256_file_hex(dir + "/missing"), reloc::IoError);
  std::filesystem::remove_all(dir);
}

// ---- the confidence gate: calibrated by `reloc_eval calibrate-gate`, stored by `reloc_model set-gate` --

namespace {

ConfidenceGate example_gate() {
  ConfidenceGate g;
  g.min_inliers = 37;
  g.min_inlier_ratio = 0.125;
  g.target_precision = 0.99;
  g.precision = 0.9925;
  g.coverage = 0.91;
  g.date = "2026-12-21T10:00:00Z";
  g.sequences = {"test_a", "test_b"};
  return g;
}

// What `reloc_eval calibrate-gate` writes (the fields set-gate reads).
nlohmann::json calibration(const ConfidenceGate& g) {
  return {{"reachable", true},
          {"gate", {{"min_inliers", g.min_inliers}, {"min_inlier_ratio", g.min_inlier_ratio}}},
          {"target_precision", g.target_precision},
          {"precision", g.precision},
          {"coverage", g.coverage},
          {"date", g.date},
          {"sequences", g.sequences},
          {"counts", {{"queries", 100}, {"passed", 91}}}};
}

std::string text_of(const std::string& p) {
  const auto b = slurp(p);
  return {b.begin(), b.end()};
}

}  // namespace

TEST(Bundle, ConfidenceGateRoundTripsAndOldBundlesHaveNone) {
  const std::string dir = tmpdir("gate");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 8);
  const BundleManifest bbm = read_manifest(paths.backbone);
  // Without a gate (every bundle before the field): none, and no key written.
  BundleManifest m = read_manifest(paths.scene);
  EXPECT_FALSE(m.gate.has_value());
  EXPECT_FALSE(m.to_json().contains("gate"));
  EXPECT_FALSE(load_scene(paths.scene, bbm).manifest.gate.has_value());
  // In the manifest JSON: to_json -> from_json keeps every field.
  m.gate = example_gate();
  const BundleManifest back = BundleManifest::from_json(m.to_json(), "m.json");
  ASSERT_TRUE(back.gate.has_value());
  EXPECT_TRUE(*back.gate == example_gate());
  EXPECT_EQ(back.to_json(), m.to_json());
  // Through a file, with a manifest field this build does not know: kept, like the tensors.
  const std::string future = with_manifest(paths.scene, dir + "/future.safetensors", [](nlohmann::json& j) {
    j["from_a_later_build"] = {{"x", 1}};
  });
  const std::string gated = dir + "/gated.safetensors";
  write_bundle_with_gate(future, gated, example_gate());
  const BundleManifest gm = read_manifest(gated);
  ASSERT_TRUE(gm.gate.has_value());
  EXPECT_TRUE(*gm.gate == example_gate());
  const SafetensorsFile a = read_safetensors(future), b = read_safetensors(gated);
  EXPECT_EQ(a.data, b.data);
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (const auto& [k, e] : a.tensors) {
    ASSERT_TRUE(b.tensors.count(k)) << k;
    EXPECT_EQ(b.tensors.at(k).shape, e.shape);
    EXPECT_EQ(b.tensors.at(k).begin, e.begin);
  }
  nlohmann::json ja = nlohmann::json::parse(a.metadata.at("manifest"));
  nlohmann::json jb = nlohmann::json::parse(b.metadata.at("manifest"));
  EXPECT_EQ(jb["gate"], example_gate().to_json());
  jb.erase("gate");
  EXPECT_EQ(ja, jb);  // everything else identical
  EXPECT_TRUE(load_scene(gated, bbm).manifest.gate.has_value());
  // A second set-gate replaces the gate (in place).
  ConfidenceGate g2 = example_gate();
  g2.min_inliers = 50;
  write_bundle_with_gate(gated, gated, g2);
  EXPECT_EQ(read_manifest(gated).gate->min_inliers, 50);
  // The calibration JSON's gate is the same gate.
  EXPECT_TRUE(gate_from_calibration(calibration(example_gate()), "gate.json") == example_gate());
  std::filesystem::remove_all(dir);
}

TEST(Bundle, HostileGatesAndCalibrationsAreRejectedNamingTheField) {
  const std::string dir = tmpdir("gate_hostile");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 9);
  BundleManifest m = read_manifest(paths.scene);
  m.gate = example_gate();
  const nlohmann::json good = m.to_json();
  auto expect_gate = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& needle) {
    nlohmann::json j = good;
    edit(j["gate"]);
    expect_error([&] { BundleManifest::from_json(j, "m.json"); }, needle);
  };
  for (const nlohmann::json& v : {nlohmann::json(-1), nlohmann::json(2000000), nlohmann::json(2.5),
                                  nlohmann::json("30"), nlohmann::json(nullptr)})
    expect_gate([&](nlohmann::json& g) { g["min_inliers"] = v; },
                "m.json: gate field 'min_inliers' must be an integer in [0, 1000000]");
  for (const char* key : {"min_inlier_ratio", "precision", "coverage"})
    for (const nlohmann::json& v : {nlohmann::json(-0.1), nlohmann::json(1.5), nlohmann::json("0.1")})
      expect_gate([&](nlohmann::json& g) { g[key] = v; },
                  std::string("gate field '") + key + "' must be a number in [0, 1]");
  expect_gate([](nlohmann::json& g) { g["target_precision"] = 0; }, "'target_precision' must be a number in (0, 1]");
  expect_gate([](nlohmann::json& g) { g.erase("min_inlier_ratio"); }, "gate field 'min_inlier_ratio' missing");
  expect_gate([](nlohmann::json& g) { g.erase("date"); }, "gate field 'date' missing");
  expect_gate([](nlohmann::json& g) { g["date"] = 7; }, "gate field 'date' must be a string");
  expect_gate([](nlohmann::json& g) { g["sequences"] = {1, 2}; }, "'sequences' must be an array of sequence names");
  expect_gate([](nlohmann::json& g) { g["min_inlier"] = 3; }, "unknown gate field 'min_inlier'");
  expect_gate([](nlohmann::json& g) { g = 0.5; }, "gate must be a JSON object");
  {  // a backbone has no gate
    nlohmann::json j = read_manifest(paths.backbone).to_json();
    j["gate"] = example_gate().to_json();
    expect_error([&] { BundleManifest::from_json(j, "b.json"); }, "'gate' in a backbone bundle");
  }
  // Calibrations: not one, no gate reached, values out of range.
  expect_error([] { gate_from_calibration(nlohmann::json::array(), "c.json"); }, "c.json: not a calibration");
  expect_error(
      [] {
        gate_from_calibration({{"gate", nullptr}}, "c.json");
      },
      "not a `reloc_eval calibrate-gate` output");
  nlohmann::json c = calibration(example_gate());
  c["reachable"] = false;
  c["gate"] = nullptr;
  c["message"] = "no gate reaches precision 0.99; the best reachable is 80.0 %";
  expect_error([&] { gate_from_calibration(c, "c.json"); },
               "c.json: the calibration found no gate reaching its precision target (no gate reaches precision 0.99");
  c = calibration(example_gate());
  c["gate"]["min_inlier_ratio"] = 1.5;
  expect_error([&] { gate_from_calibration(c, "c.json"); },
               "c.json: gate field 'min_inlier_ratio' must be a number in [0, 1]");
  c = calibration(example_gate());
  c["gate"].erase("min_inliers");
  expect_error([&] { gate_from_calibration(c, "c.json"); }, "gate field 'min_inliers' missing");
  // Writing: into a backbone, from a corrupt bundle, with a bad gate: refused, nothing written.
  expect_error([&] { write_bundle_with_gate(paths.backbone, dir + "/x.safetensors", example_gate()); },
               "a gate belongs in a scene bundle");
  ConfidenceGate bad = example_gate();
  bad.min_inlier_ratio = -1;
  expect_error([&] { write_bundle_with_gate(paths.scene, dir + "/x.safetensors", bad); }, "'min_inlier_ratio'");
  auto bytes = slurp(paths.scene);
  bytes[bytes.size() - 1] ^= 0xff;
  dump(dir + "/corrupt.safetensors", bytes);
  expect_error([&] { write_bundle_with_gate(dir + "/corrupt.safetensors", dir + "/x.safetensors", example_gate()); },
               "checksum mismatch");
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.safetensors"));
  std::filesystem::remove_all(dir);
}

TEST(Bundle, SetGateCommandWritesTheGateAndFailsCleanly) {
  const char* build = std::getenv("RELOC_BUILD_DIR");
  if (!build) GTEST_SKIP() << "RELOC_BUILD_DIR not set (run through ctest)";
  const std::string exe = std::string(build) + "/tools/model/reloc_model";
  ASSERT_TRUE(std::filesystem::exists(exe)) << exe;
  const std::string dir = tmpdir("set_gate_cli");
  const InitPaths paths = init_random_bundles(Profile::builtin("tiny"), dir, "town", 10);
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + "/" + name) << text;
    return dir + "/" + name;
  };
  // exit status and stderr of `reloc_model set-gate --bundle B --gate G --out O`
  auto set_gate = [&](const std::string& bundle, const std::string& gate, const std::string& out) {
    const std::string cmd = exe + " set-gate --bundle " + bundle + " --gate " + gate + " --out " + out + " > " + dir +
                            "/out.txt 2> " + dir + "/err.txt";
    const int rc = std::system(cmd.c_str());
    return std::make_pair(WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, text_of(dir + "/err.txt"));
  };
  const std::string good = write("gate.json", calibration(example_gate()).dump(2));
  auto [rc, err] = set_gate(paths.scene, good, dir + "/gated.safetensors");
  ASSERT_EQ(rc, 0) << err;
  ASSERT_TRUE(read_manifest(dir + "/gated.safetensors").gate.has_value());
  EXPECT_TRUE(*read_manifest(dir + "/gated.safetensors").gate == example_gate());
  EXPECT_NE(text_of(dir + "/out.txt").find("gate min_inliers 37, min_inlier_ratio 0.125"), std::string::npos);
  // `info` shows it.
  const std::string info = exe + " info " + dir + "/gated.safetensors --scan /nonexistent > " + dir + "/info.txt 2>&1";
  (void)std::system(info.c_str());  // fails at the FLOP count (no scan), after the manifest lines
  EXPECT_NE(text_of(dir + "/info.txt").find("confidence gate: min_inliers 37, min_inlier_ratio 0.125"),
            std::string::npos)
      << text_of(dir + "/info.txt");
  struct Bad {
    std::string gate_text, needle;
  };
  nlohmann::json unreachable = calibration(example_gate());
  unreachable["reachable"] = false;
  unreachable["gate"] = nullptr;
  nlohmann::json range = calibration(example_gate());
  range["gate"]["min_inliers"] = -5;
  for (const Bad& b :
       {Bad{"{ not json", "not valid JSON"}, Bad{unreachable.dump(), "no gate reaching its precision target"},
        Bad{range.dump(), "gate field 'min_inliers' must be an integer in [0, 1000000], got -5"}}) {
    const std::string g = write("bad.json", b.gate_text);
    const auto [brc, berr] = set_gate(paths.scene, g, dir + "/never.safetensors");
    EXPECT_EQ(brc, 1) << b.needle;
    EXPECT_NE(berr.find(b.needle), std::string::npos) << berr;
    EXPECT_FALSE(std::filesystem::exists(dir + "/never.safetensors"));
  }
  const auto [mrc, merr] = set_gate(dir + "/missing.safetensors", good, dir + "/never.safetensors");
  EXPECT_NE(mrc, 0);
  EXPECT_NE(merr.find("missing.safetensors"), std::string::npos) << merr;
  const auto [brc2, berr2] = set_gate(paths.backbone, good, dir + "/never.safetensors");
  EXPECT_EQ(brc2, 1);
  EXPECT_NE(berr2.find("a gate belongs in a scene bundle"), std::string::npos) << berr2;
  std::filesystem::remove_all(dir);
}
