// The linearly implicit pair ros23 (solvers/integrators/rosenbrock.hpp) on problems with known
// solutions: second order when the step halves (with the differenced J and T it is used with),
// its error estimate of order 3, a time-dependent right-hand side (T matters), and a stiff
// problem where an explicit pair's step would be 400x beyond its stability boundary.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "solvers/integrators/rosenbrock.hpp"

using namespace lpesim::solvers;

namespace {

struct FixedRun {
  double error = 0, max_estimate = 0;
  int evaluations = 0;
};

// n fixed ros23 steps of f on [0, t_end] from y0 (one state), J and T differenced every step.
FixedRun fixed_steps(const StageRhs& f, double y0, double t_end, int n, double (*exact)(double)) {
  std::vector<std::vector<double>> k(3, std::vector<double>(1));
  std::vector<double> J, T, work, jw;
  double y = y0, t = 0, h = t_end / n;
  FixedRun r;
  const double typical = 1.0;
  f(0, t, &y, k[0].data());
  for (int i = 0; i < n; ++i) {
    int ev = 0;
    EXPECT_TRUE(difference_jacobian(f, 3, 1, t, &y, k[0].data(), &typical, 1e-7, 1.0, J, T, jw, &ev));
    r.evaluations += ev;
    double y1, err;
    EXPECT_EQ(rosenbrock23_step(f, 1, t, h, &y, J, T, k, &y1, &err, work), -1);
    r.max_estimate = std::max(r.max_estimate, std::fabs(err));
    y = y1;
    t += h;
    k[0] = k[2];  // FSAL: the last stage is f(t + h, y_new)
  }
  r.error = std::fabs(y - exact(t_end));
  return r;
}

// Nonlinear and time-dependent: y' = -y^2 t, y(0) = 1  =>  y = 2 / (2 + t^2).
const StageRhs kNonlinear = [](int, double t, const double* y, double* f) {
  f[0] = -y[0] * y[0] * t;
  return true;
};
double nonlinear_exact(double t) { return 2.0 / (2.0 + t * t); }

// Stiff, Prothero-Robinson: y' = -1000 (y - cos t) - sin t, y(0) = 1  =>  y = cos t.
const StageRhs kStiff = [](int, double t, const double* y, double* f) {
  f[0] = -1000.0 * (y[0] - std::cos(t)) - std::sin(t);
  return true;
};
double stiff_exact(double t) { return std::cos(t); }

}  // namespace

TEST(Rosenbrock, Ros23ConvergesAtOrderTwoAndItsEstimateAtOrderThree) {
  const ButcherTableau* tab = find_tableau("ros23");
  ASSERT_NE(tab, nullptr);
  EXPECT_TRUE(tab->linearly_implicit);
  EXPECT_EQ(tab->stages, 3);
  EXPECT_TRUE(tab->fsal);
  const FixedRun a = fixed_steps(kNonlinear, 1.0, 1.0, 20, nonlinear_exact);
  const FixedRun b = fixed_steps(kNonlinear, 1.0, 1.0, 40, nonlinear_exact);
  EXPECT_NEAR(std::log2(a.error / b.error), 2.0, 0.4) << a.error << ", " << b.error;
  EXPECT_NEAR(std::log2(a.max_estimate / b.max_estimate), 3.0, 0.4);
  // The differences: one evaluation per state and one for T, at every step.
  EXPECT_EQ(a.evaluations, 20 * 2);
}

TEST(Rosenbrock, Ros23StaysAccurateFarBeyondAnExplicitPairsStabilityBoundary) {
  // h = 0.1: h |lambda| = 100, 40x BS32's boundary of 2.51; ros23 is L-stable.
  const FixedRun r = fixed_steps(kStiff, 1.0, 1.0, 10, stiff_exact);
  EXPECT_LT(r.error, 1e-3);  // 3.9e-4 (second order on a solution that varies like cos t)
  // The explicit pair at the same step blows up.
  const ButcherTableau& bs = bogacki_shampine_32();
  std::vector<std::vector<double>> k(bs.stages, std::vector<double>(1));
  std::vector<double> work;
  double y = 1.0, t = 0;
  kStiff(0, t, &y, k[0].data());
  for (int i = 0; i < 10; ++i) {
    double y1, err;
    rk_step(bs, kStiff, 1, t, 0.1, &y, k, &y1, &err, work);
    y = y1;
    t += 0.1;
    k[0] = k[bs.stages - 1];
  }
  EXPECT_GT(std::fabs(y - stiff_exact(1.0)), 1.0);
}

