// SparseJacobianLU (KLU and Eigen) on the engine's own Jacobian, in the scaled unknowns the back
// ends use (dr/dz = J diag(scales)), against Eigen's dense LU: at the design point and at the
// initial state (lines partly filled, another mode, other exact zeros in the union pattern), one
// object refactorising or factorising afresh as the nonzeros change.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "experiments/engine_system.hpp"
#include "solvers/backends/sparse_lu.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;

namespace {

struct Scaled {
  std::vector<double> v;  // dr/dz in the pattern's CSR order
  Eigen::MatrixXd dense;
};

Scaled scaled_jacobian(experiments::EngineStepSystem& sys, const std::vector<double>& x) {
  const auto& sp = sys.sparsity();
  Scaled s;
  s.v.assign(sp.nnz(), 0.0);
  sys.jacobian(x.data(), s.v.data());
  s.dense = Eigen::MatrixXd::Zero(sp.rows, sp.cols);
  for (int i = 0; i < sp.rows; ++i)
    for (int k = sp.row_ptr[i]; k < sp.row_ptr[i + 1]; ++k) {
      s.v[k] *= sys.variable_scales()[sp.col[k]];
      s.dense(i, sp.col[k]) += s.v[k];
    }
  return s;
}

double rel_diff(const std::vector<double>& x, const Eigen::VectorXd& ref) {
  double e = 0, m = 0;
  for (int i = 0; i < ref.size(); ++i) e = std::max(e, std::abs(x[i] - ref[i])), m = std::max(m, std::abs(ref[i]));
  return e / m;
}

void check_method(solvers::SparseJacobianLU::Method method) {
  const auto& m = lpesim::testing::reference_model();
  experiments::EngineStepSystem sys(m);
  std::vector<double> delayed(m.delay_sources().size(), 0.0);
  solvers::SparseJacobianLU lu(method);
  lu.build(sys.sparsity());
  const int n = sys.size();
  struct Point {
    std::string name;
    std::vector<double> y, x;
    double t;
  };
  const std::vector<Point> points = {{"design", m.design_states(), m.design_unknowns(), m.design_time()},
                                     {"initial", m.initial_states(), m.initial_unknowns(), 0.0},
                                     {"design again", m.design_states(), m.design_unknowns(), m.design_time()}};
  for (const auto& p : points) {
    model::Mode mode = m.mode_from_states(p.y.data());
    sys.set_step(p.y.data(), p.t, &mode, delayed.data());
    const Scaled J = scaled_jacobian(sys, p.x);
    Eigen::FullPivLU<Eigen::MatrixXd> dense(J.dense);
    if (!dense.isInvertible()) {
      std::string why;
      EXPECT_FALSE(lu.factorize(J.v.data(), why)) << p.name << ": a singular Jacobian factorised";
      continue;
    }
    std::string why;
    ASSERT_TRUE(lu.factorize(J.v.data(), why)) << p.name << ": " << why;
    // Two right-hand sides: the residual at the point (what a Newton step solves) and a smooth one.
    std::vector<double> r(n), b2(n);
    sys.residual(p.x.data(), r.data());
    for (int i = 0; i < n; ++i) b2[i] = std::sin(0.7 * i) + 2.0;
    for (const auto* b : {&r, &b2}) {
      std::vector<double> x(n);
      lu.solve(b->data(), x.data());
      const Eigen::VectorXd ref = J.dense.partialPivLu().solve(Eigen::Map<const Eigen::VectorXd>(b->data(), n));
      EXPECT_LT(rel_diff(x, ref), 1e-12) << p.name;
      // And the backward error: |J x - b| relative to |J| |x| + |b|, as a stable LU leaves it.
      const Eigen::VectorXd xv = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
      const Eigen::VectorXd res = J.dense * xv - Eigen::Map<const Eigen::VectorXd>(b->data(), n);
      const double scale = J.dense.cwiseAbs().rowwise().sum().maxCoeff() * xv.cwiseAbs().maxCoeff() +
                           Eigen::Map<const Eigen::VectorXd>(b->data(), n).cwiseAbs().maxCoeff();
      EXPECT_LT(res.cwiseAbs().maxCoeff() / scale, 1e-14) << p.name;
    }
  }
  EXPECT_EQ(lu.counts().analyses, 1);
}

TEST(SparseLUEngine, KluSolvesTheEngineJacobianAsDenseLUDoes) { check_method(solvers::SparseJacobianLU::Method::Klu); }
TEST(SparseLUEngine, EigenSolvesTheEngineJacobianAsDenseLUDoes) { check_method(solvers::SparseJacobianLU::Method::Eigen); }

}  // namespace
