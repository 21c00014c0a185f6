// Per-module inference time and achieved GFLOP/s at batch 1 for the `cpu` and `paper` profiles on
// a bench-sized scan (a real KITTI HDL-64 scan cropped to ~25k voxels at 0.25 m), next to this
// machine's single-precision GEMM rate (torch::mm 1024^3). Real (wall) time: the work is
// multi-threaded.
//   bench_models [--threads N] [--voxels 25000] [--scan FILE] [google-benchmark flags]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>

#include "reloc/io/cloud_io.hpp"
#include "reloc/models/localizer.hpp"
#include "reloc/models/model_io.hpp"
#include "reloc/models/threads.hpp"

using namespace reloc;
using namespace reloc::models;

namespace {

int g_threads = 2;
long g_voxels = 25000;
std::string g_scan;

// Crop the scan to the smallest radius giving >= target voxels (all of it if it has fewer).
PointCloud bench_scan() {
  std::string f = g_scan;
  if (f.empty()) {
    const char* env = std::getenv("RELOC_SHARED_DATA");
    f = std::string(env ? env : "/work/shared/data") + "/kitti-raw-hdl64/0000000000.pcd";
  }
  const PointCloud full = read_cloud(f);
  double lo = 1, hi = 120;
  for (int it = 0; it < 30; ++it) {
    const double mid = 0.5 * (lo + hi);
    PointCloud c;
    for (std::size_t i = 0; i < full.size(); ++i)
      if (full.xyz[i].head<2>().norm() < mid) c.push_back(full.xyz[i], 0.f);
    (long(voxelize(c, 0.25f).size()) < g_voxels ? lo : hi) = mid;
  }
  PointCloud c;
  for (std::size_t i = 0; i < full.size(); ++i)
    if (full.xyz[i].head<2>().norm() < hi) c.push_back(full.xyz[i], 0.f);
  return c;
}

struct Setup {
  Profile p;
  Backbone bb{nullptr};
  SceneModel sm{nullptr};
  PointCloud cloud;
  VoxelGrid grid;
  SparseTensor x;
  torch::Tensor f8;
  Offsets off;
  FlopReport flops;
  std::unique_ptr<Localizer> loc;
  std::string dir;
};

Setup& setup(const std::string& profile) {
  static std::map<std::string, std::unique_ptr<Setup>> cache;
  auto& s = cache[profile];
  if (s) return *s;
  s = std::make_unique<Setup>();
  set_compute_threads(g_threads);
  torch::manual_seed(0);
  s->p = Profile::builtin(profile);
  s->bb = Backbone(s->p);
  s->sm = SceneModel(s->p, "reloc", true, 0);
  s->bb->eval();
  s->sm->eval();
  s->cloud = bench_scan();
  s->grid = voxelize(s->cloud, 0.25f);
  s->x = make_input({&s->grid}, torch::kCPU);
  torch::NoGradGuard ng;
  s->flops = count_flops(s->bb, *s->sm, s->x);
  const SparseTensor f = s->bb->forward(s->x);
  s->f8 = f.feats;
  s->off = f.offsets();
  s->dir = (std::filesystem::temp_directory_path() / ("reloc_bench_" + profile)).string();
  const InitPaths paths = init_random_bundles(s->p, s->dir, "bench", 0);
  LocalizerOptions o;
  o.threads = g_threads;
  s->loc = Localizer::open(paths.backbone, o);
  s->loc->load_scene(paths.scene);
  return *s;
}

void rate(benchmark::State& st, double flops) {
  st.counters["GFLOP"] = flops / 1e9;
  st.counters["GFLOP/s"] = benchmark::Counter(flops / 1e9, benchmark::Counter::kIsIterationInvariantRate);
}

// The machine's GEMM rate with the BLAS on 1 thread (as the network runs) and on --threads.
void BM_Gemm(benchmark::State& st) {
  set_compute_threads(g_threads);
  set_blas_threads(static_cast<int>(st.range(1)));
  const int64_t n = st.range(0);
  const torch::Tensor a = torch::randn({n, n}), b = torch::randn({n, n});
  torch::Tensor c = torch::empty({n, n});
  for (auto _ : st) {
    torch::mm_out(c, a, b);
    benchmark::DoNotOptimize(c.data_ptr());
  }
  rate(st, 2.0 * n * n * n);
  set_compute_threads(g_threads);
}

void BM_Conv(benchmark::State& st, std::string profile, std::string conv) {
  Setup& s = setup(profile);
  torch::NoGradGuard ng;
  // Walk to the conv's input stride and build its input from the real upstream activations.
  SparseTensor h = s.x;
  SparseConv3d target{nullptr};
  SparseTensor in;
  SparseTensor block_in;
  for (auto& [name, c] : s.bb->convs()) {
    if (name == "res1a" || name == "res2a") block_in = h;
    SparseTensor cur = name == "res2skip" ? block_in : h;
    if (name == conv) {
      target = c;
      in = cur;
      break;
    }
    SparseTensor y = c->forward(cur);
    y = y.with(torch::relu(y.feats));
    if (name != "res2skip") h = y;
  }
  const KernelMap& km = in.ctx->kernel_map(in.stride, in.stride * target->stride, target->ksize);
  for (auto _ : st) benchmark::DoNotOptimize(target->forward(in).feats.data_ptr());
  rate(st, double(target->flops(km)));
  st.counters["pairs"] = double(km.total_pairs);
}

void BM_Backbone(benchmark::State& st, std::string profile, bool fused) {
  Setup& s = setup(profile);
  torch::NoGradGuard ng;
  s.bb->set_fused(fused);
  for (auto _ : st) benchmark::DoNotOptimize(s.bb->forward(s.x).feats.data_ptr());
  s.bb->set_fused(true);
  rate(st, double(s.flops.backbone));
  st.counters["voxels"] = double(s.flops.voxels);
  st.counters["cells"] = double(s.flops.cells);
}

void BM_KernelMaps(benchmark::State& st, std::string profile) {
  Setup& s = setup(profile);
  for (auto _ : st) {
    const SparseTensor x = make_input({&s.grid}, torch::kCPU);
    int stride = 1;
    for (auto& [name, c] : s.bb->convs()) {
      benchmark::DoNotOptimize(&x.ctx->kernel_map(stride, stride * c->stride, c->ksize));
      stride *= c->stride;
    }
  }
}

void BM_Global(benchmark::State& st, std::string profile) {
  Setup& s = setup(profile);
  torch::NoGradGuard ng;
  for (auto _ : st) benchmark::DoNotOptimize(s.sm->descriptor(s.f8, s.off).data_ptr());
  rate(st, double(s.flops.global));
}

void BM_Lfe(benchmark::State& st, std::string profile) {
  Setup& s = setup(profile);
  torch::NoGradGuard ng;
  for (auto _ : st) benchmark::DoNotOptimize(s.sm->local(s.f8, s.off).data_ptr());
  rate(st, double(s.flops.lfe));
}

// One stage-2 training step's LFE work on the scan: forward + backward in training mode, for every
// cell or for the 256 cells stage 2 samples per scan (keys/values from all cells either way).
void BM_LfeTrain(benchmark::State& st, std::string profile, bool sampled) {
  Setup& s = setup(profile);
  s.sm->lfe->train();
  const int64_t n = s.f8.size(0);
  for (auto _ : st) {
    std::vector<torch::Tensor> rows;
    if (sampled) rows.push_back(torch::randperm(n, torch::kInt64).narrow(0, 0, std::min<int64_t>(n, 256)));
    s.sm->lfe->zero_grad();
    s.sm->local(s.f8, s.off, rows).sum().backward();
  }
  s.sm->lfe->eval();
  st.counters["cells"] = double(n);
}

void BM_Regressor(benchmark::State& st, std::string profile) {
  Setup& s = setup(profile);
  torch::NoGradGuard ng;
  const torch::Tensor g = s.sm->descriptor(s.f8, s.off);
  const torch::Tensor cx = torch::randn({s.f8.size(0), 3});
  for (auto _ : st) benchmark::DoNotOptimize(s.sm->regress(g, s.f8, s.off, cx).data_ptr());
  rate(st, double(s.flops.regressor));
}

void BM_Network(benchmark::State& st, std::string profile) {
  Setup& s = setup(profile);
  torch::NoGradGuard ng;
  for (auto _ : st) {
    const SparseTensor x = make_input({&s.grid}, torch::kCPU);  // includes kernel-map building
    const SparseTensor f = s.bb->forward(x);
    benchmark::DoNotOptimize(s.sm->forward(f.feats, f.offsets(), torch::randn({f.feats.size(0), 3})).data_ptr());
  }
  rate(st, double(s.flops.total()));
}

void BM_Localize(benchmark::State& st, std::string profile) {
  Setup& s = setup(profile);
  PhaseTimings sum;
  for (auto _ : st) {
    const auto r = s.loc->localize({{"bench", &s.cloud}});
    sum.voxelize_ms += r[0].timings.voxelize_ms;
    sum.backbone_ms += r[0].timings.backbone_ms;
    sum.global_ms += r[0].timings.global_ms;
    sum.lfe_ms += r[0].timings.lfe_ms;
    sum.regressor_ms += r[0].timings.regressor_ms;
    sum.solver_ms += r[0].timings.solver_ms;
  }
  const double n = double(st.iterations());
  st.counters["voxelize_ms"] = sum.voxelize_ms / n;
  st.counters["backbone_ms"] = sum.backbone_ms / n;
  st.counters["global_ms"] = sum.global_ms / n;
  st.counters["lfe_ms"] = sum.lfe_ms / n;
  st.counters["regressor_ms"] = sum.regressor_ms / n;
  st.counters["solver_ms"] = sum.solver_ms / n;
  st.counters["Hz"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      g_threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--voxels") && i + 1 < argc)
      g_voxels = std::atol(argv[++i]);
    else if (!std::strcmp(argv[i], "--scan") && i + 1 < argc)
      g_scan = argv[++i];
    else
      rest.push_back(argv[i]);
  }
  int n = int(rest.size());
  benchmark::RegisterBenchmark("gemm_f32", BM_Gemm)
      ->ArgNames({"n", "blas_threads"})
      ->Args({1024, 1})
      ->Args({1024, g_threads})
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  for (const std::string p : {"cpu", "paper"}) {
    for (const char* c :
         {"conv1", "conv2", "conv3", "conv4", "res1a", "res1b", "res1c", "res2a", "res2b", "res2c", "res2skip"})
      benchmark::RegisterBenchmark(("conv/" + p + "/" + c).c_str(), BM_Conv, p, std::string(c))
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("kernel_maps/" + p).c_str(), BM_KernelMaps, p)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("backbone_fused/" + p).c_str(), BM_Backbone, p, true)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("backbone_autograd_path/" + p).c_str(), BM_Backbone, p, false)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("global/" + p).c_str(), BM_Global, p)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("lfe/" + p).c_str(), BM_Lfe, p)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("lfe_train_all_cells/" + p).c_str(), BM_LfeTrain, p, false)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("lfe_train_256_cells/" + p).c_str(), BM_LfeTrain, p, true)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("regressor/" + p).c_str(), BM_Regressor, p)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("network/" + p).c_str(), BM_Network, p)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("localize/" + p).c_str(), BM_Localize, p)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
