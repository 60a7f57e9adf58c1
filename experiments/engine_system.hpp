#pragma once
// Adapters from the engine model to the solvers' interfaces (the only place that knows both):
// the algebraic system of one time step (states and time frozen), with exact Jacobians from
// the model's templated residuals evaluated on ceres::Jet; its optional capabilities are the
// model's closed-form solves (compiled into prepared ops) and the liquid network as a
// FlowGraph, in the current mode (a new mode is a new Capabilities::structure).
#include <memory>
#include <vector>

#include "model/engine_model.hpp"
#include "solvers/algebraic_system.hpp"
#include "solvers/flow_graph.hpp"

namespace lpesim::experiments {

class EngineStepSystem final : public solvers::AlgebraicSystem,
                               public solvers::ClosedForms,
                               public solvers::FlowNetwork {
 public:
  explicit EngineStepSystem(const model::EngineModel& m);

  // The step's frozen inputs: states, time, mode, delayed values.
  void set_step(const double* y, double t, const model::Mode* mode, const double* delayed);
  const model::Context& context() const { return ctx_; }
  const double* states() const { return y_; }
  const model::EngineModel& model() const { return m_; }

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
  void residual_rows(const int* rows, int n, const double* x, double* r) override {
    m_.residual_rows(rows, n, x, y_, ctx_, r);
  }
  // The model's RowSet of the rows (EngineModel::prepare_rows), evaluated at the current step.
  std::unique_ptr<solvers::PreparedRows> prepare_rows(const int* rows, int n) const override;
  double derivative_one(int eq, int var, const double* x) override;
  // Both capabilities, once a step is set; the structure changes with the mode's contents.
  solvers::Capabilities capabilities() override;
  // ClosedForms: the model's closed forms; a sequence is the model's PreparedOps for its steps.
  bool solve_one(int eq, int var, double* x) override { return m_.solve_for(eq, var, x, y_, ctx_); }
  std::unique_ptr<solvers::ClosedFormSequence> prepare(const int* eq, const int* var, int n) override;
  bool defines(int eq, int var) const override { return m_.defines(eq, var, ctx_.mode); }
  // FlowNetwork: the liquid network in the current mode.
  const solvers::FlowGraph& flow_graph() override;

  // d r / d y (states), in a CSR pattern over state columns: what an implicit integrator needs.
  const solvers::SparsityPattern& state_sparsity() const { return sp_y_; }
  void state_jacobian(const double* x, double* values);
  // The same two Jacobians by the original evaluation (one width-14 Jet per equation, seeded
  // by a linear search): the reference the narrow-Jet ones above are tested against.
  void jacobian_reference(const double* x, double* values);
  void state_jacobian_reference(const double* x, double* values);

  solvers::FlowGraph flow_graph(const model::Mode& mode) const;

 private:
  const model::EngineModel& m_;
  int n_;
  const double* y_ = nullptr;
  model::Context ctx_;
  solvers::SparsityPattern sp_, sp_y_;
  std::vector<int> slot_, slot_y_;  // CSR position of each equation's k-th unknown / state
  std::vector<double> scale_, lo_, hi_;
  // Equations by Jet width: unknowns 2, 4, 8, kMaxEqVars; states 2, kMaxEqStates.
  std::vector<int> by_width_[4], by_width_y_[2];
  // Direction of each unknown / state in the equation being differentiated (-1: none); all -1
  // between evaluations.
  std::vector<int> dir_x_, dir_y_;
  // The rows whose partials hold while the mode does (EngineModel::constant_partials), with
  // their entries from the mode's first evaluation; the other rows, by Jet width, are
  // evaluated at every call. About 110 of RE-400's 180 rows (linear drops, balances,
  // definitions by a constant factor) are kept.
  struct KeptPartials {
    model::Mode mode;
    bool valid = false;
    std::vector<double> values;   // the kept rows' entries; 0.0 in every other row
    std::vector<int> by_width[4];  // the rows still evaluated, as by_width_ (or by_width_y_)
  };
  KeptPartials kept_x_, kept_y_;
  // Refills kept (for the unknowns, or for the states) in the current mode, at x.
  void keep_partials(const double* x, bool states);
  // jacobian (states = false) or state_jacobian: the kept rows, then the others by Jets.
  void kept_jacobian(bool states, const double* x, double* values);
  // Adds the Jet partials of the rows by_width[w] (by_width_ or by_width_y_ shaped) to values.
  void jacobian_groups(const std::vector<int>* by_width, bool states, const double* x, double* values);
  template <int N>
  void jacobian_group(const std::vector<int>& eqs_w, const double* x, double* values);
  template <int N>
  void state_jacobian_group(const std::vector<int>& eqs_w, const double* x, double* values);
  // The mode the structure number stands for, and its flow graph (built when first asked).
  model::Mode structure_mode_;
  long structure_ = 0;
  solvers::FlowGraph graph_;
  bool have_graph_ = false;
};

}  // namespace lpesim::experiments
