// The IDA back end's own linear algebra: its KLU linear solver (one symbolic analysis per
// pattern, refactorisation on the old pivots while they are sound, fresh pivots where they are
// not) and the serial vector operations it compiles in place of Debian's unoptimised ones,
// checked against SUNDIALS' own serial implementation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "solvers/backends/ida.hpp"
#include "solvers/backends/sundials_handles.hpp"

using namespace lpesim::solvers;

namespace {

// w = [y, x1, x2]:  y' = x1,  0 = a(t) x1 + x2 - 1,  0 = x1 - x2,  a(t) = max(0, 1 - t) (+ 0 t),
// so x1 = x2 = 1 / (1 + a): y = ln 2 - ln(2 - t) up to t = 1, then y = ln 2 + (t - 1).
// KLU's first factorisation takes a (= 1) as the pivot of x1's column; for t >= 1 a is exactly
// 0, where a refactorisation on that pivot order meets a zero pivot and must choose anew.
// breaks: breakpoints (restarts) strictly inside (0, 1), where nothing happens.
class PivotDae : public DaeSystem {
 public:
  explicit PivotDae(std::vector<double> breaks = {}) : breaks_(std::move(breaks)), scales_(3, 1.0) {
    p_.rows = p_.cols = 3;
    p_.row_ptr = {0, 2, 4, 6};
    p_.col = {0, 1, 1, 2, 1, 2};
  }
  static double a(double t) { return std::max(0.0, 1.0 - t); }
  int n_states() const override { return 1; }
  int n_algebraic() const override { return 2; }
  void residual(double t, const double* w, const double* wp, double* F) override {
    F[0] = wp[0] - w[1];
    F[1] = a(t) * w[1] + w[2] - 1.0;
    F[2] = w[1] - w[2];
  }
  const SparsityPattern& jacobian_pattern() const override { return p_; }
  void jacobian(double t, const double*, double cj, double* v) override {
    const double vals[] = {cj, -1.0, a(t), 1.0, 1.0, -1.0};
    std::copy(std::begin(vals), std::end(vals), v);
  }
  const std::vector<double>& scales() const override { return scales_; }
  int n_events() const override { return 0; }
  void events(double, const double*, double*) override {}
  void on_event(double, double*) override {}
  std::vector<double> breakpoints() const override { return breaks_; }
  void on_output(double, const double*) override {}

 private:
  std::vector<double> breaks_;
  SparsityPattern p_;
  std::vector<double> scales_;
};

double exact_y(double t) { return t <= 1.0 ? std::log(2.0) - std::log(2.0 - t) : std::log(2.0) + (t - 1.0); }

OptionMap tight() {
  OptionMap o;
  o.set("rtol", "1e-8");
  o.set("atol", "1e-10");
  return o;
}

}  // namespace

// One analysis for the run, whatever the restarts; one factorisation with pivoting, whose
// pivot order the restarts keep while it stays sound; every Jacobian factored exactly once (on
// the old pivots, or afresh).
TEST(IdaKlu, OneSymbolicAnalysisPerPatternAcrossRestarts) {
  PivotDae dae({0.2, 0.4, 0.6});
  std::vector<double> w = {0.0, 0.0, 0.0};
  IdaWork work;
  const SolveReport r = integrate_ida(dae, 0.0, 0.9, 0.1, w, tight(), &work);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_NEAR(w[0], exact_y(0.9), 1e-6);
  EXPECT_EQ(r.reinitialisations, 3);
  EXPECT_EQ(work.consistent_ic, 4);
  EXPECT_EQ(work.symbolic_analyses, 1);
  // The restarts keep the pivot order (this system's pivots stay sound until t = 1).
  EXPECT_EQ(work.factorizations, 1);
  EXPECT_EQ(work.pivot_refreshes, 0);
  EXPECT_GT(work.refactorizations, 0);
  EXPECT_EQ(work.factorizations + work.refactorizations - work.pivot_refreshes, r.jacobian_evaluations);
  EXPECT_EQ(work.root_evaluations, 0);
}

