#include "reloc/models/threads.hpp"

#include <dlfcn.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <thread>

namespace reloc::models {

bool set_blas_threads(int threads) {
  // Looked up at run time: a CUDA or MKL libtorch has no OpenBLAS, and then there is nothing to do.
  using SetThreads = void (*)(int);
  auto* f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (f) f(std::max(1, threads));
  return f != nullptr;
}

int set_compute_threads(int threads) {
  const int n = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  torch::set_num_threads(n);
  if (std::getenv("OPENBLAS_NUM_THREADS") == nullptr) set_blas_threads(1);
  return n;
}

}  // namespace reloc::models
