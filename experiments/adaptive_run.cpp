#include "experiments/adaptive_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>
#include <unistd.h>

#include "experiments/engine_system.hpp"
#include "experiments/number_text.hpp"
#include "experiments/time_grid.hpp"
#include "model/hybrid.hpp"
#include "solvers/integrators/embedded_rk.hpp"
#include "solvers/integrators/rosenbrock.hpp"
#include "solvers/registry.hpp"

namespace lpesim::experiments {

namespace {

// The table of delayed values for a loop whose query times go back (a rejected step retries
// from its start with a smaller h): DelayTable's cursor only moves forward, so this one
// searches. Recorded at accepted points only; read at t - tau by linear interpolation (before
// the first record: the first value), as DelayTable reads it.
class StageDelays {
 public:
  explicit StageDelays(std::vector<model::DelaySource> src) : src_(std::move(src)), hist_(src_.size()), out_(src_.size(), 0.0) {}
  void record(double t, const double* x) {
    for (size_t i = 0; i < src_.size(); ++i)
      if (src_[i].tau > 0) hist_[i].push_back({t, x[src_[i].var]});
  }
  // The smallest positive delay (0: none): a step no longer than it reads recorded values only.
  double min_tau() const {
    double m = 0;
    for (auto& s : src_)
      if (s.tau > 0 && (m == 0 || s.tau < m)) m = s.tau;
    return m;
  }
  const double* values_at(double t) {
    for (size_t i = 0; i < src_.size(); ++i) {
      if (src_[i].tau <= 0) continue;  // the model reads the present value itself
      const auto& h = hist_[i];
      const double tq = t - src_[i].tau;
      if (h.empty()) { out_[i] = 0.0; continue; }
      if (tq <= h.front().first) { out_[i] = h.front().second; continue; }
      if (tq >= h.back().first) { out_[i] = h.back().second; continue; }
      auto it = std::upper_bound(h.begin(), h.end(), tq, [](double v, const std::pair<double, double>& e) { return v < e.first; });
      const auto& b = *it;
      const auto& a = *(it - 1);
      const double w = (tq - a.first) / (b.first - a.first);
      out_[i] = a.second + w * (b.second - a.second);
    }
    return out_.data();
  }

