#include <gtest/gtest.h>
#include <map>

#include "tests/solvers/ls_test_problems.hpp"

namespace lpesim::solvers {
std::vector<BackendInfo> ceres_backends();
}

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

class CeresBackend : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<AlgebraicSolver> make(OptionMap opts = OptionMap()) {
    auto s = make_solver(ceres_backends(), GetParam(), opts);
    EXPECT_TRUE(s) << GetParam();
    return s;
  }
};

TEST_P(CeresBackend, Rosenbrock) {
  auto solver = make();
  auto s = rosenbrock();
  expect_root(*solver, s, {-1.2, 1.0}, {1.0, 1.0});
}

TEST_P(CeresBackend, BroydenTridiagonal10) {
  auto solver = make();
  auto s = broyden_tridiagonal(10);
  std::vector<double> x0(10, -1.0);
  SolveReport rep = expect_root(*solver, s, x0, reference_root(s, x0));
  EXPECT_GT(rep.linear_solves, 0);
}

TEST_P(CeresBackend, DenseLinearSolverToo) {
  auto solver = make(options_of({{"linear_solver", "dense_qr"}}));
  auto s = broyden_tridiagonal(10);
  std::vector<double> x0(10, -1.0);
  SolveReport rep = expect_root(*solver, s, x0, reference_root(s, x0));
  EXPECT_EQ(rep.reason.find("DENSE_QR:"), std::string::npos) << "no fallback note when asked for dense_qr";
}

TEST_P(CeresBackend, BadlyScaledUnknowns) {
  auto solver = make();
  auto s = badly_scaled();
  expect_root(*solver, s, {0.5e6, 1e-3}, {1e6, 2e-3});
}

TEST_P(CeresBackend, NoRealRootIsALocalMinimum) {
  auto solver = make();
  auto s = no_real_root();
  SolveReport rep = expect_no_root(*solver, s, {0.7});
  EXPECT_NEAR(rep.residual_norm, 1.0, 1e-6) << rep.brief();
  // LM settles at x = 0; dogleg's Gauss-Newton steps there are huge and keep being rejected.
  if (GetParam() == "ceres-lm") {
    EXPECT_NE(rep.reason.find("local minimum"), std::string::npos) << rep.reason;
  } else {
    EXPECT_TRUE(rep.reason.find("local minimum") != std::string::npos ||
                rep.reason.find("max_iterations") != std::string::npos)
        << rep.reason;
  }
}

TEST_P(CeresBackend, InconsistentLinear) {
  auto solver = make();
  auto s = inconsistent_linear();
  SolveReport rep = expect_no_root(*solver, s, {0.0, 0.0});
  EXPECT_NEAR(rep.residual_norm, 0.5, 1e-6) << rep.brief();
}

TEST_P(CeresBackend, WarmStartAtRootCostsOneResidual) {
  auto solver = make();
  expect_warm_start_at_root_costs_one_residual(*solver);
}

TEST_P(CeresBackend, ReusedAcrossSystemsAndSteps) {
  auto solver = make();
  // A time-step-like warm start: a small perturbation of the root takes few iterations.
  SolveReport rep = expect_reuse_across_systems(*solver);
  EXPECT_LE(rep.iterations, 4) << rep.brief();
}

TEST_P(CeresBackend, RespectsBounds) {
  auto solver = make();
  auto s = bounded_square();
  expect_root(*solver, s, {1.0}, {2.0});
  // A start outside the box is clamped into it.
  expect_root(*solver, s, {5.0}, {2.0});
  EXPECT_GE(s.seen_min[0], 1.0);
  EXPECT_LE(s.seen_max[0], 2.2);
}

TEST_P(CeresBackend, StepsBackFromNonFiniteResiduals) {
  auto solver = make();
  auto s = sqrt_domain();
  expect_root(*solver, s, {4.0}, {0.01});
}

