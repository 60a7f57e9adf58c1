#pragma once
// The one report every back end fills, algebraic and DAE, the same way (after
// ceres::Solver::Summary): why it stopped as a termination type and in its own words, its
// counters, and the residual at the returned point; brief() and full() print it.
#include <string>
#include <variant>
#include <vector>

namespace lpesim::solvers {

// Why a solve or an integration ended (after ceres::TerminationType). Every back end judges
// "converged" by the max-norm of the scaled residual at the point it returns, whatever its
// library says; the other types say why it stopped short of that.
enum class Termination {
  Converged,         // |r|max <= tolerance at the returned point (DAE: t_end reached)
  NoConvergence,     // the method stopped by its own test short of the tolerance (a local minimum of |r|^2, ...)
  MaxIterations,     // its iteration (or step, continuation step) limit
  MaxEvaluations,    // its evaluation budget
  WallTime,          // a wall-time limit
  Stagnation,        // no progress: line search, trust region, step or pseudo-time step collapsed
  SingularJacobian,  // a factorisation failed or a step came out non-finite
  InvalidValue,      // a residual or Jacobian that is NaN or infinite
  InvalidInput,      // the problem as given is malformed (pattern, sizes, scales, bounds, times)
  LibraryError,      // the library failed for reasons of its own (set-up, memory, a flag)
};
// "converged", "no_convergence", "max_iterations", ... (the names summary.json and reports use).
const char* termination_name(Termination t);

// A back end's figures of a whole run beyond the common counters (nested: its loops), for the
// "backend" object of summary.json: named values, a value being a number, a flag, a text or a
// list of such records.
struct Detail;
using Details = std::vector<Detail>;
struct Detail {
  std::string key;
  std::variant<long, double, bool, std::string, std::vector<Details>> value;
};

struct SolveReport {
  Termination termination = Termination::NoConvergence;
  bool converged = false;         // termination == Converged (conclude sets both)
  std::string reason;             // the back end's own words: why it stopped
  int iterations = 0;             // nonlinear iterations (outer loop of the method; DAE: Newton iterations)
  int residual_evaluations = 0;   // full residual vectors, or single-equation evaluations / n
  int jacobian_evaluations = 0;
  int linear_solves = 0;
  double residual_norm = 0.0;     // max-norm of the scaled residual at the returned x
  double wall_time_s = 0.0;
  // DAE integrations only (zero for algebraic solves): summed over every (re-)initialisation.
  int steps = 0, error_test_failures = 0, nonlinear_convergence_failures = 0, events = 0, reinitialisations = 0;
  double t_reached = 0;

  // Sets termination (Converged iff converged, else why_not) and the reason together.
  void conclude(Termination why_not, std::string words);
  // One line (ceres' BriefReport): termination, counts, |r|max, time, reason.
  std::string brief() const;
  // Every field, one per line (ceres' FullReport).
  std::string full() const;
  // Accumulates the counters of another solve (used by the time loop for run totals).
  void accumulate(const SolveReport& o);
  // Every field back to its default, reason emptied with its storage kept (for a report that
  // is written again at every time step: AlgebraicSolver::solve_into).
  void reset();
};

}  // namespace lpesim::solvers
