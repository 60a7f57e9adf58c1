#pragma once
// Adapters from the engine model to the solvers' interfaces (the only place that knows both):
// the algebraic system of one time step (states and time frozen), with exact Jacobians from
// the model's templated residuals evaluated on ceres::Jet, and the liquid network as the
// nested back end's FlowGraph.
#include <vector>

#include "model/engine_model.hpp"
#include "solvers/algebraic_system.hpp"
#include "solvers/nested/plan.hpp"

namespace lpesim::experiments {

class EngineStepSystem final : public solvers::AlgebraicSystem {
 public:
  explicit EngineStepSystem(const model::EngineModel& m);

  // The step's frozen inputs: states, time, mode, delayed values.
  void set_step(const double* y, double t, const model::Mode* mode, const double* delayed);
  const model::Context& context() const { return ctx_; }
  const double* states() const { return y_; }

  int size() const override { return n_; }
  void residual(const double* x, double* r) override { m_.residuals(x, y_, ctx_, r); }
  const solvers::SparsityPattern& sparsity() const override { return sp_; }
  void jacobian(const double* x, double* values) override;
  const std::vector<double>& variable_scales() const override { return scale_; }
  const std::vector<double>& lower_bounds() const override { return lo_; }
  const std::vector<double>& upper_bounds() const override { return hi_; }
  std::string variable_name(int i) const override { return m_.unknowns()[i].name; }
  std::string equation_name(int i) const override { return m_.equation_names()[i]; }
  double residual_one(int eq, const double* x) override { return m_.residual(eq, x, y_, ctx_); }
  double derivative_one(int eq, int var, const double* x) override;
  bool solve_one(int eq, int var, double* x) override { return m_.solve_for(eq, var, x, y_, ctx_); }
  int solve_sequence(const int* eq, const int* var, int n, double* x) override {
    return m_.solve_sequence(eq, var, n, x, y_, ctx_);
  }
  // Prepared sequences: the model's PreparedOps, kept here (one system per model user).
  int prepare_sequence(const int* eq, const int* var, int n) override;
  int solve_prepared(int handle, int first, const int* eq, const int* var, int n, double* x) override;
  void clear_prepared() override {
    ops_.clear();
    seq_.clear();
  }

  // d r / d y (states), in a CSR pattern over state columns: what an implicit integrator needs.
  const solvers::SparsityPattern& state_sparsity() const { return sp_y_; }
  void state_jacobian(const double* x, double* values);

  solvers::nested::FlowGraph flow_graph(const model::Mode& mode) const;

 private:
  const model::EngineModel& m_;
  int n_;
  const double* y_ = nullptr;
  model::Context ctx_;
  solvers::SparsityPattern sp_, sp_y_;
  std::vector<int> slot_, slot_y_;  // CSR position of each equation's k-th unknown / state
  std::vector<double> scale_, lo_, hi_;
  std::vector<model::PreparedOp> ops_;
  struct Prepared {
    const int *eq, *var;  // the arrays it was prepared from: a handle is only used for them
    int n, first_op;
  };
  std::vector<Prepared> seq_;
};

}  // namespace lpesim::experiments
