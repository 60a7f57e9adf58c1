#include "solvers/algebraic_solver.hpp"

#include <cmath>

namespace lpesim::solvers {

double max_norm(const double* r, int n) {
  double m = 0.0;
  for (int i = 0; i < n; ++i) {
    double a = std::abs(r[i]);
    if (a != a) return a;  // a NaN residual is never "small"
    if (a > m) m = a;
  }
  return m;
}

}  // namespace lpesim::solvers
