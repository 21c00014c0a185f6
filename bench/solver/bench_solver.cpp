// Solver benchmark on synthetic correspondence sets (tests/solver/synthetic_correspondences.hpp).
//   bench_solver [google-benchmark flags]   timings of SC2-PCR / RANSAC per (N, outlier ratio)
//   bench_solver --sweep [--trials T]       success/error/time table (markdown) for
//                                           N in {500, 2000, 8000} x outliers {0.5 .. 0.95}
// Success = valid && t_err < 0.5 m && r_err < 1 deg. In the sweep RANSAC runs twice per trial:
//  - same wall time: time_budget_ms = the wall time SC2-PCR took on the same set;
//  - same CPU work: max_iterations = SC2-PCR's process CPU ms x RANSAC's hypotheses per CPU ms
//    (calibrated once per configuration), which a loaded shared machine does not distort.
// Both with confidence 0.999 (the adaptive stop may end them earlier).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "reloc/core/solver.hpp"
#include "synthetic_correspondences.hpp"

namespace {

using reloc::testing::make_synthetic;

constexpr double kMaxT = 0.5, kMaxR = 1.0;
constexpr double kSigma = 0.05;

bool success(const reloc::SolverResult& r, const Eigen::Isometry3d& gt) {
  return r.valid && reloc::testing::t_error(gt, r.T_world_lidar) < kMaxT &&
         reloc::testing::r_error_deg(gt, r.T_world_lidar) < kMaxR;
}

void BM_Sc2Pcr(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const double ratio = state.range(1) / 100.0;
  const auto s = make_synthetic(n, ratio, kSigma, 7);
  int ok = 0, runs = 0;
  for (auto _ : state) {
    const reloc::SolverResult r = reloc::solve_sc2pcr(s.src, s.dst);
    benchmark::DoNotOptimize(r.T_world_lidar);
    ok += success(r, s.gt);
    ++runs;
  }
  state.counters["success"] = runs ? static_cast<double>(ok) / runs : 0;
}

void BM_Ransac(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const double ratio = state.range(1) / 100.0;
  const auto s = make_synthetic(n, ratio, kSigma, 7);
  reloc::RansacParams p;
  p.time_budget_ms = 5.0;
  p.max_iterations = 10000000;
  int ok = 0, runs = 0;
  for (auto _ : state) {
    ++p.seed;
    const reloc::SolverResult r = reloc::solve_ransac(s.src, s.dst, p);
    benchmark::DoNotOptimize(r.T_world_lidar);
    ok += success(r, s.gt);
    ++runs;
  }
  state.counters["success"] = runs ? static_cast<double>(ok) / runs : 0;
}

void args(benchmark::internal::Benchmark* b) {
  for (int n : {500, 2000, 8000})
    for (int pct : {50, 90}) b->Args({n, pct});
  b->Unit(benchmark::kMillisecond);
}
BENCHMARK(BM_Sc2Pcr)->Apply(args);
BENCHMARK(BM_Ransac)->Apply(args);

struct Stats {
  int ok = 0, total = 0;
  std::vector<double> t_err, r_err, ms;
  void add(const reloc::SolverResult& r, const Eigen::Isometry3d& gt) {
    ++total;
    ms.push_back(r.time_ms);
    if (!success(r, gt)) return;
    ++ok;
    t_err.push_back(reloc::testing::t_error(gt, r.T_world_lidar));
    r_err.push_back(reloc::testing::r_error_deg(gt, r.T_world_lidar));
  }
};

// CPU time of the whole process (all threads), ms: on a shared machine it shows the work done
// independently of how much of the wall time other processes took.
double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double med(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// RANSAC hypotheses per process-CPU millisecond on an (n, ratio) set: 2000 samples, no early stop.
double ransac_rate(int n, double ratio) {
  const auto s = make_synthetic(n, ratio, kSigma, 99);
  reloc::RansacParams p;
  p.max_iterations = 2000;
  p.confidence = 1 - 1e-12;
  p.refine = false;
  const double c0 = process_cpu_ms();
  const reloc::SolverResult r = reloc::solve_ransac(s.src, s.dst, p);
  return r.iterations / std::max(1e-3, process_cpu_ms() - c0);
}

int sweep(int trials) {
  std::printf(
      "| N | outliers | SC2-PCR success | SC2-PCR t / r err (median) | SC2-PCR wall ms (median) "
      "| SC2-PCR CPU ms (median) | RANSAC same-wall success | RANSAC same-wall iters (median) "
      "| RANSAC same-CPU success | RANSAC same-CPU iters (median) | RANSAC t / r err |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int n : {500, 2000, 8000}) {
    for (double ratio : {0.5, 0.7, 0.8, 0.9, 0.95}) {
      Stats sc2, ran, ran_cpu;
      std::vector<double> iters, iters_cpu, cpu;
      const double rate = ransac_rate(n, ratio);
      for (int t = 0; t < trials; ++t) {
        const unsigned seed =
            1000u * static_cast<unsigned>(n) + static_cast<unsigned>(ratio * 100) * 100u + static_cast<unsigned>(t);
        const auto s = make_synthetic(n, ratio, kSigma, seed);
        const double c0 = process_cpu_ms();
        const reloc::SolverResult a = reloc::solve_sc2pcr(s.src, s.dst);
        cpu.push_back(process_cpu_ms() - c0);
        sc2.add(a, s.gt);
        reloc::RansacParams p;
        p.seed = seed;
        p.max_iterations = 10000000;
        p.time_budget_ms = a.time_ms;
        const reloc::SolverResult b = reloc::solve_ransac(s.src, s.dst, p);
        ran.add(b, s.gt);
        iters.push_back(b.iterations);
        p.time_budget_ms = 0;
        p.max_iterations = std::max(1, static_cast<int>(cpu.back() * rate));
        const reloc::SolverResult c = reloc::solve_ransac(s.src, s.dst, p);
        ran_cpu.add(c, s.gt);
        iters_cpu.push_back(c.iterations);
      }
      std::printf(
          "| %d | %.0f %% | %.1f %% | %.3f m / %.3f deg | %.2f | %.2f | %.1f %% | %.0f | %.1f %% | %.0f "
          "| %.3f m / %.3f deg |\n",
          n, ratio * 100, 100.0 * sc2.ok / sc2.total, med(sc2.t_err), med(sc2.r_err), med(sc2.ms), med(cpu),
          100.0 * ran.ok / ran.total, med(iters), 100.0 * ran_cpu.ok / ran_cpu.total, med(iters_cpu),
          med(ran_cpu.t_err), med(ran_cpu.r_err));
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--sweep") == 0) {
      int trials = 100;
      for (int j = 1; j + 1 < argc; ++j)
        if (std::strcmp(argv[j], "--trials") == 0) trials = std::max(1, std::atoi(argv[j + 1]));
      return sweep(trials);
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
