#include "experiments/ida_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "experiments/engine_dae.hpp"
#include "experiments/time_grid.hpp"
#include "solvers/backends/ida.hpp"

namespace lpesim::experiments {

namespace {

// The name of component i of w = [y; x].
const std::string& w_name(const model::EngineModel& m, int i) {
  const int ns = m.n_states();
  return i < ns ? m.states()[i].name : m.unknowns()[i - ns].name;
}

// ida's step_limits: the ten components of w that limited the most steps, most first.
std::vector<solvers::Details> step_limit_records(const model::EngineModel& m, const std::vector<long>& counts) {
  std::vector<int> order(counts.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return counts[a] > counts[b]; });
  std::vector<solvers::Details> out;
  for (int i : order) {
    if (out.size() == 10 || counts[i] == 0) break;
    out.push_back({{"component", w_name(m, i)}, {"steps", counts[i]}});
  }
  return out;
}

// ida's step_limits, step by step: t, h, order, and what limited the step.
std::string step_log_csv(const model::EngineModel& m, const std::vector<solvers::IdaWork::Step>& log) {
  std::string out = "t_s,h_s,order,limiting_component,weighted_error\n";
  out.reserve(out.size() + log.size() * 64);
  char buf[96];
  for (const auto& st : log) {
    std::snprintf(buf, sizeof buf, "%.9g,%.6g,%d,", st.t, st.h, st.order);
    out += buf;
    out += w_name(m, st.limiting);
    std::snprintf(buf, sizeof buf, ",%.6g\n", st.weighted);
    out += buf;
  }
  return out;
}

}  // namespace

RunSummary run_ida(const model::EngineModel& m, const RunConfig& cfg, History& h) {
  auto wall0 = std::chrono::steady_clock::now();
  RunSummary s;
  s.solver = cfg.solver;
  s.n_unknowns = m.n_unknowns();
  s.n_states = m.n_states();
  const std::string reinit = cfg.options.get_string("reinit_guess", "nested");
  if (reinit != "nested" && reinit != "previous")
    throw solvers::OptionError("ida: reinit_guess must be 'nested' or 'previous', got '" + reinit + "'");
  check_time_grid(cfg, false);
  EngineDae dae(m, h, cfg.t_end_s, reinit == "nested", cfg.y0, cfg.x0, cfg.t_start_s);
  for (auto& c : m.spec().chambers)
    if (c.delay_s > 0) {
      s.failed = true;
      s.failure_termination = solvers::termination_name(solvers::Termination::InvalidInput);
      s.failure_reason = "ida: combustion delays (chamber '" + c.name + "' delay_s > 0) are not supported on the DAE path";
      return s;
    }
  // The rows' storage at once, as the Euler loop does: grown by doubling, a 5 s start-up's 5001
  // rows of 1 ms outputs (about 1.6 MB) cost some 900 page faults (fresh pages at every
  // reallocation), about a tenth of the run's wall time.
  const double span = cfg.t_end_s - cfg.t_start_s;
  const double n_rows = cfg.output_interval_s > 0 && span > 0 ? std::ceil(span / cfg.output_interval_s) + 2 : 2;
  // (Beyond 1e8 values, 0.8 GB, it grows as it goes: a run that fails early touches no more.)
  if (n_rows * static_cast<double>(h.columns.size()) < 1e8)
    h.data.reserve(static_cast<size_t>(n_rows) * h.columns.size());
  std::vector<double> w = dae.initial_w();
  solvers::IdaWork work;
  solvers::SolveReport r =
      solvers::integrate_ida(dae, cfg.t_start_s, cfg.t_end_s, cfg.output_interval_s, w, cfg.options, &work);
  s.steps = r.steps;
  s.nonlinear_iterations = r.iterations;
  s.residual_evaluations = r.residual_evaluations;
  s.jacobian_evaluations = r.jacobian_evaluations;
  s.max_scaled_residual = dae.max_output_residual();
  s.mode_changes = dae.mode_changes();
  s.backend = {{"error_test_failures", static_cast<long>(r.error_test_failures)},
               {"nonlinear_convergence_failures", static_cast<long>(r.nonlinear_convergence_failures)},
               {"events", static_cast<long>(r.events)},
               {"reinitialisations", static_cast<long>(r.reinitialisations)},
               {"reinit_guess", reinit},
               {"reinit_guess_failures", static_cast<long>(dae.reinit_failures())},
               {"consistent_ic", work.consistent_ic},
               {"corner_rates", work.corner_rates},
               {"root_evaluations", work.root_evaluations},
               {"klu_symbolic_analyses", work.symbolic_analyses},
               {"klu_factorizations", work.factorizations},
               {"klu_refactorizations", work.refactorizations},
               {"klu_pivot_refreshes", work.pivot_refreshes}};
  if (work.steps_logged) {
    s.backend.push_back({"step_limits", step_limit_records(m, work.limit_counts(w.size()))});
    s.files.emplace_back(kIdaStepsFile, step_log_csv(m, work.step_log));
  }
  if (!r.converged) {
    s.failed = true;
    s.failed_steps = 1;
    s.failure_t_s = r.t_reached;
    s.failure_step = r.steps;
    s.failure_reason = "ida: " + r.reason;
    s.failure_termination = solvers::termination_name(r.termination);
    s.failure_residual = dae.max_output_residual();
  }
  s.converged = r.converged;
  s.t_end_s = r.converged ? cfg.t_end_s : r.t_reached;
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

}  // namespace lpesim::experiments
