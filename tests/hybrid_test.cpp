// The hybrid model defined once (model/hybrid.hpp): the resets of its guards on hand-made
// states, and the consequence the definition exists for — nested inside Euler and IDA on the
// whole DAE integrate the same hybrid system, so their difference falls with dt as Euler's
// order says, to below 5e-5 (relative to the design values, outside the ignition instants)
// at dt = 2e-5 s against IDA at rtol 1e-10.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "experiments/euler_run.hpp"
#include "experiments/ida_run.hpp"
#include "experiments/scenario.hpp"
#include "experiments/study_metrics.hpp"
#include "model/hybrid.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;

namespace {

struct Point {
  std::vector<double> y, x;
  model::Mode mode;
};

// The design point, with the first diaphragm moved by the test.
Point design_point() {
  const auto& m = reference_model();
  Point p{m.design_states(), m.design_unknowns(), {}};
  m.update_mode(p.y.data(), p.mode);
  return p;
}

}  // namespace

TEST(Hybrid, AnImpactOnTheClosedStopIsInelasticAndHoldsWhileTheForcePushesIntoIt) {
  const auto& m = reference_model();
  const model::Hybrid h(m);
  ASSERT_EQ(h.stops().size(), 1u);
  const model::DiaphragmStop& d = h.stops()[0];
  Point p = design_point();
  p.y[d.x_state] = -1e-6;  // just through the stop, still moving in
  p.y[d.v_state] = -0.05;
  p.x[d.Fd] = 0;
  p.x[d.Fs] = 100.0, p.x[d.Fp] = 300.0;  // net force 200 N towards closed
  EXPECT_TRUE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.y[d.x_state], 0.0);
  EXPECT_EQ(p.y[d.v_state], 0.0);
  EXPECT_EQ(p.mode.stop[d.elem], -1);
  // Held: the impact guards are inactive, the release guard positive while the force pushes.
  std::vector<double> g(h.n_guards());
  h.guards(p.y.data(), p.x.data(), p.mode, g.data());
  EXPECT_GT(*std::min_element(g.begin(), g.end()), 0.0);
  // The force reverses: released, and it moves off freely.
  p.x[d.Fs] = 301.0;
  h.guards(p.y.data(), p.x.data(), p.mode, g.data());
  EXPECT_LT(*std::min_element(g.begin(), g.end()), 0.0);
  EXPECT_TRUE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.mode.stop[d.elem], 0);
  EXPECT_FALSE(h.reset(p.y.data(), p.x.data(), p.mode)) << "a released diaphragm at rest is not taken again";
}

TEST(Hybrid, AnImpactAgainstAForceThatPullsItOffStopsItButDoesNotHoldIt) {
  const model::Hybrid h(reference_model());
  const model::DiaphragmStop& d = h.stops()[0];
  Point p = design_point();
  p.y[d.x_state] = -1e-7;
  p.y[d.v_state] = -0.01;
  p.x[d.Fd] = -5.0;  // damping: ignored once it is at rest
  p.x[d.Fs] = 310.0, p.x[d.Fp] = 300.0;
  EXPECT_TRUE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.y[d.x_state], 0.0);
  EXPECT_EQ(p.y[d.v_state], 0.0);
  EXPECT_EQ(p.mode.stop[d.elem], 0);
  // Moving off the stop (v > 0 at x = 0) is no impact.
  p.y[d.v_state] = 0.01;
  EXPECT_FALSE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.y[d.v_state], 0.01);
}

