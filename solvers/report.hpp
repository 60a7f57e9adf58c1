#pragma once
// The one report every algebraic back end fills, the same way (after ceres::Solver::Summary).
#include <string>
#include <variant>
#include <vector>

namespace lpesim::solvers {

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
  bool converged = false;
  std::string reason;             // the back end's own words: why it stopped
  int iterations = 0;             // nonlinear iterations (outer loop of the method)
  int residual_evaluations = 0;   // full residual vectors, or single-equation evaluations / n
  int jacobian_evaluations = 0;
  int linear_solves = 0;
  double residual_norm = 0.0;     // max-norm of the scaled residual at the returned x
  double wall_time_s = 0.0;

  std::string brief() const;
  // Accumulates the counters of another solve (used by the time loop for run totals).
  void accumulate(const SolveReport& o);
};

}  // namespace lpesim::solvers
