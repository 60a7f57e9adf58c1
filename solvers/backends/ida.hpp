#pragma once
// SUNDIALS IDA on a whole DaeSystem: w = [y; x] integrated together with variable-order,
// variable-step BDF, instead of an algebraic solve per fixed time step.
#include <string>
#include <vector>

#include "solvers/dae_system.hpp"
#include "solvers/options.hpp"
#include "solvers/report.hpp"

namespace lpesim::solvers {

// The documented options of the `ida` back end, with their defaults.
std::vector<OptionDoc> ida_option_docs();

// What integrate_ida counts beyond SolveReport: the work of its sparse linear algebra and of its
// restarts (for the "backend" object of a run's summary).
struct IdaWork {
  long symbolic_analyses = 0;  // KLU analyses of the pattern (BTF + ordering): one per pattern
  long factorizations = 0;     // numeric factorisations choosing their pivots (klu_factor)
  long refactorizations = 0;   // numeric factorisations on the previous pivot order (klu_refactor)
  long pivot_refreshes = 0;    // of those, rejected (a zero pivot, or rcond too small) and factored afresh
  long consistent_ic = 0;      // IDACalcIC calls: at t0 and after every restart
  long corner_rates = 0;       // of those, followed by the algebraic rates from the system (corner_rates)
  long root_evaluations = 0;   // evaluations of the root functions (IDAGetNumGEvals)
  // Option step_limits: every step in order, with the component of w whose weighted local
  // error estimate was the largest (empty, and steps_logged false, without the option).
  bool steps_logged = false;
  struct Step {
    double t, h;         // where the step ended, and its size
    int order;           // of the BDF formula it used
    int limiting;        // the component of w with the largest weighted local error estimate
    double weighted;     // that estimate times its error weight (the test: their WRMS norm <= 1)
  };
  std::vector<Step> step_log;
  // Per component of w (n of them), the logged steps it limited.
  std::vector<long> limit_counts(size_t n) const {
    std::vector<long> c(n, 0);
    for (const Step& s : step_log) ++c[static_cast<size_t>(s.limiting)];
    return c;
  }
};

// Integrates dae from t0 to t_end. On entry w holds the states y (first n_states entries, taken
// as exact) and a guess of the algebraic x; IDACalcIC makes x and y' consistent at t0 and after
// every event and breakpoint. On exit w is the solution at report.t_reached.
//
// dae.on_output is called at t0, t0 + k * output_interval and t_end (output_interval <= 0: only
// t0 and t_end), with IDA's interpolated solution there. At an output time that coincides with an
// event or breakpoint the state passed is the one before on_event. IDA takes one step per call
// and the output times a step passed are interpolated, so the steps and the solution do not
// depend on output_interval; max_steps bounds the steps between two outputs (or an output and a
// restart).
//
// Throws OptionError for unknown keys or bad values, before anything is integrated. Integration
// failures (IDA errors, exceptions from the DaeSystem) never throw: converged = false with the
// termination type and reason. The report's DAE fields count steps, failures, events and
// re-initialisations, summed over every (re-)initialisation; t_reached is where it stopped.
// work, if given, receives the counts above (the KLU ones stay 0 with linear_solver = dense).
SolveReport integrate_ida(DaeSystem& dae, double t0, double t_end, double output_interval,
                        std::vector<double>& w, const OptionMap& options, IdaWork* work = nullptr);

}  // namespace lpesim::solvers
