// SC2-PCR inner kernels. The SSE2 and AVX-512 paths do the same IEEE operations in the same order
// (no FMA), so the bit rows are identical whichever path a CPU takes.
#include "solver_sc2pcr_kernels.hpp"

#include <cmath>
#include <limits>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define RELOC_X86_DISPATCH 1
#include <immintrin.h>
#endif

namespace reloc::solver_detail {
namespace {

struct RowArgs {
  const float *px, *py, *pz, *qx, *qy, *qz;
  int i, w0, words;
  float d, d_tight, r2;
  uint64_t *hard, *tight, *nearby;
  float* cbuf;
};

void compat_row_scalar(const RowArgs& a) {
  for (int w = a.w0; w < a.words; ++w) {
    uint64_t h = 0, t = 0, nb = 0;
    for (int b = 0; b < 64; ++b) {
      const int j = w * 64 + b;
      const float dx = a.px[j] - a.px[a.i], dy = a.py[j] - a.py[a.i], dz = a.pz[j] - a.pz[a.i];
      const float ex = a.qx[j] - a.qx[a.i], ey = a.qy[j] - a.qy[a.i], ez = a.qz[j] - a.qz[a.i];
      const float a2 = (dx * dx + dy * dy) + dz * dz;
      const float b2 = (ex * ex + ey * ey) + ez * ez;
      const float c = std::fabs(std::sqrt(a2) - std::sqrt(b2));
      a.cbuf[j] = c;
      h |= static_cast<uint64_t>(c < a.d) << b;
      t |= static_cast<uint64_t>(c < a.d_tight) << b;
      nb |= static_cast<uint64_t>(a2 < a.r2) << b;
    }
    a.hard[w] = h;
    a.tight[w] = t;
    a.nearby[w] = nb;
  }
}

#if defined(__SSE2__)
void compat_row_sse2(const RowArgs& a) {
  const __m128 pxi = _mm_set1_ps(a.px[a.i]), pyi = _mm_set1_ps(a.py[a.i]), pzi = _mm_set1_ps(a.pz[a.i]);
  const __m128 qxi = _mm_set1_ps(a.qx[a.i]), qyi = _mm_set1_ps(a.qy[a.i]), qzi = _mm_set1_ps(a.qz[a.i]);
  const __m128 vd = _mm_set1_ps(a.d), vdt = _mm_set1_ps(a.d_tight), vr2 = _mm_set1_ps(a.r2);
  const __m128 sign = _mm_set1_ps(-0.0f);
  for (int w = a.w0; w < a.words; ++w) {
    uint64_t h = 0, t = 0, nb = 0;
    for (int b = 0; b < 64; b += 4) {
      const int j = w * 64 + b;
      const __m128 dx = _mm_sub_ps(_mm_loadu_ps(a.px + j), pxi);
      const __m128 dy = _mm_sub_ps(_mm_loadu_ps(a.py + j), pyi);
      const __m128 dz = _mm_sub_ps(_mm_loadu_ps(a.pz + j), pzi);
      const __m128 ex = _mm_sub_ps(_mm_loadu_ps(a.qx + j), qxi);
      const __m128 ey = _mm_sub_ps(_mm_loadu_ps(a.qy + j), qyi);
      const __m128 ez = _mm_sub_ps(_mm_loadu_ps(a.qz + j), qzi);
      const __m128 a2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      const __m128 b2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(ex, ex), _mm_mul_ps(ey, ey)), _mm_mul_ps(ez, ez));
      const __m128 c = _mm_andnot_ps(sign, _mm_sub_ps(_mm_sqrt_ps(a2), _mm_sqrt_ps(b2)));
      _mm_storeu_ps(a.cbuf + j, c);
      h |= static_cast<uint64_t>(_mm_movemask_ps(_mm_cmplt_ps(c, vd))) << b;
      t |= static_cast<uint64_t>(_mm_movemask_ps(_mm_cmplt_ps(c, vdt))) << b;
      nb |= static_cast<uint64_t>(_mm_movemask_ps(_mm_cmplt_ps(a2, vr2))) << b;
    }
    a.hard[w] = h;
    a.tight[w] = t;
    a.nearby[w] = nb;
  }
}
#endif