 private:
  std::vector<model::DelaySource> src_;
  std::vector<std::vector<std::pair<double, double>>> hist_;
  std::vector<double> out_;
};


}  // namespace

RunSummary run_adaptive(const model::EngineModel& m, const RunConfig& cfg, const AdaptiveOptions& opt, History& h) {
  const solvers::BackendInfo* info = solvers::find_backend(cfg.solver);
  if (!info || info->kind == solvers::BackendKind::Dae)
    throw std::invalid_argument("'" + cfg.solver + "' is not an algebraic back end for the adaptive integrator");
  const solvers::ButcherTableau* tab = solvers::find_tableau(opt.pair);
  if (!tab) throw solvers::OptionError("the Runge-Kutta pair must be 'bs32', 'dp54' or 'ros23', got '" + opt.pair + "'");
  if (!(opt.rtol > 0 && opt.rtol < 1)) throw solvers::OptionError("--rtol must be in (0, 1), got " + short_number(opt.rtol));
  if (!(opt.atol >= 0 && std::isfinite(opt.atol))) throw solvers::OptionError("--atol must be >= 0, got " + short_number(opt.atol));
  if (cfg.events != "locate")
    throw solvers::OptionError("--events " + cfg.events + " is the Euler loop's; the adaptive integrator always locates events");
  if (cfg.guess != "auto" && cfg.guess != "extrapolate" && cfg.guess != "previous" && cfg.guess != "quadratic" &&
      cfg.guess != "cold")
    throw solvers::OptionError("--guess must be 'auto', 'previous', 'extrapolate', 'quadratic' or 'cold', got '" +
                               cfg.guess + "'");
  const bool nested = info->kind == solvers::BackendKind::Nested;
  // Nested's own predictor (option predict) extrapolates each loop's root over its last solves
  // as if they were successive steps of one size, which the stages of an RK step are not (their
  // times go back and forth, and a rejected step repeats them): from such a start its loops
  // fail (measured: at rtol 1e-2 a stage solve stuck at a variable limit until the step
  // underflowed). So here it starts from the caller's guess (unless predict is set).
  solvers::OptionMap options = cfg.options;
  if (nested && !options.values().count("predict")) options.set("predict", "false");
  std::unique_ptr<solvers::AlgebraicSolver> solver = info->make(options);
  solver->set_timing(false);
  // The guess of each stage: "previous" (the last converged solve: the previous stage's or the
  // step's start) for nested, which cost the fewest instructions on the reference start-up
  // (callgrind, rtol 3e-4: previous 0.529e9, extrapolate 0.589e9, quadratic 0.617e9, nested's
  // own predict 0.545e9); the linear extrapolation in time of the last two solves for every
  // other back end, as the Euler loop does ("quadratic": the last three).
  const std::string guess = cfg.guess != "auto" ? cfg.guess : nested ? "previous" : "extrapolate";

  auto wall0 = std::chrono::steady_clock::now();
  RunSummary s;
  s.solver = cfg.solver;
  s.integrator = "adaptive-" + tab->name;
  s.n_unknowns = m.n_unknowns();
  s.n_states = m.n_states();
  EngineStepSystem sys(m);
  const int ns = m.n_states(), nx = m.n_unknowns();
  std::vector<double> y = cfg.y0.empty() ? m.initial_states() : cfg.y0;
  std::vector<double> x = cfg.x0.empty() ? m.initial_unknowns() : cfg.x0;
  if (static_cast<int>(y.size()) != ns || static_cast<int>(x.size()) != nx)
    throw std::invalid_argument("initial states or unknowns of the wrong size for this model");
  check_time_grid(cfg, false);
  const std::vector<double> cold = m.initial_unknowns();
  const auto cols = m.history_columns();
  h.columns = history_column_names(m);
  h.data.clear();
  const auto& rate = m.state_rate_var();
  StageDelays delays(m.delay_sources());
  const model::Hybrid hybrid(m);
  const int ng = hybrid.n_guards();
  std::vector<long> limited(ns, 0);
  std::vector<double> atol(ns);
  const double atol_rel = opt.atol > 0 ? opt.atol : opt.rtol;
  for (int k = 0; k < ns; ++k) atol[k] = atol_rel * m.states()[k].scale;
  // The time corners of the inputs ahead of the start: each step ends on the next one exactly.
  // (Time events of the hybrid model, e.g. a digital controller's sample instants, belong in
  // this list: the loop steps to them and re-solves there, see `corner` below.)
  std::vector<double> corners;
  for (double b : m.breakpoints())
    if (b > cfg.t_start_s && b < cfg.t_end_s) corners.push_back(b);
  std::sort(corners.begin(), corners.end());
  corners.push_back(cfg.t_end_s);
  size_t next_corner = 0;
  double h_max = opt.h_max_s > 0 ? opt.h_max_s : std::numeric_limits<double>::infinity();
  if (delays.min_tau() > 0) h_max = std::min(h_max, delays.min_tau());

  const bool show = cfg.progress && isatty(STDERR_FILENO);
  double next_progress = cfg.t_start_s;
  model::Mode mode;
  // The last solve's report, for a failure's reason.
  solvers::SolveReport last_failed;
  auto add_work = [&](const solvers::SolveReport& r) {
    s.nonlinear_iterations += r.iterations;
    s.residual_evaluations += r.residual_evaluations;
    s.jacobian_evaluations += r.jacobian_evaluations;
    s.linear_solves += r.linear_solves;
    ++s.algebraic_solves;
    // Of the solves the run keeps: a failed stage solve rejects its step and is retried.
    if (r.converged && std::isfinite(r.residual_norm) && r.residual_norm > s.max_scaled_residual)
      s.max_scaled_residual = r.residual_norm;
  };
  auto fail = [&](double tf, const std::string& reason, solvers::Termination why, double residual) {
    s.failed = true;
    ++s.failed_steps;
    s.failure_t_s = tf;
    s.failure_step = s.steps;
    s.failure_reason = cfg.solver + reason;
    s.failure_termination = solvers::termination_name(why);
    s.failure_residual = residual;
  };
  // Solves at (ys, ts) in the current mode from x (in/out), then, while the hybrid model's
  // reset changes something, again in the new mode (at most 4 times), as the Euler loop does.
  auto solve_settled = [&](double* ys, double ts, double* xs) {
    sys.set_step(ys, ts, &mode, delays.values_at(ts));
    solvers::SolveReport r = solver->solve(sys, xs);
    add_work(r);
    for (int resets = 0; resets < 4 && r.converged && hybrid.reset(ys, xs, mode); ++resets) {
      ++s.mode_changes;
      sys.set_step(ys, ts, &mode, delays.values_at(ts));
      r = solver->solve(sys, xs);
      add_work(r);
    }
    return r;
  };

  // The start: limits, mode, the first solve (settled), as the Euler loop's step 0.
  double t = cfg.t_start_s;
  m.apply_limits(y.data(), limited.data());
  m.update_mode(y.data(), mode);
  if (guess == "cold") x = cold;
  hybrid.sample(t, y.data());  // [controller]: a sample due at the start (model/hybrid.hpp)
  {
    const solvers::SolveReport r = solve_settled(y.data(), t, x.data());
    if (!r.converged) {
      fail(t, " (at the start): " + r.reason, r.termination, r.residual_norm);
      s.backend = solver->run_details();
      s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
      s.t_end_s = t;
      return s;
    }
  }
  delays.record(t, x.data());

  // Output rows at t_start + i * interval, as the Euler loop writes them.
  const long n_out = static_cast<long>(std::floor((cfg.t_end_s - cfg.t_start_s) / cfg.output_interval_s + 1e-9));
  h.data.reserve(static_cast<size_t>(n_out + 2) * (cols.size() + 1));
  long next_out = 0;
  std::vector<double> y_out(ns), x_out(nx);
  auto push_row = [&](double tr, const double* yr, const double* xr) {
    h.data.push_back(tr);
    for (auto& c : cols) h.data.push_back(c.var >= 0 ? xr[c.var] : yr[c.state]);
  };
  // Rows inside (ta, tb] of a step [ta, ta + hs] from its dense output: the states by cubic
  // Hermite on (y0, f0, y1, f1), the algebraic unknowns linearly between the step's ends (they
  // are not integrated; their solution at the ends is what the run has).
  auto write_rows = [&](double ta, double hs, double tb, const double* y0, const double* f0, const double* y1,
                        const double* f1, const double* x0, const double* x1) {
    while (next_out <= n_out) {
      const double tr = cfg.t_start_s + next_out * cfg.output_interval_s;
      if (tr > tb + 1e-12 * std::max(1.0, std::fabs(tb))) break;
      const double theta = std::clamp((tr - ta) / hs, 0.0, 1.0);
      solvers::hermite(ns, theta, hs, y0, f0, y1, f1, y_out.data());
      for (int i = 0; i < nx; ++i) x_out[i] = x0[i] + theta * (x1[i] - x0[i]);
      push_row(tr, y_out.data(), x_out.data());
      ++next_out;
    }
  };
  if (next_out <= n_out) {
    push_row(t, y.data(), x.data());
    ++next_out;
  }
  if (cfg.observer && !cfg.observer(0, t, y.data(), x.data(), mode)) {
    s.backend = solver->run_details();
    s.converged = true;
    s.t_end_s = t;
    return s;
  }

  const int st = tab->stages;
  // xs[st]: the unknowns of a Jacobian evaluation (ros23's differences), warm-started from xs[0].
  std::vector<std::vector<double>> k(st, std::vector<double>(ns)), xs(st + 1, std::vector<double>(nx));
  std::vector<double> jac, dfdt, jac_work, typical(ns);
  for (int q = 0; q < ns; ++q) typical[q] = m.states()[q].scale;
  // The states any equation reads (the state Jacobian's columns): the others (on RE-400 the 18
  // fill fractions, which only guards and their own integration read) leave every rate alone
  // within a mode, so their columns of J are zero and are not differenced.
  std::vector<int> jac_columns;
  {
    std::vector<char> seen(ns, 0);
    for (int c : sys.state_sparsity().col) seen[c] = 1;
    for (int q = 0; q < ns; ++q)
      if (seen[q]) jac_columns.push_back(q);
  }
  // ros23's J and T: evaluated afresh every jacobian_age_max steps (default every step), at the
  // start, after a mode change or a time corner (restart_from below), and when a step made with
  // an older one is rejected.
  double jac_t = -HUGE_VAL;  // where jac was evaluated
  bool jac_valid = false;
  long jac_age = 0;
  std::vector<double> work, y1(ns), err(ns), ystage(ns), g0(ng), g1(ng), gy(ns), gx(nx);
  // The last converged solves along the trajectory (the accepted steps' stages and those of the
  // step being tried), oldest first, since the last mode change: each stage's guess is their
  // quadratic (or linear) extrapolation to the stage's time.
  struct Solved {
    double t;
    std::vector<double> x;
  };
  std::vector<Solved> recent{{t, x}};
  auto remember = [&](double ts, const std::vector<double>& xv) {
    if (!recent.empty() && recent.back().t >= ts) recent.back() = {ts, xv};  // DP54's two stages at c = 1
    else recent.push_back({ts, xv});
    if (recent.size() > 10) recent.erase(recent.begin());
  };
  auto restart_from = [&](double ts, const std::vector<double>& xv) {
    recent.assign(1, {ts, xv});
    jac_valid = false;
  };
  auto forget_after = [&](double ts) {  // a rejected attempt's stages
    while (recent.size() > 1 && recent.back().t > ts) recent.pop_back();
  };
  auto rates_of = [&](const double* xv, double* f) {
    for (int j = 0; j < ns; ++j) f[j] = xv[rate[j]];
  };
  rates_of(x.data(), k[0].data());
  xs[0] = x;

  // The first step: 1 % of the states' weighted size over their rates' (Hairer, Norsett &
  // Wanner I, II.4, the first estimate), within [1e-8, 1e-3] s.
  double hs = opt.h_initial_s;
  if (!(hs > 0)) {
    double d0 = 0, d1 = 0;
    for (int j = 0; j < ns; ++j) {
      const double w = atol[j] + opt.rtol * std::fabs(y[j]);
      d0 += (y[j] / w) * (y[j] / w);
      d1 += (k[0][j] / w) * (k[0][j] / w);
    }
    d0 = std::sqrt(d0 / std::max(ns, 1));
    d1 = std::sqrt(d1 / std::max(ns, 1));
    hs = d0 < 1e-5 || d1 < 1e-5 ? 1e-6 : 0.01 * d0 / d1;
    hs = std::clamp(hs, 1e-8, 1e-3);
  }
  const solvers::StepController ctl;
  bool after_reject = false;
  std::string stage_reason;
  solvers::Termination stage_why = solvers::Termination::NoConvergence;
  double stage_residual = 0, failed_stage_t = 0;
  int stage_failed = -1;

  // Stage i of a step: the states at that stage (limited as the Euler loop limits them) and
  // the algebraic system solved there by the back end, warm-started from the previous stage's
  // solution ("previous") or from the last converged solves extrapolated to the stage's time.
  double step_corner = HUGE_VAL;  // the time corner the current step ends on, if it ends on one
  const solvers::StageRhs rhs = [&](int i, double ts, const double* yi, double* f) {
    std::copy(yi, yi + ns, ystage.begin());
    m.apply_limits(ystage.data());
    std::vector<double>& xi = xs[i];
    const bool jacobian_stage = i == st;
    if (guess == "cold") xi = cold;
    else if (jacobian_stage) xi = xs[0];
    else if (guess == "quadratic" && recent.size() >= 3) {  // Lagrange through the last three
      const Solved &a = recent[recent.size() - 3], &b = recent[recent.size() - 2], &c = recent.back();
      const double la = (ts - b.t) * (ts - c.t) / ((a.t - b.t) * (a.t - c.t));
      const double lb = (ts - a.t) * (ts - c.t) / ((b.t - a.t) * (b.t - c.t));
      const double lc = (ts - a.t) * (ts - b.t) / ((c.t - a.t) * (c.t - b.t));
      for (int q = 0; q < nx; ++q) xi[q] = la * a.x[q] + lb * b.x[q] + lc * c.x[q];
    } else if ((guess == "extrapolate" || guess == "quadratic") && recent.size() >= 2) {
      const Solved &b = recent[recent.size() - 2], &c = recent.back();
      for (int q = 0; q < nx; ++q) xi[q] = c.x[q] + (ts - c.t) * (c.x[q] - b.x[q]) / (c.t - b.t);
    } else {
      xi = xs[i - 1];
    }
    // A step that ends on a time corner sees the inputs from the left there: a schedule that
    // jumps at the corner (a setpoint step) changes the rates only after it (the restart).
    const double t_inputs = ts >= step_corner ? std::nextafter(step_corner, -HUGE_VAL) : ts;
    sys.set_step(ystage.data(), t_inputs, &mode, delays.values_at(ts));
    const solvers::SolveReport r = solver->solve(sys, xi.data());
    add_work(r);
    if (r.iterations > s.max_step_iterations) {
      s.max_step_iterations = r.iterations;
      s.max_step_iterations_t_s = ts;
    }
    if (!r.converged) {
      stage_reason = r.reason;
      stage_why = r.termination;
      stage_residual = r.residual_norm;
      failed_stage_t = ts;
      return false;
    }
    rates_of(xi.data(), f);
    if (!jacobian_stage && (guess == "extrapolate" || guess == "quadratic")) remember(ts, xi);
    return true;
  };

  while (t < cfg.t_end_s && !s.failed) {
    while (next_corner + 1 < corners.size() && corners[next_corner] <= t) ++next_corner;
    // A [controller] sample instant is a time corner too: the step ends on it and the sample
    // (a reset of the held states, model/hybrid.hpp) is taken there, as at the Euler loop's.
    const double t_stop = std::min(corners[next_corner], std::max(hybrid.next_sample(y.data()), t));
    // Land on the corner exactly; a step that would leave a sliver before it stretches to it.
    double hstep = std::min(hs, h_max);
    bool corner = false;
    if (t + hstep >= t_stop - 1e-3 * hstep) {
      hstep = t_stop - t;
      corner = true;
    }
    if (hstep < opt.h_min_s && !corner) {
      fail(t, " (adaptive " + tab->name + "): step size underflow, h = " + short_number(hstep) + " s < " + short_number(opt.h_min_s) + " s" +
                  (stage_failed >= 0 ? "; the last rejection was a failed stage solve at t = " + short_number(failed_stage_t) +
                                           " s: " + stage_reason
                                     : "; the error estimate keeps rejecting the step"),
           stage_failed >= 0 ? stage_why : solvers::Termination::NoConvergence, stage_failed >= 0 ? stage_residual : 0);
      break;
    }
    if (cfg.max_wall_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() > cfg.max_wall_s) {
      fail(t, ": wall-time limit of " + short_number(cfg.max_wall_s) + " s reached", solvers::Termination::WallTime, 0);
      s.failed_steps = 0;
      break;
    }
    xs[0] = x;
    step_corner = corner ? t_stop : HUGE_VAL;
    int bad;
    if (tab->linearly_implicit) {
      // J and T at the step's start, once per start (a rejected step retries with them).
      // (Never twice at one point: a rejected step retries from the same t with the same J.)
      if (!jac_valid || (jac_t != t && (after_reject || (opt.jacobian_age_max > 0 && jac_age >= opt.jacobian_age_max)))) {
        int evals = 0;
        jac_valid = solvers::difference_jacobian(rhs, st, ns, t, y.data(), k[0].data(), typical.data(), 1e-6, 1.0, jac,
                                                 dfdt, jac_work, &evals, &jac_columns);
        ++s.jacobian_estimates;
        jac_t = t;
        jac_age = 0;
      }
      bad = !jac_valid ? 0 : solvers::rosenbrock23_step(rhs, ns, t, hstep, y.data(), jac, dfdt, k, y1.data(), err.data(), work,
                                                                       &jac_columns);
      ++jac_age;
      if (bad == -2) bad = 0;  // W singular: retried with a smaller step, as a failed stage
    } else {
      bad = solvers::rk_step(*tab, rhs, ns, t, hstep, y.data(), k, y1.data(), err.data(), work);
    }
    if (bad >= 0) {  // a stage's solve failed: a rejection with a much smaller step
      stage_failed = bad;
      forget_after(t);
      ++s.steps_rejected;
      ++s.stage_solve_failures;
      hs = 0.25 * hstep;
      after_reject = true;
      continue;
    }
    const double norm = solvers::error_norm(ns, err.data(), y.data(), y1.data(), atol.data(), opt.rtol);
    if (norm > 1.0) {
      forget_after(t);
      ++s.steps_rejected;
      stage_failed = -1;
      hs = hstep * ctl.factor(norm, tab->embedded_order, true);
      after_reject = true;
      continue;
    }
    double h_next = hstep * ctl.factor(norm, tab->embedded_order, after_reject);
    // Stiffness: a step well beyond the stability boundary (the engine's fastest poles, about
    // -1e3 1/s at design, and the stiffer start-up) is rejected even if its error estimate
    // passes, which it can for a step or two before the instability grows: the next step is
    // kept inside the boundary. (An implicit or Rosenbrock pair would not need this.)
    const double rho = solvers::stiffness_estimate(ns, k[0].data(), k[st - 1].data(), y.data(), y1.data(), atol.data(), opt.rtol);
    if (opt.stability_limit && rho > 0 && !false && hstep * rho > 1.5 * tab->real_stability) {
      ++s.steps_rejected;
      ++s.stiffness_rejections;
      forget_after(t);
      hs = 0.9 * tab->real_stability / rho;
      after_reject = true;
      continue;
    }
    if (opt.stability_limit && rho > 0) h_next = std::min(h_next, 0.9 * tab->real_stability / rho * 1.5);
    after_reject = false;
    stage_failed = -1;
    const std::vector<double>& x1 = xs[st - 1];  // FSAL: solved at (t + h, y1)
    const std::vector<double>& f1 = k[st - 1];
    // Guards along the step: a crossing (positive at the start, <= 0 at the end) is located on
    // the dense output (states by Hermite, unknowns linear) by Illinois to event_tol_s.
    hybrid.guards(y.data(), x.data(), mode, g0.data());
    hybrid.guards(y1.data(), x1.data(), mode, g1.data());
    double theta = 1.0;
    bool event = false;
    for (int j = 0; j < ng; ++j) {
      if (g1[j] > 0) continue;
      event = true;
      if (!(g0[j] > 0)) continue;  // already down at the start: reset at the end of the step
      auto gj = [&](double th) {
        solvers::hermite(ns, th, hstep, y.data(), k[0].data(), y1.data(), f1.data(), gy.data());
        for (int q = 0; q < nx; ++q) gx[q] = x[q] + th * (x1[q] - x[q]);
        std::vector<double> g(ng);
        hybrid.guards(gy.data(), gx.data(), mode, g.data());
        return g[j];
      };
      theta = std::min(theta, solvers::illinois_root(gj, g0[j], g1[j], opt.event_tol_s / hstep));
    }
    // A state that was inside its physical range at the step's start and ends beyond it by more
    // than its tolerance overshot: the variable limits would clamp it, and stages clamped alike
    // give alike rates, so the error estimate (rates weighted to sum 0) cannot see it (at rtol
    // 1e-2 the start-up went unstable at the ignition this way and ended clamped, not failed).
    // Rejected, as an event would be located. A state resting on its limit is clamped as the
    // Euler loop clamps it.
    if (opt.limit_rejection && !event) {  // a fill reaching 1 is a guard: located, not rejected
      std::copy(y1.begin(), y1.end(), ystage.begin());
      m.apply_limits(ystage.data());
      std::copy(y.begin(), y.end(), gy.begin());
      m.apply_limits(gy.data());  // y is already limited: gy == y where it is inside
      double overshoot = 0;
      for (int q = 0; q < ns; ++q)
        if (ystage[q] != y1[q] && ystage[q] != y[q])  // crossed into the limit during this step
          overshoot = std::max(overshoot, std::fabs(y1[q] - ystage[q]) / (atol[q] + opt.rtol * std::fabs(ystage[q])));
      if (overshoot > 1.0) {
        forget_after(t);
        ++s.steps_rejected;
        ++s.limit_rejections;
        hs = 0.5 * hstep;
        after_reject = true;
        continue;
      }
    }
    if (event && theta < 1.0) {
      // Truncate the step at the crossing: the interpolant's state there, the unknowns solved
      // in the old mode (the reset reads the forces), then the resets and the new mode.
      const double te = t + theta * hstep;
      std::vector<double> ye(ns), xe(nx);
      solvers::hermite(ns, theta, hstep, y.data(), k[0].data(), y1.data(), f1.data(), ye.data());
      for (int q = 0; q < nx; ++q) xe[q] = x[q] + theta * (x1[q] - x[q]);
      write_rows(t, hstep, te, y.data(), k[0].data(), y1.data(), f1.data(), x.data(), x1.data());
      m.apply_limits(ye.data(), limited.data());
      sys.set_step(ye.data(), te, &mode, delays.values_at(te));
      const solvers::SolveReport r0 = solver->solve(sys, xe.data());
      add_work(r0);
      if (!r0.converged) {
        fail(te, " (at an event located inside the step): " + r0.reason, r0.termination, r0.residual_norm);
        break;
      }
      const bool full = m.update_mode(ye.data(), mode);  // the fill may land exactly on 1
      if (hybrid.reset(ye.data(), xe.data(), mode) || full) ++s.mode_changes;
      const solvers::SolveReport r = solve_settled(ye.data(), te, xe.data());
      if (!r.converged) {
        fail(te, " (after an event located inside the step): " + r.reason, r.termination, r.residual_norm);
        break;
      }
      ++s.events;
      ++s.steps;
      t = te;
      y = ye;
      x = xe;
      restart_from(t, x);  // the unknowns jump at a mode change
      // Restart from the event with the step that reached it, at least: the controller has
      // no error estimate across the discontinuity.
      hs = std::max(std::min(h_next, theta * hstep), 100 * opt.h_min_s);
    } else {
      write_rows(t, hstep, t + hstep, y.data(), k[0].data(), y1.data(), f1.data(), x.data(), x1.data());
      t = corner ? t_stop : t + hstep;
      y = y1;
      x = x1;
      ++s.steps;
      // A step cut short to land on a corner or a sample instant says little about the next
      // one: it keeps the step size proposed before the cut unless its own error asks for more.
      hs = corner ? std::max(h_next, hs) : h_next;
      m.apply_limits(y.data(), limited.data());
      // A guard already down at the start, a mode the states imply: settle it here.
      const bool changed = m.update_mode(y.data(), mode);
      const bool sampled = hybrid.sample(t, y.data());
      // On a time corner the inputs may jump (inputs from the right now): solve again there.
      if (event || changed || sampled || corner) {
        if (changed) ++s.mode_changes;
        const solvers::SolveReport r = solve_settled(y.data(), t, x.data());
        if (!r.converged) {
          fail(t, " (at a mode change at the end of a step): " + r.reason, r.termination, r.residual_norm);
          break;
        }
        if (event) ++s.events;
        restart_from(t, x);
      }
    }
    rates_of(x.data(), k[0].data());
    delays.record(t, x.data());
    if (cfg.observer && !cfg.observer(s.steps, t, y.data(), x.data(), mode)) break;
    if (show && t >= next_progress) {
      std::fprintf(stderr, "\r%s (adaptive %s): t = %.3f s of %.3f s", cfg.solver.c_str(), tab->name.c_str(), t,
                   cfg.t_end_s);
      next_progress = t + (cfg.t_end_s - cfg.t_start_s) / 100;
    }
  }
  if (show) std::fprintf(stderr, "\r%70s\r", "");
  // The last row at t_end exactly (the final step ends there).
  if (!s.failed && next_out <= n_out) push_row(t, y.data(), x.data());
  s.backend = solver->run_details();
  for (int q = 0; q < ns; ++q)
    if (limited[q]) s.limited_states.emplace_back(m.states()[q].name, limited[q]);
  s.converged = !s.failed;
  s.t_end_s = s.failed ? s.failure_t_s : t;
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

}  // namespace lpesim::experiments
