#include <gtest/gtest.h>
#include <map>
#include <string>
#include <utility>
#include <vector>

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

// Rosenbrock with a steeper valley: r = (k (x1 - x0^2), 1 - x0); root (1, 1) for any k. k = 10
// is the classical one (rosenbrock() in ls_test_problems.hpp); at k = 100 and 1000 a descent
// method crawls along the curved valley floor.
LambdaSystem steep_rosenbrock(double k) {
  return LambdaSystem(
      2,
      [k](const double* x, double* r) {
        r[0] = k * (x[1] - x[0] * x[0]);
        r[1] = 1.0 - x[0];
      },
      [k](const double* x, double* J) {
        J[0] = -2.0 * k * x[0];
        J[1] = k;
        J[2] = -1.0;
        J[3] = 0.0;
      },
      dense_pattern(2));
}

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
  EXPECT_EQ(rep.termination, Termination::MaxIterations) << rep.brief();
}

TEST_P(CeresBackend, InvalidSystemIsReportedNotThrown) {
  auto solver = make();
  auto s = rosenbrock();
  s.scales_ = {1.0, 0.0};
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep;
  EXPECT_NO_THROW(rep = solver->solve(s, x.data()));
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.termination, Termination::InvalidInput) << rep.brief();
}

// use_nonmonotonic_steps reaches Ceres and changes the outcome: in the steep valley (k = 100)
// both trust-region methods take more than the default 50 iterations as descent methods (LM 85,
// dogleg 76 with Ceres 2.1), and fewer than 30 when a step may raise the cost for a while.
TEST_P(CeresBackend, NonmonotonicStepsGetAlongASteepValley) {
  auto monotone = make();
  auto s = steep_rosenbrock(100.0);
  std::vector<double> x = {-1.2, 1.0};
  SolveReport rep = monotone->solve(s, x.data());
  note(*monotone, rep);
  EXPECT_FALSE(rep.converged) << rep.brief();
  EXPECT_EQ(rep.termination, Termination::MaxIterations) << rep.brief();

  auto nonmonotone = make(options_of({{"use_nonmonotonic_steps", "true"}}));
  auto s2 = steep_rosenbrock(100.0);
  SolveReport rep2 = expect_root(*nonmonotone, s2, {-1.2, 1.0}, {1.0, 1.0});
  EXPECT_LE(rep2.iterations, 30) << rep2.brief();
}

// max_consecutive_nonmonotonic_steps reaches Ceres: at k = 1000 a window of one step is nearly
// the descent method again (LM 230 iterations, dogleg 38), the default window of 5 is not (21).
TEST_P(CeresBackend, NonmonotonicWindowIsCeres) {
  std::map<std::string, int> iterations;
  for (const char* w : {"1", "5"}) {
    auto solver = make(options_of(
        {{"use_nonmonotonic_steps", "true"}, {"max_consecutive_nonmonotonic_steps", w}, {"max_iterations", "500"}}));
    auto s = steep_rosenbrock(1000.0);
    iterations[w] = expect_root(*solver, s, {-1.2, 1.0}, {1.0, 1.0}).iterations;
  }
  EXPECT_LT(iterations["5"], iterations["1"]);
  EXPECT_LE(iterations["5"], 30);
}

// jacobi_scaling reaches Ceres. Ceres' LM damping and dogleg region are already normalised by
// the Jacobian's column norms, so with direct linear solvers the scaling changes rounding more
// than the path: both settings solve, at points that differ in their last bits.
TEST_P(CeresBackend, JacobiScalingIsCeres) {
  std::vector<std::vector<double>> roots;
  for (const char* j : {"true", "false"}) {
    auto solver = make(options_of({{"jacobi_scaling", j}, {"max_iterations", "500"}}));
    auto s = steep_rosenbrock(100.0);
    std::vector<double> x = {-1.2, 1.0};
    SolveReport rep = solver->solve(s, x.data());
    note(*solver, rep);
    EXPECT_TRUE(rep.converged) << j << ": " << rep.brief();
    EXPECT_NEAR(x[0], 1.0, 1e-6) << j;
    EXPECT_NEAR(x[1], 1.0, 1e-6) << j;
    roots.push_back(x);
  }
  EXPECT_NE(roots[0], roots[1]) << "jacobi_scaling made no difference at all: is it passed to Ceres?";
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
    // Ceres' own defaults.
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

// A malformed value of each Ceres option is an OptionError that names the key.
TEST(CeresBackends, MalformedValuesNameTheirKey) {
  auto list = ceres_backends();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"use_nonmonotonic_steps", "maybe"},
      {"max_consecutive_nonmonotonic_steps", "0"},
      {"max_consecutive_nonmonotonic_steps", "-3"},
      {"max_consecutive_nonmonotonic_steps", "five"},
      {"jacobi_scaling", "2"},
  };
  for (const char* name : {"ceres-lm", "ceres-dogleg"}) {
    const BackendInfo* b = find_in(list, name);
    ASSERT_TRUE(b);
    for (const auto& [k, v] : bad) {
      try {
        b->make(options_of({{k, v}}));
        ADD_FAILURE() << name << ": " << k << "=" << v << " accepted";
      } catch (const OptionError& e) {
        EXPECT_NE(std::string(e.what()).find("'" + k + "'"), std::string::npos) << e.what();
      }
    }
    // The window is checked even with nonmonotonic steps off (Ceres checks it only when on).
    EXPECT_THROW(b->make(options_of({{"use_nonmonotonic_steps", "false"}, {"max_consecutive_nonmonotonic_steps", "0"}})),
                 OptionError);
    EXPECT_NO_THROW(b->make(options_of({{"use_nonmonotonic_steps", "on"}, {"max_consecutive_nonmonotonic_steps", "1"},
                                        {"jacobi_scaling", "false"}})));
  }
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