#ifdef RELOC_X86_DISPATCH
// GCC 12 warns inside its own _mm512_sqrt_ps (_mm512_undefined_ps); a known false positive.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
__attribute__((target("avx512f"))) void compat_row_avx512(const RowArgs& a) {
  const __m512 pxi = _mm512_set1_ps(a.px[a.i]), pyi = _mm512_set1_ps(a.py[a.i]);
  const __m512 pzi = _mm512_set1_ps(a.pz[a.i]), qxi = _mm512_set1_ps(a.qx[a.i]);
  const __m512 qyi = _mm512_set1_ps(a.qy[a.i]), qzi = _mm512_set1_ps(a.qz[a.i]);
  const __m512 vd = _mm512_set1_ps(a.d), vdt = _mm512_set1_ps(a.d_tight), vr2 = _mm512_set1_ps(a.r2);
  for (int w = a.w0; w < a.words; ++w) {
    uint64_t h = 0, t = 0, nb = 0;
    for (int b = 0; b < 64; b += 16) {
      const int j = w * 64 + b;
      const __m512 dx = _mm512_sub_ps(_mm512_loadu_ps(a.px + j), pxi);
      const __m512 dy = _mm512_sub_ps(_mm512_loadu_ps(a.py + j), pyi);
      const __m512 dz = _mm512_sub_ps(_mm512_loadu_ps(a.pz + j), pzi);
      const __m512 ex = _mm512_sub_ps(_mm512_loadu_ps(a.qx + j), qxi);
      const __m512 ey = _mm512_sub_ps(_mm512_loadu_ps(a.qy + j), qyi);
      const __m512 ez = _mm512_sub_ps(_mm512_loadu_ps(a.qz + j), qzi);
      const __m512 a2 =
          _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)), _mm512_mul_ps(dz, dz));
      const __m512 b2 =
          _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(ex, ex), _mm512_mul_ps(ey, ey)), _mm512_mul_ps(ez, ez));
      const __m512 c = _mm512_abs_ps(_mm512_sub_ps(_mm512_sqrt_ps(a2), _mm512_sqrt_ps(b2)));
      _mm512_storeu_ps(a.cbuf + j, c);
      h |= static_cast<uint64_t>(_mm512_cmp_ps_mask(c, vd, _CMP_LT_OQ)) << b;
      t |= static_cast<uint64_t>(_mm512_cmp_ps_mask(c, vdt, _CMP_LT_OQ)) << b;
      nb |= static_cast<uint64_t>(_mm512_cmp_ps_mask(a2, vr2, _CMP_LT_OQ)) << b;
    }
    a.hard[w] = h;
    a.tight[w] = t;
    a.nearby[w] = nb;
  }
}
#pragma GCC diagnostic pop

const bool kHasAvx512 = __builtin_cpu_supports("avx512f");
const bool kHasVpopcnt = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vpopcntdq");
const bool kHasPopcnt = __builtin_cpu_supports("popcnt");
#endif

// Shared body; inlined into each target-specific wrapper so it is compiled for that ISA.
__attribute__((always_inline)) inline int seed_sc2_body(const BitMatrix& hard, const BitMatrix& tight, int s,
                                                        Sc2Candidate* out) {
  const uint64_t* hs = hard.row(s);
  const uint64_t* ts = tight.row(s);
  const int words = hard.words;
  int m = 0;
  for (int w = 0; w < words; ++w) {
    for (uint64_t bits = hs[w]; bits; bits &= bits - 1) {
      const int j = w * 64 + __builtin_ctzll(bits);
      const uint64_t* tj = tight.row(j);
      int c = 0;
      for (int k = 0; k < words; ++k) c += __builtin_popcountll(ts[k] & tj[k]);
      if (c > 0) out[m++] = {j == s ? std::numeric_limits<int>::max() : c, j};
    }
  }
  return m;
}

