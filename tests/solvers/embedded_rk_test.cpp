// The embedded Runge-Kutta pairs of solvers/integrators/embedded_rk.hpp on problems with known
// solutions: each pair's order from the error ratio when h halves, the error estimate's order,
// an adaptive loop meeting its tolerance, and a guard's crossing located on the dense output
// (a falling ball reaching the floor at a known time).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "solvers/integrators/embedded_rk.hpp"

using namespace lpesim::solvers;

namespace {

// Nonlinear, with a closed form: y' = -y^2 t, y(0) = 1  =>  y = 2 / (2 + t^2).
const StageRhs kRhs = [](int, double t, const double* y, double* f) {
  f[0] = -y[0] * y[0] * t;
  return true;
};
double exact(double t) { return 2.0 / (2.0 + t * t); }

// Global error at t = 1 after n fixed steps; also the largest local error estimate.
double global_error(const ButcherTableau& tab, int n, double* max_est = nullptr) {
  std::vector<std::vector<double>> k;
  std::vector<double> work;
  double y = 1.0, t = 0.0, h = 1.0 / n, est = 0;
  k.assign(tab.stages, std::vector<double>(1));
  kRhs(0, t, &y, k[0].data());
  for (int i = 0; i < n; ++i) {
    double y1, err;
    EXPECT_EQ(rk_step(tab, kRhs, 1, t, h, &y, k, &y1, &err, work), -1);
    est = std::max(est, std::fabs(err));
    y = y1;
    t += h;
    if (tab.fsal) k[0] = k[tab.stages - 1];
    else kRhs(0, t, &y, k[0].data());
  }
  if (max_est) *max_est = est;
  return std::fabs(y - exact(1.0));
}

}  // namespace

TEST(EmbeddedRk, EachPairConvergesAtItsOrderWhenTheStepHalves) {
  for (const ButcherTableau* tab : {&bogacki_shampine_32(), &dormand_prince_54()}) {
    // Rows of b and of a sum to c (consistency), b and e sum to 1 and 0.
    double sb = 0, se = 0;
    for (int i = 0; i < tab->stages; ++i) {
      sb += tab->b[i];
      se += tab->e[i];
      double row = 0;
      for (int j = 0; j < i; ++j) row += tab->A(i, j);
      EXPECT_NEAR(row, tab->c[i], 1e-15) << tab->name << " stage " << i;
    }
    EXPECT_NEAR(sb, 1.0, 1e-15) << tab->name;
    EXPECT_NEAR(se, 0.0, 1e-15) << tab->name;
    const int n = tab->order == 3 ? 20 : 16;  // both in the asymptotic range, above roundoff
    const double e1 = global_error(*tab, n), e2 = global_error(*tab, 2 * n);
    const double observed = std::log2(e1 / e2);
    EXPECT_NEAR(observed, tab->order, 0.5) << tab->name << ": errors " << e1 << ", " << e2;
    // The estimate is a local error of the embedded order q + 1: halving h divides it by 2^(q+1).
    double est1, est2;
    global_error(*tab, n, &est1);
    global_error(*tab, 2 * n, &est2);
    EXPECT_NEAR(std::log2(est1 / est2), tab->embedded_order + 1, 0.4) << tab->name;
  }
}

TEST(EmbeddedRk, AnAdaptiveLoopMeetsItsToleranceWithFewerStepsForALooserOne) {
  StepController ctl;
  int steps_at[2] = {0, 0};
  const double rtols[2] = {1e-4, 1e-7};
  for (int r = 0; r < 2; ++r) {
    const ButcherTableau& tab = bogacki_shampine_32();
    std::vector<std::vector<double>> k(tab.stages, std::vector<double>(1));
    std::vector<double> work;
    double y = 1.0, t = 0.0, h = 1e-3, atol = 1e-12;
    kRhs(0, t, &y, k[0].data());
    bool rejected = false;
    while (t < 4.0) {
      h = std::min(h, 4.0 - t);
      double y1, err;
      ASSERT_EQ(rk_step(tab, kRhs, 1, t, h, &y, k, &y1, &err, work), -1);
      const double norm = error_norm(1, &err, &y, &y1, &atol, rtols[r]);
      if (norm > 1) {
        h *= ctl.factor(norm, tab.embedded_order, true);
        rejected = true;
        continue;
      }
      t += h;
      y = y1;
      k[0] = k[tab.stages - 1];
      h *= ctl.factor(norm, tab.embedded_order, rejected);
      rejected = false;
      ++steps_at[r];
    }
    // Local control: the global error is a modest multiple of the tolerance.
    EXPECT_LE(std::fabs(y - exact(4.0)), 30 * rtols[r] * exact(4.0)) << rtols[r];
  }
  EXPECT_LT(steps_at[0] * 5, steps_at[1]);
}

TEST(EmbeddedRk, TheControllerShrinksOnRejectionAndNeverGrowsRightAfterOne) {
  StepController c;
  EXPECT_LT(c.factor(2.0, 2, false), 1.0);
  EXPECT_GE(c.factor(1e6, 2, false), c.fac_min);
  EXPECT_LE(c.factor(1e-9, 2, false), c.fac_max);
  EXPECT_LE(c.factor(1e-9, 2, true), 1.0);
  EXPECT_EQ(c.factor(NAN, 2, false), c.fac_min);
  double e = NAN, y0 = 1, y1 = 1, atol = 1;
  EXPECT_FALSE(error_norm(1, &e, &y0, &y1, &atol, 1e-3) <= 1.0) << "a NaN error must reject";
}

// A ball dropped from 10 m (g = 9.81): the floor guard g = height crosses at sqrt(2 * 10 / g).
// One big BS32 step over the whole fall is exact (the solution is quadratic, the pair 3rd
// order), and so is its cubic Hermite: Illinois must find the crossing to its tolerance.
TEST(EmbeddedRk, AGuardCrossingIsLocatedOnTheDenseOutputToItsTolerance) {
  const double grav = 9.81, h0 = 10.0, t_hit = std::sqrt(2 * h0 / grav);
  const StageRhs ball = [&](int, double, const double* y, double* f) {
    f[0] = y[1];
    f[1] = -grav;
    return true;
  };
  const ButcherTableau& tab = bogacki_shampine_32();
  std::vector<std::vector<double>> k(tab.stages, std::vector<double>(2));
  std::vector<double> work;
  double y[2] = {h0, 0.0}, y1[2], err[2];
  ball(0, 0, y, k[0].data());
  const double h = 2.0;  // past the floor
  ASSERT_EQ(rk_step(tab, ball, 2, 0.0, h, y, k, y1, err, work), -1);
  ASSERT_LT(y1[0], 0.0);
  int evals = 0;
  const auto height = [&](double th) {
    double out[2];
    hermite(2, th, h, y, k[0].data(), y1, k[tab.stages - 1].data(), out);
    ++evals;
    return out[0];
  };
  const double tol = 1e-9;
  int iters = 0;
  const double theta = illinois_root(height, y[0], y1[0], tol / h, 60, &iters);
  EXPECT_NEAR(theta * h, t_hit, 2 * tol);
  EXPECT_LE(height(theta), 0.0) << "the returned point is past the crossing, where the change is due";
  EXPECT_LT(iters, 20) << "Illinois converges superlinearly; plain regula falsi stalls on one side";
  // The same on a guard that is linear in theta: one secant step lands on it.
  const double lin = illinois_root([](double th) { return 0.3 - th; }, 0.3, -0.7, 1e-12);
  EXPECT_NEAR(lin, 0.3, 1e-12);
}
