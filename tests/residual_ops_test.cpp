// The full residual runs through prepared ops (EngineModel::residuals, after every step), and so
// does a single one (EngineModel::residual, the loops' closing equations); the templated
// residual<double> is the reference. They must agree bit for bit, in every mode the
// start-up passes through and off the solution (negative flows, closed valves, dry nodes).
#include <gtest/gtest.h>

#include <cmath>

#include "experiments/euler_run.hpp"
#include "tests/engine_fixture.hpp"
#include "tests/residual_match.hpp"

using namespace lpesim;
using lpesim::testing::mismatches;

TEST(ResidualOps, MatchTheTemplatedResidualAtTheDesignPoint) {
  const auto& m = lpesim::testing::reference_model();
  auto y = m.design_states(), x = m.design_unknowns();
  std::string what;
  EXPECT_EQ(mismatches(m, y, x, m.mode_from_states(y.data()), m.design_time(), &what), 0) << what;
}

TEST(ResidualOps, MatchTheTemplatedResidualThroughTheStartUpAndOffTheSolution) {
  const auto& m = lpesim::testing::reference_model();
  experiments::RunConfig cfg;
  cfg.t_end_s = 1.5;
  cfg.dt_s = 1e-4;
  int states = 0, bad = 0;
  std::string what;
  std::vector<model::Mode> modes_seen;
  cfg.observer = [&](long k, double t, const double* yp, const double* xp, const model::Mode& mode) {
    if (k % 250 != 0) return true;
    std::vector<double> y(yp, yp + m.n_states()), x(xp, xp + m.n_unknowns());
    bad += mismatches(m, y, x, mode, t, &what);
    // Off the solution: every unknown moved by up to 150 % of its scale, so flows reverse.
    for (int i = 0; i < m.n_unknowns(); ++i) x[i] += 1.5 * m.unknowns()[i].scale * std::sin(0.7 * i + k);
    bad += mismatches(m, y, x, mode, t, &what);
    ++states;
    bool seen = false;
    for (auto& s : modes_seen) seen = seen || s == mode;
    if (!seen) modes_seen.push_back(mode);
    return true;
  };
  experiments::History h;
  auto s = experiments::run_euler(m, cfg, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_GT(states, 50);
  EXPECT_GE(modes_seen.size(), 8u);  // filling, ignitions, stops: the mode-dependent forms
  EXPECT_EQ(bad, 0) << what;
}
