#pragma once
// One place that sizes the compute thread pools of a process (Localizer, trainer, benchmarks).

namespace reloc::models {

// Sets libtorch's intra-op OpenMP threads to `threads` (0 = all cores) and returns the count.
// The BLAS library (OpenBLAS in Debian's libtorch) is kept single-threaded unless the user set
// OPENBLAS_NUM_THREADS: its own pthread pool and torch's OpenMP pool spin against each other on
// few cores (measured on 2 cores: the cpu network ran 2.4x slower, stage-2 training 2.3x slower).
int set_compute_threads(int threads);

// Sets the BLAS library's own thread count; false when the BLAS has no such knob (not OpenBLAS).
bool set_blas_threads(int threads);

}  // namespace reloc::models
