#pragma once
// Small AlgebraicSystems with known answers for the library back ends' tests (ceres-*, nlopt-*,
// minpack-hybrj): residual and Jacobian written by hand, sparsity given explicitly.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "solvers/algebraic_solver.hpp"
#include "solvers/algebraic_system.hpp"
#include "solvers/backends/backends.hpp"
#include "solvers/registry.hpp"

namespace lpesim::solvers::testing {

// A system from two lambdas: r(x) and the dense Jacobian J(x) (row-major n x n); the sparsity is
// taken as the given pattern, and jacobian() gathers the dense values into it.
class LambdaSystem : public AlgebraicSystem {
 public:
  using Residual = std::function<void(const double*, double*)>;
  using Dense = std::function<void(const double*, double*)>;

  LambdaSystem(int n, Residual r, Dense J, SparsityPattern p) : n_(n), r_(std::move(r)), J_(std::move(J)), p_(std::move(p)) {
    scales_.assign(n, 1.0);
    lb_.assign(n, -std::numeric_limits<double>::infinity());
    ub_.assign(n, std::numeric_limits<double>::infinity());
    dense_.assign(static_cast<size_t>(n) * n, 0.0);
    seen_min.assign(n, std::numeric_limits<double>::infinity());
    seen_max.assign(n, -std::numeric_limits<double>::infinity());
  }

  int size() const override { return n_; }
  void residual(const double* x, double* r) override {
    ++residual_calls;
    for (int i = 0; i < n_; ++i) {
      seen_min[i] = std::min(seen_min[i], x[i]);
      seen_max[i] = std::max(seen_max[i], x[i]);
    }
    r_(x, r);
  }
  const SparsityPattern& sparsity() const override { return p_; }
  void jacobian(const double* x, double* values) override {
    ++jacobian_calls;
    J_(x, dense_.data());
    for (int i = 0; i < n_; ++i)
      for (int k = p_.row_ptr[i]; k < p_.row_ptr[i + 1]; ++k) values[k] = dense_[static_cast<size_t>(i) * n_ + p_.col[k]];
  }
  const std::vector<double>& variable_scales() const override { return scales_; }
  const std::vector<double>& lower_bounds() const override { return lb_; }
  const std::vector<double>& upper_bounds() const override { return ub_; }
  std::string variable_name(int i) const override { return "x" + std::to_string(i); }
  std::string equation_name(int i) const override { return "r" + std::to_string(i); }
  double residual_one(int eq, const double* x) override {
    std::vector<double> r(n_);
    r_(x, r.data());
    return r[eq];
  }
  double derivative_one(int eq, int var, const double* x) override {
    J_(x, dense_.data());
    return dense_[static_cast<size_t>(eq) * n_ + var];
  }

  std::vector<double> scales_, lb_, ub_;
  int residual_calls = 0, jacobian_calls = 0;
  std::vector<double> seen_min, seen_max;  // range of every x the residual was evaluated at

 private:
  int n_;
  Residual r_;
  Dense J_;
  SparsityPattern p_;
  std::vector<double> dense_;
};

inline SparsityPattern dense_pattern(int n) {
  SparsityPattern p;
  p.rows = p.cols = n;
  p.row_ptr.push_back(0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) p.col.push_back(j);
    p.row_ptr.push_back(static_cast<int>(p.col.size()));
  }
  return p;
}

inline SparsityPattern tridiagonal_pattern(int n) {
  SparsityPattern p;
  p.rows = p.cols = n;
  p.row_ptr.push_back(0);
  for (int i = 0; i < n; ++i) {
    for (int j = std::max(0, i - 1); j <= std::min(n - 1, i + 1); ++j) p.col.push_back(j);
    p.row_ptr.push_back(static_cast<int>(p.col.size()));
  }
  return p;
}

// Rosenbrock as a system: r = (10 (x1 - x0^2), 1 - x0); root (1, 1); start (-1.2, 1).
inline LambdaSystem rosenbrock() {
  return LambdaSystem(
      2,
      [](const double* x, double* r) {
        r[0] = 10.0 * (x[1] - x[0] * x[0]);
        r[1] = 1.0 - x[0];
      },
      [](const double* x, double* J) {
        J[0] = -20.0 * x[0];
        J[1] = 10.0;
        J[2] = -1.0;
        J[3] = 0.0;
      },
      dense_pattern(2));
}

