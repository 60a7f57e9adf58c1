#include "solvers/algebraic_solver.hpp"

#include <atomic>
#include <cmath>
#include <limits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace lpesim::solvers {

// Every back end calls max_norm after every evaluation, so it runs several values at a time.
#if defined(__x86_64__) && defined(__GNUC__)
// Eight values at a time where the CPU has AVX2 (picked once, at the first call): VMAXPD is
// MAXPD per lane, and an unordered compare of each value with itself marks a NaN. Max is exact
// in any order, so the result is the SSE2 path's, bit for bit. A nested step's final check is
// one call on its 67 rows: 336 instructions a call in SSE2, about 2 % of the step.
[[gnu::target("avx2")]] static double max_norm_avx2(const double* r, int n) {
  const __m256d sign = _mm256_set1_pd(-0.0);
  __m256d m0 = _mm256_setzero_pd(), m1 = m0, nan = m0;
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m256d a = _mm256_loadu_pd(r + i), b = _mm256_loadu_pd(r + i + 4);
    m0 = _mm256_max_pd(_mm256_andnot_pd(sign, a), m0);
    m1 = _mm256_max_pd(_mm256_andnot_pd(sign, b), m1);
    nan = _mm256_or_pd(nan, _mm256_or_pd(_mm256_cmp_pd(a, a, _CMP_UNORD_Q), _mm256_cmp_pd(b, b, _CMP_UNORD_Q)));
  }
  double lanes[4];
  _mm256_storeu_pd(lanes, _mm256_max_pd(m0, m1));
  double m = 0.0;
  for (double l : lanes) if (l > m) m = l;
  bool any_nan = _mm256_movemask_pd(nan) != 0;
  for (; i < n; ++i) {
    const double a = std::abs(r[i]);
    any_nan |= a != a;
    if (a > m) m = a;
  }
  return any_nan ? std::numeric_limits<double>::quiet_NaN() : m;
}
#endif

double max_norm(const double* r, int n) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return max_norm_avx2(r, n);
#endif
  return detail::max_norm_sse2(r, n);
}

// Four values at a time where SSE2 is there: MAXPD(a, m) is exactly "a > m ? a : m" per lane,
// so a NaN never wins a lane; the sum of the |r_i| is NaN exactly when one is (they are not
// negative, so no inf - inf), and a NaN residual is never "small": the norm is then NaN.
double detail::max_norm_sse2(const double* r, int n) {
  double m = 0.0, sum = 0.0;
  int i = 0;
#if defined(__SSE2__)
  const __m128d sign = _mm_set1_pd(-0.0);
  __m128d m0 = _mm_setzero_pd(), m1 = m0, s0 = m0, s1 = m0;
  for (; i + 4 <= n; i += 4) {
    const __m128d a = _mm_andnot_pd(sign, _mm_loadu_pd(r + i));
    const __m128d b = _mm_andnot_pd(sign, _mm_loadu_pd(r + i + 2));
    m0 = _mm_max_pd(a, m0);
    m1 = _mm_max_pd(b, m1);
    s0 = _mm_add_pd(s0, a);
    s1 = _mm_add_pd(s1, b);
  }
  double lanes[2], sums[2];
  _mm_storeu_pd(lanes, _mm_max_pd(m0, m1));
  _mm_storeu_pd(sums, _mm_add_pd(s0, s1));
  m = lanes[0] > lanes[1] ? lanes[0] : lanes[1];
  sum = sums[0] + sums[1];
#endif
  for (; i < n; ++i) {
    const double a = std::abs(r[i]);
    sum += a;
    if (a > m) m = a;
  }
  return std::isnan(sum) ? std::numeric_limits<double>::quiet_NaN() : m;
}

long new_structure_number() {
  static std::atomic<long> next{0};
  return ++next;
}

std::string SparsityPattern::problem(int n) const {
  if (rows != n || cols != n) return "sparsity pattern is not " + std::to_string(n) + " x " + std::to_string(n);
  if (static_cast<int>(row_ptr.size()) != n + 1 || row_ptr[0] != 0 || row_ptr[n] != nnz())
    return "sparsity pattern: malformed row_ptr";
  for (int i = 0; i < n; ++i)
    if (row_ptr[i + 1] < row_ptr[i]) return "sparsity pattern: decreasing row_ptr";
  for (int c : col)
    if (c < 0 || c >= n) return "sparsity pattern: column index out of range";
  return "";
}

}  // namespace lpesim::solvers
