#pragma once
// The one scaling layer under every global adapter (newton, broyden, ptc, homotopy, kinsol*,
// ceres-*, nlopt-*, minpack-hybrj): the system seen in scaled unknowns z = x / variable_scales(),
// its residuals as the model scales them (already dimensionless, algebraic_system.hpp), dr/dz in
// the pattern's CSR order, and the bounds in scaled units, lz = lb / s, uz = ub / s (the
// scales are positive, so the order is kept). Every adapter starts from the guess put inside the
// bounds (start / to_z); the libraries with bounds (Ceres, NLopt) are handed lz, uz; the
// adapters' own iterations (newton, broyden, ptc, homotopy) project each trial point into them
// (project). So every back end solves the same problem: r(x) = 0 with lb <= x <= ub.
//
// Evaluations are cached on the exact bits of z (libraries often ask twice for the same point:
// Ceres for the residual and then the Jacobian at an accepted step; hybrj evaluates the start
// point the adapter checked), so the counters are the number of real model evaluations; a
// finite point that meets the tolerance is captured as a solution whatever a library then does.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "solvers/algebraic_solver.hpp"
#include "solvers/options.hpp"

namespace lpesim::solvers::scaled {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

// The library adapters' reasons quote norms to 3 significant digits.
inline std::string sci2(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2e", v);
  return buf;
}

inline bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// Options every adapter has (one declaration each).
inline OptionDoc tolerance_doc() {
  return real_option("tolerance", "1e-8", positive(),
                     "converged iff the max-norm of the scaled residual at the returned point is <= this "
                     "(checked by the adapter, whatever the method or library reports)");
}
inline OptionDoc max_iterations_doc() {
  return integer_option("max_iterations", "50", at_least(1), "cap on nonlinear iterations per solve");
}

class ScaledSystem {
 public:
  enum class Bind { Same, Rebuilt, Invalid };

