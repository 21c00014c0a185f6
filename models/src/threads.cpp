#include "reloc/models/threads.hpp"

#include <dlfcn.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <vector>
#include <thread>
#ifdef __GLIBC__
#include <malloc.h>
#endif

namespace reloc::models {

bool set_blas_threads(int threads) {
  // Looked up at run time: a CUDA or MKL libtorch has no OpenBLAS, and then there is nothing to do.
  using SetThreads = void (*)(int);
  auto* f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (f) f(std::max(1, threads));
  return f != nullptr;
}

void keep_freed_memory() {
#ifdef __GLIBC__
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);  // glibc's maximum on 64-bit
  mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
#endif
}

at::Tensor map_rows(const at::Tensor& x, const std::function<at::Tensor(const at::Tensor&)>& f, int64_t min_rows) {
  const int64_t n = x.size(0);
  const int64_t parts = std::min<int64_t>(at::get_num_threads(), n / std::max<int64_t>(1, min_rows));
  if (parts < 2 || !x.device().is_cpu() || torch::GradMode::is_enabled()) return f(x);
  std::vector<at::Tensor> out(static_cast<std::size_t>(parts));
  std::vector<std::exception_ptr> err(out.size());
  const bool inference = c10::InferenceMode::is_enabled();
#pragma omp parallel for num_threads(parts) schedule(static, 1)
  for (int64_t p = 0; p < parts; ++p) {
    try {
      c10::InferenceMode worker_inference(inference);  // both modes are per thread
      torch::NoGradGuard worker_no_grad;
      const int64_t a = n * p / parts, b = n * (p + 1) / parts;
      out[static_cast<std::size_t>(p)] = f(x.narrow(0, a, b - a));
    } catch (...) {
      err[static_cast<std::size_t>(p)] = std::current_exception();  // never across the OpenMP region
    }
  }
  for (const auto& e : err)
    if (e) std::rethrow_exception(e);
  return torch::cat(out, 0);
}

int set_compute_threads(int threads) {
  keep_freed_memory();
  const int n = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  torch::set_num_threads(n);
  if (std::getenv("OPENBLAS_NUM_THREADS") == nullptr) set_blas_threads(1);
  return n;
}

}  // namespace reloc::models
