#include "solvers/nested/nested_solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace lpesim::solvers::nested {

std::vector<OptionDoc> NestedOptions::docs() {
  return {{"tolerance", "1e-8", "converged iff the max-norm of the full scaled residual is at most this"},
          {"loop_tolerance", "1e-10", "each loop iterates until |closing residual| is at most this"},
          {"max_iterations", "60", "iteration limit of each loop and of each single-equation solve"},
          {"secant", "false", "derivative of each loop: forward difference (false, Newton-Raphson) or secant"},
          {"fd_relative_step", "1e-7", "relative step of the forward-difference derivative"},
          {"reuse_derivative", "true", "first iteration of each loop uses its slope from the previous solve (later iterations take a fresh forward difference)"},
          {"predict", "true", "each loop starts from its solution extrapolated over the last steps (quadratic in time; it takes successive solves for steps of one size, as the Euler loop makes them, and a new plan starts afresh), a nested loop moved by its measured sensitivity to the pressure at its start; false: from the caller's guess"}};
}

NestedOptions NestedOptions::from(const OptionMap& m) {
  m.check_known("nested", docs());
  NestedOptions o;
  o.tolerance = m.get_double("tolerance", o.tolerance);
  o.loop_tolerance = m.get_double("loop_tolerance", o.loop_tolerance);
  o.max_iterations = m.get_int("max_iterations", o.max_iterations);
  o.secant = m.get_bool("secant", o.secant);
  o.fd_relative_step = m.get_double("fd_relative_step", o.fd_relative_step);
  o.reuse_derivative = m.get_bool("reuse_derivative", o.reuse_derivative);
  o.predict = m.get_bool("predict", o.predict);
  if (o.tolerance <= 0 || o.loop_tolerance <= 0 || o.max_iterations < 1 || o.fd_relative_step <= 0)
    throw OptionError("nested: tolerances, max_iterations and fd_relative_step must be positive");
  return o;
}

BackendInfo NestedSolver::info() {
  return {"nested", BackendKind::Nested,
          "the paper's method: nested single-variable Newton-Raphson loops built by following the liquid",
          NestedOptions::docs(), {}};
}

NestedSolver::NestedSolver(NestedOptions o) : opt_(o) {
  loop_options_.tol = opt_.loop_tolerance;
  loop_options_.max_iterations = opt_.max_iterations;
  loop_options_.secant = opt_.secant;
  loop_options_.fd_relative_step = opt_.fd_relative_step;
}

void NestedSolver::set_graph(const FlowGraph& g, const AlgebraicSystem& sys) {
  plan_ = build_plan(g, sys);
  have_plan_ = true;
  memory_.assign(plan_.loops.size(), LoopMemory{});
  assign_slope_.assign(sys.size(), SlopeMemory{});
  stats_.assign(plan_.loops.size(), LoopStats{});
  eq_.clear();
  var_.clear();
  top_ = compile(plan_.steps);
  body_.clear();
  for (const Loop& L : plan_.loops) body_.push_back(compile(L.body));
  prepared_for_ = nullptr;
}

void NestedSolver::prepare(AlgebraicSystem& sys) {
  sys.clear_prepared();
  auto blocks = [&](Blocks& bs) {
    for (Block& b : bs)
      if (b.loop < 0) b.handle = sys.prepare_sequence(eq_.data() + b.first, var_.data() + b.first, b.count);
  };
  blocks(top_);
  for (Blocks& b : body_) blocks(b);
  prepared_for_ = &sys;
}

NestedSolver::Blocks NestedSolver::compile(const std::vector<Step>& steps) {
  Blocks out;
  for (const Step& s : steps) {
    if (s.kind == Step::Loop) {
      out.push_back({0, 0, s.loop});
      continue;
    }
    if (out.empty() || out.back().loop >= 0) out.push_back({static_cast<int>(eq_.size()), 0, -1});
    eq_.push_back(s.eq);
    var_.push_back(s.var);
    ++out.back().count;
  }
  return out;
}

// No closed form: a single-variable Newton on this one equation with its exact derivative
// (the first step with the derivative of its last solve, as the loops do).
bool NestedSolver::assign_by_newton(int eq, int var, AlgebraicSystem& sys, double* x) {
  SlopeMemory& mem = assign_slope_[eq];
  for (int k = 0; k < opt_.max_iterations; ++k) {
    double r = sys.residual_one(eq, x);
    ++equation_evals_;
    if (std::abs(r) <= opt_.loop_tolerance) return true;
    double d;
    if (k == 0 && opt_.reuse_derivative && mem.valid) {
      d = mem.slope;
    } else {
      d = sys.derivative_one(eq, var, x);
      ++equation_evals_;
      mem.slope = d;
      mem.valid = std::isfinite(d) && d != 0.0;
    }
    if (d == 0.0 || !std::isfinite(d) || !std::isfinite(r)) break;
    x[var] = std::clamp(x[var] - r / d, lo_[var], hi_[var]);
  }
  if (failure_.empty()) failure_ = "no solution of '" + sys.equation_name(eq) + "' for " + sys.variable_name(var);
  return false;
}

// Each step in closed form where the system has one, else by assign_by_newton.
bool NestedSolver::run_assigns(const Block& b, AlgebraicSystem& sys, double* x) {
  const int* eq = eq_.data() + b.first;
  const int* var = var_.data() + b.first;
  equation_evals_ += b.count;
  bool ok = true;
  for (int k = 0; k < b.count; ++k) {
    k += sys.solve_prepared(b.handle, k, eq, var, b.count, x);
    if (k < b.count) ok = assign_by_newton(eq[k], var[k], sys, x) && ok;
  }
  return ok;
}

