// IDA on the RE-400 start-up at the tolerance of the speed target (rtol 1e-4): the work it does
// (one KLU analysis, one restart per event and breakpoint, no error test failing at every step)
// and the trajectory it gives, against IDA at rtol 1e-10 and against nested Euler.
// It runs under the sanitizer build too (scripts/ci_extra.sh leaves out the group Startup only).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <variant>

#include "engine_fixture.hpp"
#include "experiments/engine_dae.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/ida_run.hpp"
#include "experiments/scenario.hpp"
#include "experiments/study_metrics.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;

namespace {

struct IdaRun {
  experiments::RunSummary summary;
  experiments::History history;
};

IdaRun run_ida(const std::string& rtol, const std::string& atol = "", double output_interval_s = 1e-3) {
  experiments::RunConfig cfg;
  cfg.solver = "ida";
  cfg.output_interval_s = output_interval_s;
  cfg.options.set("rtol", rtol);
  if (!atol.empty()) cfg.options.set("atol", atol);
  IdaRun r;
  r.summary = experiments::run_ida(reference_model(), cfg, r.history);
  return r;
}

long backend_count(const experiments::RunSummary& s, const std::string& key) {
  for (const auto& d : s.backend)
    if (d.key == key) return std::get<long>(d.value);
  ADD_FAILURE() << "no backend entry " << key;
  return -1;
}

experiments::Accuracy against(const experiments::History& run, const experiments::History& ref) {
  return experiments::compare_runs(run, ref, 7.0e6, 1500.0, 101325.0, 0.01, "p_cc_Pa", "omega_rad_s",
                                   {"p_cc_Pa", "p_gg_Pa"});
}

const IdaRun& at_1e4() {
  static const IdaRun r = run_ida("1e-4");
  return r;
}

}  // namespace

TEST(StartupIda, WorkIsOneAnalysisAndOneRestartPerEventOrBreakpoint) {
  const experiments::RunSummary& s = at_1e4().summary;
  ASSERT_FALSE(s.failed) << s.failure_reason;
  // The breakpoints the run stops at (valve-schedule and starter corners inside (0, 5 s)).
  experiments::History scratch;
  const experiments::EngineDae dae(reference_model(), scratch, 5.0, true);
  long breakpoints = 0;
  for (double b : dae.breakpoints()) breakpoints += b > 0.0 && b < 5.0;
  ASSERT_GT(breakpoints, 0);
  const long events = backend_count(s, "events"), reinits = backend_count(s, "reinitialisations");
  EXPECT_GT(events, 0);
  EXPECT_EQ(reinits, events + breakpoints);
  EXPECT_EQ(backend_count(s, "consistent_ic"), reinits + 1);
  // KLU: the pattern (the union over the modes) is analysed once; every Jacobian is factored
  // once, mostly on the previous pivots, also across the restarts: new pivots at the first
  // Jacobian and where the old order became unsound only (12 factorisations for 29 restarts at
  // rtol 1e-4, 2026-12-24).
  EXPECT_EQ(backend_count(s, "klu_symbolic_analyses"), 1);
  const long f = backend_count(s, "klu_factorizations"), rf = backend_count(s, "klu_refactorizations"),
             fresh = backend_count(s, "klu_pivot_refreshes");
  EXPECT_EQ(f + rf - fresh, s.jacobian_evaluations);
  EXPECT_EQ(f, 1 + fresh);
  EXPECT_LT(f, reinits);
  EXPECT_GT(rf, 10 * f);
  // With the rates tested relative to their value alone (rate_floor = 0), the error test failed
  // at every step from 1.3 to 2.0 s (about 800 failures in 4200 steps); with the floor, about 1
  // in 14.
  EXPECT_LT(backend_count(s, "error_test_failures"), s.steps / 8);
}

