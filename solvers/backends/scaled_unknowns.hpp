#pragma once
// Plumbing shared by the Newton-type adapters (newton, broyden, kinsol*): the system seen in
// scaled unknowns z = x / variable_scales(), dr/dz in the pattern's CSR order, the model
// evaluation counters, and a one-entry cache of the last residual so that the final report does
// not pay for an evaluation the solver already made.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "solvers/algebraic_solver.hpp"
#include "solvers/options.hpp"

namespace lpesim::solvers::nwt {

inline std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

inline bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

inline OptionDoc tolerance_doc() {
  return {"tolerance", "1e-8",
          "converged iff the max-norm of the scaled residual at the returned point is <= this "
          "(checked by the adapter, whatever the method or library reports)"};
}
inline OptionDoc max_iterations_doc() {
  return {"max_iterations", "50", "cap on nonlinear iterations per solve"};
}

class ScaledUnknowns {
 public:
  enum class Bind { Same, Rebuilt, Invalid };

  // O(nnz) comparison with the system bound last time, so that a different system of the same
  // size (or a reallocated one at the same address) never reuses factorizations of another.
  Bind bind(AlgebraicSystem& s) {
    const SparsityPattern& p = s.sparsity();
    const std::vector<double>& sc = s.variable_scales();
    if (valid_ && &s == sys_ && s.size() == n_ && p.row_ptr == pattern_.row_ptr && p.col == pattern_.col &&
        sc == scales_) {
      return Bind::Same;
    }
    valid_ = false;
    sys_ = &s;
    n_ = s.size();
    pattern_ = p;
    scales_ = sc;
    error_ = validate();
    if (!error_.empty()) return Bind::Invalid;
    x_.assign(n_, 0.0);
    r_cache_.assign(n_, 0.0);
    z_cache_.assign(n_, 0.0);
    have_cache_ = false;
    valid_ = true;
    return Bind::Rebuilt;
  }

  const std::string& error() const { return error_; }
  int n() const { return n_; }
  int nnz() const { return pattern_.nnz(); }
  const SparsityPattern& pattern() const { return pattern_; }
  const std::vector<double>& scales() const { return scales_; }

  void reset_counters() {
    nres = njac = 0;
    have_cache_ = false;
  }

  void to_z(const double* x, double* z) const {
    for (int j = 0; j < n_; ++j) z[j] = x[j] / scales_[j];
  }
  void to_x(const double* z, double* x) const {
    for (int j = 0; j < n_; ++j) x[j] = z[j] * scales_[j];
  }

  // r(z) into r; false if any component is not finite.
  bool residual(const double* z, double* r) {
    to_x(z, x_.data());
    sys_->residual(x_.data(), r);
    ++nres;
    std::memcpy(z_cache_.data(), z, sizeof(double) * n_);
    std::memcpy(r_cache_.data(), r, sizeof(double) * n_);
    have_cache_ = true;
    return all_finite(r, n_);
  }

  // As residual(), but a call at exactly the bits of the last evaluated z copies that result
  // instead of evaluating again (libraries often re-evaluate the start point the adapter checked).
  bool residual_cached(const double* z, double* r) {
    if (have_cache_ && std::memcmp(z, z_cache_.data(), sizeof(double) * n_) == 0) {
      if (r != r_cache_.data()) std::memcpy(r, r_cache_.data(), sizeof(double) * n_);
      return all_finite(r, n_);
    }
    return residual(z, r);
  }

  // dr/dz in the order of pattern().col; false if any entry is not finite.
  bool jacobian(const double* z, double* values) {
    to_x(z, x_.data());
    sys_->jacobian(x_.data(), values);
    ++njac;
    const std::vector<int>& col = pattern_.col;
    const int nz = pattern_.nnz();
    for (int k = 0; k < nz; ++k) values[k] *= scales_[col[k]];
    return all_finite(values, nz);
  }

  // Max-norm of r at z, reusing the last evaluation when it was at exactly these bits.
  double norm_at(const double* z) {
    if (!(have_cache_ && std::memcmp(z, z_cache_.data(), sizeof(double) * n_) == 0)) {
      std::vector<double>& r = scratch_;
      r.resize(n_);
      residual(z, r.data());
    }
    return max_norm(r_cache_.data(), n_);
  }

  int nres = 0, njac = 0;

 private:
  std::string validate() const {
    const SparsityPattern& p = pattern_;
    const int n = n_;
    if (n <= 0) return "empty system";
    if (std::string e = p.problem(n); !e.empty()) return e;
    std::vector<int> seen(n, -1);
    for (int i = 0; i < n; ++i)
      for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) {
        if (seen[p.col[k]] == i)
          return "sparsity pattern: entry (" + std::to_string(i) + ", " + std::to_string(p.col[k]) + ") listed twice";
        seen[p.col[k]] = i;
      }
    if (static_cast<int>(scales_.size()) != n) return "variable_scales has the wrong size";
    for (double s : scales_)
      if (!(s > 0.0) || !std::isfinite(s)) return "variable_scales must be positive and finite";
    return {};
  }

  AlgebraicSystem* sys_ = nullptr;
  bool valid_ = false;
  std::string error_;
  int n_ = 0;
  SparsityPattern pattern_;
  std::vector<double> scales_, x_, r_cache_, z_cache_, scratch_;
  bool have_cache_ = false;
};

// Fills the fields every adapter fills the same way. The adapter sets the iteration and linear
// solve counts and the reason.
inline void finish_report(ScaledUnknowns& P, const double* z, double* x, double tolerance,
                          std::chrono::steady_clock::time_point t0, SolveReport& rep) {
  double norm = P.norm_at(z);
  P.to_x(z, x);
  rep.residual_norm = norm;
  rep.converged = norm <= tolerance;  // false for NaN
  rep.residual_evaluations = P.nres;
  rep.jacobian_evaluations = P.njac;
  rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace lpesim::solvers::nwt
