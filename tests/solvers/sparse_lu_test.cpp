// SparseJacobianLU (solvers/backends/sparse_lu.hpp), both methods, against Eigen's dense LU:
// random sparse systems that need off-diagonal pivots, a refactorisation after a change of
// values against a fresh factorisation, refactorisations with pivots gone bad and with a pivot
// gone to an exact zero (a mode change), and singular matrices, which are reported.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "solvers/backends/sparse_lu.hpp"

namespace lpesim::solvers::testing {
namespace {

using Method = SparseJacobianLU::Method;

// A CSR matrix with its values, and its dense copy.
struct Csr {
  SparsityPattern p;
  std::vector<double> v;
  Eigen::MatrixXd dense() const {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(p.rows, p.cols);
    for (int i = 0; i < p.rows; ++i)
      for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) A(i, p.col[k]) += v[k];
    return A;
  }
};

Csr from_dense(const Eigen::MatrixXd& A) {
  Csr c;
  c.p.rows = c.p.cols = static_cast<int>(A.rows());
  c.p.row_ptr.assign(1, 0);
  for (int i = 0; i < A.rows(); ++i) {
    for (int j = 0; j < A.cols(); ++j)
      if (A(i, j) != 0.0) c.p.col.push_back(j), c.v.push_back(A(i, j));
    c.p.row_ptr.push_back(static_cast<int>(c.p.col.size()));
  }
  return c;
}

// n x n, a diagonally dominant matrix with ~4 random off-diagonal entries a row, its rows
// then shuffled: nonsingular and well conditioned, but its diagonal mostly empty, so that the
// factorisation must pivot off the diagonal.
Csr random_sparse(int n, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> col(0, n - 1);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    double s = 0;
    for (int e = 0; e < 4; ++e) {
      const int j = col(g);
      if (j == i) continue;
      D(i, j) = u(g);
    }
    for (int j = 0; j < n; ++j) s += j == i ? 0.0 : std::abs(D(i, j));
    D(i, i) = (1.0 + s) * (u(g) < 0 ? -1.0 : 1.0);
  }
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), g);
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i) A.row(i) = D.row(perm[i]);
  return from_dense(A);
}

double rel_diff(const std::vector<double>& x, const Eigen::VectorXd& ref) {
  double e = 0, m = 0;
  for (int i = 0; i < ref.size(); ++i) e = std::max(e, std::abs(x[i] - ref[i])), m = std::max(m, std::abs(ref[i]));
  return e / m;
}

std::vector<double> solve(SparseJacobianLU& lu, const std::vector<double>& b) {
  std::vector<double> x(b.size());
  lu.solve(b.data(), x.data());
  return x;
}

class BothMethods : public ::testing::TestWithParam<Method> {};

TEST_P(BothMethods, RandomSparseSolveEqualsDenseSolve) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const Csr a = random_sparse(80, seed);
    SparseJacobianLU lu(GetParam());
    lu.build(a.p);
    std::string why;
    ASSERT_TRUE(lu.factorize(a.v.data(), why)) << why;
    std::vector<double> b(80);
    for (int i = 0; i < 80; ++i) b[i] = std::sin(1.0 + i);
    const Eigen::VectorXd ref = a.dense().partialPivLu().solve(Eigen::Map<const Eigen::VectorXd>(b.data(), 80));
    EXPECT_LT(rel_diff(solve(lu, b), ref), 1e-12) << "seed " << seed;
    // In place (b and x the same array), as the interface allows.
    std::vector<double> bx = b;
    lu.solve(bx.data(), bx.data());
    EXPECT_LT(rel_diff(bx, ref), 1e-12) << "seed " << seed;
  }
}

// A singular matrix, numerically (a row that is twice another) or structurally (an empty
// column), is a false factorize with a reason, not a crash, and the next good matrix factorises.
TEST_P(BothMethods, SingularMatrixIsReported) {
  Eigen::MatrixXd A(3, 3);
  A << 1, 2, 0, 2, 4, 0, 0, 1, 3;
  Csr s = from_dense(A);
  SparseJacobianLU lu(GetParam());
  lu.build(s.p);
  std::string why;
  EXPECT_FALSE(lu.factorize(s.v.data(), why));
  EXPECT_FALSE(why.empty());

  Eigen::MatrixXd B(3, 3);
  B << 1, 0, 0, 2, 0, 1, 0, 0, 3;  // column 1 empty
  Csr t = from_dense(B);
  SparseJacobianLU lu2(GetParam());
  lu2.build(t.p);
  why.clear();
  EXPECT_FALSE(lu2.factorize(t.v.data(), why));
  EXPECT_FALSE(why.empty());

  // The first pattern again with values that make it regular.
  std::vector<double> good = s.v;
  good[2] = 5.0;  // A(1,0) = 5: rows (1 2 0), (5 4 0), (0 1 3)
  why.clear();
  ASSERT_TRUE(lu.factorize(good.data(), why)) << why;
  Csr g = s;
  g.v = good;
  const std::vector<double> b = {1, 2, 3};
  const Eigen::VectorXd ref = g.dense().partialPivLu().solve(Eigen::Vector3d(1, 2, 3));
  EXPECT_LT(rel_diff(solve(lu, b), ref), 1e-14);

  // A non-finite entry is refused.
  good[0] = std::nan("");
  why.clear();
  EXPECT_FALSE(lu.factorize(good.data(), why));
  EXPECT_NE(why.find("not finite"), std::string::npos) << why;
}