  // Compares the system with the one bound last time (identity, pattern, scales, bounds: O(nnz)),
  // so that a different system of the same size (or a reallocated one at the same address)
  // never reuses factorizations of another. Rebuilt tells the adapter to rebuild its library
  // objects; Invalid comes with error().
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
    bounded_ = false;
    for (int j = 0; j < n; ++j) {
      if (static_cast<int>(lb.size()) == n && is_bound(lb[j])) lz_[j] = lb[j] / scales_[j], bounded_ = true;
      if (static_cast<int>(ub.size()) == n && is_bound(ub[j])) uz_[j] = ub[j] / scales_[j], bounded_ = true;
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
  int nnz() const { return pattern_.nnz(); }
  const SparsityPattern& pattern() const { return pattern_; }
  const std::vector<double>& scales() const { return scales_; }
  const std::vector<double>& lower_z() const { return lz_; }
  const std::vector<double>& upper_z() const { return uz_; }
  bool bounded() const { return bounded_; }

  // Starts one solve: resets the counters, the cache (the system's frozen inputs — time,
  // states, mode — have changed since the last solve even where z has not) and the captured
  // solution; tolerance is what counts as a solution for the capture.
  void reset_counters(double tolerance = 0.0) {
    nres = njac = 0;
    tol_ = tolerance;
    solved_ = false;
    have_r_ = have_j_ = false;
    t0_ = std::chrono::steady_clock::now();
  }

  // x in scaled unknowns, put inside the bounds (every start point); returns how many
  // components were outside and moved onto their bound.
  int to_z(const double* x, double* z) const {
    for (int j = 0; j < n_; ++j) z[j] = x[j] / scales_[j];
    return project(z);
  }
  void to_x(const double* z, double* x) const {
    for (int j = 0; j < n_; ++j) x[j] = z[j] * scales_[j];
  }
  // z moved onto the nearest point inside the bounds (componentwise; NaN is left as it is);
  // returns how many components it moved.
  int project(double* z) const {
    if (!bounded_) return 0;
    int moved = 0;
    for (int j = 0; j < n_; ++j) {
      if (z[j] < lz_[j]) z[j] = lz_[j], ++moved;
      if (z[j] > uz_[j]) z[j] = uz_[j], ++moved;
    }
    return moved;
  }

  // ---- the Newton-type adapters' calls: results into the caller's arrays -------------------
  // r(z) into r; false if any component is not finite.
  bool residual(const double* z, double* r) {
    evaluate(z, r);
    return r_finite_;
  }
  // As residual(), but a call at exactly the bits of the last evaluated z copies that result.
  bool residual_cached(const double* z, double* r) {
    if (have_r_ && same(z, r_at_)) {
      if (r != r_.data()) std::memcpy(r, r_.data(), sizeof(double) * n_);
      return r_finite_;
    }
    return residual(z, r);
  }
  // dr/dz in the order of pattern().col into values; false if any entry is not finite.
  bool jacobian(const double* z, double* values) {
    const double* j = jacobian(z);
    if (j != values) std::memcpy(values, jz_.data(), sizeof(double) * pattern_.nnz());
    return j != nullptr;
  }
  // Max-norm of r at z, reusing the last evaluation when it was at exactly these bits.
  double norm_at(const double* z) {
    if (!(have_r_ && same(z, r_at_))) evaluate(z, r_.data());
    return max_norm(r_.data(), n_);
  }

  // ---- the library adapters' calls: results in the layer's arrays --------------------------
  // Starts one solve (reset_counters) from x put inside the bounds, which the libraries require
  // of a start point, and evaluates it. start_finite() tells whether the residual there is finite.
  const double* start(const double* x, double tolerance) {
    reset_counters(tolerance);
    to_z(x, z0_.data());
    start_finite_ = residual(z0_.data()) != nullptr;
    return z0_.data();
  }
  bool start_finite() const { return start_finite_; }
  // r(z), or null if any component is not finite.
  const double* residual(const double* z) {
    if (!(have_r_ && same(z, r_at_))) evaluate(z, r_.data());
    return r_finite_ ? r_.data() : nullptr;
  }
  // dr/dz in the order of pattern().col, or null if not finite.
  const double* jacobian(const double* z) {
    if (!(have_j_ && same(z, j_at_))) {
      to_x(z, x_.data());
      sys_->jacobian(x_.data(), jx_.data());
      ++njac;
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

  // Writes the returned point to x (the captured solution if there is one, else z) and fills
  // converged, residual_norm, the counters and the wall time. The reason is the adapter's.
  // Returns the residual max-norm (NaN if not finite).
  double finish(const double* z, double* x, SolveReport& rep) {
    const double* zr = solved_ ? sol_.data() : z;
    const double* r = residual(zr);
    const double norm = r ? max_norm(r, n_) : std::numeric_limits<double>::quiet_NaN();
    to_x(zr, x);
    rep.converged = r != nullptr && norm <= tol_;
    rep.residual_norm = norm;
    rep.residual_evaluations = nres;
    rep.jacobian_evaluations = njac;
    rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    return norm;
  }

  // The common wording of a failure at the returned point, after the library's own words.
  std::string describe_failure(double norm, bool least_squares_stationary, const std::string& library) const {
    if (std::isnan(norm)) return "residual not finite at the returned point (" + library + ")";
    if (least_squares_stationary)
      return "stopped at a local minimum of |r|^2 with |r|max " + sci2(norm) + " > tolerance " + sci2(tol_) + " (" +
             library + ")";
    return library + "; |r|max " + sci2(norm) + " > tolerance " + sci2(tol_);
  }
  std::string describe_success(double norm, const std::string& library) const {
    return "|r|max " + sci2(norm) + " <= tolerance " + sci2(tol_) + " (" + library + ")";
  }

  int nres = 0, njac = 0;

 private:
  // r(z) into out (r_ or the caller's array), remembered as the last evaluation.
  void evaluate(const double* z, double* out) {
    to_x(z, x_.data());
    sys_->residual(x_.data(), out);
    ++nres;
    if (out != r_.data()) std::memcpy(r_.data(), out, sizeof(double) * n_);
    std::memcpy(r_at_.data(), z, sizeof(double) * n_);
    have_r_ = true;
    r_finite_ = all_finite(r_.data(), n_);
    if (r_finite_ && !solved_ && tol_ > 0 && max_norm(r_.data(), n_) <= tol_) {
      solved_ = true;
      std::memcpy(sol_.data(), z, sizeof(double) * n_);
    }
  }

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
    if (lb_x_.size() == static_cast<size_t>(n) && ub_x_.size() == static_cast<size_t>(n))
      for (int j = 0; j < n; ++j)
        if (lb_x_[j] > ub_x_[j]) return "lower bound above upper bound for " + sys_->variable_name(j);
    return {};
  }

  bool same(const double* z, const std::vector<double>& at) const {
    return std::memcmp(z, at.data(), sizeof(double) * n_) == 0;
  }

  AlgebraicSystem* sys_ = nullptr;
  bool valid_ = false, bounded_ = false;
  std::string error_;
  int n_ = 0;
  SparsityPattern pattern_;
  std::vector<double> scales_, lb_x_, ub_x_, lz_, uz_;
  std::vector<double> x_, r_, r_at_, jx_, jz_, j_at_, sol_, z0_;
  bool have_r_ = false, have_j_ = false, r_finite_ = false, j_finite_ = false;
  bool start_finite_ = false;
  double tol_ = 0.0;
  bool solved_ = false;
  std::chrono::steady_clock::time_point t0_;
};

// Fills the fields every Newton-type adapter fills the same way (they return their own last
// point, not a captured one). The adapter sets the iteration and linear solve counts and the reason.
inline void finish_report(ScaledSystem& P, const double* z, double* x, double tolerance,
                          std::chrono::steady_clock::time_point t0, SolveReport& rep) {
  const double norm = P.norm_at(z);
  P.to_x(z, x);
  rep.residual_norm = norm;
  rep.converged = norm <= tolerance;  // false for NaN
  rep.residual_evaluations = P.nres;
  rep.jacobian_evaluations = P.njac;
  rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The parts of a solve every library adapter shares: binding, the start point check and the
// early exits. Returns true if the report is already complete (invalid system, start point
// solved or not evaluable); otherwise the adapter runs its library from the returned z0.
inline bool begin_solve(ScaledSystem& P, AlgebraicSystem& system, double* x, double tolerance, SolveReport& rep,
                        bool& rebuilt, const double*& z0) {
  ScaledSystem::Bind b = P.bind(system);
  rebuilt = b == ScaledSystem::Bind::Rebuilt;
  if (b == ScaledSystem::Bind::Invalid) {
    rep = SolveReport{};
    rep.converged = false;
    rep.residual_norm = std::numeric_limits<double>::quiet_NaN();
    rep.conclude(Termination::InvalidInput, "invalid system: " + P.error());
    return true;
  }
  z0 = P.start(x, tolerance);
  if (P.solved()) {
    const double norm = P.finish(z0, x, rep);
    rep.conclude(Termination::NoConvergence,
                 "start point already within tolerance: " + P.describe_success(norm, "no iteration"));
    return true;
  }
  if (!P.start_finite()) {
    P.finish(z0, x, rep);
    rep.conclude(Termination::InvalidValue, "residual not finite at the start point");
    return true;
  }
  return false;
}

}  // namespace lpesim::solvers::scaled
