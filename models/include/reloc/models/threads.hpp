#pragma once
#include <functional>

namespace at {
class Tensor;
}
// One place that sets up a process for compute (Localizer, trainer, benchmarks): thread pools and
// the allocator.

namespace reloc::models {

// Sets libtorch's intra-op OpenMP threads to `threads` (0 = all cores) and returns the count.
// The BLAS library (OpenBLAS in Debian's libtorch) is kept single-threaded unless the user set
// OPENBLAS_NUM_THREADS: its own pthread pool and torch's OpenMP pool spin against each other on
// few cores (measured on 2 cores: the cpu network ran 2.4x slower, stage-2 training 2.3x slower).
// Also calls keep_freed_memory().
int set_compute_threads(int threads);

// glibc hands every freed block above its mmap threshold (128 KB, adaptive up to 32 MB) back to
// the kernel, and the next allocation of the same size page-faults it in again; libtorch frees and
// re-allocates the same large buffers every layer and every step. This raises the threshold to its
// maximum and stops heap trimming, so freed memory is reused (RSS stays at the peak instead).
// Idempotent; a no-op without glibc.
void keep_freed_memory();

// Row-parallel inference: f (row-wise: output row i depends on input row i only) applied to
// contiguous row blocks of x, one per compute thread, concatenated. OpenBLAS runs single-threaded
// beside torch's OpenMP pool (above), so one large matmul would otherwise use one core. Falls
// back to f(x) in grad mode, off the CPU, with one thread, or for fewer than min_rows rows per
// thread. Results equal f(x) up to BLAS rounding.
at::Tensor map_rows(const at::Tensor& x, const std::function<at::Tensor(const at::Tensor&)>& f, int64_t min_rows = 64);

// Sets the BLAS library's own thread count; false when the BLAS has no such knob (not OpenBLAS).
bool set_blas_threads(int threads);

}  // namespace reloc::models
