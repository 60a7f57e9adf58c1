#pragma once
// What a run leaves behind: the history table (one row per output interval) and the summary.
#include <map>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "solvers/report.hpp"

namespace lpesim::experiments {

struct History {
  std::vector<std::string> columns;  // named with units; first is t_s
  std::vector<double> data;          // row-major
  int rows() const { return columns.empty() ? 0 : static_cast<int>(data.size() / columns.size()); }
  double at(int row, const std::string& col) const;  // throws if the column does not exist
  // Written to path + ".part" and renamed: a run that is killed leaves no complete-looking file.
  void write_csv(const std::string& path) const;
};

struct RunSummary {
  std::string solver;
  bool converged = false;           // every step converged and the run reached t_end
  int steps = 0;
  long nonlinear_iterations = 0, residual_evaluations = 0, jacobian_evaluations = 0, linear_solves = 0;
  int failed_steps = 0;
  double max_scaled_residual = 0, wall_time_s = 0, t_end_s = 0;
  int n_unknowns = 0, n_states = 0, mode_changes = 0;
  // The paper's variable limits: how often each state was moved back into its physical range
  // (the Euler loop's apply_limits; state name, count; states never limited are left out).
  std::vector<std::pair<std::string, long>> limited_states;
  int max_step_iterations = 0;      // the most nonlinear iterations of one step, and when
  double max_step_iterations_t_s = 0;
  bool failed = false;
  double failure_t_s = 0;
  int failure_step = 0;
  std::string failure_reason;
  std::string failure_termination;  // solvers::termination_name of why it failed
  double failure_residual = 0;
  solvers::Details backend;         // the back end's own counters: summary.json's "backend" object
  // Further files of the run's output folder, name and contents (lpesim run writes them before
  // summary.json): ida_steps.csv with the ida option step_limits.
  std::vector<std::pair<std::string, std::string>> files;
  // summary.json (README's format), written by nlohmann_json: numbers that read back to the
  // same doubles, non-finite ones as null, "failure": null when the run did not fail.
  // The time integrator: "euler", or "adaptive-bs32" / "adaptive-dp54" (adaptive_run.hpp), which
  // also report their rejected steps (stage_solve_failures of them: a stage's solve failed;
  // stiffness_rejections: beyond the stability boundary; limit_rejections: a state carried
  // beyond its range), "adaptive-ros23" also its Jacobian estimates (each n + 1 solves),
  // the events located inside a step, and every algebraic solve (stages, events, resets).
  std::string integrator = "euler";
  long steps_rejected = 0, stage_solve_failures = 0, stiffness_rejections = 0, limit_rejections = 0, events = 0, algebraic_solves = 0;
  long jacobian_estimates = 0;
  std::string to_json() const;
};

// The scalar fields of a summary.json, read by nlohmann_json: the top level's by their key,
// the failure's as "failure.KEY"; a number as the digits written, a flag as true / false, a
// null as "". Throws std::runtime_error naming the file if it cannot be read or parsed.
std::map<std::string, std::string> read_summary_fields(const std::string& path);

// a as one word for the shell: quoted when it holds a space, a quote or a dollar sign.
std::string shell_quote(const std::string& a);

// Runs Debian's /usr/bin/python3 (the one with matplotlib) on a plot script with the output
// folder as its argument; says on err, as `who`, if python is missing or the script fails.
void run_plot_script(const std::string& script, const std::string& dir, const std::string& who, std::ostream& err);

// Writes text to path atomically (path + ".part", then rename); throws std::runtime_error.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace lpesim::experiments
