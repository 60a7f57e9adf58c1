// max_norm, the norm every back end is judged by: the largest |r_i|, NaN if any r_i is NaN,
// at every length and position (it runs eight values at a time with AVX2, four with SSE2, then
// the rest one by one: lengths to 21 cover a full block, its tail and both).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "solvers/algebraic_solver.hpp"

using lpesim::solvers::detail::max_norm_sse2;

// Both paths: the one this CPU takes, and the SSE2 one a CPU without AVX2 takes.
double max_norm(const double* r, int n) {
  const double a = lpesim::solvers::max_norm(r, n), b = max_norm_sse2(r, n);
  EXPECT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << "the two paths differ at n " << n << ": " << a << " vs " << b;
  return a;
}

TEST(MaxNorm, IsTheLargestMagnitudeAtEveryLengthAndPosition) {
  for (int n = 1; n <= 21; ++n) {
    for (int at = 0; at < n; ++at) {
      std::vector<double> r(n);
      for (int i = 0; i < n; ++i) r[i] = 0.1 * std::sin(1.0 + i);
      r[at] = (at % 2 ? -1.0 : 1.0) * 7.5;
      EXPECT_EQ(max_norm(r.data(), n), 7.5) << "n " << n << " at " << at;
    }
  }
  EXPECT_EQ(max_norm(nullptr, 0), 0.0);
}

TEST(MaxNorm, IsNanIfAnyResidualIsNanAndInfiniteIfOneIs) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (int n = 1; n <= 21; ++n) {
    for (int at = 0; at < n; ++at) {
      std::vector<double> r(n, 1.0);
      r[at] = nan;
      EXPECT_TRUE(std::isnan(max_norm(r.data(), n))) << "n " << n << " at " << at;
      r[at] = -inf;
      if (n > 1) r[(at + 1) % n] = inf;
      EXPECT_EQ(max_norm(r.data(), n), inf) << "n " << n << " at " << at;
    }
  }
}
