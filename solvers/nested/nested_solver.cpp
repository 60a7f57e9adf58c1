#include "solvers/nested/nested_solver.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstring>
#include <iostream>

namespace lpesim::solvers::nested {

std::vector<OptionDoc> NestedOptions::docs() {
  return {real_option("tolerance", "1e-8", positive(), "converged iff the max-norm of the full scaled residual is at most this"),
          real_option("loop_tolerance", "1e-10", positive(), "each loop iterates until |closing residual| is at most this"),
          integer_option("max_iterations", "60", at_least(1), "iteration limit of each loop and of each single-equation solve"),
          bool_option("secant", "false", "derivative of each loop: forward difference (false, Newton-Raphson) or secant"),
          real_option("fd_relative_step", "1e-7", positive(), "relative step of the forward-difference derivative"),
          bool_option("reuse_derivative", "true", "first iteration of each loop uses its slope from the previous solve (later iterations take a fresh forward difference)"),
          bool_option("predict", "true", "each loop starts from its solution extrapolated over the last steps (quadratic in time; it takes successive solves for steps of one size, as the Euler loop makes them, and a new plan starts afresh), a nested loop moved by its measured sensitivity to the pressure at its start (the iterate of its parent loop); false: from the caller's guess"),
          bool_option("follow_graph", "true", "follow the liquid of the flow graph a system offers (the engine's does); false: plan from the incidence as for a system without a graph"),
          choice_option("order", "auto", {"auto", "given"}, "the loops when no flow graph is followed: auto = block triangular form (SuiteSparse BTF: maximum matching + strongly connected components), each block of more than one equation torn by Cellier's heuristic, one loop per tear, a block's loops nested; given = the unknowns of option tears torn first, in that nesting order, the rest ordered as auto would; the plan is built at the first solve and again for a system of another size or pattern"),
          text_option("tears", "", "order=given: comma-separated unknowns to tear (names as the system calls them, or indices), outermost loop first"),
          bool_option("print_plan", "false", "print each plan (its loops and what closes them) to stderr when it is built"),
          bool_option("skip_exact_rows", "true", "the final check (every row's scaled residual at most tolerance) skips the rows the plan proves exactly zero: a definition x[v] = f(x) assigned by its own closed form (ClosedForms::defines) after the last write of every unknown its row reads, in the plan's order (a loop's tear at the loop's start; each converged loop's last body evaluation is at its root); and takes a loop's closing row from the loop (its residual at the root) where every unknown the row reads was last written before that; false: evaluates every row"),
          bool_option("verify_exact_rows", "false", "evaluate the rows skip_exact_rows skips as well: a skipped row whose residual is not exactly zero, or a closing row whose residual is not its loop's bit for bit, fails the solve (invalid_input), naming the row (the system's ClosedForms::defines or the plan is wrong): a check for tests and for new models"),
          integer_option("max_evaluations", "10000000", at_least(1), "loop body evaluations allowed per solve; the work of nested loops grows as max_iterations^depth, so a deep plan fails when it has used these up")};
}

NestedOptions NestedOptions::from(const OptionMap& m) {
  static const std::vector<OptionDoc> declared = docs();
  const OptionValues v("nested", declared, m);  // keys, types and ranges as declared
  NestedOptions o;
  o.tolerance = v.real("tolerance");
  o.loop_tolerance = v.real("loop_tolerance");
  o.max_iterations = v.integer("max_iterations");
  o.secant = v.flag("secant");
  o.fd_relative_step = v.real("fd_relative_step");
  o.reuse_derivative = v.flag("reuse_derivative");
  o.predict = v.flag("predict");
  o.follow_graph = v.flag("follow_graph");
  o.print_plan = v.flag("print_plan");
  o.skip_exact_rows = v.flag("skip_exact_rows");
  o.verify_exact_rows = v.flag("verify_exact_rows");
  o.max_evaluations = v.integer("max_evaluations");
  if (v.text("order") == "given") o.incidence.order = IncidenceOptions::Order::Given;
  const std::string tears = v.text("tears");
  for (size_t a = 0; a <= tears.size();) {
    size_t b = std::min(tears.find(',', a), tears.size());
    std::string t = tears.substr(a, b - a);
    t.erase(0, t.find_first_not_of(" \t"));
    t.erase(t.find_last_not_of(" \t") + 1);
    if (!t.empty()) o.incidence.tears.push_back(t);
    a = b + 1;
  }
  if (o.incidence.order == IncidenceOptions::Order::Given && o.incidence.tears.empty())
    throw OptionError("option 'tears': order=given needs at least one unknown to tear");
  if (o.incidence.order == IncidenceOptions::Order::Auto && !o.incidence.tears.empty())
    throw OptionError("option 'tears': only with order=given (order is auto)");
  if (o.tolerance <= 0 || o.loop_tolerance <= 0 || o.max_iterations < 1 || o.fd_relative_step <= 0)
    throw OptionError("nested: tolerances, max_iterations and fd_relative_step must be positive");
  return o;
}

BackendInfo NestedSolver::info() {
  return {"nested", BackendKind::Nested,
          "the paper's method: nested single-variable Newton-Raphson loops, following the liquid (engine) or from "
          "any system's incidence (block triangular form and tearing)",
          NestedOptions::docs(), [](const OptionMap& m) -> std::unique_ptr<AlgebraicSolver> {
            return std::make_unique<NestedSolver>(NestedOptions::from(m));
          },
          {}};
}

NestedSolver::NestedSolver(NestedOptions o) : opt_(o) {
  loop_options_.tol = opt_.loop_tolerance;
  loop_options_.max_iterations = opt_.max_iterations;
  loop_options_.secant = opt_.secant;
  loop_options_.fd_relative_step = opt_.fd_relative_step;
}

void NestedSolver::plan_from_incidence(AlgebraicSystem& sys) {
  retire_plan();  // no plan until this one is built
  Plan p = build_plan_from_incidence(sys, opt_.incidence, &summary_);
  planned_pattern_ = sys.sparsity();
  install(std::move(p), sys, false, sys.capabilities());
}

void NestedSolver::plan_for(AlgebraicSystem& sys) { ensure_plan(sys, sys.capabilities()); }

// A structure of 0 is not known to be the one planned for: planned again (graph) or prepared
// again (incidence) at every solve.
void NestedSolver::ensure_plan(AlgebraicSystem& sys, const Capabilities& c) {
  const bool same = c.structure != 0 && c.structure == structure_;
  if (opt_.follow_graph && c.flow_network) {
    if (have_plan_ && graph_ && same) return;
    retire_plan();
    install(build_plan(c.flow_network->flow_graph(), sys), sys, true, c);
  } else if (!have_plan_ || graph_ || !planned_for(sys)) {
    plan_from_incidence(sys);
  } else if (!same) {
    prepare(sys, c);
  }
}

namespace {

// Adds a plan's per-loop totals to a run's, one entry per distinct loop description.
template <class Totals>
void add_loop_totals(Totals& totals, const Plan& plan, const std::vector<NestedSolver::LoopStats>& stats) {
  for (size_t i = 0; i < stats.size(); ++i) {
    const Loop& L = plan.loops[i];
    auto it = std::find_if(totals.begin(), totals.end(), [&](const auto& e) { return e.description == L.description; });
    if (it == totals.end()) it = totals.insert(totals.end(), typename Totals::value_type{L.description, L.depth, {}});
    it->stats.solves += stats[i].solves;
    it->stats.iterations += stats[i].iterations;
    it->stats.evaluations += stats[i].evaluations;
  }
}

}  // namespace

void NestedSolver::retire_plan() {
  if (!have_plan_) return;
  add_loop_totals(retired_, plan_, stats_);
  ++plans_;
  have_plan_ = false;
}

Details NestedSolver::run_details() const {
  std::vector<LoopTotal> totals = retired_;
  if (have_plan_) add_loop_totals(totals, plan_, stats_);
  std::vector<Details> loops;
  for (const LoopTotal& e : totals)
    loops.push_back({{"loop", e.description},
                     {"depth", static_cast<long>(e.depth)},
                     {"solves", e.stats.solves},
                     {"iterations", e.stats.iterations},
                     {"evaluations", e.stats.evaluations}});
  // plan_depth: the most loop levels any plan of the run had (plan_depth(), as the solve reports
  // say "plan depth D"): 3 on an engine whose regulator divides inside a branch.
  long levels = 0;
  for (const LoopTotal& e : totals) levels = std::max(levels, static_cast<long>(e.depth) + 1);
  // checked_rows: how many rows the current plan's final check evaluates (the others it proves
  // exactly zero, or takes from their loops: prove_exact_rows), of rows.
  const long rows = static_cast<long>(exact_row_.size());
  const long checked = all_rows_ ? rows : static_cast<long>(checked_rows_.size());
  return {{"plans", plans_ + (have_plan_ ? 1 : 0)}, {"plan_depth", levels}, {"rows", rows},
          {"checked_rows", checked}, {"loops", std::move(loops)}};
}

bool NestedSolver::planned_for(const AlgebraicSystem& sys) const {
  const SparsityPattern& sp = sys.sparsity();
  return sys.size() == planned_pattern_.rows && sp.rows == planned_pattern_.rows && sp.cols == planned_pattern_.cols &&
         sp.row_ptr == planned_pattern_.row_ptr && sp.col == planned_pattern_.col;
}

void NestedSolver::install(Plan p, AlgebraicSystem& sys, bool graph, const Capabilities& c) {
  plan_ = std::move(p);
  have_plan_ = true;
  graph_ = graph;
  depth_ = plan_depth(plan_);
  reason_head_ = std::snprintf(reason_, sizeof reason_ - 48, "converged; plan depth %d, %zu loop%s, ", depth_,
                               plan_.loops.size(), plan_.loops.size() == 1 ? "" : "s");
  reason_head_ = std::min(reason_head_, static_cast<int>(sizeof reason_) - 49);  // if it was cut short
  if (opt_.print_plan) {
    std::cerr << "nested plan, ";
    if (graph) {
      std::cerr << "following the liquid: ";
    } else {
      const IncidenceSummary& u = summary_;
      std::cerr << "from the incidence of " << sys.size() << " equations: " << u.blocks << " blocks (largest "
                << u.largest_block << "), " << u.tears << " tears (" << u.given_tears << " given) in " << u.torn_blocks
                << " blocks, depth " << depth_ << "; ";
    }
    std::cerr << plan_.describe(sys);
  }
  memory_.assign(plan_.loops.size(), LoopMemory{});
  assign_slope_.assign(sys.size(), SlopeMemory{});
  stats_.assign(plan_.loops.size(), LoopStats{});
  eq_.clear();
  var_.clear();
  top_ = compile(plan_.steps);
  body_.clear();
  for (const Loop& L : plan_.loops) body_.push_back(compile(L.body));
  prepare(sys, c);
}

void NestedSolver::prepare(const AlgebraicSystem& sys, const Capabilities& c) {
  seqs_.clear();
  auto blocks = [&](Blocks& bs) {
    for (Block& b : bs) {
      if (b.loop >= 0) continue;
      b.seq = -1;
      if (!c.closed_forms) continue;
      seqs_.push_back(c.closed_forms->prepare(eq_.data() + b.first, var_.data() + b.first, b.count));
      b.seq = static_cast<int>(seqs_.size()) - 1;
    }
  };
  blocks(top_);
  for (Blocks& b : body_) blocks(b);
  structure_ = c.structure;
  prove_exact_rows(sys, c);
}

// Why a skipped row is exactly zero. The plan runs its steps in one order, each loop's body
// once per iterate; a converged loop's last evaluation is at the root it returns
// (solve_scalar stops right after evaluating f there), so the last run of every step comes
// after the last run of every step before it in that order. A step that assigns x[v] by its
// row's own definition (defines(eq, v)), where every other unknown of the row (the pattern is
// the union over modes) was last written before it and v is not written again after it, keeps
// x[v] - f(x) = 0 bit for bit to the end: its residual needs no evaluation. Every other row
// (laws, closing equations, inverses, steps solved by Newton) is evaluated.
void NestedSolver::prove_exact_rows(const AlgebraicSystem& sys, const Capabilities& c) {
  const int n = sys.size();
  exact_row_.assign(n, 0);
  checked_rows_.clear();
  reused_loops_.clear();
  loop_f_.assign(plan_.loops.size(), 0.0);
  checked_set_.reset();
  all_rows_ = !opt_.skip_exact_rows || !c.closed_forms;
  if (all_rows_) return;
  struct Assign { int eq, var, pos; };
  std::vector<Assign> assigns;
  std::vector<int> last(n, -1);  // position of each unknown's last write
  int pos = 0;
  struct Close { int loop, pos; };
  std::vector<Close> closes;
  auto walk = [&](auto&& self, const Blocks& blocks) -> void {
    for (const Block& b : blocks) {
      if (b.loop >= 0) {
        last[plan_.loops[b.loop].var] = pos++;  // the tear, set at each iterate before the body
        self(self, body_[b.loop]);
        closes.push_back({b.loop, pos++});  // its closing row, evaluated after each body
        continue;
      }
      for (int k = 0; k < b.count; ++k) {
        const int eq = eq_[b.first + k], var = var_[b.first + k];
        last[var] = pos;
        assigns.push_back({eq, var, pos++});
      }
    }
  };
  walk(walk, top_);
  const SparsityPattern& sp = sys.sparsity();
  for (const Assign& a : assigns) {
    if (last[a.var] != a.pos || !c.closed_forms->defines(a.eq, a.var)) continue;
    bool final = true;
    for (int j = sp.row_ptr[a.eq]; j < sp.row_ptr[a.eq + 1] && final; ++j) {
      const int v = sp.col[j];
      final = v == a.var || (last[v] >= 0 && last[v] < a.pos);
    }
    exact_row_[a.eq] = final;
  }
  // A loop's closing row is evaluated after every run of its body, the last time at the root
  // the loop returns: where every unknown it reads was last written before that, the loop's
  // last closing residual is the row's final residual, bit for bit (the same function on the
  // same values), and the check takes it instead of evaluating the row again.
  std::vector<uint8_t> reused(n, 0);
  for (const Close& cl : closes) {
    const int eq = plan_.loops[cl.loop].closing_eq;
    if (exact_row_[eq] || reused[eq]) continue;
    bool final = true;
    for (int j = sp.row_ptr[eq]; j < sp.row_ptr[eq + 1] && final; ++j) final = last[sp.col[j]] >= 0 && last[sp.col[j]] < cl.pos;
    if (!final) continue;
    reused[eq] = 1;
    reused_loops_.push_back(cl.loop);
  }
  for (int i = 0; i < n; ++i)
    if (!exact_row_[i] && !reused[i]) checked_rows_.push_back(i);
  rr_.resize(checked_rows_.size() + reused_loops_.size());
  checked_set_ = sys.prepare_rows(checked_rows_.data(), static_cast<int>(checked_rows_.size()));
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
  if (!all_rows_ && exact_row_[eq]) unproven_ = true;  // within the tolerance, not exact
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
  if (failure_.empty()) {
    failure_ = "no solution of '" + sys.equation_name(eq) + "' for " + sys.variable_name(var);
    failure_termination_ = Termination::NoConvergence;
  }
  return false;
}

// Each step in closed form where the system has one, else by assign_by_newton. Most blocks are
// solved whole by their sequence: that path saves no registers for the rest (run_assigns_from),
// which it runs about ten times a time step.
bool NestedSolver::run_assigns(const Block& b, AlgebraicSystem& sys, double* x) {
  equation_evals_ += b.count;
  const int k = b.seq >= 0 ? seqs_[b.seq]->solve(0, x) : 0;
  return k >= b.count || run_assigns_from(b, k, sys, x);
}

bool NestedSolver::run_assigns_from(const Block& b, int k, AlgebraicSystem& sys, double* x) {
  const int* eq = eq_.data() + b.first;
  const int* var = var_.data() + b.first;
  bool ok = true;
  ClosedFormSequence* seq = b.seq >= 0 ? seqs_[b.seq].get() : nullptr;
  for (; k < b.count; ++k) {
    ok = assign_by_newton(eq[k], var[k], sys, x) && ok;
    if (seq && k + 1 < b.count) k += seq->solve(k + 1, x);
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
    if (equation_evals_ >= opt_.max_evaluations) {  // ends every loop of the solve
      budget_hit_ = true;
      return std::numeric_limits<double>::quiet_NaN();
    }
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
    loop_f_[loop] = r.f;  // its closing row's residual at the root (the final check may take it)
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
    if (budget_hit_ && failure_.empty()) {
      failure_ = "max_evaluations (" + std::to_string(opt_.max_evaluations) +
                 ") loop body evaluations used up in this solve (plan depth " + std::to_string(depth()) + ")";
      failure_termination_ = Termination::MaxEvaluations;
    }
    if (failure_.empty()) {
      failure_termination_ = r.termination;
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
  SolveReport rep;
  solve_into(sys, x, rep);
  return rep;
}

void NestedSolver::solve_into(AlgebraicSystem& sys, double* x, SolveReport& rep) {
  const auto t0 = timing_ ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
  rep.reset();
  const int n = sys.size();
  {
    try {
      ensure_plan(sys, sys.capabilities());
    } catch (const PlanError& e) {
      // No plan, so no solve: the guess is returned, judged like any other point.
      equation_evals_ = 0;
      r_.resize(n);
      sys.residual(x, r_.data());
      rep.residual_norm = max_norm(r_.data(), n);
      rep.residual_evaluations = 1;
      rep.conclude(Termination::InvalidInput, std::string("nested: ") + e.what());
      if (timing_) rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return;
    }
  }
  equation_evals_ = 0;
  iterations_ = 0;
  ++step_;
  failure_.clear();
  budget_hit_ = false;
  lo_ = sys.lower_bounds().data();
  hi_ = sys.upper_bounds().data();
  scale_ = sys.variable_scales().data();
  unproven_ = false;
  bool ok = run(top_, sys, x);
  r_.resize(n);
  const bool every_row = all_rows_ || unproven_;
  if (every_row) {
    sys.residual(x, r_.data());
    rep.residual_norm = max_norm(r_.data(), n);
  } else {
    const int m = static_cast<int>(checked_rows_.size());
    if (checked_set_) checked_set_->evaluate(x, rr_.data());
    else sys.residual_rows(checked_rows_.data(), m, x, rr_.data());
    const int k = static_cast<int>(reused_loops_.size());
    for (int j = 0; j < k; ++j) rr_[m + j] = loop_f_[reused_loops_[j]];
    rep.residual_norm = max_norm(rr_.data(), m + k);
  }
  rep.iterations = iterations_;
  rep.residual_evaluations = 1 + static_cast<int>((equation_evals_ + n - 1) / n);
  rep.converged = ok && rep.residual_norm <= opt_.tolerance;
  if (!every_row && (!rep.converged || opt_.verify_exact_rows)) {  // a failure is judged on every row
    sys.residual(x, r_.data());
    rep.residual_norm = max_norm(r_.data(), n);
    if (opt_.verify_exact_rows && ok)
      for (int loop : reused_loops_) {
        const int i = plan_.loops[loop].closing_eq;
        if (std::bit_cast<uint64_t>(r_[i]) == std::bit_cast<uint64_t>(loop_f_[loop])) continue;
        char v[160];
        std::snprintf(v, sizeof v, "' was proved final at its loop's root, but its residual is %.17g, its loop's "
                      "last closing residual %.17g: the plan is wrong", r_[i], loop_f_[loop]);
        failure_ = "row '";
        failure_ += sys.equation_name(i);
        failure_ += v;
        failure_termination_ = Termination::InvalidInput;
        rep.converged = false;
        break;
      }
    if (opt_.verify_exact_rows && ok && rep.converged)
      for (int i = 0; i < n; ++i)
        if (exact_row_[i] && r_[i] != 0.0) {
          char v[32];
          std::snprintf(v, sizeof v, "%.3e", r_[i]);
          failure_ = "row '" + sys.equation_name(i) +
                     "' was proved exactly zero (a definition assigned after every unknown it reads), but its "
                     "residual is " + v + ": the system's ClosedForms::defines or the plan is wrong";
          failure_termination_ = Termination::InvalidInput;
          rep.converged = false;
          break;
        }
  }
  if (rep.converged) {
    // "converged; plan depth D, L loops, E equation evaluations": the plan's words are in
    // reason_ already; E and the tail are written after them and the whole copied once (this
    // runs every time step and costs about what a literal reason did).
    static constexpr char kTail[] = " equation evaluations";
    char* end = std::to_chars(reason_ + reason_head_, reason_ + reason_head_ + 24, equation_evals_).ptr;
    std::memcpy(end, kTail, sizeof kTail - 1);
    rep.reason.assign(reason_, static_cast<size_t>(end - reason_) + sizeof kTail - 1);
    rep.termination = Termination::Converged;
  } else if (!failure_.empty()) {
    rep.conclude(failure_termination_, failure_);
  } else {
    int worst = 0;
    for (int i = 0; i < n; ++i) if (!(std::abs(r_[i]) <= std::abs(r_[worst]))) worst = i;
    rep.conclude(std::isnan(rep.residual_norm) ? Termination::InvalidValue : Termination::NoConvergence,
                 "loops converged but the full residual is " + std::to_string(rep.residual_norm) + " at '" +
                     sys.equation_name(worst) + "'");
  }
  if (timing_) rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace lpesim::solvers::nested