// The speed's lower limit 0 is a stop: a turbopump that comes to rest while the net torque
// would turn it backwards is held there (its rate 0) until the torque turns it forwards.
TEST(Hybrid, ATurbopumpThatComesToRestAgainstItsTorqueIsHeldUntilTheTorqueReverses) {
  const auto& m = reference_model();
  const model::Hybrid h(m);
  const int w = m.find_state("turbopump.omega_rad_s"), tq = m.find_unknown("shaft.torque_net_N_m");
  const int rate = m.state_rate_var()[w];
  ASSERT_GE(w, 0);
  ASSERT_GE(tq, 0);
  Point p = design_point();
  p.y[w] = -1e-3;  // a fixed step overshot the rest
  p.x[tq] = -50.0;
  EXPECT_TRUE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.y[w], 0.0);
  EXPECT_EQ(p.mode.shaft_held, 1);
  // Held: its rate is 0 whatever the torque (the law's residual and the prepared op alike).
  std::vector<double> delayed(m.delay_sources().size(), 0.0);
  const model::Context c{&p.mode, m.design_time(), delayed.data()};
  const int rate_eq = [&] {
    for (int i = 0; i < m.n_unknowns(); ++i)
      if (m.equation_names()[i] == "shaft: Eq. 9") return i;
    return -1;
  }();
  ASSERT_GE(rate_eq, 0);
  p.x[rate] = 0.0;
  EXPECT_EQ(m.residual(rate_eq, p.x.data(), p.y.data(), c), 0.0);
  EXPECT_EQ(m.reference_residual(rate_eq, p.x.data(), p.y.data(), c), 0.0);
  std::vector<double> g(h.n_guards());
  h.guards(p.y.data(), p.x.data(), p.mode, g.data());
  EXPECT_GT(*std::min_element(g.begin(), g.end()), 0.0);
  // The torque turns positive: released.
  p.x[tq] = 1.0;
  h.guards(p.y.data(), p.x.data(), p.mode, g.data());
  EXPECT_LT(*std::min_element(g.begin(), g.end()), 0.0);
  EXPECT_TRUE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.mode.shaft_held, 0);
  EXPECT_FALSE(h.reset(p.y.data(), p.x.data(), p.mode)) << "a released shaft at rest is not taken again";
  EXPECT_NE(m.residual(rate_eq, p.x.data(), p.y.data(), c), 0.0);  // free: omega' = torque / I again
}

// At rest against a forward torque it stops on the limit but is not held.
TEST(Hybrid, ATurbopumpAtRestWithAForwardTorqueIsNotHeld) {
  const auto& m = reference_model();
  const model::Hybrid h(m);
  const int w = m.find_state("turbopump.omega_rad_s"), tq = m.find_unknown("shaft.torque_net_N_m");
  Point p = design_point();
  p.y[w] = 0.0;
  p.x[tq] = 5.0;
  EXPECT_FALSE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.mode.shaft_held, 0);
}

TEST(Hybrid, AFillThatReachesOneMakesTheElementFullAndChangesTheMode) {
  const auto& m = reference_model();
  const model::Hybrid h(m);
  Point p{m.initial_states(), m.initial_unknowns(), {}};
  m.update_mode(p.y.data(), p.mode);
  h.initial_stops(p.y.data(), p.mode);  // at rest the spring holds the diaphragm open
  const int fill = m.find_state("dv10.fill");
  ASSERT_GE(fill, 0);
  p.y[fill] = 1.0 - 1e-12;  // a located root lands within its tolerance of full
  EXPECT_TRUE(h.reset(p.y.data(), p.x.data(), p.mode));
  EXPECT_EQ(p.y[fill], 1.0);
  std::vector<double> g(h.n_guards());
  h.guards(p.y.data(), p.x.data(), p.mode, g.data());
  EXPECT_GT(*std::min_element(g.begin(), g.end()), 0.0) << "after the reset no guard has crossed";
}

namespace {

experiments::History run(const std::string& solver, double dt, const std::string& rtol = "") {
  experiments::RunConfig cfg;
  cfg.solver = solver;
  cfg.dt_s = dt;
  if (!rtol.empty()) {
    cfg.options.set("rtol", rtol);
    cfg.options.set("atol", "1e-12");
  }
  experiments::History h;
  auto s = solver == "ida" ? experiments::run_ida(reference_model(), cfg, h)
                           : experiments::run_euler(reference_model(), cfg, h);
  EXPECT_FALSE(s.failed) << solver << ": " << s.failure_reason;
  return h;
}

experiments::Accuracy against(const experiments::History& run, const experiments::History& ref) {
  return experiments::compare_runs(run, ref, 7.0e6, 1500.0, 101325.0, 0.01, "p_cc_Pa", "omega_rad_s",
                                   {"p_cc_Pa", "p_gg_Pa"});
}

}  // namespace

// Before the stops were one definition, IDA let the diaphragm pass through its closed stop
// (to about -2.25e-4 m at t = 0.47 s) where the Euler loop stopped it, and the two disagreed by
// about 1.2e-4 in omega whatever dt and rtol. (StartupHybrid runs under the sanitizer build too:
// scripts/ci_extra.sh leaves out the group Startup only.)
TEST(StartupHybrid, NestedAndIdaConvergeToTheSameTrajectory) {
  const experiments::History ida = run("ida", 1e-4, "1e-10");
  double x_min = 1.0;
  for (int i = 0; i < ida.rows(); ++i) x_min = std::min(x_min, ida.at(i, "sv8.x_m"));
  EXPECT_GE(x_min, 0.0) << "the diaphragm passed through its closed stop";
  const experiments::Accuracy coarse = against(run("nested", 1e-4), ida);
  const experiments::Accuracy fine = against(run("nested", 2e-5), ida);
  EXPECT_LE(fine.pcc_max_outside, 5e-5);
  EXPECT_LE(fine.omega_max_outside, 5e-5);
  // First order: a fifth of the step, a fifth of the difference (within a factor 1.6).
  EXPECT_GE(coarse.pcc_max_outside / fine.pcc_max_outside, 5.0 / 1.6);
  EXPECT_GE(coarse.omega_max_outside / fine.omega_max_outside, 5.0 / 1.6);
  EXPECT_LE(fine.event_dt_max_s, 1e-3);
}