TEST(StartupIda, TrajectoryWithinToleranceOfTheTightReferenceAndOfNested) {
  const IdaRun& run = at_1e4();
  ASSERT_FALSE(run.summary.failed) << run.summary.failure_reason;
  const IdaRun ref = run_ida("1e-10", "1e-12");
  ASSERT_FALSE(ref.summary.failed) << ref.summary.failure_reason;
  const experiments::Accuracy a = against(run.history, ref.history);
  // 4.8e-5 and 3.5e-5 when IDA aimed at every output time; 3.7e-5 and 2.7e-5 since it steps
  // regardless of them (build/lpesim run model/engines/re400.toml --solver ida
  // --solver-option rtol=1e-4 against rtol=1e-10, atol=1e-12).
  EXPECT_LE(a.pcc_max_outside, 6e-5);
  EXPECT_LE(a.omega_max_outside, 6e-5);
  EXPECT_LE(a.pcc_rms, 3e-4);
  EXPECT_EQ(a.events_missing, 0);
  EXPECT_LE(a.event_dt_max_s, 1e-3);  // the output grid
  // The same hybrid events as the tight reference (mode changes), none missed, and no
  // chattering root: at most a few root returns that changed nothing. The reference has 4 since
  // restarts take the algebraic rates from the right (corner_rates), 2 before: SV8's closed-stop
  // impact twice at 0.4695 s (put on the stop, not held), and its release guard twice at
  // 1.2510 s, located 1.2e-12 and then 6.5e-17 before its crossing.
  EXPECT_EQ(run.summary.mode_changes, ref.summary.mode_changes);
  EXPECT_LE(backend_count(run.summary, "events"), run.summary.mode_changes + 6);
  EXPECT_LE(backend_count(ref.summary, "events"), ref.summary.mode_changes + 6);

  experiments::RunConfig cfg;
  cfg.solver = "nested";
  cfg.dt_s = 1e-4;
  experiments::History nested;
  const experiments::RunSummary ns = experiments::run_euler(reference_model(), cfg, nested);
  ASSERT_FALSE(ns.failed) << ns.failure_reason;
  const experiments::Accuracy b = against(run.history, nested);
  // Nested Euler at dt 1e-4 is itself 1.5e-4 (p_cc) from the reference outside the ignitions.
  EXPECT_LE(b.pcc_max_outside, 3e-4);
  EXPECT_LE(b.omega_max_outside, 3e-4);
  EXPECT_EQ(b.events_missing, 0);
}

// history.csv's 1 ms output interval against 0.1 s: the same steps, Newton iterations,
// Jacobians, root evaluations and events (outputs are interpolated within the steps taken), so
// the same trajectory. When IDA aimed at every output time the 1 ms run took 3371 steps against
// 3361, 8591 root evaluations against 3621, and 60 % more instructions.
TEST(StartupIda, WorkDoesNotDependOnTheOutputInterval) {
  const IdaRun& fine = at_1e4();
  const IdaRun coarse = run_ida("1e-4", "", 0.1);
  ASSERT_FALSE(fine.summary.failed) << fine.summary.failure_reason;
  ASSERT_FALSE(coarse.summary.failed) << coarse.summary.failure_reason;
  EXPECT_EQ(fine.summary.steps, coarse.summary.steps);
  EXPECT_EQ(fine.summary.nonlinear_iterations, coarse.summary.nonlinear_iterations);
  EXPECT_EQ(fine.summary.residual_evaluations, coarse.summary.residual_evaluations);
  EXPECT_EQ(fine.summary.jacobian_evaluations, coarse.summary.jacobian_evaluations);
  for (const char* key : {"root_evaluations", "events", "reinitialisations", "error_test_failures"})
    EXPECT_EQ(backend_count(fine.summary, key), backend_count(coarse.summary, key)) << key;
  ASSERT_EQ(coarse.history.rows(), 51);
  ASSERT_EQ(fine.history.rows(), 5001);
  const size_t nc = fine.history.columns.size();
  ASSERT_EQ(coarse.history.columns, fine.history.columns);
  for (int r = 0; r < coarse.history.rows(); ++r)
    for (size_t c = 0; c < nc; ++c) {
      const double a = coarse.history.data[r * nc + c], b = fine.history.data[100 * r * nc + c];
      // The output times themselves differ by rounding (0.1 k against 0.001 (100 k)).
      EXPECT_NEAR(a, b, 1e-9 * std::max(1.0, std::abs(a))) << fine.history.columns[c] << " at row " << r;
    }
}