TEST(Rosenbrock, AFailedEvaluationIsReportedNotUsed) {
  // Forward differences refused (a state at the edge of what f accepts): the backward one is used.
  const StageRhs edge = [](int, double, const double* y, double* f) {
    if (y[0] > 1.0) return false;
    f[0] = -y[0];
    return true;
  };
  std::vector<double> J, T, w;
  const double y = 1.0, f0 = -1.0, typical = 1.0;
  int ev = 0;
  ASSERT_TRUE(difference_jacobian(edge, 3, 1, 0.0, &y, &f0, &typical, 1e-6, 1.0, J, T, w, &ev));
  EXPECT_NEAR(J[0], -1.0, 1e-6);
  EXPECT_EQ(ev, 3);  // forward refused, backward, then T
  // Nothing accepted: false.
  const StageRhs never = [](int, double, const double*, double*) { return false; };
  EXPECT_FALSE(difference_jacobian(never, 3, 1, 0.0, &y, &f0, &typical, 1e-6, 1.0, J, T, w, &ev));
  // A stage that fails is named by its index.
  std::vector<std::vector<double>> k(3, std::vector<double>(1, f0));
  double y1, err;
  const StageRhs stage1_fails = [](int i, double, const double* yy, double* f) {
    f[0] = -yy[0];
    return i != 1;
  };
  J.assign(1, -1.0);
  T.assign(1, 0.0);
  EXPECT_EQ(rosenbrock23_step(stage1_fails, 1, 0.0, 0.1, &y, J, T, k, &y1, &err, w), 1);
  // W = 1 - h d J singular (h d J = 1): -2.
  const double d = 1.0 / (2.0 + std::sqrt(2.0));
  J.assign(1, 1.0 / (0.1 * d));
  EXPECT_EQ(rosenbrock23_step(kNonlinear, 1, 0.0, 0.1, &y, J, T, k, &y1, &err, w), -2);
}

// W's solves on J's nonzero columns only (columns, as the engine passes them: f reads 2 of its
// 4 states) give the step the full LU gives, to rounding; and a singular W is found there too.
TEST(Rosenbrock, TheSolvesOnJsNonzeroColumnsEqualTheFullSolves) {
  // y0' = -50 y0 + y2^2 - t, y1' = y0 - y2, y2' = -3 y2 + sin y0, y3' = y2: J's columns 0 and 2.
  const StageRhs f = [](int, double t, const double* y, double* d) {
    d[0] = -50 * y[0] + y[2] * y[2] - t;
    d[1] = y[0] - y[2];
    d[2] = -3 * y[2] + std::sin(y[0]);
    d[3] = y[2];
    return true;
  };
  const std::vector<double> y = {0.3, -1.0, 0.7, 2.0}, typical(4, 1.0);
  const std::vector<int> cols = {0, 2};
  std::vector<std::vector<double>> k(3, std::vector<double>(4));
  std::vector<double> J, T, jw, work;
  f(0, 0.1, y.data(), k[0].data());
  ASSERT_TRUE(difference_jacobian(f, 3, 4, 0.1, y.data(), k[0].data(), typical.data(), 1e-7, 1.0, J, T, jw, nullptr, &cols));
  for (double h : {1e-3, 0.05, 2.0}) {
    std::vector<double> a(4), ea(4), b(4), eb(4);
    auto k2 = k;
    ASSERT_EQ(rosenbrock23_step(f, 4, 0.1, h, y.data(), J, T, k, a.data(), ea.data(), work), -1);
    ASSERT_EQ(rosenbrock23_step(f, 4, 0.1, h, y.data(), J, T, k2, b.data(), eb.data(), work, &cols), -1);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(a[i], b[i], 1e-13 * (1 + std::fabs(a[i]))) << "h " << h << " y" << i;
      EXPECT_NEAR(ea[i], eb[i], 1e-13 * (1 + std::fabs(ea[i]))) << "h " << h << " err" << i;
    }
  }
  // J_00 = 1 / (h d) makes I - h d J singular in the column block.
  std::vector<double> Js(16, 0.0), y1(4), e(4);
  const double h = 0.1, d = 1.0 / (2.0 + std::sqrt(2.0));
  Js[0] = 1.0 / (h * d);
  EXPECT_EQ(rosenbrock23_step(f, 4, 0.1, h, y.data(), Js, T, k, y1.data(), e.data(), work, &cols), -2);
}
