#include "reloc/models/model_io.hpp"

#include <cstring>
#include <filesystem>
#include <map>

namespace reloc::models {

namespace {

std::string shape_str(at::IntArrayRef s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

bool to_dtype(torch::ScalarType t, DType& out) {
  switch (t) {
    case torch::kFloat32: out = DType::kF32; return true;
    case torch::kFloat64: out = DType::kF64; return true;
    case torch::kInt32: out = DType::kI32; return true;
    case torch::kInt64: out = DType::kI64; return true;
    case torch::kUInt8: out = DType::kU8; return true;
    default: return false;
  }
}

// Parameters and buffers by full name, sorted (the on-disk order).
std::map<std::string, torch::Tensor> named_state(torch::nn::Module& m) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : m.named_parameters(true)) out[p.key()] = p.value();
  for (const auto& b : m.named_buffers(true)) out[b.key()] = b.value();
  return out;
}

void fill_module(const SafetensorsFile& f, torch::nn::Module& m, const std::string& name) {
  torch::NoGradGuard no_grad;
  auto state = named_state(m);
  for (const auto& [key, e] : f.tensors)
    if (!state.count(key))
      throw BundleError(name + ": unexpected tensor '" + key + "' (bundle built for another network layout?)");
  for (auto& [key, t] : state) {
    auto it = f.tensors.find(key);
    if (it == f.tensors.end()) throw BundleError(name + ": tensor '" + key + "' missing");
    const TensorEntry& e = it->second;
    DType want;
    if (!to_dtype(t.scalar_type(), want)) throw BundleError(name + ": tensor '" + key + "': unsupported module dtype");
    if (e.dtype != want)
      throw BundleError(name + ": tensor '" + key + "': expected dtype " + dtype_name(want) + ", got " +
                        dtype_name(e.dtype));
    if (at::IntArrayRef(e.shape) != t.sizes())
      throw BundleError(name + ": tensor '" + key + "': expected shape " + shape_str(t.sizes()) + ", got " +
                        shape_str(e.shape));
    torch::Tensor src = torch::empty(t.sizes(), torch::TensorOptions().dtype(t.scalar_type()));
    if (e.end > e.begin) std::memcpy(src.data_ptr(), f.ptr(e), e.end - e.begin);
    t.copy_(src);
  }
}

// A scene fits a backbone when the backbone's own sizes (and the local feature width d the heads
// read) agree; the heads' sizes are the scene's, so one backbone serves scenes of several sizes.
bool same_backbone_shape(const Profile& scene, const Profile& backbone) {
  return scene.stem == backbone.stem && scene.d == backbone.d && scene.block_form == backbone.block_form;
}

}  // namespace

std::size_t save_module(const std::string& path, torch::nn::Module& m, BundleManifest manifest) {
  SafetensorsFile f;
  for (const auto& [key, t0] : named_state(m)) {
    const torch::Tensor t = t0.detach().to(torch::kCPU).contiguous();
    TensorEntry e;
    if (!to_dtype(t.scalar_type(), e.dtype)) throw BundleError(path + ": tensor '" + key + "': unsupported dtype");
    e.shape.assign(t.sizes().begin(), t.sizes().end());
    e.begin = f.data.size();
    const std::size_t n = static_cast<std::size_t>(t.numel()) * t.element_size();
    f.data.resize(e.begin + n);
    if (n) std::memcpy(f.data.data() + e.begin, t.data_ptr(), n);
    e.end = f.data.size();
    f.tensors.emplace(key, e);
  }
  manifest.checksum = checksum_string(f.data);  // data order == encoding order (sorted names)
  f.metadata["manifest"] = manifest.to_json().dump();
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  write_safetensors(path, f);
  return std::filesystem::file_size(path);
}

BundleManifest load_module(const std::string& path, torch::nn::Module& m, const std::string& expected_kind) {
  const SafetensorsFile f = read_safetensors(path);
  BundleManifest man = manifest_of(f, path);
  if (man.kind != expected_kind) throw BundleError(path + ": is a " + man.kind + " bundle, expected " + expected_kind);
  fill_module(f, m, path);
  return man;
}

BackboneBundle load_backbone(const std::string& path, torch::Device device) {
  const SafetensorsFile f = read_safetensors(path);
  BackboneBundle b;
  b.manifest = manifest_of(f, path);
  if (b.manifest.kind != "backbone")
    throw BundleError(path + ": is a " + b.manifest.kind + " bundle, expected backbone");
  b.net = Backbone(b.manifest.profile);
  fill_module(f, *b.net, path);
  b.net->to(device);
  b.net->eval();
  b.bytes = std::filesystem::file_size(path);
  return b;
}

SceneBundle load_scene(const std::string& path, const BundleManifest& backbone, torch::Device device) {
  const SafetensorsFile f = read_safetensors(path);
  SceneBundle s;
  s.manifest = manifest_of(f, path);
  // A scene has its own voxel size (the backbone works on integer voxel coordinates, so scenes of
  // different sizes share it); without one it is the backbone's, as before scenes carried one.
  if (s.manifest.voxel_size == 0.f) s.manifest.voxel_size = backbone.voxel_size;
  const BundleManifest& m = s.manifest;
  if (m.kind != "scene") throw BundleError(path + ": is a " + m.kind + " bundle, expected scene");
  if (m.scene.empty()) throw BundleError(path + ": scene bundle without a scene name");
  if (!same_backbone_shape(m.profile, backbone.profile))
    throw BundleError(path + ": profile mismatch: scene built for profile '" + m.profile.name + "' " +
                      m.profile.to_json().dump() + ", backbone is '" + backbone.profile.name + "' " +
                      backbone.profile.to_json().dump());
  if (m.global_head == "lightloc" && m.num_clusters < 1)
    throw BundleError(path + ": lightloc head needs num_clusters >= 1");
  try {
    s.net = SceneModel(m.profile, m.global_head, m.lfe, m.num_clusters);
  } catch (const std::invalid_argument& e) {
    throw BundleError(path + ": " + e.what());
  }
  fill_module(f, *s.net, path);
  s.net->to(device);
  s.net->eval();
  s.bytes = std::filesystem::file_size(path);
  return s;
}

InitPaths init_random_bundles(const Profile& p, const std::string& dir, const std::string& scene, uint64_t seed,
                              const std::string& global_head, bool lfe, int num_clusters, float voxel_size) {
  torch::manual_seed(seed);
  Backbone bb(p);
  SceneModel sm(p, global_head, lfe, global_head == "lightloc" ? num_clusters : 0);
  BundleManifest m;
  m.kind = "backbone";
  m.version = "random-seed-" + std::to_string(seed);
  m.profile = p;
  m.voxel_size = voxel_size;
  m.training = {{"source", "random init (untrained)"}, {"seed", seed}};
  InitPaths out{dir + "/backbone.safetensors", dir + "/" + scene + ".safetensors"};
  save_module(out.backbone, *bb, m);
  m.kind = "scene";
  m.scene = scene;
  m.global_head = global_head;
  m.lfe = lfe;
  m.num_clusters = sm->num_clusters;
  save_module(out.scene, *sm, m);
  return out;
}

}  // namespace reloc::models
