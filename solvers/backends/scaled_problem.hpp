#pragma once
// Plumbing shared by the library adapters (ceres-*, nlopt-*, minpack-hybrj): the system seen in
// scaled unknowns z = x / variable_scales(), evaluations cached on the exact bits of z, the
// common convergence test, and the common part of the report.
//
// Libraries often ask twice for the same point (Ceres asks for the residual and then the
// Jacobian at an accepted step; hybrj evaluates the start point we already checked), so the
// cache makes the counters the number of real model evaluations.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "solvers/algebraic_solver.hpp"
#include "solvers/options.hpp"

namespace lpesim::solvers::lsq {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2e", v);
  return buf;
}

// Options every adapter has; the default of max_iterations and its meaning differ by library.
inline OptionDoc tolerance_doc() {
  return {"tolerance", "1e-8",
          "converged iff the max-norm of the scaled residual at the returned point is <= this "
          "(checked by the adapter, whatever the library reports)"};
}

class ScaledProblem {
 public:
  enum class Bind { Same, Rebuilt, Invalid };

  // Compares the system with the one bound last time (identity, pattern, scales, bounds: O(nnz)).
  // Rebuilt tells the adapter to rebuild its library objects; Invalid comes with error().
  Bind bind(AlgebraicSystem& s) {
    const SparsityPattern& p = s.sparsity();
    const std::vector<double>& sc = s.variable_scales();
    const std::vector<double>& lb = s.lower_bounds();
    const std::vector<double>& ub = s.upper_bounds();
    if (valid_ && &s == sys_ && n_ == s.size() && p.row_ptr == pattern_.row_ptr && p.col == pattern_.col &&
        sc == scales_ && lb == lb_x_ && ub == ub_x_)
      return Bind::Same;

    valid_ = false;
    sys_ = &s;
    n_ = s.size();
    pattern_ = p;
    scales_ = sc;
    lb_x_ = lb;
    ub_x_ = ub;
    error_ = validate();
    if (!error_.empty()) return Bind::Invalid;

    const int n = n_;
    lz_.assign(n, -kInf);
    uz_.assign(n, kInf);
    // Bounds are optional in practice: an empty vector means none, and so does a kNoBound
    // marker or an infinity (is_bound), which become the infinities every library here reads
    // as "unbounded" (and which bounded() and Ceres' SetParameter*Bound calls skip).
    for (int j = 0; j < n; ++j) {
      if (static_cast<int>(lb.size()) == n && is_bound(lb[j])) lz_[j] = lb[j] / scales_[j];
      if (static_cast<int>(ub.size()) == n && is_bound(ub[j])) uz_[j] = ub[j] / scales_[j];
    }
    x_.assign(n, 0.0);
    r_.assign(n, 0.0);
    r_at_.assign(n, 0.0);
    jx_.assign(pattern_.nnz(), 0.0);
    jz_.assign(pattern_.nnz(), 0.0);
    j_at_.assign(n, 0.0);
    sol_.assign(n, 0.0);
    z0_.assign(n, 0.0);
    have_r_ = have_j_ = false;
    valid_ = true;
    return Bind::Rebuilt;
  }

  const std::string& error() const { return error_; }
  int n() const { return n_; }
  const SparsityPattern& pattern() const { return pattern_; }
  const std::vector<double>& lower_z() const { return lz_; }
  const std::vector<double>& upper_z() const { return uz_; }
  bool bounded() const {
    for (int j = 0; j < n_; ++j)
      if (std::isfinite(lz_[j]) || std::isfinite(uz_[j])) return true;
    return false;
  }

  // Starts one solve: resets counters and the captured solution, converts the guess to z
  // (clamped into the bounds, which the libraries require of a start point) and evaluates it.
  // Returns the start point; start_finite() tells whether the residual there is finite.
  const double* start(const double* x, double tolerance) {
    tol_ = tolerance;
    nres_ = njac_ = 0;
    solved_ = false;
    // The cached evaluations belong to the last solve: the system's frozen inputs (time, states,
    // mode) have changed since, even where z has not (a steady state).
    have_r_ = have_j_ = false;
    t0_ = std::chrono::steady_clock::now();
    for (int j = 0; j < n_; ++j) {
      double z = x[j] / scales_[j];
      if (z < lz_[j]) z = lz_[j];
      if (z > uz_[j]) z = uz_[j];
      z0_[j] = z;
    }
    start_finite_ = residual(z0_.data()) != nullptr;
    return z0_.data();
  }
  bool start_finite() const { return start_finite_; }

  // r(z), or null if any component is not finite. A finite point that meets the tolerance is
  // captured: it is a solution whatever the library then does with it.
  const double* residual(const double* z) {
    if (!(have_r_ && same(z, r_at_))) {
      to_x(z);
      sys_->residual(x_.data(), r_.data());
      ++nres_;
      std::memcpy(r_at_.data(), z, sizeof(double) * n_);
      have_r_ = true;
      r_finite_ = all_finite(r_.data(), n_);
      if (r_finite_ && !solved_ && max_norm(r_.data(), n_) <= tol_) {
        solved_ = true;
        std::memcpy(sol_.data(), z, sizeof(double) * n_);
      }
    }
    return r_finite_ ? r_.data() : nullptr;
  }

