// The adaptive integrator (experiments/adaptive_run.hpp) on the reference engine: the nominal
// start-up with nested at every stage ends at the design point, its mode changes (fills,
// ignitions) come within 1 ms of the fixed-step Euler loop's, history.csv keeps the Euler
// loop's rows and columns, and its bad inputs are refused with a clear message. The sanitizer
// build runs these too: scripts/ci_extra.sh leaves out the group Startup only, not StartupAdaptive.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "experiments/adaptive_run.hpp"
#include "experiments/engine_system.hpp"
#include "experiments/study_metrics.hpp"
#include "solvers/options.hpp"
#include "tests/design_point.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;

namespace {

experiments::Accuracy against(const experiments::History& run, const experiments::History& ref) {
  return experiments::compare_runs(run, ref, 7.0e6, 1500.0, 101325.0, 0.01, "p_cc_Pa", "omega_rad_s",
                                   {"p_cc_Pa", "p_gg_Pa"});
}

// Issue 12's accuracy: every fill and ignition within 1 ms of the reference's (1 ms is one
// output row), p_cc and omega within 1 % outside the ignitions.
void expect_one_percent(const experiments::History& run, const experiments::History& ref) {
  const experiments::Accuracy a = against(run, ref);
  EXPECT_EQ(a.events_missing, 0);
  EXPECT_LE(a.event_dt_max_s, 1e-3 + 1e-9);
  EXPECT_LE(a.pcc_max_outside, 0.01);
  EXPECT_LE(a.omega_max_outside, 0.01);
}

}  // namespace

TEST(StartupAdaptive, NestedReachesTheDesignPointWithTheEulerLoopsEvents) {
  const auto& m = reference_model();
  experiments::RunConfig cfg;
  experiments::AdaptiveOptions ao;
  ao.rtol = 1e-4;  // the tolerance that meets 1 % on p_cc and omega (adaptive_run.hpp)
  experiments::History h, euler;
  const experiments::RunSummary s = experiments::run_adaptive(m, cfg, ao, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_EQ(s.integrator, "adaptive-bs32");
  EXPECT_LE(s.max_scaled_residual, 1e-8);
  const experiments::RunSummary se = experiments::run_euler(m, cfg, euler);
  ASSERT_FALSE(se.failed) << se.failure_reason;
  // The same rows (every output interval from 0 to 5 s) and columns as the Euler loop's.
  ASSERT_EQ(h.columns, euler.columns);
  ASSERT_EQ(h.rows(), euler.rows());
  for (int i = 0; i < h.rows(); i += 997) EXPECT_NEAR(h.at(i, "t_s"), euler.at(i, "t_s"), 1e-9);
  const int last = h.rows() - 1;
  EXPECT_NEAR(h.at(last, "t_s"), 5.0, 1e-9);
  // The design point of Table 1, within half a percent (as the Euler start-up test).
  lpesim::testing::expect_table1(h, last, 0.005);
  // Every fill and ignition within 1 ms of the Euler loop's (which locates them too), as read
  // off the 1 ms output rows (so 1 ms is one row), and the accuracy the issue asks for.
  expect_one_percent(h, euler);
  EXPECT_GT(s.events, 0);
  // Far fewer steps than the Euler loop's 50 000, and the counts add up: each accepted or
  // rejected BS32 step solves 3 stages, plus the start, the events and their resets.
  EXPECT_LT(s.steps, se.steps / 5);
  EXPECT_GE(s.algebraic_solves, 3L * (s.steps + s.steps_rejected - s.stage_solve_failures));
  EXPECT_NE(s.to_json().find("\"integrator\": \"adaptive-bs32\""), std::string::npos);
  EXPECT_NE(s.to_json().find("\"steps_rejected\": "), std::string::npos);
}

// The linearly implicit pair: limited by accuracy, not by the engine's fastest poles (about
// -1e3 1/s), it meets 1 % at a looser tolerance in a tenth of BS32's steps.
TEST(StartupAdaptive, Ros23MeetsOnePercentInAFractionOfTheExplicitPairsSteps) {
  const auto& m = reference_model();
  experiments::RunConfig cfg;
  experiments::AdaptiveOptions ao;
  ao.pair = "ros23";
  ao.rtol = 3e-3;
  experiments::History h, euler;
  const experiments::RunSummary s = experiments::run_adaptive(m, cfg, ao, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_EQ(s.integrator, "adaptive-ros23");
  EXPECT_EQ(s.stiffness_rejections, 0);
  const experiments::RunSummary se = experiments::run_euler(m, cfg, euler);
  ASSERT_FALSE(se.failed) << se.failure_reason;
  ASSERT_EQ(h.rows(), euler.rows());
  lpesim::testing::expect_table1(h, h.rows() - 1, 0.005);
  expect_one_percent(h, euler);
  // BS32 takes about 2100 steps at any tolerance (adaptive_run.hpp); ros23 about 135 here.
  EXPECT_LT(s.steps, 300);
  // One Jacobian estimate per step start: a solve for each state some equation reads (5 of
  // RE-400's 23: the fill fractions are read by no equation) and one for T (more where a
  // difference is refused), and two new stage solves per attempt.
  experiments::EngineStepSystem sys(m);
  std::vector<int> cols(sys.state_sparsity().col);
  std::sort(cols.begin(), cols.end());
  const long read = std::unique(cols.begin(), cols.end()) - cols.begin();
  EXPECT_EQ(read, 5);
  EXPECT_EQ(s.jacobian_estimates, s.steps) << "one per step start; a rejected step retries with its J";
  EXPECT_GE(s.algebraic_solves, s.jacobian_estimates * (read + 1) + 2 * s.steps);
  EXPECT_NE(s.to_json().find("\"jacobian_estimates\": "), std::string::npos);
}

TEST(Adaptive, BadOptionsAreRefusedWithTheirName) {
  const auto& m = reference_model();
  experiments::RunConfig cfg;
  experiments::History h;
  experiments::AdaptiveOptions ao;
  ao.pair = "rk45";
  try {
    experiments::run_adaptive(m, cfg, ao, h);
    FAIL() << "an unknown pair was accepted";
  } catch (const solvers::OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("rk45"), std::string::npos) << e.what();
  }
  ao = {};
  cfg.events = "step";
  EXPECT_THROW(experiments::run_adaptive(m, cfg, ao, h), solvers::OptionError);
  cfg.events = "locate";
  cfg.solver = "ida";
  EXPECT_THROW(experiments::run_adaptive(m, cfg, ao, h), std::invalid_argument);
}

// A short run (0.2 s: the first fills) with the smallest step limit above what the error
// control needs: it must fail located, with its reason, not loop or crash.
TEST(StartupAdaptive, AStepSizeUnderflowIsALocatedFailure) {
  const auto& m = reference_model();
  experiments::RunConfig cfg;
  cfg.t_end_s = 0.2;
  experiments::AdaptiveOptions ao;
  ao.rtol = 1e-9;
  ao.h_min_s = 1e-4;  // the tolerance needs far smaller steps at the start
  experiments::History h;
  const experiments::RunSummary s = experiments::run_adaptive(m, cfg, ao, h);
  ASSERT_TRUE(s.failed);
  EXPECT_NE(s.failure_reason.find("step size underflow"), std::string::npos) << s.failure_reason;
  EXPECT_LT(s.failure_t_s, 0.2);
}