#ifdef RELOC_X86_DISPATCH
__attribute__((target("avx512f,avx512vpopcntdq"))) int seed_sc2_vpopcnt(const BitMatrix& hard, const BitMatrix& tight,
                                                                        int s, Sc2Candidate* out) {
  return seed_sc2_body(hard, tight, s, out);
}
__attribute__((target("popcnt"))) int seed_sc2_popcnt(const BitMatrix& hard, const BitMatrix& tight, int s,
                                                      Sc2Candidate* out) {
  return seed_sc2_body(hard, tight, s, out);
}
#endif

// In-place transpose of a 64 x 64 bit block (row r = a[r], column c = bit c; recursive block
// swap, Hacker's Delight 7-3).
void transpose64(uint64_t a[64]) {
  uint64_t m = 0x00000000FFFFFFFFull;
  for (int j = 32; j != 0; j >>= 1, m ^= m << j) {
    for (int k = 0; k < 64; k = ((k | j) + 1) & ~j) {
      const uint64_t t = ((a[k] >> j) ^ a[k | j]) & m;
      a[k | j] ^= t;
      a[k] ^= t << j;
    }
  }
}

}  // namespace

void compat_row(const FloatSet& fs, int i, float d, float d_tight, float r2, uint64_t* hard, uint64_t* tight,
                uint64_t* nearby, float* cbuf) {
  const int words = (fs.n + 63) / 64;
  const RowArgs a{
      fs.px.data(), fs.py.data(), fs.pz.data(), fs.qx.data(), fs.qy.data(), fs.qz.data(), i, i >> 6, words, d,
      d_tight,      r2,           hard,         tight,        nearby,       cbuf};
#if defined(RELOC_X86_DISPATCH)
  if (kHasAvx512)
    compat_row_avx512(a);
  else
    compat_row_sse2(a);
#elif defined(__SSE2__)
  compat_row_sse2(a);
#else
  compat_row_scalar(a);
#endif
  (void)compat_row_scalar;  // the portable reference path (used on non-SSE2 targets)
  const uint64_t above = (i & 63) == 63 ? 0 : ~uint64_t{0} << ((i & 63) + 1);
  hard[a.w0] &= above;
  tight[a.w0] &= above;
  nearby[a.w0] &= above;
  if (fs.n % 64 != 0) {
    const uint64_t mask = (uint64_t{1} << (fs.n % 64)) - 1;
    hard[words - 1] &= mask;
    tight[words - 1] &= mask;
    nearby[words - 1] &= mask;
  }
}

void mirror_lower(BitMatrix& m, int threads) {
  const int blocks = m.words;
  // Block row bi writes only word column bi of later block rows: no two tasks write one word.
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int bi = 0; bi < blocks; ++bi) {
    uint64_t a[64];
    for (int bj = bi; bj < blocks; ++bj) {
      uint64_t any = 0;
      for (int r = 0; r < 64; ++r) {
        const int row = bi * 64 + r;
        a[r] = row < m.n ? m.row(row)[bj] : 0;
        any |= a[r];
      }
      if (!any) continue;
      transpose64(a);
      for (int r = 0; r < 64; ++r) {
        const int row = bj * 64 + r;
        if (row < m.n) m.row(row)[bi] |= a[r];  // bj == bi: the block's own lower half
      }
    }
  }
  for (int i = 0; i < m.n; ++i) m.row(i)[i >> 6] |= uint64_t{1} << (i & 63);
}

int seed_sc2(const BitMatrix& hard, const BitMatrix& tight, int s, Sc2Candidate* out) {
#ifdef RELOC_X86_DISPATCH
  if (kHasVpopcnt) return seed_sc2_vpopcnt(hard, tight, s, out);
  if (kHasPopcnt) return seed_sc2_popcnt(hard, tight, s, out);
#endif
  return seed_sc2_body(hard, tight, s, out);
}

}  // namespace reloc::solver_detail
