#pragma once
// The paper's main program (Fig. 2): at each step the variable limits are imposed, the
// algebraic system is solved by the chosen back end (warm-started from the previous step),
// outputs are written, the states are integrated by explicit Euler, and the table of delayed
// values is extended. Any algebraic back end runs in this same loop.
#include <functional>
#include <string>

#include "experiments/history.hpp"
#include "model/engine_model.hpp"
#include "solvers/algebraic_solver.hpp"

namespace lpesim::experiments {

struct RunConfig {
  std::string solver = "nested";
  double dt_s = 1e-4, t_end_s = 5.0, output_interval_s = 1e-3;
  solvers::OptionMap options;
  bool progress = false;  // a progress line on stderr (only when it is a terminal)
  // Initial guess of each step for every back end: the previous solution ("previous"), its
  // linear extrapolation from the last two steps ("extrapolate") or the quadratic through the
  // last three ("quadratic"); never across a mode change. "auto": "previous" for nested, whose
  // loops predict their own starts (option predict) and whose other unknowns are assigned, so
  // an extrapolated guess would be overwritten; "extrapolate" for every other back end.
  std::string guess = "auto";
  // "cold" (a guess above too): every step's solve starts from the model's rest guess
  // (initial_unknowns: ambient pressures, no flow), not from the last step: the basin of
  // convergence of a back end, not its warm-started behaviour.
  // Where the run starts: at t_start_s from y0 / x0 (states / unknowns; empty: the model's rest
  // state and rest guess). A study starts steady-state scenarios at the design point this way.
  double t_start_s = 0;
  std::vector<double> y0, x0;
  // Where a guard of the hybrid model (model/hybrid.hpp: an element full, a stop reached)
  // crosses inside a step: "locate" splits the step there (the crossing of the Euler line,
  // exact for these guards, which are linear in the states), resets, solves in the new mode
  // and takes the rest of the step with its rates; "step" lets the change wait for the end of
  // the step, as the paper's program does, which delays every event by up to dt.
  std::string events = "locate";
  double max_wall_s = 0;  // > 0: the run fails with a located reason once it has taken this long
  // Called after every solved step (before the states are integrated); returning false ends
  // the run there (not a failure). For harnesses and benchmarks that need a step's inputs.
  std::function<bool(long step, double t, const double* y, const double* x, const model::Mode& mode)> observer;
};

// Throws solvers::OptionError for a bad option, std::invalid_argument for an unknown solver.
RunSummary run_euler(const model::EngineModel& m, const RunConfig& cfg, History& h);

// The column set of history.csv for this model.
std::vector<std::string> history_column_names(const model::EngineModel& m);

}  // namespace lpesim::experiments
