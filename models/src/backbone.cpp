#include <stdexcept>

#include "reloc/models/networks.hpp"

namespace reloc::models {

namespace {
SparseTensor relu(const SparseTensor& x) { return x.with(torch::relu(x.feats)); }
}  // namespace

BackboneImpl::BackboneImpl(const Profile& p) : block_form(p.block_form) {
  const std::string err = p.validate();
  if (!err.empty()) throw std::invalid_argument("Backbone: profile: " + err);
  const auto& s = p.stem;
  conv1 = register_module("conv1", SparseConv3d(3, s[0], 3, 1));
  conv2 = register_module("conv2", SparseConv3d(s[0], s[1], 3, 2));
  conv3 = register_module("conv3", SparseConv3d(s[1], s[2], 3, 2));
  conv4 = register_module("conv4", SparseConv3d(s[2], s[3], 3, 2));
  res1a = register_module("res1a", SparseConv3d(s[3], s[3], 3, 1));
  res1b = register_module("res1b", SparseConv3d(s[3], s[3], 1, 1));
  res1c = register_module("res1c", SparseConv3d(s[3], s[3], 3, 1));
  res2a = register_module("res2a", SparseConv3d(s[3], p.d, 3, 1));
  res2b = register_module("res2b", SparseConv3d(p.d, p.d, 1, 1));
  res2c = register_module("res2c", SparseConv3d(p.d, p.d, 3, 1));
  res2skip = register_module("res2skip", SparseConv3d(s[3], p.d, 1, 1));
}

SparseTensor BackboneImpl::forward(const SparseTensor& x) {
  if (x.stride != 1) throw std::invalid_argument("Backbone: input must be at stride 1");
  SparseTensor h = relu(conv1->forward(x));
  h = relu(conv2->forward(h));
  h = relu(conv3->forward(h));
  h = relu(conv4->forward(h));
  // Residual blocks. reference: h + relu(branch) (identity never clipped, signed output);
  // relu_after_sum: relu(h + branch), the form of bundles older than Profile::block_form.
  const bool reference = block_form == "reference";
  auto join = [&](const torch::Tensor& identity, const torch::Tensor& branch) {
    return reference ? identity + torch::relu(branch) : torch::relu(identity + branch);
  };
  SparseTensor r = relu(res1a->forward(h));
  r = relu(res1b->forward(r));
  r = res1c->forward(r);
  h = h.with(join(h.feats, r.feats));
  r = relu(res2a->forward(h));
  r = relu(res2b->forward(r));
  r = res2c->forward(r);
  const SparseTensor skip = res2skip->forward(h);
  return h.with(join(skip.feats, r.feats));
}

void BackboneImpl::set_fused(bool on) {
  for (auto& [n, c] : convs()) c->fused = on;
}

std::vector<std::pair<std::string, SparseConv3d>> BackboneImpl::convs() {
  return {{"conv1", conv1}, {"conv2", conv2}, {"conv3", conv3},      {"conv4", conv4},
          {"res1a", res1a}, {"res1b", res1b}, {"res1c", res1c},      {"res2a", res2a},
          {"res2b", res2b}, {"res2c", res2c}, {"res2skip", res2skip}};
}

int64_t BackboneImpl::flops(const SparseTensor& x) {
  int stride = 1;
  int64_t total = 0;
  for (auto& [n, c] : convs()) {
    const KernelMap& km = x.ctx->kernel_map(stride, stride * c->stride, c->ksize);
    total += c->flops(km);
    stride *= c->stride;
  }
  return total;
}

int64_t count_parameters(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace reloc::models
