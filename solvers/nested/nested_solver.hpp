#pragma once
// The paper's back end: nested single-variable Newton-Raphson loops. One solver, two ways of
// choosing its loops: following the liquid of the flow graph a system offers (its FlowNetwork
// capability; plan.hpp; what the engine uses: loops on the flows, then every remaining
// equation solved for the unknown it defines), or, for any AlgebraicSystem without a graph,
// from its incidence structure (block triangular form and tearing, tearing.hpp). The plan is
// built at the first solve and again whenever the system's structure changes (a new
// Capabilities::structure: another mode, another system; or another pattern); runs of
// assignments are handed once per structure to the system's ClosedForms, if it has them. After the plan has run,
// the full residual vector is evaluated: nested is judged by the same system and the same norm
// as every global back end.
#include <memory>
#include <string>

#include "solvers/algebraic_solver.hpp"
#include "solvers/nested/plan.hpp"
#include "solvers/nested/tearing.hpp"
#include "solvers/registry.hpp"
#include "solvers/scalar_newton.hpp"

namespace lpesim::solvers::nested {

struct NestedOptions {
  double tolerance = 1e-8;        // max-norm of the full scaled residual for "converged"
  double loop_tolerance = 1e-10;  // |closing residual| of each loop
  int max_iterations = 60;        // per loop and per single-equation solve
  bool secant = false;            // derivative: forward difference (false) or secant (true)
  double fd_relative_step = 1e-7;
  bool reuse_derivative = true;   // start each loop with its slope from the previous solve
  bool predict = true;            // start each loop from its extrapolated trajectory
  // The plan when no graph is set (NestedOptions::docs() says what each means).
  IncidenceOptions incidence;     // order auto (BTF + tearing) or given (with tears)
  bool follow_graph = true;       // follow the system's flow graph where it offers one
  bool print_plan = false;        // describe each plan on stderr when it is built
  // The final check: false evaluates every row; true skips the rows the plan proves exactly
  // zero (prove_exact_rows in nested_solver.cpp).
  bool skip_exact_rows = true;
  bool verify_exact_rows = false;  // evaluate the skipped rows too: each must be exactly zero
  // Loop body evaluations allowed per solve: the work of nested loops multiplies with their
  // depth (max_iterations^depth), so a deep plan must end as a failure, not run for hours.
  long max_evaluations = 10000000;
  static std::vector<OptionDoc> docs();
  static NestedOptions from(const OptionMap& m);
};

class NestedSolver final : public AlgebraicSolver {
 public:
  explicit NestedSolver(NestedOptions o = {});
  static BackendInfo info();
  std::string name() const override { return "nested"; }

  // The plan solve would use for sys in its current structure, built now if it is not there
  // (for a caller that wants to see it before solving). Throws PlanError as plan_from_incidence.
  void plan_for(AlgebraicSystem& sys);
  // The plan from sys's incidence structure (options order, tears), as solve builds it when it
  // follows no graph. Throws PlanError (structurally singular, or a graph that is not a forest)
  // or OptionError (a tear that is not an unknown of sys); solve reports the first and lets the
  // second through.
  void plan_from_incidence(AlgebraicSystem& sys);
  const Plan& plan() const { return plan_; }
  // Nesting depth of the plan (plan_depth), and the single-equation evaluations of the last
  // solve (closing equations of loops, closed-form and Newton single-equation solves).
  int depth() const { return depth_; }
  long equation_evaluations() const { return equation_evals_; }
  // The last incidence plan's make-up (blocks, tears).
  const IncidenceSummary& incidence_summary() const { return summary_; }
  SolveReport solve(AlgebraicSystem& system, double* x) override;
  void solve_into(AlgebraicSystem& system, double* x, SolveReport& rep) override;
  // "plans": how many plans it went through; "loops": per distinct loop (a loop's description
  // names its elements and its end, so the same loop in another fill state is another entry),
  // its solves, iterations and body evaluations summed over those plans.
  Details run_details() const override;