  // dr/dz in the order of pattern().col, or null if not finite.
  const double* jacobian(const double* z) {
    if (!(have_j_ && same(z, j_at_))) {
      to_x(z);
      sys_->jacobian(x_.data(), jx_.data());
      ++njac_;
      const std::vector<int>& col = pattern_.col;
      for (int k = 0; k < pattern_.nnz(); ++k) jz_[k] = jx_[k] * scales_[col[k]];
      std::memcpy(j_at_.data(), z, sizeof(double) * n_);
      have_j_ = true;
      j_finite_ = all_finite(jz_.data(), pattern_.nnz());
    }
    return j_finite_ ? jz_.data() : nullptr;
  }

  bool solved() const { return solved_; }
  bool is_solution(const double* z) const { return solved_ && same(z, sol_); }

  // Writes the returned point to x (the captured solution if there is one, else the library's
  // point z) and fills converged, residual_norm, the counters and the wall time. The reason is
  // the adapter's. Returns the residual max-norm (NaN if not finite).
  double finish(const double* z, double* x, SolveReport& rep) {
    const double* zr = solved_ ? sol_.data() : z;
    const double* r = residual(zr);
    double norm = r ? max_norm(r, n_) : std::numeric_limits<double>::quiet_NaN();
    for (int j = 0; j < n_; ++j) x[j] = zr[j] * scales_[j];
    rep.converged = r != nullptr && norm <= tol_;
    rep.residual_norm = norm;
    rep.residual_evaluations = nres_;
    rep.jacobian_evaluations = njac_;
    rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    return norm;
  }

  // The common wording of a failure at the returned point, after the library's own words.
  std::string describe_failure(double norm, bool least_squares_stationary, const std::string& library) const {
    if (std::isnan(norm)) return "residual not finite at the returned point (" + library + ")";
    if (least_squares_stationary)
      return "stopped at a local minimum of |r|^2 with |r|max " + sci(norm) + " > tolerance " + sci(tol_) + " (" +
             library + ")";
    return library + "; |r|max " + sci(norm) + " > tolerance " + sci(tol_);
  }

  std::string describe_success(double norm, const std::string& library) const {
    return "|r|max " + sci(norm) + " <= tolerance " + sci(tol_) + " (" + library + ")";
  }

 private:
  std::string validate() const {
    const SparsityPattern& p = pattern_;
    const int n = n_;
    if (n <= 0) return "empty system";
    if (std::string e = p.problem(n); !e.empty()) return e;
    if (static_cast<int>(scales_.size()) != n) return "variable_scales has the wrong size";
    for (double s : scales_)
      if (!(s > 0.0) || !std::isfinite(s)) return "variable_scales must be positive and finite";
    if (lb_x_.size() == static_cast<size_t>(n) && ub_x_.size() == static_cast<size_t>(n))
      for (int j = 0; j < n; ++j)
        if (lb_x_[j] > ub_x_[j]) return "lower bound above upper bound for " + sys_->variable_name(j);
    return {};
  }

  void to_x(const double* z) {
    for (int j = 0; j < n_; ++j) x_[j] = z[j] * scales_[j];
  }
  bool same(const double* z, const std::vector<double>& at) const {
    return std::memcmp(z, at.data(), sizeof(double) * n_) == 0;
  }
  static bool all_finite(const double* v, int n) {
    for (int i = 0; i < n; ++i)
      if (!std::isfinite(v[i])) return false;
    return true;
  }

  AlgebraicSystem* sys_ = nullptr;
  bool valid_ = false;
  std::string error_;
  int n_ = 0;
  SparsityPattern pattern_;
  std::vector<double> scales_, lb_x_, ub_x_, lz_, uz_;
  std::vector<double> x_, r_, r_at_, jx_, jz_, j_at_, sol_, z0_;
  bool have_r_ = false, have_j_ = false, r_finite_ = false, j_finite_ = false;
  bool start_finite_ = false;
  double tol_ = 1e-8;
  bool solved_ = false;
  int nres_ = 0, njac_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

// The parts of a solve every adapter shares: binding, the start point check and the early
// exits. Returns true if the report is already complete (invalid system, start point solved or
// not evaluable); otherwise the adapter runs its library from the returned z0.
inline bool begin_solve(ScaledProblem& P, AlgebraicSystem& system, double* x, double tolerance, SolveReport& rep,
                        bool& rebuilt, const double*& z0) {
  ScaledProblem::Bind b = P.bind(system);
  rebuilt = b == ScaledProblem::Bind::Rebuilt;
  if (b == ScaledProblem::Bind::Invalid) {
    rep = SolveReport{};
    rep.converged = false;
    rep.residual_norm = std::numeric_limits<double>::quiet_NaN();
    rep.conclude(Termination::InvalidInput, "invalid system: " + P.error());
    return true;
  }
  z0 = P.start(x, tolerance);
  if (P.solved()) {
    double norm = P.finish(z0, x, rep);
    rep.conclude(Termination::NoConvergence, "start point already within tolerance: " + P.describe_success(norm, "no iteration"));
    return true;
  }
  if (!P.start_finite()) {
    P.finish(z0, x, rep);
    rep.conclude(Termination::InvalidValue, "residual not finite at the start point");
    return true;
  }
  return false;
}

}  // namespace lpesim::solvers::lsq
