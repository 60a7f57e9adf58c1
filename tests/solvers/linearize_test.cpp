// The linearisation of a small DAE with an analytic answer (solvers/linearize.hpp): a mass on a
// spring and damper pushed by an actuator force F = g u, u a commanded input:
//   states y = (p, v);  unknowns x = (p', v', F, u)
//   0 = p' - v,  0 = m v' - (F - k p - c v),  0 = F - g u,  0 = u - schedule(t)
// A = [[0, 1], [-k/m, -c/m]], B = [[0], [g/m]]; the output F has C = 0, D = g; the output p has
// C = [1 0]; the DC gain from u to p is g/k; the poles are the roots of m s^2 + c s + k.
#include <gtest/gtest.h>

#include <cmath>

#include "solvers/linearize.hpp"

using namespace lpesim::solvers;

namespace {

constexpr double m = 2.0, k = 50.0, c = 4.0, g = 3.0;

DaeJacobians spring() {
  DaeJacobians j;
  j.Gx = Eigen::MatrixXd::Zero(4, 4);
  j.Gy = Eigen::MatrixXd::Zero(4, 2);
  j.Gx(0, 0) = 1, j.Gy(0, 1) = -1;                              // p' - v
  j.Gx(1, 1) = m, j.Gx(1, 2) = -1, j.Gy(1, 0) = k, j.Gy(1, 1) = c;  // m v' - F + k p + c v
  j.Gx(2, 2) = 1, j.Gx(2, 3) = -g;                              // F - g u
  j.Gx(3, 3) = 1;                                               // u - schedule
  j.rate_var = {0, 1};
  return j;
}

}  // namespace

TEST(Linearize, MassSpringDamperHasItsAnalyticStateSpaceModel) {
  LinearModel lm = linearize_dae(spring(), {3}, {{2, -1}, {-1, 0}});
  ASSERT_EQ(lm.states.size(), 2u);
  EXPECT_TRUE(lm.frozen.empty());
  EXPECT_NEAR(lm.A(0, 0), 0.0, 1e-14);
  EXPECT_NEAR(lm.A(0, 1), 1.0, 1e-14);
  EXPECT_NEAR(lm.A(1, 0), -k / m, 1e-12);
  EXPECT_NEAR(lm.A(1, 1), -c / m, 1e-12);
  EXPECT_NEAR(lm.B(0, 0), 0.0, 1e-14);
  EXPECT_NEAR(lm.B(1, 0), g / m, 1e-12);
  EXPECT_NEAR(lm.C.row(0).norm(), 0.0, 1e-14);  // F depends on u alone
  EXPECT_NEAR(lm.D(0, 0), g, 1e-12);
  EXPECT_NEAR(lm.C(1, 0), 1.0, 1e-14);
  EXPECT_NEAR(lm.dc_gain(1, 0), g / k, 1e-12);
  // m s^2 + c s + k = 0: s = -c/2m +- i sqrt(k/m - (c/2m)^2).
  ASSERT_EQ(lm.poles.size(), 2u);
  for (auto p : lm.poles) {
    EXPECT_NEAR(p.real(), -c / (2 * m), 1e-10);
    EXPECT_NEAR(std::abs(p.imag()), std::sqrt(k / m - std::pow(c / (2 * m), 2)), 1e-10);
  }
}

TEST(Linearize, AStateThatCannotMoveIsLeftOut) {
  // A third state q with q' = 0 in this mode (a filled element's fill fraction).
  DaeJacobians j = spring();
  j.Gx.conservativeResize(5, 5);
  j.Gx.row(4).setZero();
  j.Gx.col(4).setZero();
  j.Gx(4, 4) = 1;  // q' = 0
  j.Gy.conservativeResize(5, 3);
  j.Gy.row(4).setZero();
  j.Gy.col(2).setZero();
  j.Gy(1, 2) = 7.0;  // q pushes the mass: a constant, since it does not move
  j.rate_var = {0, 1, 4};
  LinearModel lm = linearize_dae(j, {3}, {{-1, 0}});
  EXPECT_EQ(lm.states, (std::vector<int>{0, 1}));
  EXPECT_EQ(lm.frozen, (std::vector<int>{2}));
  EXPECT_NEAR(lm.A(1, 0), -k / m, 1e-12);
}

TEST(Linearize, AnUnknownThatOtherUnknownsSetIsNoInput) {
  try {
    linearize_dae(spring(), {2}, {{-1, 0}});  // F = g u: not set alone
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown 2 is not an input"), std::string::npos) << e.what();
  }
}
