// Every algebraic back end on the engine model itself: from a perturbed guess at the design
// point it either finds the design solution or reports failure — never a wrong root.
#include <gtest/gtest.h>

#include <cmath>

#include "experiments/engine_system.hpp"
#include "solvers/registry.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;

class BackendOnEngine : public ::testing::TestWithParam<std::string> {};

TEST_P(BackendOnEngine, FindsTheDesignPointOrReportsFailure) {
  const auto& m = lpesim::testing::reference_model();
  const auto* info = solvers::find_backend(GetParam());
  ASSERT_NE(info, nullptr);
  auto solver = info->make(solvers::OptionMap());
  std::vector<double> y = m.design_states(), exact = m.design_unknowns(), delayed(m.delay_sources().size(), 0.0);
  model::Mode mode = m.mode_from_states(y.data());
  experiments::EngineStepSystem sys(m);
  sys.set_step(y.data(), m.design_time(), &mode, delayed.data());
  std::vector<double> x = exact;
  for (size_t i = 0; i < x.size(); ++i) x[i] *= 1.0 + 1e-3 * std::sin(2.0 + i);  // a time step's worth off
  auto rep = solver->solve(sys, x.data());
  std::vector<double> r(m.n_unknowns());
  sys.residual(x.data(), r.data());
  double norm = 0;
  for (double v : r) norm = std::max(norm, std::abs(v));
  EXPECT_NEAR(rep.residual_norm, norm, 1e-12 + 1e-6 * norm) << "the report must state the residual at the returned x";
  if (!rep.converged) {
    EXPECT_FALSE(rep.reason.empty());
    GTEST_SKIP() << GetParam() << " did not converge (reported): " << rep.reason;
  }
  EXPECT_LE(norm, 1e-8);
  // The same root. The burnt-out starter's stage is excluded: with no expansion work its
  // spouting velocity sits on the 1 m/s floor, where the velocity ratio is ill-conditioned
  // (it does not matter: its power is zero).
  for (int i = 0; i < m.n_unknowns(); ++i) {
    const std::string& n = m.unknowns()[i].name;
    if (n.rfind("turbine.starter.", 0) == 0) continue;
    EXPECT_NEAR(x[i], exact[i], 1e-5 * m.unknowns()[i].scale) << n;
  }
}

INSTANTIATE_TEST_SUITE_P(AllAlgebraic, BackendOnEngine,
                         ::testing::Values("newton", "broyden", "kinsol", "kinsol-picard", "kinsol-anderson",
                                           "ceres-lm", "ceres-dogleg", "nlopt-lbfgs", "nlopt-slsqp", "minpack-hybrj"),
                         [](const auto& info) {
                           std::string s = info.param;
                           for (char& c : s) if (c == '-') c = '_';
                           return s;
                         });

TEST(BackendOnEngine, NewtonTypeBackEndsConvergeAtTheDesignPoint) {
  // The Newton-type methods must not merely report: they solve this well-posed step.
  const auto& m = lpesim::testing::reference_model();
  for (const char* name : {"newton", "kinsol", "minpack-hybrj"}) {
    auto solver = solvers::find_backend(name)->make(solvers::OptionMap());
    std::vector<double> y = m.design_states(), x = m.design_unknowns(), delayed(m.delay_sources().size(), 0.0);
    model::Mode mode = m.mode_from_states(y.data());
    experiments::EngineStepSystem sys(m);
    sys.set_step(y.data(), m.design_time(), &mode, delayed.data());
    for (size_t i = 0; i < x.size(); ++i) x[i] *= 1.0 + 1e-3 * std::sin(2.0 + i);
    auto rep = solver->solve(sys, x.data());
    EXPECT_TRUE(rep.converged) << name << ": " << rep.reason;
  }
}
