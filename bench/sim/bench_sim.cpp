// Simulation speed on the benchmark scene (preset "bench": 400 m world, HDL-32E at 0.2 deg =
// 57,600 rays per scan). Scans cycle through the poses of the first training traversal.
#include <benchmark/benchmark.h>

#include <memory>

#include "reloc/sim/generate.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace {
using namespace reloc::sim;

struct Scene {
  GenConfig cfg = preset_config("bench");
  Plan plan = make_plan(cfg);
  Raycaster caster{plan.world};
};
Scene& scene() {
  static Scene s;
  return s;
}

void scan_bench(benchmark::State& state, int threads) {
#ifdef _OPENMP
  const int before = omp_get_max_threads();
  omp_set_num_threads(threads > 0 ? threads : omp_get_num_procs());
#endif
  Scene& s = scene();
  const Drive& d = s.plan.drives.front();
  std::size_t k = 0;
  long points = 0;
  for (auto _ : state) {
    const DynamicScene dyn(dynamic_prims(s.plan.world, d, k), d.T_world_lidar[k].translation(), s.cfg.sensor.max_range);
    const Scan scan = simulate_scan(s.caster, s.cfg.sensor, d.T_world_lidar[k], d.group_on, &dyn,
                                    scan_key(s.cfg.seed, d.spec.index, static_cast<int>(k)));
    points += static_cast<long>(scan.cloud.size());
    benchmark::DoNotOptimize(scan.cloud.xyz.data());
    k = (k + 7) % d.T_world_lidar.size();
  }
  state.counters["points/scan"] = benchmark::Counter(static_cast<double>(points) / state.iterations());
  state.counters["rays/s"] = benchmark::Counter(static_cast<double>(s.cfg.sensor.beams()) * s.cfg.sensor.az_steps(),
                                                benchmark::Counter::kIsIterationInvariantRate);
#ifdef _OPENMP
  state.counters["threads"] = threads > 0 ? threads : omp_get_num_procs();
  omp_set_num_threads(before);
#endif
}

void BM_Hdl32Scan_OneCore(benchmark::State& state) { scan_bench(state, 1); }
void BM_Hdl32Scan_AllCores(benchmark::State& state) { scan_bench(state, 0); }

void BM_BuildBenchWorld(benchmark::State& state) {
  const GenConfig cfg = preset_config("bench");
  for (auto _ : state) {
    WorldParams wp = cfg.world;
    wp.seed = cfg.seed;
    const World w = build_world(wp);
    const Raycaster caster(w);
    benchmark::DoNotOptimize(caster.cell_refs());
  }
}

BENCHMARK(BM_Hdl32Scan_OneCore)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
BENCHMARK(BM_Hdl32Scan_AllCores)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
BENCHMARK(BM_BuildBenchWorld)->Unit(benchmark::kMillisecond)->MinTime(1.0);
}  // namespace

BENCHMARK_MAIN();
