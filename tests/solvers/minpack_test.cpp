#include <gtest/gtest.h>

#include <map>

#include "tests/solvers/ls_test_problems.hpp"

namespace lpesim::solvers {
std::vector<BackendInfo> minpack_backends();
}

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

std::unique_ptr<AlgebraicSolver> hybrj(OptionMap opts = OptionMap()) {
  auto s = make_solver(minpack_backends(), "minpack-hybrj", opts);
  EXPECT_TRUE(s);
  return s;
}

// Both diag modes: 2 (unit diag in the model-scaled unknowns, the default) and 1 (hybrj's own).
class HybrjMode : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<AlgebraicSolver> make() { return hybrj(options_of({{"mode", GetParam()}})); }
};

TEST_P(HybrjMode, Rosenbrock) {
  auto solver = make();
  auto s = rosenbrock();
  SolveReport rep = expect_root(*solver, s, {-1.2, 1.0}, {1.0, 1.0});
  EXPECT_GT(rep.linear_solves, 0);
}

TEST_P(HybrjMode, BroydenTridiagonal10) {
  auto solver = make();
  auto s = broyden_tridiagonal(10);
  std::vector<double> x0(10, -1.0);
  expect_root(*solver, s, x0, reference_root(s, x0));
}

TEST_P(HybrjMode, BadlyScaledUnknowns) {
  auto solver = make();
  auto s = badly_scaled();
  expect_root(*solver, s, {0.5e6, 1e-3}, {1e6, 2e-3});
}

TEST_P(HybrjMode, NoRealRoot) {
  auto solver = make();
  auto s = no_real_root();
  SolveReport rep = expect_no_root(*solver, s, {0.7});
  EXPECT_GE(rep.residual_norm, 1.0 - 1e-9) << rep.brief();
  EXPECT_NE(rep.reason.find("hybrj info"), std::string::npos) << rep.reason;
}

TEST_P(HybrjMode, InconsistentLinear) {
  auto solver = make();
  auto s = inconsistent_linear();
  SolveReport rep = expect_no_root(*solver, s, {0.0, 0.0});
  EXPECT_GE(rep.residual_norm, 0.5 - 1e-9) << rep.brief();
}

INSTANTIATE_TEST_SUITE_P(Modes, HybrjMode, ::testing::Values("2", "1"));

TEST(MinpackHybrj, WarmStartAtRootCostsOneResidual) {
  auto solver = hybrj();
  expect_warm_start_at_root_costs_one_residual(*solver);
}

TEST(MinpackHybrj, ReusedAcrossSystemsAndSteps) {
  auto solver = hybrj();
  SolveReport rep = expect_reuse_across_systems(*solver);
  EXPECT_LE(rep.iterations, 5) << rep.brief();
}

TEST(MinpackHybrj, NonFiniteTrialResidualIsReported) {
  // The full Newton step from x = 4 lands at x < 0; hybrj has no way to step back from NaN.
  auto solver = hybrj();
  auto s = sqrt_domain();
  std::vector<double> x = {4.0};
  SolveReport rep;
  EXPECT_NO_THROW(rep = solver->solve(s, x.data()));
  note(*solver, rep);
  if (rep.converged) {
    EXPECT_NEAR(x[0], 0.01, 1e-6);
  } else {
    EXPECT_NE(rep.reason.find("not finite"), std::string::npos) << rep.reason;
    EXPECT_DOUBLE_EQ(x[0], 4.0);  // the last accepted point
  }
}

TEST(MinpackHybrj, IterationCap) {
  auto solver = hybrj(options_of({{"max_iterations", "2"}}));
  auto s = rosenbrock();
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep = solver->solve(s, x.data());
  note(*solver, rep);
  EXPECT_FALSE(rep.converged) << rep.brief();
  EXPECT_LE(rep.iterations, 2);
  EXPECT_EQ(rep.termination, Termination::MaxIterations) << rep.brief();
}

TEST(MinpackHybrj, MaxfevCap) {
  auto solver = hybrj(options_of({{"maxfev", "3"}}));
  auto s = rosenbrock();
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep = solver->solve(s, x.data());
  note(*solver, rep);
  EXPECT_FALSE(rep.converged) << rep.brief();
  EXPECT_EQ(rep.termination, Termination::MaxEvaluations) << rep.brief();
}

TEST(MinpackHybrj, InvalidSystemIsReportedNotThrown) {
  auto solver = hybrj();
  auto s = rosenbrock();
  s.scales_ = {1.0};
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep;
  EXPECT_NO_THROW(rep = solver->solve(s, x.data()));
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.termination, Termination::InvalidInput) << rep.brief();
}

TEST(MinpackHybrj, Descriptor) {
  auto list = minpack_backends();
  ASSERT_EQ(list.size(), 1u);
  const BackendInfo& b = list[0];
  EXPECT_EQ(b.name, "minpack-hybrj");
  EXPECT_EQ(b.kind, BackendKind::Algebraic);
  EXPECT_FALSE(b.summary.empty());
  std::map<std::string, std::string> defaults;
  for (const OptionDoc& d : b.options) defaults[d.key] = d.default_value;
  EXPECT_EQ(defaults["tolerance"], "1e-8");
  EXPECT_EQ(defaults["max_iterations"], "50");
  EXPECT_EQ(defaults["xtol"], "1e-10");
  EXPECT_TRUE(defaults.count("maxfev") && defaults.count("mode"));
  EXPECT_NO_THROW(b.make(OptionMap(defaults)));
}

TEST(MinpackHybrj, OptionsAreValidated) {
  auto list = minpack_backends();
  const BackendInfo& b = list[0];
  EXPECT_THROW(b.make(options_of({{"bogus", "1"}})), OptionError);
  EXPECT_THROW(b.make(options_of({{"mode", "3"}})), OptionError);
  EXPECT_THROW(b.make(options_of({{"xtol", "-1"}})), OptionError);
  EXPECT_THROW(b.make(options_of({{"maxfev", "-1"}})), OptionError);
  EXPECT_THROW(b.make(options_of({{"factor", "0"}})), OptionError);
  EXPECT_THROW(b.make(options_of({{"tolerance", "1e-8x"}})), OptionError);
}

TEST(MinpackHybrj, InTheBackendList) {
  EXPECT_TRUE(listed("minpack-hybrj"));
}

}  // namespace