// Broyden tridiagonal: r_i = (3 - 2 x_i) x_i - x_{i-1} - 2 x_{i+1} + 1, x_{-1} = x_n = 0; start -1.
inline LambdaSystem broyden_tridiagonal(int n) {
  return LambdaSystem(
      n,
      [n](const double* x, double* r) {
        for (int i = 0; i < n; ++i) {
          double xm = i > 0 ? x[i - 1] : 0.0, xp = i < n - 1 ? x[i + 1] : 0.0;
          r[i] = (3.0 - 2.0 * x[i]) * x[i] - xm - 2.0 * xp + 1.0;
        }
      },
      [n](const double* x, double* J) {
        std::fill(J, J + n * n, 0.0);
        for (int i = 0; i < n; ++i) {
          J[i * n + i] = 3.0 - 4.0 * x[i];
          if (i > 0) J[i * n + i - 1] = -1.0;
          if (i < n - 1) J[i * n + i + 1] = -2.0;
        }
      },
      tridiagonal_pattern(n));
}

// x^2 + 1 = 0: no real root; |r|^2 has its minimum 1 at x = 0.
inline LambdaSystem no_real_root() {
  return LambdaSystem(
      1, [](const double* x, double* r) { r[0] = x[0] * x[0] + 1.0; },
      [](const double* x, double* J) { J[0] = 2.0 * x[0]; }, dense_pattern(1));
}

// x0 + x1 = 1, x0 + x1 = 2: inconsistent, singular; least-squares residual 0.5 each.
inline LambdaSystem inconsistent_linear() {
  return LambdaSystem(
      2,
      [](const double* x, double* r) {
        r[0] = x[0] + x[1] - 1.0;
        r[1] = x[0] + x[1] - 2.0;
      },
      [](const double*, double* J) {
        J[0] = J[1] = J[2] = J[3] = 1.0;
      },
      dense_pattern(2));
}

// Badly scaled physical unknowns (a pressure ~1e6, a flow ~1e-3), scaled residuals:
// r0 = x0 / 1e6 * x1 / 1e-3 - 2, r1 = x0 / 1e6 - x1 / 1e-3 + 1; root x0 = 1e6, x1 = 2e-3.
inline LambdaSystem badly_scaled() {
  LambdaSystem s(
      2,
      [](const double* x, double* r) {
        double a = x[0] / 1e6, b = x[1] / 1e-3;
        r[0] = a * b - 2.0;
        r[1] = a - b + 1.0;
      },
      [](const double* x, double* J) {
        double a = x[0] / 1e6, b = x[1] / 1e-3;
        J[0] = b / 1e6;
        J[1] = a / 1e-3;
        J[2] = 1.0 / 1e6;
        J[3] = -1.0 / 1e-3;
      },
      dense_pattern(2));
  s.scales_ = {1e6, 1e-3};
  return s;
}

// sqrt(x) - 0.1 = 0 from x = 4: the full Newton step lands at x < 0, where the residual is NaN.
inline LambdaSystem sqrt_domain() {
  return LambdaSystem(
      1, [](const double* x, double* r) { r[0] = std::sqrt(x[0]) - 0.1; },
      [](const double* x, double* J) { J[0] = 0.5 / std::sqrt(x[0]); }, dense_pattern(1));
}

// x^2 - 4 = 0 with bounds [1, 2.2]: only the root +2 is admissible; from x = 1 the Newton step
// (to 2.5) leaves the box. (A lower bound of 0 would make x = 0, where J = 0, a trap.)
inline LambdaSystem bounded_square() {
  LambdaSystem s(
      1, [](const double* x, double* r) { r[0] = x[0] * x[0] - 4.0; },
      [](const double* x, double* J) { J[0] = 2.0 * x[0]; }, dense_pattern(1));
  s.lb_ = {1.0};
  s.ub_ = {2.2};
  return s;
}

// Reference root by damped dense Newton (small n only), to compare the back ends against.
inline std::vector<double> reference_root(LambdaSystem& s, std::vector<double> x) {
  const int n = s.size();
  const SparsityPattern& p = s.sparsity();
  std::vector<double> r(n), vals(p.nnz()), A(static_cast<size_t>(n) * n), d(n);
  for (int it = 0; it < 100; ++it) {
    s.residual(x.data(), r.data());
    double m = 0.0;
    for (double v : r) m = std::max(m, std::abs(v));
    if (m < 1e-14) break;
    s.jacobian(x.data(), vals.data());
    std::fill(A.begin(), A.end(), 0.0);
    for (int i = 0; i < n; ++i)
      for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) A[static_cast<size_t>(i) * n + p.col[k]] = vals[k];
    for (int i = 0; i < n; ++i) d[i] = -r[i];
    for (int c = 0; c < n; ++c) {  // Gaussian elimination with partial pivoting
      int piv = c;
      for (int i = c + 1; i < n; ++i)
        if (std::abs(A[i * n + c]) > std::abs(A[piv * n + c])) piv = i;
      for (int j = 0; j < n; ++j) std::swap(A[c * n + j], A[piv * n + j]);
      std::swap(d[c], d[piv]);
      for (int i = c + 1; i < n; ++i) {
        double f = A[i * n + c] / A[c * n + c];
        for (int j = c; j < n; ++j) A[i * n + j] -= f * A[c * n + j];
        d[i] -= f * d[c];
      }
    }
    for (int i = n - 1; i >= 0; --i) {
      for (int j = i + 1; j < n; ++j) d[i] -= A[i * n + j] * d[j];
      d[i] /= A[i * n + i];
    }
    for (int i = 0; i < n; ++i) x[i] += d[i];
  }
  return x;
}

