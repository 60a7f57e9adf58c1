#include "experiments/engine_dae.hpp"

#include <algorithm>
#include <cmath>

#include "solvers/algebraic_solver.hpp"

namespace lpesim::experiments {

EngineDae::EngineDae(const model::EngineModel& m, History& h, double t_end, bool nested_reinit, std::vector<double> y0,
                     std::vector<double> x0, double t0)
    : m_(m), h_(h), sys_(m), ns_(m.n_states()), nx_(m.n_unknowns()),
      delayed_(m.delay_sources().size(), 0.0), r_(m.n_unknowns()),
      y0_(y0.empty() ? m.initial_states() : std::move(y0)), x0_(x0.empty() ? m.initial_unknowns() : std::move(x0)),
      hybrid_(m),
      nested_reinit_(nested_reinit) {
  for (auto& s : m.states()) scales_.push_back(s.scale);
  for (auto& v : m.unknowns()) scales_.push_back(v.scale);
  // [controller]: the sample at t0, then IDA stops at every later one (a time event whose
  // reset, Hybrid::sample, on_event applies).
  hybrid_.sample(t0, y0_.data());
  for (double b : m.breakpoints())
    if (b > t0 && b < t_end) breakpoints_.push_back(b);
  for (double b : hybrid_.sample_times(y0_.data(), t0, t_end)) breakpoints_.push_back(b);
  std::sort(breakpoints_.begin(), breakpoints_.end());
  // Pattern over w = [y; x]: state rows touch y_k (through y') and their rate unknown;
  // algebraic rows touch the states and unknowns of their equation.
  const auto& sx = sys_.sparsity();
  const auto& sy = sys_.state_sparsity();
  pattern_.rows = pattern_.cols = ns_ + nx_;
  pattern_.row_ptr.assign(1, 0);
  const auto& rate = m.state_rate_var();
  for (int k = 0; k < ns_; ++k) {
    int a = k, b = ns_ + rate[k];
    slot_state_diag_.push_back(static_cast<int>(pattern_.col.size()) + (a < b ? 0 : 1));
    slot_state_rate_.push_back(static_cast<int>(pattern_.col.size()) + (a < b ? 1 : 0));
    pattern_.col.push_back(std::min(a, b));
    pattern_.col.push_back(std::max(a, b));
    pattern_.row_ptr.push_back(static_cast<int>(pattern_.col.size()));
  }
  slot_y_.resize(sy.nnz());
  slot_x_.resize(sx.nnz());
  for (int i = 0; i < nx_; ++i) {
    for (int k = sy.row_ptr[i]; k < sy.row_ptr[i + 1]; ++k) {  // state columns come first
      slot_y_[k] = static_cast<int>(pattern_.col.size());
      pattern_.col.push_back(sy.col[k]);
    }
    for (int k = sx.row_ptr[i]; k < sx.row_ptr[i + 1]; ++k) {
      slot_x_[k] = static_cast<int>(pattern_.col.size());
      pattern_.col.push_back(ns_ + sx.col[k]);
    }
    pattern_.row_ptr.push_back(static_cast<int>(pattern_.col.size()));
  }
  jx_.resize(sx.nnz());
  jy_.resize(sy.nnz());
  cols_ = m.history_columns();
  h_.columns = {"t_s"};
  for (auto& c : cols_) h_.columns.push_back(c.name);
  h_.data.clear();
  const std::vector<double>& y = y0_;
  m.update_mode(y.data(), mode_);
  hybrid_.initial_stops(y.data(), mode_);
}

std::vector<double> EngineDae::initial_w() const {
  std::vector<double> w = y0_;
  w.insert(w.end(), x0_.begin(), x0_.end());
  return w;
}

void EngineDae::step_context(double t, const double* w) {
  sys_.set_step(w, t, &mode_, delayed_.data());
}

void EngineDae::residual(double t, const double* w, const double* wp, double* F) {
  step_context(t, w);
  const double* x = w + ns_;
  const auto& rate = m_.state_rate_var();
  for (int k = 0; k < ns_; ++k) F[k] = (wp[k] - x[rate[k]]) / scales_[k];
  sys_.residual(x, F + ns_);
}

void EngineDae::jacobian(double t, const double* w, double cj, double* values) {
  step_context(t, w);
  const double* x = w + ns_;
  for (int k = 0; k < ns_; ++k) {
    values[slot_state_diag_[k]] = cj / scales_[k];
    values[slot_state_rate_[k]] = -1.0 / scales_[k];
  }
  sys_.jacobian(x, jx_.data());
  sys_.state_jacobian(x, jy_.data());
  for (size_t k = 0; k < jx_.size(); ++k) values[slot_x_[k]] = jx_[k];
  for (size_t k = 0; k < jy_.size(); ++k) values[slot_y_[k]] = jy_[k];
}

bool EngineDae::algebraic_rates(double t, const double* w, double* wp) {
  const double* x = w + ns_;
  // g_t: the residual's change with time alone (the inputs' schedules), forward, over a step
  // far below any input's time scale and far above the residual's rounding.
  const double dt = 1e-7 * std::max(1.0, std::abs(t));
  std::vector<double> rhs(nx_);
  step_context(t + dt, w);
  sys_.residual(x, r_.data());
  step_context(t, w);
  sys_.residual(x, rhs.data());
  sys_.jacobian(x, jx_.data());
  sys_.state_jacobian(x, jy_.data());
  const auto& sy = sys_.state_sparsity();
  for (int i = 0; i < nx_; ++i) {
    double s = (r_[i] - rhs[i]) / dt;
    for (int k = sy.row_ptr[i]; k < sy.row_ptr[i + 1]; ++k) s += jy_[k] * wp[sy.col[k]];
    rhs[i] = -s;
  }
  if (rates_lu_.size() != nx_) rates_lu_.build(sys_.sparsity());
  std::string why;
  if (!rates_lu_.factorize(jx_.data(), why)) return false;
  rates_lu_.solve(rhs.data(), rhs.data());
  for (double v : rhs)
    if (!std::isfinite(v)) return false;
  std::copy(rhs.begin(), rhs.end(), wp + ns_);
  return true;
}

void EngineDae::events(double t, const double* w, double* g) { hybrid_.guards(w, w + ns_, mode_, g); }

void EngineDae::on_event(double t, double* w) {
  double* x = w + ns_;
  const model::Mode before = mode_;
  hybrid_.sample(t, w);  // [controller]: a sample instant (a breakpoint); IDACalcIC follows
  // The resets of the guards that crossed, then the unknowns of the new mode; these move the
  // diaphragm forces, so a stop may have to be released (or taken) at once: were it left held
  // with its force already reversed, its release guard would start negative and never cross.
  // Until the mode settles, as the Euler loop does.
  for (int pass = 0; pass < 4; ++pass) {
    const bool full = m_.update_mode(w, mode_);  // a fill root may land exactly on 1
    if (!hybrid_.reset(w, x, mode_) && !full) break;
    if (nested_reinit_) {
      std::vector<double> guess(x, x + nx_);
      step_context(t, w);
      if (nested_.solve(sys_, guess.data()).converged) std::copy(guess.begin(), guess.end(), x);
      else ++reinit_failures_;
    }
  }
  if (!(mode_ == before)) ++mode_changes_;
}

void EngineDae::on_output(double t, const double* w) {
  step_context(t, w);
  const double* x = w + ns_;
  sys_.residual(x, r_.data());
  max_residual_ = std::max(max_residual_, solvers::max_norm(r_.data(), nx_));
  h_.data.push_back(t);
  for (auto& c : cols_) h_.data.push_back(c.var >= 0 ? x[c.var] : w[c.state]);
}

}  // namespace lpesim::experiments
