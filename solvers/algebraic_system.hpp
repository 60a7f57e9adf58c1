#pragma once
// The one interface every algebraic back end sees: a square system r(x) = 0 at one time step.
// Residuals are already scaled by the model (dimensionless, O(1) at typical values); unknowns
// are physical, with typical scales and limits given so that a back end can scale them.
// Nothing here knows of engines: the experiments layer adapts a model to this interface.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace lpesim::solvers {

// Bounds (lower_bounds(), upper_bounds()): an unknown without a bound on a side is marked there
// by -kNoBound / +kNoBound (the engine model's Variable default), by an infinity, or by an empty
// vector for every unknown. A library must not be handed a marker as a bound: to it 1e300 is a
// finite bound like any other (Ceres, for one, then takes its bounds-constrained path at every
// iteration). Whoever passes bounds on tests each value with is_bound.
inline constexpr double kNoBound = 1e300;
// True iff b is a real bound: finite and of magnitude below kNoBound (false for NaN).
inline bool is_bound(double b) { return std::isfinite(b) && std::abs(b) < kNoBound; }

// Compressed sparse rows: row i (an equation) has columns col[row_ptr[i] .. row_ptr[i+1]).
struct SparsityPattern {
  int rows = 0, cols = 0;
  std::vector<int> row_ptr, col;
  int nnz() const { return static_cast<int>(col.size()); }
  // What makes this not a well-formed n x n CSR pattern, or "" (algebraic_solver.cpp).
  std::string problem(int n) const;
};

struct FlowGraph;  // flow_graph.hpp

// Optional capabilities (algebraic_system.hpp's Capabilities): what a system may offer beyond
// the core, the way a SUNDIALS operation table leaves an entry NULL. Only nested asks for them.

// A fixed run of single-equation steps "solve eq[k] for var[k]", compiled once (a nested plan's
// run of assignments) and solved at every iterate of the loops around it.
class ClosedFormSequence {
 public:
  virtual ~ClosedFormSequence() = default;
  // Solves steps first, first + 1, ... in turn at the system's current inputs, stopping at the
  // first without a closed form: returns how many it solved (from first).
  virtual int solve(int first, double* x) = 0;
};

// Closed-form solves of one equation for one of its unknowns.
class ClosedForms {
 public:
  virtual ~ClosedForms() = default;
  // Solves equation eq for unknown var (writes x[var]) if a closed form is known; else false.
  virtual bool solve_one(int eq, int var, double* x) = 0;
  // The steps eq[k], var[k], k < n, compiled (the arrays are copied). The sequence belongs to
  // this system and is valid while Capabilities::structure stays the same.
  virtual std::unique_ptr<ClosedFormSequence> prepare(const int* eq, const int* var, int n) = 0;
  // True iff the closed form of eq for var is the equation's own definition of var, x[var] =
  // f(x), evaluated as residual eq evaluates it: right after the closed form has set x[var],
  // residual eq is then exactly zero, and stays so while the other unknowns it reads keep their
  // values. It may hold in one structure (Capabilities::structure: a mode of a hybrid model)
  // and not in another; it is asked for the current one. (A nested solve needs not evaluate
  // such rows in its final check when its plan proves those values final.) False when not known.
  virtual bool defines(int /*eq*/, int /*var*/) const { return false; }
};

// The liquid network of the unknowns, for plans that follow the liquid.
class FlowNetwork {
 public:
  virtual ~FlowNetwork() = default;
  // The graph in the system's current discrete mode (fill states move loop ends).
  virtual const FlowGraph& flow_graph() = 0;
};

struct Capabilities {
  ClosedForms* closed_forms = nullptr;    // nullptr: no closed forms
  FlowNetwork* flow_network = nullptr;    // nullptr: no flow graph
  // Names the structure the capabilities describe (the flow graph, the prepared sequences):
  // it changes whenever that does (a new discrete mode) and no two systems share one (drawn
  // from new_structure_number()). 0: not known; a user must then assume it changed.
  long structure = 0;
};

// A number never handed out before in this process (for Capabilities::structure).
long new_structure_number();

// A fixed set of rows compiled once (a nested plan's final check), evaluated at every solve:
// r[k] is residual rows[k] at x, the system's current inputs.
class PreparedRows {
 public:
  virtual ~PreparedRows() = default;
  virtual void evaluate(const double* x, double* r) = 0;
};

// The core: what every back end uses.
class AlgebraicSystem {
 public:
  virtual ~AlgebraicSystem() = default;
  virtual int size() const = 0;
  // Scaled residuals r(x), all of them.
  virtual void residual(const double* x, double* r) = 0;
  // Fixed structural pattern of dr/dx (the union over the model's discrete modes).
  virtual const SparsityPattern& sparsity() const = 0;
  // Exact dr/dx in the order of sparsity().col.
  virtual void jacobian(const double* x, double* values) = 0;
  virtual const std::vector<double>& variable_scales() const = 0;
  virtual const std::vector<double>& lower_bounds() const = 0;
  virtual const std::vector<double>& upper_bounds() const = 0;
  virtual std::string variable_name(int i) const = 0;
  virtual std::string equation_name(int i) const = 0;
  // Single-equation access, for single-variable methods: r_eq(x), and d r_eq / d x_var at x.
  virtual double residual_one(int eq, const double* x) = 0;
  virtual double derivative_one(int eq, int var, const double* x) = 0;
  // Residuals rows[k] into r[k], k < n: residual_one on each unless the system has better.
  virtual void residual_rows(const int* rows, int n, const double* x, double* r) {
    for (int k = 0; k < n; ++k) r[k] = residual_one(rows[k], x);
  }
  // rows[k], k < n, compiled for repeated evaluation (the arrays are copied), valid for this
  // system's lifetime; nullptr (the default) if the system has nothing better than residual_rows.
  virtual std::unique_ptr<PreparedRows> prepare_rows(const int* /*rows*/, int /*n*/) const { return nullptr; }
  // The optional capabilities this system offers now (none by default).
  virtual Capabilities capabilities() { return {}; }
};

}  // namespace lpesim::solvers
