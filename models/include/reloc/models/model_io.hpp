#pragma once
// Torch modules <-> bundles (bundle.hpp). Every parameter and buffer (BatchNorm statistics
// included) is stored under its module path name ("conv1.weight", "regressor.head3.bias").
#include <torch/torch.h>

#include <string>

#include "reloc/models/bundle.hpp"
#include "reloc/models/networks.hpp"

namespace reloc::models {

// Writes m's tensors plus the manifest (checksum filled in) atomically. Returns bytes written.
std::size_t save_module(const std::string& path, torch::nn::Module& m, BundleManifest manifest);
// Strict load into an already-constructed module: every name present, no extras, same shape and
// dtype, checksum OK, manifest kind == expected_kind. Throws BundleError naming the tensor.
BundleManifest load_module(const std::string& path, torch::nn::Module& m, const std::string& expected_kind);

struct BackboneBundle {
  BundleManifest manifest;
  Backbone net{nullptr};
  std::size_t bytes = 0;
};
BackboneBundle load_backbone(const std::string& path, torch::Device device = torch::kCPU);

struct SceneBundle {
  BundleManifest manifest;
  SceneModel net{nullptr};
  std::size_t bytes = 0;
};
// Throws BundleError if the scene's profile does not match the backbone's. The scene keeps its own
// voxel size (manifest.voxel_size; a manifest without one gets the backbone's).
SceneBundle load_scene(const std::string& path, const BundleManifest& backbone, torch::Device device = torch::kCPU);

// Randomly initialised (seeded) backbone + scene bundles for tests and for services before a
// trainer has run: writes DIR/backbone.safetensors and DIR/<scene>.safetensors; returns their paths.
struct InitPaths {
  std::string backbone, scene;
};
InitPaths init_random_bundles(const Profile& p, const std::string& dir, const std::string& scene, uint64_t seed,
                              const std::string& global_head = "reloc", bool lfe = true, int num_clusters = 25,
                              float voxel_size = 0.25f);

}  // namespace reloc::models