// Past t = 1 the old pivot is exactly zero: the refactorisation is rejected and KLU chooses
// new pivots on the same analysis, and the integration goes on to the closed form.
TEST(IdaKlu, ZeroPivotOfTheOldOrderIsFactoredAfresh) {
  PivotDae dae;
  std::vector<double> w = {0.0, 0.0, 0.0};
  IdaWork work;
  const SolveReport r = integrate_ida(dae, 0.0, 1.5, 0.1, w, tight(), &work);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_NEAR(w[0], exact_y(1.5), 1e-6);
  EXPECT_NEAR(w[1], 1.0, 1e-8);
  EXPECT_EQ(work.symbolic_analyses, 1);
  EXPECT_GE(work.pivot_refreshes, 1);
  EXPECT_EQ(work.factorizations + work.refactorizations - work.pivot_refreshes, r.jacobian_evaluations);
}

TEST(IdaKlu, DenseLinearSolverCountsNoKluWork) {
  PivotDae dae;
  std::vector<double> w = {0.0, 0.0, 0.0};
  OptionMap o = tight();
  o.set("linear_solver", "dense");
  IdaWork work;
  const SolveReport r = integrate_ida(dae, 0.0, 1.5, 0.1, w, o, &work);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_NEAR(w[0], exact_y(1.5), 1e-6);
  EXPECT_EQ(work.symbolic_analyses + work.factorizations + work.refactorizations, 0);
  EXPECT_EQ(work.consistent_ic, 1);
}

TEST(IdaKlu, RateFloorOption) {
  PivotDae dae;
  std::vector<double> w = {0.0, 0.0, 0.0};
  OptionMap o = tight();
  o.set("rate_floor", "0");
  const SolveReport r = integrate_ida(dae, 0.0, 1.5, 0.1, w, o);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_NEAR(w[0], exact_y(1.5), 1e-6);
  o.set("rate_floor", "-1");
  EXPECT_THROW(integrate_ida(dae, 0.0, 1.5, 0.1, w, o), OptionError);
}

namespace {

namespace ss = lpesim::solvers::sundials;

// Two vectors of length n with random entries, one with the compiled operations, one SUNDIALS'.
struct VectorPair {
  ss::Vector mine, theirs;
};

class SerialOps : public ::testing::Test {
 protected:
  static constexpr sunindextype n = 203;  // the engine's DAE
  void SetUp() override { ctx_ = ss::make_context(); }
  // A vector with the compiled operations and an identical one with SUNDIALS' own.
  VectorPair random_pair() {
    VectorPair p{ss::new_serial_vector(n, ctx_), ss::Vector(N_VNew_Serial(n, ctx_))};
    std::uniform_real_distribution<double> u(-2.0, 2.0);
    for (sunindextype i = 0; i < n; ++i) NV_Ith_S(p.mine.get(), i) = NV_Ith_S(p.theirs.get(), i) = u(rng_);
    return p;
  }
  static void expect_same(N_Vector a, N_Vector b) {
    for (sunindextype i = 0; i < n; ++i)
      EXPECT_NEAR(NV_Ith_S(a, i), NV_Ith_S(b, i), 1e-14 * std::max(1.0, std::abs(NV_Ith_S(b, i)))) << "entry " << i;
  }
  ss::Context ctx_;
  std::mt19937 rng_{12};
};

}  // namespace

