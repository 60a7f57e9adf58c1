// The "no bound" convention of AlgebraicSystem (kNoBound, is_bound) as the library adapters'
// shared ScaledProblem reads it: the engine model marks an unknown without a bound by +-1e300,
// which must not reach a library as a bound (Ceres would take its bounds-constrained path at
// every iteration for a box nobody asked for).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "solvers/algebraic_system.hpp"
#include "solvers/backends/scaled_system.hpp"
#include "solvers/registry.hpp"
#include "tests/solvers/ls_test_problems.hpp"
#include "tests/solvers/test_problems.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(BoundConvention, NoBoundMarkersAreNotBounds) {
  EXPECT_FALSE(is_bound(1e300));
  EXPECT_FALSE(is_bound(-1e300));
  EXPECT_FALSE(is_bound(kNoBound));
  EXPECT_FALSE(is_bound(-kNoBound));
  EXPECT_FALSE(is_bound(1e301));
  EXPECT_FALSE(is_bound(kInf));
  EXPECT_FALSE(is_bound(-kInf));
  EXPECT_FALSE(is_bound(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_TRUE(is_bound(0.0));
  EXPECT_TRUE(is_bound(-1.0));
  EXPECT_TRUE(is_bound(1e299));
  EXPECT_TRUE(is_bound(-1e299));
}

// Three unknowns, as the engine model declares them: +-1e300 on two (no bound), a real lower
// bound on the third; scales != 1 so that a marker divided by its scale stays no bound.
TEST(BoundConvention, ScaledProblemSeesOnlyTheRealBound) {
  auto s = broyden_tridiagonal(3);
  s.scales_ = {1e-3, 2.0, 1e6};
  s.lb_ = {-1e300, -1e300, 5e5};
  s.ub_ = {1e300, 1e300, 1e300};
  scaled::ScaledSystem P;
  ASSERT_EQ(P.bind(s), scaled::ScaledSystem::Bind::Rebuilt) << P.error();
  EXPECT_TRUE(P.bounded());
  EXPECT_EQ(P.lower_z()[0], -kInf);
  EXPECT_EQ(P.lower_z()[1], -kInf);
  EXPECT_EQ(P.lower_z()[2], 0.5);
  for (int j = 0; j < 3; ++j) EXPECT_EQ(P.upper_z()[j], kInf) << j;

  // Markers only, on both sides, and infinities: nothing is bounded.
  s.lb_ = {-1e300, -kInf, -1e300};
  s.ub_ = {1e300, 1e300, kInf};
  ASSERT_EQ(P.bind(s), scaled::ScaledSystem::Bind::Rebuilt) << P.error();
  EXPECT_FALSE(P.bounded());
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(P.lower_z()[j], -kInf) << j;
    EXPECT_EQ(P.upper_z()[j], kInf) << j;
  }

  // A real upper bound of 0 is a bound.
  s.ub_ = {1e300, 0.0, 1e300};
  ASSERT_EQ(P.bind(s), scaled::ScaledSystem::Bind::Rebuilt) << P.error();
  EXPECT_TRUE(P.bounded());
  EXPECT_EQ(P.upper_z()[1], 0.0);
  EXPECT_EQ(P.upper_z()[0], kInf);
}

}  // namespace

// One scaling layer, one problem: r = x^2 - 1 with 0.2 <= x <= 10 has the one root x = 1 in
// its box (the other, -1, is outside). From x0 = -3, outside the box, every back end that
// honours bounds starts from the guess put on the bound (0.2) and keeps its iterates inside,
// so those that converge find +1, never -1 (before the one layer newton, broyden, ptc and
// homotopy ignored the bounds and went from -3 to -1).
namespace {
class TwoRootsOneInBox : public TestSystem {
 public:
  TwoRootsOneInBox() {
    set_structure({{0}}, {2.0});  // a scale != 1: the box is in scaled units inside the layer
    lower_ = {0.2};
    upper_ = {10.0};
    start = {-3.0};
    root = {1.0};
  }

 protected:
  void eval_residual(const double* x, double* r) override { r[0] = x[0] * x[0] - 1.0; }
  void eval_jacobian(const double* x, double* v) override { v[0] = 2.0 * x[0]; }
};
}  // namespace

TEST(OneScalingLayer, EveryBackEndWithBoundsStaysInTheBoxAndFindsItsRoot) {
  int checked = 0;
  for (const BackendInfo& b : backends()) {
    // The global adapters: nested works equation by equation (no scaling layer), ida on a DAE.
    if (b.kind != BackendKind::Algebraic) continue;
    TwoRootsOneInBox p;
    auto solver = b.make(OptionMap{});
    const Outcome o = run(*solver, p);
    const std::string e = report_problems(o, p);
    EXPECT_TRUE(e.empty()) << b.name << ": " << e;
    // KINSOL's own iterations see the bounds only as sign constraints (option constraints);
    // hybrj has none: both start inside the box, like every back end.
    const bool iterates_in_box = b.name.rfind("kinsol", 0) != 0 && b.name != "minpack-hybrj";
    if (iterates_in_box) {
      EXPECT_GE(o.x[0], 0.2) << b.name << ": " << o.report.reason;
      EXPECT_LE(o.x[0], 10.0) << b.name << ": " << o.report.reason;
    }
    if (o.report.converged) {
      EXPECT_NEAR(o.x[0], 1.0, 1e-6) << b.name;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 13);  // newton, broyden, ptc, homotopy, 3 kinsol, 2 ceres, 3 nlopt, hybrj
  // The Newton-type adapters converge to the root in the box.
  for (const char* name : {"newton", "broyden", "ptc", "homotopy", "kinsol", "ceres-lm"}) {
    TwoRootsOneInBox p;
    auto solver = find_backend(name)->make(OptionMap{});
    const Outcome o = run(*solver, p);
    EXPECT_TRUE(o.report.converged) << name << ": " << o.report.reason;
    EXPECT_NEAR(o.x[0], 1.0, 1e-6) << name;
  }
}
