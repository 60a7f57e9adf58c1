// The parameterised suite every algebraic back end runs (algebraic_backend_suite.hpp): known
// roots, honest failures, reuse of one instance and warm starts. Instantiated per back end in
// newton_test.cpp and kinsol_test.cpp.
#include "algebraic_backend_suite.hpp"

namespace lpesim::solvers::testing {

TEST_P(AlgebraicBackend, SolvesRosenbrock) {
  Rosenbrock p;
  EXPECT_EQ(solves_to(*solver, p, p.root), "");
}

TEST_P(AlgebraicBackend, SolvesPhysicalChainInScaledUnknowns) {
  PhysicalChain p;
  EXPECT_EQ(solves_to(*solver, p, p.root), "");
}

TEST_P(AlgebraicBackend, SolvesBroydenTridiagonalToReferenceRoot) {
  BroydenTridiagonal ref_problem;
  std::vector<double> ref = reference_root(ref_problem);
  ASSERT_FALSE(ref.empty());
  ASSERT_LE(ref_problem.residual_norm(ref.data()), 1e-12);
  BroydenTridiagonal p;
  EXPECT_EQ(solves_to(*solver, p, ref), "");
}

TEST_P(AlgebraicBackend, ReportsNoRealRootAsFailure) {
  NoRealRoot p;
  EXPECT_EQ(fails_honestly(*solver, p), "");
}

// At x0 = 0 the Jacobian of NoRealRoot is singular: a failure to report, not to crash on.
TEST_P(AlgebraicBackend, ReportsSingularJacobianAsFailure) {
  NoRealRoot p;
  Outcome o = run(*solver, p, {0.0, 0.0});
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(report_problems(o, p), "");
}

TEST_P(AlgebraicBackend, ReportsNonFiniteStartPoint) {
  PhysicalChain p;
  std::vector<double> x0 = p.start;
  // A NaN guess (an unknown never set): no back end can evaluate it, and putting the guess
  // inside the bounds (T >= 1, where -1 would be moved to) leaves a NaN as it is.
  x0[3] = std::numeric_limits<double>::quiet_NaN();
  Outcome o = run(*solver, p, x0);
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_EQ(o.report.termination, Termination::InvalidValue) << o.report.brief();
}

// One instance across systems of different sizes, and warm starts as in a time loop.
TEST_P(AlgebraicBackend, ReusesOneInstanceAcrossSystemsAndWarmStarts) {
  Rosenbrock a;
  BroydenTridiagonal b;
  EXPECT_EQ(solves_to(*solver, a, a.root), "");
  Outcome ob = run(*solver, b);
  EXPECT_TRUE(ob.report.converged) << ob.report.reason;
  EXPECT_EQ(solves_to(*solver, a, a.root), "");

  Outcome again = run(*solver, b, ob.x);
  EXPECT_TRUE(again.report.converged);
  EXPECT_EQ(again.report.iterations, 0);
  EXPECT_EQ(again.report.jacobian_evaluations, 0);
  EXPECT_EQ(report_problems(again, b), "");

  PhysicalChain c;
  std::vector<double> x = c.start;
  for (int step = 0; step <= 200; ++step) {
    c.p_in = 5.0e6 + 5.0e3 * step;
    Outcome o = run(*solver, c, x);
    ASSERT_TRUE(o.report.converged) << "step " << step << ": " << o.report.reason;
    ASSERT_EQ(report_problems(o, c), "") << "step " << step;
    if (step > 0) {
      EXPECT_LE(o.report.iterations, GetParam().warm_iterations) << "step " << step;
    }
    x = o.x;
  }
}

}  // namespace lpesim::solvers::testing
