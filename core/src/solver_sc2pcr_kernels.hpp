#pragma once
// SC2-PCR inner kernels (solver_sc2pcr_kernels.cpp): the pairwise cross-distance test as bit
// rows, the bit-matrix mirror and the seeds' second-order compatibility. x86-64 builds dispatch
// at run time to AVX-512 / POPCNT variants when the CPU has them (the build baseline is SSE2).
#include <cstdint>
#include <vector>

#include "solver_internal.hpp"

namespace reloc::solver_detail {

// N x N bit matrix, one row of `words` 64-bit words per correspondence.
struct BitMatrix {
  int n = 0, words = 0;
  std::vector<uint64_t> bits;
  void resize(int rows) {
    n = rows;
    words = (rows + 63) / 64;
    bits.assign(static_cast<size_t>(n) * words, 0);
  }
  uint64_t* row(int i) { return bits.data() + static_cast<size_t>(i) * words; }
  const uint64_t* row(int i) const { return bits.data() + static_cast<size_t>(i) * words; }
  bool test(int i, int j) const { return (row(i)[j >> 6] >> (j & 63)) & 1u; }
};

// Row i of the cross-distance test for columns j > i, c_ij = | ‖p_i-p_j‖ - ‖q_i-q_j‖ |: sets
// words >= i/64 of hard (c < d), tight (c < d_tight) and nearby (‖p_i-p_j‖^2 < r2) and writes
// c_ij into cbuf[j] (cbuf has fs.padded entries). Columns <= i and padding are left zero.
void compat_row(const FloatSet& fs, int i, float d, float d_tight, float r2, uint64_t* hard, uint64_t* tight,
                uint64_t* nearby, float* cbuf);

// Completes a symmetric bit matrix from its strict upper triangle (lower = upper^T) and sets the
// diagonal. Parallel over block rows with `threads` threads.
void mirror_lower(BitMatrix& m, int threads);

struct Sc2Candidate {
  int sc2;
  int j;
};

// Second-order compatibility of seed s with every j that is hard-compatible with it:
// out[k] = {popcount(T_s & T_j), j} for those with a non-zero count, in ascending j; the seed
// itself gets INT_MAX so that it ranks first. Returns the number written (<= n).
int seed_sc2(const BitMatrix& hard, const BitMatrix& tight, int s, Sc2Candidate* out);

}  // namespace reloc::solver_detail
