// Voxelization throughput: 1 M points at 0.25 m (issue: "well under a second").
#include <benchmark/benchmark.h>

#include <random>

#include "reloc/core/voxelize.hpp"

namespace {

std::vector<Eigen::Vector3f> lidar_like(std::size_t n) {
  // Points on rings around the origin like a spinning sensor, out to 80 m.
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> az(0, 6.2831853f), el(-0.5f, 0.2f), r(2, 80);
  std::vector<Eigen::Vector3f> p(n);
  for (auto& x : p) {
    const float a = az(rng), e = el(rng), d = r(rng);
    x = {d * std::cos(e) * std::cos(a), d * std::cos(e) * std::sin(a), d * std::sin(e)};
  }
  return p;
}

void BM_Voxelize(benchmark::State& state) {
  const auto pts = lidar_like(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    auto g = reloc::voxelize(pts, 0.25f);
    benchmark::DoNotOptimize(g.coords.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_Voxelize)->Arg(120000)->Arg(1000000)->Unit(benchmark::kMillisecond);

void BM_PoolToStride8(benchmark::State& state) {
  const auto g = reloc::voxelize(lidar_like(120000), 0.25f);
  for (auto _ : state) {
    auto c = reloc::pool_to_stride(g.coords, 8);
    benchmark::DoNotOptimize(c.coords.data());
  }
}
BENCHMARK(BM_PoolToStride8)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
