#include "solvers/algebraic_solver.hpp"

#include <cmath>
#include <limits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace lpesim::solvers {

// Every back end calls this after every evaluation, so it runs two lanes at a time where SSE2
// is there: MAXPD(a, m) is exactly "a > m ? a : m" per lane, so a NaN never wins a lane and is
// looked for separately (a NaN residual is never "small": the norm is then NaN).
double max_norm(const double* r, int n) {
  double m = 0.0;
  bool nan = false;
  int i = 0;
#if defined(__SSE2__)
  const __m128d sign = _mm_set1_pd(-0.0);
  __m128d mv = _mm_setzero_pd(), bad = _mm_setzero_pd();
  for (; i + 2 <= n; i += 2) {
    const __m128d a = _mm_andnot_pd(sign, _mm_loadu_pd(r + i));
    bad = _mm_or_pd(bad, _mm_cmpunord_pd(a, a));
    mv = _mm_max_pd(a, mv);
  }
  double lanes[2];
  _mm_storeu_pd(lanes, mv);
  m = lanes[0] > lanes[1] ? lanes[0] : lanes[1];
  nan = _mm_movemask_pd(bad) != 0;
#endif
  for (; i < n; ++i) {
    const double a = std::abs(r[i]);
    nan = nan || a != a;
    if (a > m) m = a;
  }
  return nan ? std::numeric_limits<double>::quiet_NaN() : m;
}

}  // namespace lpesim::solvers
