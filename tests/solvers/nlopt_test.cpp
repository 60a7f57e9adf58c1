#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "tests/solvers/ls_test_problems.hpp"

namespace lpesim::solvers {
std::vector<BackendInfo> nlopt_backends();
}

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

class NloptBackend : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<AlgebraicSolver> make(OptionMap opts = OptionMap()) {
    auto s = make_solver(nlopt_backends(), GetParam(), opts);
    EXPECT_TRUE(s) << GetParam();
    return s;
  }
  bool derivative_free() const { return GetParam() == "nlopt-sbplx"; }
};

TEST_P(NloptBackend, Rosenbrock) {
  auto solver = make();
  auto s = rosenbrock();
  SolveReport rep = expect_root(*solver, s, {-1.2, 1.0}, {1.0, 1.0});
  EXPECT_EQ(rep.linear_solves, 0);
  if (derivative_free()) {
    EXPECT_EQ(rep.jacobian_evaluations, 0);
  }
}

TEST_P(NloptBackend, BroydenTridiagonal10) {
  auto solver = make();
  auto s = broyden_tridiagonal(10);
  std::vector<double> x0(10, -1.0);
  expect_root(*solver, s, x0, reference_root(s, x0));
}

TEST_P(NloptBackend, BadlyScaledUnknowns) {
  auto solver = make();
  auto s = badly_scaled();
  expect_root(*solver, s, {0.5e6, 1e-3}, {1e6, 2e-3});
}

TEST_P(NloptBackend, NoRealRoot) {
  auto solver = make();
  auto s = no_real_root();
  SolveReport rep = expect_no_root(*solver, s, {0.7});
  EXPECT_GE(rep.residual_norm, 1.0 - 1e-9) << rep.brief();
}

TEST_P(NloptBackend, InconsistentLinear) {
  auto solver = make();
  auto s = inconsistent_linear();
  SolveReport rep = expect_no_root(*solver, s, {0.0, 0.0});
  EXPECT_GE(rep.residual_norm, 0.5 - 1e-9) << rep.brief();
}

TEST_P(NloptBackend, WarmStartAtRootCostsOneResidual) {
  auto solver = make();
  expect_warm_start_at_root_costs_one_residual(*solver);
}

TEST_P(NloptBackend, ReusedAcrossSystems) {
  auto solver = make();
  expect_reuse_across_systems(*solver);
}

TEST_P(NloptBackend, RespectsBounds) {
  auto solver = make();
  auto s = bounded_square();
  expect_root(*solver, s, {1.0}, {2.0});
  expect_root(*solver, s, {5.0}, {2.0});  // clamped into the box first
  EXPECT_GE(s.seen_min[0], 1.0);
  EXPECT_LE(s.seen_max[0], 2.2);
}

TEST_P(NloptBackend, NonFiniteResidualsDoNotThrow) {
  // The minimisers get +inf outside the model's domain; whatever they make of it, the report
  // must be consistent with the point returned.
  auto solver = make();
  auto s = sqrt_domain();
  std::vector<double> x = {4.0};
  SolveReport rep;
  EXPECT_NO_THROW(rep = solver->solve(s, x.data()));
  note(*solver, rep);
  // Each algorithm's outcome is deterministic and pinned, so that a change of branch fails.
  const std::map<std::string, bool> converges = {{"nlopt-lbfgs", true}, {"nlopt-slsqp", true}, {"nlopt-sbplx", true}};
  ASSERT_EQ(rep.converged, converges.at(GetParam())) << rep.brief();
  if (rep.converged) {
    EXPECT_NEAR(x[0], 0.01, 1e-6) << rep.brief();
  } else {
    EXPECT_FALSE(rep.reason.empty());
    EXPECT_NE(rep.termination, Termination::Converged);
  }
}

TEST_P(NloptBackend, EvaluationCap) {
  auto solver = make(options_of({{"max_iterations", "5"}}));
  auto s = rosenbrock();
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep = solver->solve(s, x.data());
  note(*solver, rep);
  EXPECT_FALSE(rep.converged) << rep.brief();
  EXPECT_LE(rep.iterations, 5);
  EXPECT_LE(rep.residual_evaluations, 6);  // the cap, plus the start-point check
  EXPECT_EQ(rep.termination, Termination::MaxEvaluations) << rep.brief();
}

TEST_P(NloptBackend, InvalidSystemIsReportedNotThrown) {
  auto solver = make();
  auto s = rosenbrock();
  s.lb_ = {2.0, 0.0};
  s.ub_ = {1.0, 5.0};
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep;
  EXPECT_NO_THROW(rep = solver->solve(s, x.data()));
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.termination, Termination::InvalidInput) << rep.brief();
}

INSTANTIATE_TEST_SUITE_P(All, NloptBackend, ::testing::Values("nlopt-lbfgs", "nlopt-slsqp", "nlopt-sbplx"));

TEST(NloptBackends, Descriptors) {
  auto list = nlopt_backends();
  ASSERT_EQ(list.size(), 3u);
  for (const BackendInfo& b : list) {
    EXPECT_EQ(b.kind, BackendKind::Algebraic);
    EXPECT_FALSE(b.summary.empty());
    ASSERT_TRUE(b.make);
    std::map<std::string, std::string> defaults;
    for (const OptionDoc& d : b.options) {
      EXPECT_FALSE(d.help.empty()) << d.key;
      defaults[d.key] = d.default_value;
    }
    EXPECT_TRUE(defaults.count("max_iterations") && defaults.count("xtol_rel") && defaults.count("ftol_rel")) << b.name;
    EXPECT_NO_THROW(b.make(OptionMap(defaults))) << b.name;
  }
  EXPECT_NE(find_in(list, "nlopt-sbplx")->summary.find("DERIVATIVE-FREE"), std::string::npos);
}

TEST(NloptBackends, OptionsAreValidated) {
  auto list = nlopt_backends();
  const BackendInfo* lbfgs = find_in(list, "nlopt-lbfgs");
  const BackendInfo* sbplx = find_in(list, "nlopt-sbplx");
  ASSERT_TRUE(lbfgs && sbplx);
  EXPECT_THROW(lbfgs->make(options_of({{"bogus", "1"}})), OptionError);
  EXPECT_THROW(lbfgs->make(options_of({{"initial_step", "0.1"}})), OptionError);  // derivative-free only
  EXPECT_THROW(lbfgs->make(options_of({{"tolerance", "abc"}})), OptionError);
  EXPECT_THROW(lbfgs->make(options_of({{"tolerance", "0"}})), OptionError);
  EXPECT_THROW(lbfgs->make(options_of({{"max_iterations", "-3"}})), OptionError);
  EXPECT_THROW(lbfgs->make(options_of({{"xtol_rel", "-1"}})), OptionError);
  EXPECT_THROW(sbplx->make(options_of({{"initial_step", "0"}})), OptionError);
  EXPECT_NO_THROW(sbplx->make(options_of({{"initial_step", "0.01"}})));
}

TEST(NloptBackends, InTheBackendList) {
  EXPECT_TRUE(listed("nlopt-lbfgs"));
  EXPECT_TRUE(listed("nlopt-slsqp"));
  EXPECT_TRUE(listed("nlopt-sbplx"));
}

}  // namespace