// The paper's variable limits are counted per state and reported (summary.json's
// "limited_states"): with the events left to the end of the step (the paper's program) every
// fill fraction overshoots 1 once, is limited back, and then stays; located, a fill lands on 1.
TEST(StartupHybrid, EveryLimitingIsCountedPerState) {
  const auto& m = reference_model();
  int fills = 0;
  for (const auto& s : m.states()) fills += s.name.size() > 5 && s.name.substr(s.name.size() - 5) == ".fill";
  ASSERT_EQ(fills, 18);
  for (const char* events : {"step", "locate"}) {
    experiments::RunConfig cfg;
    cfg.events = events;
    experiments::History h;
    auto s = experiments::run_euler(m, cfg, h);
    ASSERT_FALSE(s.failed) << s.failure_reason;
    long fill_limits = 0;
    for (auto& [name, n] : s.limited_states) {
      EXPECT_GT(n, 0) << name;
      if (name.find(".fill") != std::string::npos) fill_limits += n;
    }
    if (std::string(events) == "step") {
      EXPECT_EQ(fill_limits, 18) << "each fill once";
      EXPECT_EQ(nlohmann::json::parse(s.to_json()).at("limited_states").value("dv10.fill", 0L), 1) << s.to_json();
    } else {
      EXPECT_LE(fill_limits, 18);
    }
  }
}

// experiments/scenarios/nominal_smooth10.toml (every smooth join 10x wider): at rest the net
// torque would turn the turbopump backwards. The Euler loop used to clamp the speed at its
// limit 0 at every step (294 steps), and IDA, which knows no state limits, spun it backwards
// (-79 rad/s at 0.05 s) and failed at 0.977 s. With the stop both hold it at 0 until the torque
// reverses, and the study's reference (IDA at rtol 1e-10) completes the scenario, on nested's
// trajectory (1 s of it: 0.2 s in Release, 1.3 s under the sanitizers).
TEST(StartupHybrid, TheTurbopumpHeldAtRestByItsStopInEveryIntegrator) {
  const experiments::Scenario sc =
      experiments::read_scenario(lpesim::testing::source_path("experiments/scenarios/nominal_smooth10.toml"));
  const experiments::ScenarioRun sr =
      experiments::prepare_scenario_run(lpesim::testing::source_path("model/engines/re400.toml"), sc, 0);
  auto config = [&](const std::string& solver) {
    experiments::RunConfig cfg;
    cfg.solver = solver;
    sr.start(cfg);
    cfg.t_end_s = 1.0;
    if (solver == "ida") {
      cfg.options.set("rtol", "1e-10");
      cfg.options.set("atol", "1e-12");
    }
    return cfg;
  };
  experiments::History hn, hi;
  const experiments::RunSummary sn = experiments::run_euler(*sr.model, config("nested"), hn);
  ASSERT_TRUE(sn.converged) << sn.failure_reason;
  for (auto& [name, n] : sn.limited_states) EXPECT_NE(name, "turbopump.omega_rad_s") << n << " times";
  int held_rows = 0;
  for (int i = 0; i < hn.rows(); ++i) held_rows += hn.at(i, "omega_rad_s") == 0.0;
  EXPECT_GE(held_rows, 20) << "held at exactly 0 for tens of ms";
  const experiments::RunSummary si = experiments::run_ida(*sr.model, config("ida"), hi);
  ASSERT_TRUE(si.converged) << si.failure_reason;
  double w_min = 1.0;
  for (int i = 0; i < hi.rows(); ++i) w_min = std::min(w_min, hi.at(i, "omega_rad_s"));
  EXPECT_GE(w_min, 0.0);
  const experiments::Accuracy a = experiments::compare_runs(hn, hi, 7.0e6, 1500.0, 101325.0, 0.01, "p_cc_Pa",
                                                            "omega_rad_s", {"p_cc_Pa", "p_gg_Pa"});
  EXPECT_LE(a.omega_max_outside, 1e-3);
}