bool NestedSolver::run(const Blocks& blocks, AlgebraicSystem& sys, double* x) {
  bool ok = true;
  for (const Block& b : blocks) ok = (b.loop < 0 ? run_assigns(b, sys, x) : run_loop(b.loop, sys, x)) && ok;
  return ok;
}

bool NestedSolver::run_loop(int loop, AlgebraicSystem& sys, double* x) {
  const Loop& L = plan_.loops[loop];
  const Blocks& body = body_[loop];
  bool inner_ok = true;
  auto f = [&](double theta) {
    x[L.var] = theta;
    inner_ok = run(body, sys, x);
    ++equation_evals_;
    return sys.residual_one(L.closing_eq, x);
  };
  LoopMemory& mem = memory_[loop];
  const double in = L.in_var >= 0 ? x[L.in_var] : 0.0;
  const bool nested = L.in_var >= 0;
  double theta0 = x[L.var];
  if (mem.have_last && mem.last_step != step_) {
    // First solve of this loop in this time step: its last solve of the previous step (made
    // at the parent's converged iterate) becomes the newest point of its trajectory.
    for (int k = LoopMemory::kTraj - 1; k > 0; --k) mem.traj[k] = mem.traj[k - 1];
    mem.traj[0] = {mem.last_root, mem.last_in};
    mem.n_traj = std::min(mem.n_traj + 1, LoopMemory::kTraj);
    if (opt_.predict && mem.n_traj >= 2) {
      // Where the solution is heading: the trajectory extrapolated in time (quadratic through
      // the last three steps, linear through two), then, for a nested loop, moved by its
      // sensitivity to how far its inlet pressure is from where that was heading.
      const auto& q = mem.traj;
      auto extrapolate = [&](double LoopMemory::Point::*f) {
        return mem.n_traj >= 3 ? 3 * (q[0].*f - q[1].*f) + q[2].*f : 2 * q[0].*f - q[1].*f;
      };
      theta0 = extrapolate(&LoopMemory::Point::theta);
      if (nested && mem.have_sensitivity) theta0 += mem.sensitivity * (in - extrapolate(&LoopMemory::Point::in));
    }
  } else if (opt_.predict && nested && mem.have_sensitivity) {
    // Again in the same step, for a new iterate of its parent: only the inlet pressure moved.
    theta0 = mem.last_root + mem.sensitivity * (in - mem.last_in);
  }
  ScalarResult r = solve_scalar(f, theta0, lo_[L.var], hi_[L.var], scale_[L.var], loop_options_,
                                opt_.reuse_derivative ? &mem.slope : nullptr);
  if (r.converged) {
    // The root as well as the accepted iterate shows it: one more (unevaluated) Newton step
    // with the loop's slope. Accepted iterates scatter within the tolerance, and extrapolating
    // through them would amplify that scatter into the next step's first residual.
    double root = r.x;
    if (mem.slope.valid && r.x > lo_[L.var] && r.x < hi_[L.var]) {
      const double c = r.x - r.f / mem.slope.slope;
      if (std::isfinite(c) && std::abs(c - r.x) <= 1e-6 * std::max(std::abs(r.x), scale_[L.var])) root = c;
    }
    // The sensitivity to the inlet pressure from two solves of the same step (across steps
    // the states moved too); across steps only until a same-step pair has been seen.
    const double d_in = in - mem.last_in;
    if (nested && mem.have_last && (mem.last_step == step_ || !mem.have_sensitivity) &&
        std::abs(d_in) > 1e-12 * (std::abs(in) + 1.0)) {
      mem.sensitivity = (root - mem.last_root) / d_in;
      mem.have_sensitivity = std::isfinite(mem.sensitivity);
    }
    mem.last_in = in;
    mem.last_root = root;
    mem.have_last = true;
    mem.last_step = step_;
  }
  iterations_ += r.iterations;
  LoopStats& st = stats_[loop];
  ++st.solves;
  st.iterations += r.iterations;
  st.evaluations += r.evaluations;
  if (!r.converged) {
    if (failure_.empty()) {
      char buf[160];
      std::snprintf(buf, sizeof buf, ": %s after %d iterations, closing residual %.3e at %s = %.6g", r.reason,
                    r.iterations, r.f, sys.variable_name(L.var).c_str(), r.x);
      failure_ = L.description + buf;
    }
    return false;
  }
  return inner_ok;
}

SolveReport NestedSolver::solve(AlgebraicSystem& sys, double* x) {
  const auto t0 = timing_ ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
  SolveReport rep;
  if (!have_plan_) {
    rep.reason = "nested: no plan (set_graph was not called)";
    return rep;
  }
  equation_evals_ = 0;
  iterations_ = 0;
  ++step_;
  failure_.clear();
  lo_ = sys.lower_bounds().data();
  hi_ = sys.upper_bounds().data();
  scale_ = sys.variable_scales().data();
  if (prepared_for_ != &sys) prepare(sys);
  bool ok = run(top_, sys, x);
  const int n = sys.size();
  r_.resize(n);
  sys.residual(x, r_.data());
  rep.residual_norm = max_norm(r_.data(), n);
  rep.iterations = iterations_;
  rep.residual_evaluations = 1 + static_cast<int>((equation_evals_ + n - 1) / n);
  rep.converged = ok && rep.residual_norm <= opt_.tolerance;
  if (rep.converged) {
    rep.reason = "all loops converged";
  } else if (!failure_.empty()) {
    rep.reason = failure_;
  } else {
    int worst = 0;
    for (int i = 0; i < n; ++i) if (!(std::abs(r_[i]) <= std::abs(r_[worst]))) worst = i;
    rep.reason = "loops converged but the full residual is " + std::to_string(rep.residual_norm) + " at '" +
                 sys.equation_name(worst) + "'";
  }
  if (timing_) rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace lpesim::solvers::nested
