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
      nested_reinit_(nested_reinit) {
  for (auto& s : m.states()) scales_.push_back(s.scale);
  for (auto& v : m.unknowns()) scales_.push_back(v.scale);
  for (double b : m.breakpoints())
    if (b > t0 && b < t_end) breakpoints_.push_back(b);
  const auto& els = m.spec().elements;
  for (size_t e = 0; e < els.size(); ++e) {
    int st = m.find_state(els[e].name + ".fill");
    if (st >= 0) fills_.push_back({static_cast<int>(e), st});
    if (els[e].type == model::ElementType::Stabilizer) {
      const std::string& n = els[e].name;
      diaphragms_.push_back({static_cast<int>(e), m.find_state(n + ".x_m"), m.find_state(n + ".v_m_s"),
                             m.find_unknown(n + ".force_spring_N"), m.find_unknown(n + ".force_pressure_N"),
                             m.find_unknown(n + ".force_damping_N"), els[e].stabilizer.stroke_m});
    }
  }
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
  for (auto& d : diaphragms_)
    if (y[d.x] >= d.stroke) mode_.stop[d.elem] = +1;  // the spring holds it open at rest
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

void EngineDae::events(double t, const double* w, double* g) {
  const double* x = w + ns_;
  size_t j = 0;
  for (auto& f : fills_) g[j++] = mode_.filled[f.elem] ? -1.0 : 1.0 - w[f.state];
  for (auto& d : diaphragms_) {
    const int8_t s = mode_.stop[d.elem];
    const double F = x[d.Fs] - x[d.Fp] - x[d.Fd];
    g[j++] = s ? 1.0 : w[d.x] / d.stroke;             // reaches the closed stop
    g[j++] = s ? 1.0 : (d.stroke - w[d.x]) / d.stroke; // reaches the open stop
    g[j++] = s ? s * F / (x[d.Fp] + 1.0) : 1.0;       // held stop released: net force reverses
  }
}

void EngineDae::on_event(double t, double* w) {
  double* x = w + ns_;
  const model::Mode before = mode_;
  for (auto& f : fills_)
    if (w[f.state] >= 1.0 - 1e-9) w[f.state] = 1.0;
  // The re-initialised unknowns move the diaphragm forces, so a stop may have to be released
  // (or taken) at once: were it left held with its force already reversed, the release root
  // would start negative and no sign change would ever be seen. Until the mode settles.
  // A held stop is released once its net force no longer pushes into it: at the release root
  // that force is zero to rounding (so "reversed" means <= a hair above zero), and a diaphragm
  // released by this event is not taken again by it.
  std::vector<uint8_t> released(diaphragms_.size(), 0);
  for (int pass = 0; pass < 4; ++pass) {
    const model::Mode prev = mode_;
    for (size_t i = 0; i < diaphragms_.size(); ++i) {
      const auto& d = diaphragms_[i];
      int8_t& s = mode_.stop[d.elem];
      const double F = x[d.Fs] - x[d.Fp] - x[d.Fd];
      if (s) {
        if (s * F <= 1e-9 * (std::abs(x[d.Fp]) + 1.0)) { s = 0; released[i] = 1; }
        continue;
      }
      if (released[i]) continue;
      if (w[d.x] <= 1e-12 * d.stroke && F <= 0) { s = -1; w[d.x] = 0; w[d.v] = 0; }
      if (w[d.x] >= d.stroke * (1 - 1e-12) && F >= 0) { s = +1; w[d.x] = d.stroke; w[d.v] = 0; }
    }
    m_.update_mode(w, mode_);
    if (mode_ == prev) break;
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