TEST_F(SerialOps, CompiledOperationsAgreeWithSundials) {
  VectorPair x = random_pair(), y = random_pair(), z = random_pair(), w = random_pair(), id = random_pair();
  for (sunindextype i = 0; i < n; ++i) {
    NV_Ith_S(w.mine.get(), i) = NV_Ith_S(w.theirs.get(), i) = std::abs(NV_Ith_S(w.theirs.get(), i)) + 0.1;
    NV_Ith_S(id.mine.get(), i) = NV_Ith_S(id.theirs.get(), i) = i % 3 == 0 ? 0.0 : 1.0;
  }
  // The compiled table is installed, and a clone (how IDA makes its work vectors) has it too.
  EXPECT_EQ(x.mine.get()->ops->nvlinearsum, &ss::serial_ops::linear_sum);
  ss::Vector clone(N_VClone(x.mine.get()));
  EXPECT_EQ(clone.get()->ops->nvlinearcombination, &ss::serial_ops::linear_combination);

  N_VLinearSum(0.7, x.mine, -1.3, y.mine, z.mine);
  N_VLinearSum_Serial(0.7, x.theirs, -1.3, y.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VLinearSum(2.0, z.mine, 1.0, y.mine, z.mine);  // z aliased
  N_VLinearSum_Serial(2.0, z.theirs, 1.0, y.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VScale(-0.25, x.mine, z.mine);
  N_VScale_Serial(-0.25, x.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VScale(1.0, y.mine, z.mine);
  N_VScale_Serial(1.0, y.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VProd(x.mine, y.mine, z.mine);
  N_VProd_Serial(x.theirs, y.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VDiv(x.mine, w.mine, z.mine);
  N_VDiv_Serial(x.theirs, w.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VAbs(x.mine, z.mine);
  N_VAbs_Serial(x.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VInv(w.mine, z.mine);
  N_VInv_Serial(w.theirs, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VAddConst(x.mine, 3.5, z.mine);
  N_VAddConst_Serial(x.theirs, 3.5, z.theirs);
  expect_same(z.mine, z.theirs);
  N_VConst(-1.5, z.mine);
  N_VConst_Serial(-1.5, z.theirs);
  expect_same(z.mine, z.theirs);

  auto near = [](double a, double b) { EXPECT_NEAR(a, b, 1e-13 * std::max(1.0, std::abs(b))); };
  near(N_VDotProd(x.mine, y.mine), N_VDotProd_Serial(x.theirs, y.theirs));
  near(N_VMaxNorm(x.mine), N_VMaxNorm_Serial(x.theirs));
  near(N_VMin(x.mine), N_VMin_Serial(x.theirs));
  near(N_VL1Norm(x.mine), N_VL1Norm_Serial(x.theirs));
  near(N_VWrmsNorm(x.mine, w.mine), N_VWrmsNorm_Serial(x.theirs, w.theirs));
  near(N_VWrmsNormMask(x.mine, w.mine, id.mine), N_VWrmsNormMask_Serial(x.theirs, w.theirs, id.theirs));
  near(N_VWL2Norm(x.mine, w.mine), N_VWL2Norm_Serial(x.theirs, w.theirs));
  near(N_VWSqrSumLocal(x.mine, w.mine), N_VWSqrSumLocal_Serial(x.theirs, w.theirs));
  near(N_VWSqrSumMaskLocal(x.mine, w.mine, id.mine), N_VWSqrSumMaskLocal_Serial(x.theirs, w.theirs, id.theirs));
}

// The fused and vector-array operations IDA's predictor, interpolation and corrector use
// (against SUNDIALS' serial ones, which the library only enables on request).
TEST_F(SerialOps, FusedOperationsAgreeWithSundials) {
  std::vector<VectorPair> X;
  for (int i = 0; i < 6; ++i) X.push_back(random_pair());
  VectorPair z = random_pair();
  auto mine = [&](int k) {
    std::vector<N_Vector> v;
    for (int i = 0; i < k; ++i) v.push_back(X[i].mine.get());
    return v;
  };
  auto theirs = [&](int k) {
    std::vector<N_Vector> v;
    for (int i = 0; i < k; ++i) v.push_back(X[i].theirs.get());
    return v;
  };
  double c[6] = {1.0, -0.5, 0.25, 2.0, -3.0, 0.125};
  for (int nv : {1, 2, 6}) {
    auto a = mine(nv), b = theirs(nv);
    ASSERT_EQ(N_VLinearCombination(nv, c, a.data(), z.mine), 0);
    ASSERT_EQ(N_VLinearCombination_Serial(nv, c, b.data(), z.theirs), 0);
    expect_same(z.mine, z.theirs);
  }
  // z = X[0] (IDA's predictor accumulates into phi[0]), with c[0] = 1 and c[0] != 1.
  for (double c0 : {1.0, 0.5}) {
    c[0] = c0;
    auto a = mine(4), b = theirs(4);
    ASSERT_EQ(N_VLinearCombination(4, c, a.data(), X[0].mine), 0);
    ASSERT_EQ(N_VLinearCombination_Serial(4, c, b.data(), X[0].theirs), 0);
    expect_same(X[0].mine, X[0].theirs);
  }
  {
    auto a = mine(3), b = theirs(3);
    std::vector<N_Vector> za = {X[3].mine, X[4].mine, X[5].mine}, zb = {X[3].theirs, X[4].theirs, X[5].theirs};
    ASSERT_EQ(N_VScaleAddMulti(3, c, z.mine, a.data(), za.data()), 0);
    ASSERT_EQ(N_VScaleAddMulti_Serial(3, c, z.theirs, b.data(), zb.data()), 0);
    for (int i = 0; i < 3; ++i) expect_same(za[i], zb[i]);
    ASSERT_EQ(N_VLinearSumVectorArray(3, 0.3, a.data(), -0.7, za.data(), za.data()), 0);
    ASSERT_EQ(N_VLinearSumVectorArray_Serial(3, 0.3, b.data(), -0.7, zb.data(), zb.data()), 0);
    for (int i = 0; i < 3; ++i) expect_same(za[i], zb[i]);
    ASSERT_EQ(N_VScaleVectorArray(3, c, a.data(), za.data()), 0);
    ASSERT_EQ(N_VScaleVectorArray_Serial(3, c, b.data(), zb.data()), 0);
    for (int i = 0; i < 3; ++i) expect_same(za[i], zb[i]);
    double dm[3], dt[3];
    ASSERT_EQ(N_VDotProdMulti(3, z.mine, a.data(), dm), 0);
    ASSERT_EQ(N_VDotProdMulti_Serial(3, z.theirs, b.data(), dt), 0);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(dm[i], dt[i], 1e-13 * std::max(1.0, std::abs(dt[i])));
    ASSERT_EQ(N_VConstVectorArray(3, 4.0, za.data()), 0);
    ASSERT_EQ(N_VConstVectorArray_Serial(3, 4.0, zb.data()), 0);
    for (int i = 0; i < 3; ++i) expect_same(za[i], zb[i]);
  }
}

// The linear combination in one pass over the elements gives, for every count of vectors IDA
// passes (1..6, and beyond), the same bits as the sum taken one vector at a time, also when z
// is one of the X (the pass loads an element of every X before storing it), and on a length
// that is odd (the last element outside the pairs).
TEST_F(SerialOps, LinearCombinationIsTheOrderedSumBitForBit) {
  const double c[8] = {1.0, -0.5, 0.25, 2.0, -3.0, 0.125, 0.7, -1.1};
  for (int nv = 1; nv <= 8; ++nv)
    for (int alias = -1; alias < std::min(nv, 6); ++alias) {
      std::vector<VectorPair> X;
      for (int i = 0; i < nv; ++i) X.push_back(random_pair());
      VectorPair z = random_pair();
      N_Vector target = alias < 0 ? z.mine.get() : X[alias].mine.get();
      std::vector<double> expected(n);
      for (sunindextype j = 0; j < n; ++j) {
        double s = c[0] * NV_Ith_S(X[0].mine.get(), j);
        for (int i = 1; i < nv; ++i) s += c[i] * NV_Ith_S(X[i].mine.get(), j);
        expected[j] = s;
      }
      std::vector<N_Vector> v;
      for (auto& p : X) v.push_back(p.mine.get());
      ASSERT_EQ(N_VLinearCombination(nv, const_cast<double*>(c), v.data(), target), 0);
      for (sunindextype j = 0; j < n; ++j)
        ASSERT_EQ(NV_Ith_S(target, j), expected[j]) << "nv " << nv << ", z = X[" << alias << "], entry " << j;
    }
}