INSTANTIATE_TEST_SUITE_P(SparseJacobianLU, BothMethods, ::testing::Values(Method::Klu, Method::Eigen),
                         [](const auto& i) { return i.param == Method::Klu ? std::string("klu") : std::string("eigen"); });

// KLU: the second factorisation of the same pattern with new values (same nonzeros) is a
// klu_refactor, and it solves as a fresh factorisation of those values does.
TEST(SparseJacobianLU, KluRefactorAfterValueChangeEqualsFreshFactor) {
  const Csr a = random_sparse(60, 11);
  Csr a2 = a;
  std::mt19937 g(3);
  std::uniform_real_distribution<double> u(0.8, 1.25);
  for (double& v : a2.v) v *= u(g);  // same nonzeros, new values (still dominant up to 25 %)
  SparseJacobianLU lu;
  lu.build(a.p);
  std::string why;
  ASSERT_TRUE(lu.factorize(a.v.data(), why)) << why;
  ASSERT_TRUE(lu.factorize(a2.v.data(), why)) << why;
  EXPECT_EQ(lu.counts().analyses, 1);
  EXPECT_EQ(lu.counts().fresh, 1);
  EXPECT_EQ(lu.counts().refactors, 1);
  SparseJacobianLU fresh;
  fresh.build(a2.p);
  ASSERT_TRUE(fresh.factorize(a2.v.data(), why)) << why;
  std::vector<double> b(60);
  for (int i = 0; i < 60; ++i) b[i] = std::cos(0.3 * i);
  const std::vector<double> xr = solve(lu, b), xf = solve(fresh, b);
  const Eigen::VectorXd ref = a2.dense().partialPivLu().solve(Eigen::Map<const Eigen::VectorXd>(b.data(), 60));
  EXPECT_LT(rel_diff(xr, ref), 1e-12);
  EXPECT_LT(rel_diff(xr, Eigen::Map<const Eigen::VectorXd>(xf.data(), 60)), 1e-12);
}

// Pivots chosen for one matrix that are poor for the next (same nonzeros): the refactorisation's
// pivot growth is caught and the matrix factorised afresh; and an old pivot that has become an
// exact zero (what a mode change does) gives a fresh factorisation without trying to refactor.
TEST(SparseJacobianLU, KluRedoesPoorOrZeroPivotsFresh) {
  Eigen::MatrixXd A(2, 2);
  A << 1, 0.5, 0.5, 1;  // pivots on the diagonal
  Csr a = from_dense(A);
  SparseJacobianLU lu;
  lu.build(a.p);
  std::string why;
  ASSERT_TRUE(lu.factorize(a.v.data(), why)) << why;
  Csr bad = a;
  bad.v = {1e-14, 1.0, 1.0, 1.0};  // (0,0) tiny: the old first pivot would grow U by 1e14
  ASSERT_TRUE(lu.factorize(bad.v.data(), why)) << why;
  EXPECT_EQ(lu.counts().rejected, 1);
  EXPECT_EQ(lu.counts().fresh, 2);
  const std::vector<double> b = {1.0, 2.0};
  const Eigen::VectorXd ref = bad.dense().partialPivLu().solve(Eigen::Vector2d(1, 2));
  EXPECT_LT(rel_diff(solve(lu, b), ref), 1e-14);

  Csr zero = a;
  zero.v = {0.0, 1.0, 1.0, 1.0};  // (0,0) exactly zero: a different nonzero set
  ASSERT_TRUE(lu.factorize(zero.v.data(), why)) << why;
  EXPECT_EQ(lu.counts().rejected, 1);  // not tried as a refactorisation
  EXPECT_EQ(lu.counts().fresh, 3);
  const Eigen::VectorXd refz = zero.dense().partialPivLu().solve(Eigen::Vector2d(1, 2));
  EXPECT_LT(rel_diff(solve(lu, b), refz), 1e-14);
}

// After a failed factorisation a solve gives non-finite values (which every caller checks),
// never the solution of an older matrix.
TEST(SparseJacobianLU, KluSolveAfterFailureIsNotFinite) {
  Eigen::MatrixXd A(2, 2);
  A << 2, 1, 1, 1;
  Csr a = from_dense(A);
  SparseJacobianLU lu;
  lu.build(a.p);
  std::string why;
  ASSERT_TRUE(lu.factorize(a.v.data(), why)) << why;
  const std::vector<double> sing = {1.0, 1.0, 1.0, 1.0};
  EXPECT_FALSE(lu.factorize(sing.data(), why));
  const std::vector<double> x = solve(lu, {1.0, 1.0});
  EXPECT_FALSE(std::isfinite(x[0]) && std::isfinite(x[1]));
}

}  // namespace
}  // namespace lpesim::solvers::testing
