// serial_ops::wsqr_sum's loop (sundials_handles.hpp): sum over i of (x_i w_i)^2, in the order of
// i, as SUNDIALS' N_VWSqrSumLocal_Serial adds them.
//
// The sum is a chain of dependent additions, so its time is their latency, one per element
// (IDA's WRMS norms on the engine's 203 unknowns: 8 % of an IDA start-up). About half of the
// squares IDA sums there are exactly zero (the corrections and errors of unknowns that do not
// move: a closed line's flow, a cold chamber's). Adding +0.0 to a sum that starts at +0.0 and
// only ever adds squares (never -0.0) leaves it as it is, bit for bit, and so does leaving the
// addition out: with AVX-512 the squares are made eight at a time, the nonzero ones packed in
// their order (VCOMPRESSPD; a NaN is nonzero), and only those added, in that order. The
// result is the plain loop's, bit for bit, NaN and infinity included.
#include "solvers/backends/sundials_handles.hpp"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace lpesim::solvers::sundials::serial_ops::detail {

namespace {

double plain(const double* x, const double* w, long n) {
  double s = 0;
  for (long i = 0; i < n; ++i) {
    const double p = x[i] * w[i];
    s += p * p;
  }
  return s;
}

#if defined(__x86_64__) && defined(__GNUC__)
[[gnu::target("avx512f")]] double nonzero(const double* x, const double* w, long n) {
  constexpr long kChunk = 256;
  alignas(64) double sq[kChunk];
  double s = 0;
  for (long c = 0; c < n; c += kChunk) {
    const long m = n - c < kChunk ? n - c : kChunk;
    long k = 0, i = 0;
    for (; i + 8 <= m; i += 8) {
      const __m512d p = _mm512_mul_pd(_mm512_loadu_pd(x + c + i), _mm512_loadu_pd(w + c + i));
      const __m512d q = _mm512_mul_pd(p, p);
      const __mmask8 keep = _mm512_cmp_pd_mask(q, _mm512_setzero_pd(), _CMP_NEQ_UQ);
      _mm512_mask_compressstoreu_pd(sq + k, keep, q);
      k += __builtin_popcount(keep);
    }
    for (; i < m; ++i) {
      const double p = x[c + i] * w[c + i];
      const double q = p * p;
      if (q != 0.0 || q != q) sq[k++] = q;
    }
    for (long j = 0; j < k; ++j) s += sq[j];
  }
  return s;
}
#endif

}  // namespace

double wsqr_sum(const double* x, const double* w, long n) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx512 = __builtin_cpu_supports("avx512f");
  if (avx512) return nonzero(x, w, n);
#endif
  return plain(x, w, n);
}

}  // namespace lpesim::solvers::sundials::serial_ops::detail