// The study's reference on the shutdown (experiments/scenarios/shutdown.toml) at rtol 1e-10:
// after the steady tenth of a second IDA restarts at the valve's first corner. Its first step
// there once came from the segment's length (5e-5 s), and ten error-test failures stopped the
// run at 2.05 s (IDA_ERR_FAIL).
namespace {
// A committed scenario by IDA at the study's reference tolerances (rtol 1e-10, atol 1e-12).
experiments::RunSummary reference_run(const std::string& scenario, const char* corner_rates = "true") {
  experiments::Scenario s =
      experiments::read_scenario(lpesim::testing::source_path("experiments/scenarios/" + scenario + ".toml"));
  experiments::ScenarioRun sr =
      experiments::prepare_scenario_run(lpesim::testing::source_path("model/engines/re400.toml"), s, 0);
  experiments::RunConfig cfg;
  cfg.solver = "ida";
  cfg.options.set("rtol", "1e-10");
  cfg.options.set("atol", "1e-12");
  cfg.options.set("corner_rates", corner_rates);
  sr.start(cfg);
  experiments::History h;
  experiments::RunSummary sum = experiments::run_ida(*sr.model, cfg, h);
  if (sum.converged) {
    EXPECT_NEAR(sum.t_end_s, sr.t_end_s, 1e-9) << scenario;
  }
  return sum;
}
}  // namespace

TEST(ScenarioIda, TheShutdownReferenceRestartsAtTheValvesCorner) {
  const experiments::RunSummary sum = reference_run("shutdown");
  EXPECT_TRUE(sum.converged) << sum.failure_reason;
}

// At the regulator's ramp corner (t = 2.05 s) the algebraic unknowns' rates jump. IDACalcIC
// leaves their y' as before the restart, and at rtol 1e-10 the first error test then failed
// until h reached hmin; with the rates from the right (corner_rates, EngineDae::algebraic_rates)
// the reference completes.
TEST(ScenarioIda, TheReferenceRestartsAtTheRegulatorsRampCornerWithTheRatesFromTheRight) {
  const experiments::RunSummary with = reference_run("regulator_plus30");
  EXPECT_TRUE(with.converged) << with.failure_reason;
  EXPECT_GT(backend_count(with, "corner_rates"), 0);
  const experiments::RunSummary without = reference_run("regulator_plus30", "false");
  EXPECT_FALSE(without.converged);
  EXPECT_NE(without.failure_reason.find("2.05"), std::string::npos) << without.failure_reason;
}

// What limits IDA's steps at rtol 1e-4 (option step_limits; results/ida_options/README.md): the
// valve of the stabilizer SV8, its velocity and that velocity's rate, while it moves, from its
// line's fill (0.47 s) until it rests on its open stop (0.73 s). The option only observes: the
// run is the same.
TEST(StartupIda, StepLimitsNameTheValveOfSv8AndChangeNothing) {
  experiments::RunConfig cfg;
  cfg.solver = "ida";
  cfg.output_interval_s = 1e-3;
  cfg.options.set("rtol", "1e-4");
  cfg.options.set("step_limits", "true");
  experiments::History h;
  const experiments::RunSummary s = experiments::run_ida(reference_model(), cfg, h);
  ASSERT_TRUE(s.converged) << s.failure_reason;
  EXPECT_EQ(s.steps, at_1e4().summary.steps);
  EXPECT_EQ(h.data, at_1e4().history.data);
  const std::vector<solvers::Details>* limits = nullptr;
  for (const auto& d : s.backend)
    if (d.key == "step_limits") limits = &std::get<std::vector<solvers::Details>>(d.value);
  ASSERT_NE(limits, nullptr);
  ASSERT_GE(limits->size(), 2u);
  auto component = [&](size_t i) { return std::get<std::string>((*limits)[i][0].value); };
  auto steps = [&](size_t i) { return std::get<long>((*limits)[i][1].value); };
  for (size_t i = 0; i < 2; ++i)
    EXPECT_TRUE(component(i) == "sv8.v_m_s" || component(i) == "sv8.v_m_s_rate") << i << ": " << component(i);
  EXPECT_GT(steps(0) + steps(1), s.steps / 3) << "of " << s.steps << " steps";
  for (size_t i = 1; i < limits->size(); ++i) EXPECT_LE(steps(i), steps(i - 1));
  for (const auto& d : at_1e4().summary.backend) EXPECT_NE(d.key, "step_limits") << "listed without the option";
}
