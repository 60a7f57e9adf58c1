#include "solvers/report.hpp"

#include <cstdio>

namespace lpesim::solvers {

std::string SolveReport::brief() const {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: %d iterations, %d residual and %d Jacobian evaluations, |r|max %.3e, %.3g s (%s)",
                converged ? "converged" : "FAILED", iterations, residual_evaluations, jacobian_evaluations,
                residual_norm, wall_time_s, reason.c_str());
  return buf;
}

void SolveReport::accumulate(const SolveReport& o) {
  iterations += o.iterations;
  residual_evaluations += o.residual_evaluations;
  jacobian_evaluations += o.jacobian_evaluations;
  linear_solves += o.linear_solves;
  wall_time_s += o.wall_time_s;
  if (o.residual_norm > residual_norm) residual_norm = o.residual_norm;
}

}  // namespace lpesim::solvers