 private:
  // The plan's step lists, compiled once per plan: each is a list of blocks, a block being a
  // run of single-equation steps (their equations and unknowns side by side in eq_, var_) or
  // one loop.
  struct Block {
    int first = 0, count = 0;  // assigns eq_[first .. first+count)
    int loop = -1;             // or this loop of the plan
    int seq = -1;              // its prepared sequence in seqs_ (none: -1)
  };
  using Blocks = std::vector<Block>;
  Blocks compile(const std::vector<Step>& steps);
  // Makes the plan current (graph: it follows a flow graph) and prepares its sequences.
  void install(Plan p, AlgebraicSystem& sys, bool graph, const Capabilities& c);
  // Adds the current plan's loop totals to the run's and drops the plan.
  void retire_plan();
  // Makes sure the plan and the prepared sequences are those of sys now; PlanError if none.
  void ensure_plan(AlgebraicSystem& sys, const Capabilities& c);
  bool planned_for(const AlgebraicSystem& sys) const;
  bool run(const Blocks& blocks, AlgebraicSystem& sys, double* x);
  bool run_assigns(const Block& b, AlgebraicSystem& sys, double* x);
  [[gnu::noinline]] bool run_assigns_from(const Block& b, int k, AlgebraicSystem& sys, double* x);  // its step k on
  bool run_loop(int loop, AlgebraicSystem& sys, double* x);
  [[gnu::noinline]] bool assign_by_newton(int eq, int var, AlgebraicSystem& sys, double* x);

  NestedOptions opt_;
  ScalarNewtonOptions loop_options_;  // every loop's, from opt_
  Plan plan_;
  bool have_plan_ = false;
  bool graph_ = false;           // the plan follows a flow graph, not the incidence
  int depth_ = 0;
  char reason_[96];              // "converged; plan depth D, L loops, " for this plan, then room
  int reason_head_ = 0;          // for the evaluations of each solve (solve writes them there)
  IncidenceSummary summary_;
  SparsityPattern planned_pattern_;  // what an incidence plan was built for
  Blocks top_;
  std::vector<Blocks> body_;  // per loop
  std::vector<int> eq_, var_;
  // The runs of assignments compiled by the system's ClosedForms, for structure_ (0: never).
  std::vector<std::unique_ptr<ClosedFormSequence>> seqs_;
  long structure_ = 0;
  void prepare(const AlgebraicSystem& sys, const Capabilities& c);
  // The rows the final check evaluates (checked_rows_; all when all_rows_), from the plan, the
  // pattern and ClosedForms::defines; exact_row_[eq] marks the others.
  void prove_exact_rows(const AlgebraicSystem& sys, const Capabilities& c);
  std::vector<int> checked_rows_;
  std::vector<uint8_t> exact_row_;
  bool all_rows_ = true;
  bool unproven_ = false;  // this solve assigned an exact row by Newton: check every row
  // Loops whose closing row the check takes from the loop (its last closing residual, loop_f_,
  // is the row's final one: prove_exact_rows), not evaluated again.
  std::vector<int> reused_loops_;
  std::vector<double> loop_f_;  // per loop: its closing residual at its last root
  std::vector<double> rr_;  // the checked rows' residuals, then the reused loops'
  std::unique_ptr<PreparedRows> checked_set_;  // checked_rows_ compiled by the system (or none)
  // The system's bounds and scales, looked up once per solve.
  const double *lo_ = nullptr, *hi_ = nullptr, *scale_ = nullptr;
  std::vector<double> r_;
  // What each loop of the plan remembers from its last solve: its slope, and how its solution
  // moved with the pressure where it starts (a nested loop is re-solved for every iterate of
  // its parent; predicting its start from that sensitivity saves most of its iterations).
  struct LoopMemory {
    SlopeMemory slope;
    double last_in = 0, last_root = 0, sensitivity = 0;
    bool have_last = false, have_sensitivity = false;
    long last_step = -1;  // the solve (time step) of last_root
    struct Point { double theta = 0, in = 0; };
    static constexpr int kTraj = 3;
    Point traj[kTraj];    // its final roots of the last steps, newest first
    int n_traj = 0;
  };
 public:
  // Totals per loop since the plan was built: solves, iterations, body evaluations.
  struct LoopStats {
    long solves = 0, iterations = 0, evaluations = 0;
  };
  const std::vector<LoopStats>& loop_stats() const { return stats_; }

 private:
  std::vector<LoopStats> stats_;
  // The loop totals of the plans retired so far (run_details adds the current one's).
  struct LoopTotal {
    std::string description;
    int depth = 0;
    LoopStats stats;
  };
  std::vector<LoopTotal> retired_;
  long plans_ = 0;
  std::vector<LoopMemory> memory_;
  std::vector<SlopeMemory> assign_slope_;  // per equation solved by assign_by_newton
  // Counters of the solve in progress.
  long equation_evals_ = 0;
  long step_ = 0;  // solves since the plan was built
  int iterations_ = 0;
  std::string failure_;
  Termination failure_termination_ = Termination::NoConvergence;  // of the first failure_
  bool budget_hit_ = false;  // this solve used up max_evaluations
};

}  // namespace lpesim::solvers::nested
