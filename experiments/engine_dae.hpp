#pragma once
// The engine model as one semi-explicit DAE for SUNDIALS IDA: w = [y; x],
//   F_state = (y' - x[rate]) / scale_y = 0,   F_alg = r(x, y, t) = 0.
// Discrete changes are the hybrid model's (model/hybrid.hpp): its guards are IDA's root
// functions and its resets start each re-initialisation, as in the Euler loop.
#include <vector>

#include "experiments/engine_system.hpp"
#include "experiments/history.hpp"
#include "model/hybrid.hpp"
#include "solvers/backends/sparse_lu.hpp"
#include "solvers/nested/nested_solver.hpp"
#include "solvers/dae_system.hpp"

namespace lpesim::experiments {

class EngineDae final : public solvers::DaeSystem {
 public:
  // nested_reinit: after each event, hand IDACalcIC the nested plan's solution in the new
  // mode as its guess of the algebraic unknowns (else the values before the event).
  // y0 / x0: the initial states and unknowns at t0 (empty: the model's rest state and guess).
  EngineDae(const model::EngineModel& m, History& h, double t_end, bool nested_reinit, std::vector<double> y0 = {},
            std::vector<double> x0 = {}, double t0 = 0.0);

  std::vector<double> initial_w() const;
  double max_output_residual() const { return max_residual_; }
  int mode_changes() const { return mode_changes_; }
  int reinit_failures() const { return reinit_failures_; }

  int n_states() const override { return ns_; }
  int n_algebraic() const override { return nx_; }
  void residual(double t, const double* w, const double* wp, double* F) override;
  const solvers::SparsityPattern& jacobian_pattern() const override { return pattern_; }
  void jacobian(double t, const double* w, double cj, double* values) override;
  const std::vector<double>& scales() const override { return scales_; }
  int n_events() const override { return hybrid_.n_guards(); }
  void events(double t, const double* w, double* g) override;
  void on_event(double t, double* w) override;
  std::vector<double> breakpoints() const override { return breakpoints_; }
  void on_output(double t, const double* w) override;
  // By the implicit function theorem on g(t, y, x) = 0: x' = -g_x^-1 (g_t + g_y y'), g_t a
  // forward difference in t (the inputs' slopes after t), g_x and g_y exact.
  bool algebraic_rates(double t, const double* w, double* wp) override;

 private:
  void step_context(double t, const double* w);

  const model::EngineModel& m_;
  History& h_;
  EngineStepSystem sys_;
  int ns_, nx_;
  model::Mode mode_;
  std::vector<double> delayed_, scales_, breakpoints_, r_, jx_, jy_;
  std::vector<double> y0_, x0_;
  solvers::SparsityPattern pattern_;
  std::vector<int> slot_x_, slot_y_, slot_state_diag_, slot_state_rate_;
  model::Hybrid hybrid_;
  std::vector<model::EngineModel::HistoryColumn> cols_;
  bool nested_reinit_;
  solvers::nested::NestedSolver nested_;
  solvers::SparseJacobianLU rates_lu_;  // g_x, for algebraic_rates (built when first needed)
  int reinit_failures_ = 0;
  double max_residual_ = 0;
  int mode_changes_ = 0;
};

}  // namespace lpesim::experiments
