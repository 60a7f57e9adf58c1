// The `homotopy` back end (Newton homotopy, predictor-corrector continuation in lambda) on small
// problems with known roots.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "algebraic_backend_suite.hpp"
#include "solvers/backends/backends.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

// Small first steps take at least four continuation steps (0.1, 0.3, 0.7, 1) per solve, each
// with a corrector iteration or two: a warm start costs more than Newton's 2 or 3 iterations.
INSTANTIATE_TEST_SUITE_P(
    Homotopy, AlgebraicBackend,
    ::testing::Values(Case{"homotopy", "homotopy", {}},
                      Case{"homotopy_small_steps", "homotopy", {{"initial_step", "0.1"}}, 12},
                      Case{"homotopy_secant", "homotopy", {{"initial_step", "0.1"}, {"predictor", "secant"}}, 12},
                      Case{"homotopy_strict", "homotopy",
                           {{"initial_step", "0.05"}, {"contraction", "0.25"}, {"corrector_iterations", "4"}}, 16},
                      Case{"homotopy_loose_path", "homotopy", {{"initial_step", "0.1"}, {"corrector_tolerance", "1e-2"}},
                           12}),
    [](const ::testing::TestParamInfo<Case>& i) { return i.param.label; });

// r0 = 2 z0 - z1 - 1, r1 = z0 + z1 - 5: linear, root (2, 3). The Newton homotopy's path is the
// straight line z0 + lambda (z* - z0), which the tangent predictor follows exactly.
class Linear : public TestSystem {
 public:
  Linear() {
    set_structure({{0, 1}, {0, 1}});
    start = {0.0, 0.0};
    root = {2.0, 3.0};
  }

 protected:
  void eval_residual(const double* x, double* r) override {
    r[0] = 2.0 * x[0] - x[1] - 1.0;
    r[1] = x[0] + x[1] - 5.0;
  }
  void eval_jacobian(const double*, double* v) override {
    v[0] = 2.0;
    v[1] = -1.0;
    v[2] = 1.0;
    v[3] = 1.0;
  }
};

TEST(HomotopyBackend, IsRegisteredWithDocumentedOptions) {
  const BackendInfo& b = info("homotopy");
  EXPECT_EQ(b.kind, BackendKind::Algebraic);
  EXPECT_FALSE(b.summary.empty());
  EXPECT_TRUE(b.make);
  std::map<std::string, std::string> d;
  for (const auto& o : b.options) {
    EXPECT_FALSE(o.help.empty()) << o.key;
    d[o.key] = o.default_value;
  }
  EXPECT_EQ(d.size(), 9u);
  EXPECT_EQ(d["linear_solver"], "klu");
  EXPECT_EQ(d["tolerance"], "1e-8");
  EXPECT_EQ(d["initial_step"], "1");
  EXPECT_EQ(d["min_step"], "1e-6");
  EXPECT_EQ(d["max_steps"], "100");
  EXPECT_EQ(d["corrector_iterations"], "10");
  EXPECT_EQ(d["corrector_tolerance"], "1e-6");
  EXPECT_EQ(d["contraction"], "0.5");
  EXPECT_EQ(d["predictor"], "tangent");
  OptionMap all;
  for (const auto& o : b.options) all.set(o.key, o.default_value);
  EXPECT_NO_THROW(b.make(all));
  bool listed = false;
  for (const BackendInfo& a : algebraic_backends()) listed = listed || a.name == "homotopy";
  EXPECT_TRUE(listed);
}

TEST(HomotopyBackend, RejectsUnknownAndMalformedOptions) {
  const BackendInfo& b = info("homotopy");
  EXPECT_THROW(b.make(opts({{"max_iterations", "10"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"step", "0.1"}})), OptionError);
  for (const char* v : {"0", "-0.1", "1.5", "nan", "x"})
    EXPECT_THROW(b.make(opts({{"initial_step", v}})), OptionError) << v;
  for (const char* v : {"0", "1", "-1"}) EXPECT_THROW(b.make(opts({{"min_step", v}})), OptionError) << v;
  EXPECT_THROW(b.make(opts({{"initial_step", "0.01"}, {"min_step", "0.1"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"max_steps", "0"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"corrector_iterations", "0"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"corrector_tolerance", "0"}})), OptionError);
  for (const char* v : {"0", "1", "2"}) EXPECT_THROW(b.make(opts({{"contraction", v}})), OptionError) << v;
  EXPECT_THROW(b.make(opts({{"predictor", "euler"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"predictor", "Tangent"}})), OptionError);
  EXPECT_NO_THROW(b.make(opts({{"predictor", "secant"}, {"initial_step", "0.2"}, {"min_step", "1e-3"}})));
}

// A linear system: every predicted point is on the path, no corrector iteration is needed, the
// only Jacobian is the one at z0 for the first tangent; the steps double 0.1, 0.2, 0.4, (0.3).
TEST(HomotopyBackend, FollowsTheStraightPathOfALinearSystemWithoutCorrections) {
  Linear p;
  Outcome o = run(*info("homotopy").make(opts({{"initial_step", "0.1"}})), p);
  ASSERT_TRUE(o.report.converged) << o.report.reason;
  EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-12);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_EQ(o.report.iterations, 0) << o.report.reason;
  EXPECT_EQ(o.report.jacobian_evaluations, 1);
  EXPECT_EQ(o.report.linear_solves, 1);
  EXPECT_EQ(o.report.residual_evaluations, 5);  // z0 and four predicted points
  EXPECT_NE(o.report.reason.find("4 continuation steps (4 accepted, 0 rejected)"), std::string::npos)
      << o.report.reason;
}