TEST_P(CeresBackend, IterationCap) {
  auto solver = make(options_of({{"max_iterations", "2"}}));
  auto s = rosenbrock();
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep = solver->solve(s, x.data());
  note(*solver, rep);
  EXPECT_FALSE(rep.converged) << rep.brief();
  EXPECT_LE(rep.iterations, 2);
  EXPECT_NE(rep.reason.find("max_iterations"), std::string::npos) << rep.reason;
}

TEST_P(CeresBackend, InvalidSystemIsReportedNotThrown) {
  auto solver = make();
  auto s = rosenbrock();
  s.scales_ = {1.0, 0.0};
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep;
  EXPECT_NO_THROW(rep = solver->solve(s, x.data()));
  EXPECT_FALSE(rep.converged);
  EXPECT_NE(rep.reason.find("invalid system"), std::string::npos) << rep.reason;
}

INSTANTIATE_TEST_SUITE_P(All, CeresBackend, ::testing::Values("ceres-lm", "ceres-dogleg"));

TEST(CeresBackends, Descriptors) {
  auto list = ceres_backends();
  ASSERT_EQ(list.size(), 2u);
  for (const BackendInfo& b : list) {
    EXPECT_EQ(b.kind, BackendKind::Algebraic);
    EXPECT_FALSE(b.summary.empty());
    ASSERT_TRUE(b.make);
    std::map<std::string, std::string> defaults;
    for (const OptionDoc& d : b.options) {
      EXPECT_FALSE(d.help.empty()) << d.key;
      defaults[d.key] = d.default_value;
    }
    EXPECT_TRUE(defaults.count("tolerance") && defaults.count("max_iterations")) << b.name;
    EXPECT_EQ(defaults["tolerance"], "1e-8");
    EXPECT_EQ(defaults["max_iterations"], "50");
    // Every documented default is accepted when given explicitly.
    EXPECT_NO_THROW(b.make(OptionMap(defaults))) << b.name;
  }
}

TEST(CeresBackends, OptionsAreValidated) {
  auto list = ceres_backends();
  const BackendInfo* lm = find_in(list, "ceres-lm");
  const BackendInfo* dl = find_in(list, "ceres-dogleg");
  ASSERT_TRUE(lm && dl);
  EXPECT_THROW(lm->make(options_of({{"bogus", "1"}})), OptionError);
  EXPECT_THROW(lm->make(options_of({{"dogleg_type", "subspace_dogleg"}})), OptionError);  // dogleg only
  EXPECT_THROW(lm->make(options_of({{"tolerance", "abc"}})), OptionError);
  EXPECT_THROW(lm->make(options_of({{"tolerance", "-1"}})), OptionError);
  EXPECT_THROW(lm->make(options_of({{"max_iterations", "0"}})), OptionError);
  EXPECT_THROW(lm->make(options_of({{"linear_solver", "magic"}})), OptionError);
  EXPECT_THROW(dl->make(options_of({{"dogleg_type", "zigzag"}})), OptionError);
  // DOGLEG needs a factorising linear solver: Ceres refuses CGNR, and so do we.
  EXPECT_THROW(dl->make(options_of({{"linear_solver", "cgnr"}})), OptionError);
  EXPECT_NO_THROW(dl->make(options_of({{"dogleg_type", "subspace_dogleg"}})));
}

TEST(CeresBackends, SubspaceDogleg) {
  auto solver = make_solver(ceres_backends(), "ceres-dogleg", options_of({{"dogleg_type", "subspace_dogleg"}}));
  ASSERT_TRUE(solver);
  auto s = broyden_tridiagonal(10);
  std::vector<double> x0(10, -1.0);
  expect_root(*solver, s, x0, reference_root(s, x0));
}

TEST(CeresBackends, InTheBackendList) {
  EXPECT_TRUE(listed("ceres-lm"));
  EXPECT_TRUE(listed("ceres-dogleg"));
}

}  // namespace
