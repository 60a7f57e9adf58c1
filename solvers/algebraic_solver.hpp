#pragma once
// An algebraic back end: solves an AlgebraicSystem from a guess, fills a SolveReport.
// The time loop and the harness hold only this interface.
#include <memory>
#include <string>
#include <vector>

#include "solvers/algebraic_system.hpp"
#include "solvers/options.hpp"
#include "solvers/report.hpp"

namespace lpesim::solvers {

class AlgebraicSolver {
 public:
  virtual ~AlgebraicSolver() = default;
  virtual std::string name() const = 0;
  // x: in, the initial guess (the previous step's solution); out, the returned point.
  // Must not throw on non-convergence: report it.
  virtual SolveReport solve(AlgebraicSystem& system, double* x) = 0;
};

// Convergence test shared by all back ends: max-norm of the scaled residual.
double max_norm(const double* r, int n);

}  // namespace lpesim::solvers