// OptionMap({{"k", "v"}}) is ambiguous with the copy constructor when there is one pair.
inline OptionMap options_of(std::map<std::string, std::string> kv) { return OptionMap(std::move(kv)); }

// The back end `name` from a list such as ceres_backends(), built from options.
inline std::unique_ptr<AlgebraicSolver> make_solver(const std::vector<BackendInfo>& list, const std::string& name,
                                                    const OptionMap& opts = OptionMap()) {
  for (const BackendInfo& b : list)
    if (b.name == name) return b.make(opts);
  return nullptr;
}

inline const BackendInfo* find_in(const std::vector<BackendInfo>& list, const std::string& name) {
  for (const BackendInfo& b : list)
    if (b.name == name) return &b;
  return nullptr;
}

// LS_VERBOSE=1 prints every report, to see what each method does on each problem.
inline void note(const AlgebraicSolver& solver, const SolveReport& rep) {
  if (std::getenv("LS_VERBOSE")) std::printf("  %s: %s\n", solver.name().c_str(), rep.brief().c_str());
}

inline bool listed(const std::string& name) {
  for (const BackendInfo& b : algebraic_backends())
    if (b.name == name) return b.kind == BackendKind::Algebraic;
  return false;
}

// Solves from x0 and checks the report claims convergence, the point is `root` within `within`,
// and the report is consistent with what the system saw.
inline SolveReport expect_root(AlgebraicSolver& solver, LambdaSystem& s, std::vector<double> x, const std::vector<double>& root,
                               double within = 1e-6) {
  int r0 = s.residual_calls, j0 = s.jacobian_calls;
  SolveReport rep = solver.solve(s, x.data());
  note(solver, rep);
  EXPECT_TRUE(rep.converged) << solver.name() << ": " << rep.brief();
  EXPECT_LE(rep.residual_norm, 1e-8) << rep.brief();
  for (size_t i = 0; i < root.size(); ++i)
    EXPECT_NEAR(x[i], root[i], within * std::max(1.0, std::abs(root[i]))) << solver.name() << " x" << i << ": " << rep.brief();
  EXPECT_EQ(rep.residual_evaluations, s.residual_calls - r0) << rep.brief();
  EXPECT_EQ(rep.jacobian_evaluations, s.jacobian_calls - j0) << rep.brief();
  EXPECT_GT(rep.iterations, 0) << rep.brief();
  EXPECT_GE(rep.wall_time_s, 0.0);
  EXPECT_FALSE(rep.reason.empty());
  return rep;
}

// A system with no root: the report must say so (not claim a wrong root) without throwing.
inline SolveReport expect_no_root(AlgebraicSolver& solver, LambdaSystem& s, std::vector<double> x) {
  SolveReport rep;
  EXPECT_NO_THROW(rep = solver.solve(s, x.data()));
  note(solver, rep);
  EXPECT_FALSE(rep.converged) << solver.name() << ": " << rep.brief();
  EXPECT_FALSE(rep.residual_norm <= 1e-8) << rep.brief();
  EXPECT_FALSE(rep.reason.empty());
  return rep;
}

// Started at Rosenbrock's root, a solve takes no iteration: one residual, no Jacobian.
inline void expect_warm_start_at_root_costs_one_residual(AlgebraicSolver& solver) {
  auto s = rosenbrock();
  std::vector<double> x = {1.0, 1.0};
  SolveReport rep = solver.solve(s, x.data());
  note(solver, rep);
  EXPECT_TRUE(rep.converged) << rep.brief();
  EXPECT_EQ(rep.iterations, 0);
  EXPECT_EQ(rep.residual_evaluations, 1);
  EXPECT_EQ(rep.jacobian_evaluations, 0);
}

// One instance on systems of different sizes in turn, then a time-step-like warm start (the
// root moved by 0.1 %); returns that last solve's report for the caller's iteration bound.
inline SolveReport expect_reuse_across_systems(AlgebraicSolver& solver) {
  auto a = rosenbrock();
  auto b = broyden_tridiagonal(10);
  std::vector<double> xb0(10, -1.0);
  std::vector<double> rootb = reference_root(b, xb0);
  expect_root(solver, a, {-1.2, 1.0}, {1.0, 1.0});
  expect_root(solver, b, xb0, rootb);
  expect_root(solver, a, {-1.2, 1.0}, {1.0, 1.0});
  std::vector<double> x = rootb;
  for (double& v : x) v *= 1.001;
  return expect_root(solver, b, x, rootb);
}

}  // namespace lpesim::solvers::testing