// Counts: iterations are corrector iterations; one Jacobian per corrector iteration plus J(z0);
// the tangent predictor adds one solve at z0 and one per accepted step before lambda = 1 that
// needed a correction, the secant predictor only the one at z0.
TEST(HomotopyBackend, CountsCorrectorIterationsSolvesAndJacobians) {
  for (const char* pred : {"tangent", "secant"}) {
    Rosenbrock p;
    Outcome o = run(*info("homotopy").make(opts({{"initial_step", "0.1"}, {"predictor", pred}})), p);
    ASSERT_TRUE(o.report.converged) << pred << ": " << o.report.reason;
    EXPECT_EQ(report_problems(o, p), "") << pred;
    EXPECT_GT(o.report.iterations, 0) << pred;
    EXPECT_EQ(o.report.jacobian_evaluations, o.report.iterations + 1) << pred;
    if (std::string(pred) == "secant") {
      EXPECT_EQ(o.report.linear_solves, o.report.iterations + 1) << o.report.reason;
    } else {
      EXPECT_GT(o.report.linear_solves, o.report.iterations + 1) << o.report.reason;
      EXPECT_LE(o.report.linear_solves, 2 * o.report.iterations + 1) << o.report.reason;
    }
  }
}

// FalseValleys from x = 2: the full Newton step (the first predictor) jumps to x = -20.7, the
// corrector there does not contract, the step is halved until the predictor stays on the path
// x in (0, 2], which leads to the root. Full Newton steps diverge.
TEST(HomotopyBackend, HalvesTheStepWhereFullNewtonStepsDiverge) {
  FalseValleys p, q;
  Outcome o = run(*info("homotopy").make(OptionMap{}), p);
  ASSERT_TRUE(o.report.converged) << o.report.reason;
  EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-8);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_EQ(o.report.reason.find(" 0 rejected"), std::string::npos) << o.report.reason;
  Outcome full = run(*info("newton").make(opts({{"line_search", "none"}})), q);
  EXPECT_FALSE(full.report.converged) << full.report.reason;
}

// The start-up overshoot: along the path every residual shrinks by the same factor, and the
// continuation reaches the root from small first steps as well as from the whole step.
TEST(HomotopyBackend, SolvesTheStartUpOvershoot) {
  for (const char* step : {"1", "0.1", "0.01"}) {
    StartUp p;
    Outcome o = run(*info("homotopy").make(opts({{"initial_step", step}})), p);
    ASSERT_TRUE(o.report.converged) << step << ": " << o.report.reason;
    EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-6) << step;
    EXPECT_EQ(report_problems(o, p), "") << step;
  }
}

// NoRealRoot: the path x0^2 + 1 = (1 - lambda) 1.25 has a turning point at lambda = 0.2
// (x0 = 0, singular Jacobian). Natural-parameter continuation cannot pass it: the steps shrink
// below min_step there, the failure names lambda, and the returned point is the last one on the
// path, with |r| below the start's.
TEST(HomotopyBackend, StopsAtATurningPointAndReturnsTheLastPathPoint) {
  NoRealRoot p;
  Outcome o = run(*info("homotopy").make(OptionMap{}), p);
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_EQ(o.report.termination, Termination::Stagnation) << o.report.brief();
  EXPECT_NE(o.report.reason.find("at lambda = 0.2"), std::string::npos) << o.report.reason;
  EXPECT_LT(o.report.residual_norm, p.residual_norm(p.start.data()));
  EXPECT_NEAR(o.x[0], 0.0, 0.05);
}

TEST(HomotopyBackend, StepCapIsReported) {
  FalseValleys p;
  Outcome o = run(*info("homotopy").make(opts({{"max_steps", "2"}})), p);
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(o.report.termination, Termination::MaxIterations) << o.report.brief();
  EXPECT_NE(o.report.reason.find("2 continuation steps"), std::string::npos) << o.report.reason;
  EXPECT_EQ(report_problems(o, p), "");
}

TEST(HomotopyBackend, ToleranceIsTheFinalTest) {
  BroydenTridiagonal a, b;
  Outcome loose = run(*info("homotopy").make(opts({{"tolerance", "1e-3"}})), a);
  Outcome tight = run(*info("homotopy").make(opts({{"tolerance", "1e-13"}})), b);
  ASSERT_TRUE(loose.report.converged && tight.report.converged) << loose.report.reason << tight.report.reason;
  EXPECT_LE(loose.report.residual_norm, 1e-3);
  EXPECT_LE(tight.report.residual_norm, 1e-13);
  EXPECT_LT(loose.report.iterations, tight.report.iterations);
  EXPECT_EQ(report_problems(loose, a, 1e-3), "");
  EXPECT_EQ(report_problems(tight, b, 1e-13), "");
}

}  // namespace
