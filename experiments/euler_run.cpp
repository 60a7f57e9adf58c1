#include "experiments/euler_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <unistd.h>

#include "experiments/delay_table.hpp"
#include "experiments/engine_system.hpp"
#include "experiments/time_grid.hpp"
#include "model/hybrid.hpp"
#include "solvers/registry.hpp"

namespace lpesim::experiments {

std::vector<std::string> history_column_names(const model::EngineModel& m) {
  std::vector<std::string> c{"t_s"};
  for (auto& h : m.history_columns()) c.push_back(h.name);
  return c;
}

RunSummary run_euler(const model::EngineModel& m, const RunConfig& cfg, History& h) {
  const solvers::BackendInfo* info = solvers::find_backend(cfg.solver);
  if (!info || info->kind == solvers::BackendKind::Dae)
    throw std::invalid_argument("'" + cfg.solver + "' is not an algebraic back end for the Euler loop");
  check_time_grid(cfg, true);
  std::unique_ptr<solvers::AlgebraicSolver> solver = info->make(cfg.options);
  solver->set_timing(false);  // the run is timed as a whole (wall_time_s of the summary)
  const bool nested = info->kind == solvers::BackendKind::Nested;

  auto wall0 = std::chrono::steady_clock::now();
  RunSummary s;
  s.solver = cfg.solver;
  s.n_unknowns = m.n_unknowns();
  s.n_states = m.n_states();
  EngineStepSystem sys(m);
  std::vector<double> y = cfg.y0.empty() ? m.initial_states() : cfg.y0;
  std::vector<double> x = cfg.x0.empty() ? m.initial_unknowns() : cfg.x0;
  if (static_cast<int>(y.size()) != m.n_states() || static_cast<int>(x.size()) != m.n_unknowns())
    throw std::invalid_argument("initial states or unknowns of the wrong size for this model");
  const std::vector<double> cold = m.initial_unknowns();
  const auto cols = m.history_columns();
  h.columns = history_column_names(m);
  h.data.clear();
  const auto& rate = m.state_rate_var();
  const int ns = m.n_states();
  DelayTable delays(m.delay_sources());
  if (cfg.guess != "auto" && cfg.guess != "extrapolate" && cfg.guess != "previous" && cfg.guess != "quadratic" &&
      cfg.guess != "cold")
    throw solvers::OptionError("--guess must be 'auto', 'previous', 'extrapolate', 'quadratic' or 'cold', got '" +
                               cfg.guess + "'");
  const std::string guess = cfg.guess != "auto" ? cfg.guess : nested ? "previous" : "extrapolate";
  const bool cold_guess = guess == "cold";
  const bool extrapolate = guess == "extrapolate" || guess == "quadratic";
  const bool quadratic = guess == "quadratic";
  std::vector<double> x_prev2 = x;
  std::vector<double> x_prev = x;
  long last_mode_change = 0;
  model::Mode mode;
  const long n_steps = std::lround((cfg.t_end_s - cfg.t_start_s) / cfg.dt_s);  // within range: check_time_grid
  long next_output = 0;
  // A row every output_every steps; an interval beyond the run's end gives the first row alone
  // (rounded in double first: the ratio may exceed what a long holds).
  const double every = std::round(cfg.output_interval_s / cfg.dt_s);
  const long output_every = every >= static_cast<double>(n_steps) + 1 ? n_steps + 1 : std::max(1L, static_cast<long>(every));
  // Every row's storage at once: growing it row by row re-allocates and re-faults fresh pages,
  // which costs more than the simulation's output itself (and is slow in sandboxed kernels).
  h.data.reserve(static_cast<size_t>(n_steps / output_every + 2) * (cols.size() + 1));
  const bool show = cfg.progress && isatty(STDERR_FILENO);
  long next_progress = 0;
  const model::Hybrid hybrid(m);
  if (cfg.events != "locate" && cfg.events != "step")
    throw solvers::OptionError("--events must be 'locate' or 'step', got '" + cfg.events + "'");
  const bool locate = cfg.events == "locate";
  std::vector<double> y_old(ns), g0(hybrid.n_guards()), g1(hybrid.n_guards());
  std::vector<long> limited(ns, 0);
  // Solves the step at time ts; then, while the hybrid model's reset changes something (a stop
  // reached or released, an element full: the change takes effect where its guard crossed),
  // solves again in the new mode, at most 4 times (nested re-plans by itself when the system's
  // structure changes). The report sums the work; convergence, termination, residual and reason
  // are the last solve's. resets: how many resets it made. Into r; the reports live across the
  // steps, so that their reasons keep their storage (solve_into).
  solvers::SolveReport step_report, event_report, again;
  auto solve_settled = [&](double ts, int& resets, solvers::SolveReport& r) -> const solvers::SolveReport& {
    solver->solve_into(sys, x.data(), r);
    for (resets = 0; resets < 4 && r.converged && hybrid.reset(y.data(), x.data(), mode); ++resets) {
      ++s.mode_changes;
      sys.set_step(y.data(), ts, &mode, delays.values_at(ts));
      solver->solve_into(sys, x.data(), again);
      r.accumulate(again);
      r.converged = again.converged;
      r.termination = again.termination;
      r.residual_norm = again.residual_norm;
      r.reason = again.reason;
    }
    return r;
  };
  auto add_work = [&](const solvers::SolveReport& r) {
    s.nonlinear_iterations += r.iterations;
    s.residual_evaluations += r.residual_evaluations;
    s.jacobian_evaluations += r.jacobian_evaluations;
    s.linear_solves += r.linear_solves;
  };
  // Ends the run as a located failure at time tf of step k (a failed solve counts as a failed step).
  auto fail = [&](double tf, long k, const std::string& reason, solvers::Termination why, double residual,
                  bool failed_step) {
    s.failed = true;
    if (failed_step) ++s.failed_steps;
    s.failure_t_s = tf;
    s.failure_step = static_cast<int>(k);
    s.failure_reason = cfg.solver + reason;
    s.failure_termination = solvers::termination_name(why);
    s.failure_residual = residual;
  };

  for (long k = 0; k <= n_steps; ++k) {
    const double t = cfg.t_start_s + k * cfg.dt_s;
    m.apply_limits(y.data(), limited.data());  // the paper's variable limits
    if (m.update_mode(y.data(), mode) || k == 0) {
      if (k > 0) ++s.mode_changes;
      last_mode_change = k;  // nested re-plans by itself: the system's structure changed
    }
    hybrid.sample(t, y.data());  // [controller]: a sample due at the step's start (model/hybrid.hpp)
    sys.set_step(y.data(), t, &mode, delays.values_at(t));
    if (quadratic && k >= last_mode_change + 3) {  // through the last three solutions
      for (size_t i = 0; i < x.size(); ++i) {
        double xi = x[i];
        x[i] = 3.0 * (xi - x_prev[i]) + x_prev2[i];
        x_prev2[i] = x_prev[i];
        x_prev[i] = xi;
      }
    } else if (extrapolate && k >= last_mode_change + 2) {
      for (size_t i = 0; i < x.size(); ++i) {
        double xi = x[i];
        x[i] = 2.0 * xi - x_prev[i];
        if (quadratic) x_prev2[i] = x_prev[i];
        x_prev[i] = xi;
      }
    } else if (extrapolate) {  // too soon after a mode change: only remember
      x_prev2 = x_prev;
      x_prev = x;
    }
    if (cold_guess) x = cold;
    int resets = 0;
    const solvers::SolveReport& r = solve_settled(t, resets, step_report);
    if (resets > 0) last_mode_change = k;
    if (r.iterations > s.max_step_iterations) {
      s.max_step_iterations = r.iterations;
      s.max_step_iterations_t_s = t;
    }
    add_work(r);
    if (std::isfinite(r.residual_norm) && r.residual_norm > s.max_scaled_residual) s.max_scaled_residual = r.residual_norm;
    if (!r.converged) {
      fail(t, k, ": " + r.reason, r.termination, r.residual_norm, true);
      break;
    }
    if (k == next_output) {
      h.data.push_back(t);
      for (auto& c : cols) h.data.push_back(c.var >= 0 ? x[c.var] : y[c.state]);
      next_output += output_every;
    }
    s.steps = static_cast<int>(k);
    if (cfg.observer && !cfg.observer(k, t, y.data(), x.data(), mode)) break;
    if (k == n_steps) break;
    if (cfg.max_wall_s > 0 && (k & 255) == 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() > cfg.max_wall_s) {
      fail(t, k, ": wall-time limit of " + std::to_string(cfg.max_wall_s) + " s reached", solvers::Termination::WallTime,
           r.residual_norm, false);
      break;
    }
    delays.record(t, x.data());
    if (locate) std::copy(y.begin(), y.end(), y_old.begin());
    for (int j = 0; j < ns; ++j) y[j] += cfg.dt_s * x[rate[j]];  // explicit Euler
    if (locate) {
      // The first guard that crosses on the Euler line from y_old to y, at fraction theta.
      // (The guards at the start only where one is down at the end: most steps cross none.)
      hybrid.guards(y.data(), x.data(), mode, g1.data());
      double theta = 1.0;
      if (!g1.empty() && *std::min_element(g1.begin(), g1.end()) <= 0) {
        hybrid.guards(y_old.data(), x.data(), mode, g0.data());
        for (size_t j = 0; j < g0.size(); ++j)
          if (g0[j] > 0 && g1[j] <= 0) theta = std::min(theta, g0[j] / (g0[j] - g1[j]));
      }
      // A [controller] sample strictly inside the step splits it there too (one at its end or
      // start is taken at the start of a step). A guard crossing first takes the split; the
      // sample then waits for the next step's start (late by less than dt).
      const double t_sample = hybrid.next_sample(y_old.data());
      if (t_sample > t + 1e-9 && t_sample < t + cfg.dt_s - 1e-9) theta = std::min(theta, (t_sample - t) / cfg.dt_s);
      if (theta < 1.0) {
        for (int j = 0; j < ns; ++j) y[j] = y_old[j] + theta * cfg.dt_s * x[rate[j]];
        const double te = t + theta * cfg.dt_s;
        m.apply_limits(y.data(), limited.data());
        const bool full = m.update_mode(y.data(), mode);  // the fill may land exactly on 1
        hybrid.sample(te, y.data());  // [controller], if the split is at its sample instant
        if (hybrid.reset(y.data(), x.data(), mode) || full) ++s.mode_changes;
        sys.set_step(y.data(), te, &mode, delays.values_at(te));
        int event_resets = 0;
        const solvers::SolveReport& e = solve_settled(te, event_resets, event_report);
        add_work(e);
        if (!e.converged) {
          fail(te, k, " (at an event inside the step): " + e.reason, e.termination, e.residual_norm, true);
          break;
        }
        for (int j = 0; j < ns; ++j) y[j] += (1.0 - theta) * cfg.dt_s * x[rate[j]];
        last_mode_change = k + 1;
      }
    }
    if (show && k >= next_progress) {
      std::fprintf(stderr, "\r%s: t = %.3f s of %.3f s", cfg.solver.c_str(), t, cfg.t_end_s);
      next_progress = k + n_steps / 100 + 1;
    }
  }
  if (show) std::fprintf(stderr, "\r%60s\r", "");
  s.backend = solver->run_details();
  for (int k = 0; k < ns; ++k)
    if (limited[k]) s.limited_states.emplace_back(m.states()[k].name, limited[k]);
  s.converged = !s.failed;
  s.t_end_s = s.failed ? s.failure_t_s : cfg.t_end_s;
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

}  // namespace lpesim::experiments
