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
  // The same solve, its report written into rep: a back end that overrides it writes rep's
  // reason into the storage rep already has, so that a time loop solving every step into one
  // report allocates nothing for it (nested: a start-up's 50 000 reasons). By default
  // rep = solve(system, x).
  virtual void solve_into(AlgebraicSystem& system, double* x, SolveReport& rep) { rep = solve(system, x); }
  // Figures of all solves since it was made, beyond what each report counts (none by default).
  virtual Details run_details() const { return {}; }
  // Whether a solve reads the clock for its report's wall_time_s (a solve of a few microseconds
  // pays some percent for it); a caller that times the whole run turns it off.
  void set_timing(bool on) { timing_ = on; }

 protected:
  bool timing_ = true;
};

// Convergence test shared by all back ends: max-norm of the scaled residual.
double max_norm(const double* r, int n);
namespace detail {
// max_norm without its AVX2 path (what it computes on a CPU without AVX2), for the tests.
double max_norm_sse2(const double* r, int n);
}  // namespace detail

}  // namespace lpesim::solvers
