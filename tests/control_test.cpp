// [controller] (model/controller.hpp): the discrete PI law by hand, its input errors, and the
// engine under control reaching its setpoints (Scenario*: the sanitizer CI skips it).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "engine_fixture.hpp"
#include "experiments/adaptive_run.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/ida_run.hpp"
#include "model/controller.hpp"
#include "model/engine_loader.hpp"
#include "model/hybrid.hpp"
#include "tests/residual_match.hpp"

namespace lpesim {
namespace {

model::ControllerSpec hand_spec() {
  model::ControllerSpec c;
  c.enabled = true;
  c.kp_1_Pa = 0.5;
  c.ki_1_Pa_s = 2.0;
  c.sample_s = 0.1;
  c.u_min = 0.0;
  c.u_max = 1.0;
  c.start_s = 1.0;
  return c;
}

TEST(Controller, PiLawWithClampingAntiWindupByHand) {
  const model::ControllerSpec c = hand_spec();
  // Open loop (t < start_s): the command is the valve's schedule, the integral tracks it so
  // that Kp e + I equals it (bumpless transfer): e = 5 - 3 = 2, I = 0.4 - 0.5 * 2.
  model::PiSample s = model::pi_sample(c, 0.5, 3.0, 5.0, 123.0, 0.4);
  EXPECT_DOUBLE_EQ(s.command, 0.4);
  EXPECT_DOUBLE_EQ(s.integral, -0.6);
  // Closed loop, unsaturated: e = 0.2, u = 0.5 * 0.2 + 0.3 = 0.4; I' = 0.3 + 2 * 0.1 * 0.2.
  s = model::pi_sample(c, 1.0, 4.8, 5.0, 0.3, 0.4);
  EXPECT_DOUBLE_EQ(s.command, 0.4);
  EXPECT_DOUBLE_EQ(s.integral, 0.34);
  // Saturated high: e = 3, v = 1.5 + 0.34 > 1, u = 1; I' = 0.34 + 0.6 = 0.94 is clamped to
  // u_max - Kp e = -0.5: the integral does not wind up past what holds the command on the limit.
  s = model::pi_sample(c, 1.1, 2.0, 5.0, s.integral, 0.4);
  EXPECT_DOUBLE_EQ(s.command, 1.0);
  EXPECT_DOUBLE_EQ(s.integral, -0.5);
  // The error reverses (e = -0.4): with clamping the command leaves the limit at once,
  // v = -0.2 - 0.5 < 0, u = 0 (the low limit), and I' >= u_min - Kp e = 0.2.
  s = model::pi_sample(c, 1.2, 5.4, 5.0, s.integral, 0.4);
  EXPECT_DOUBLE_EQ(s.command, 0.0);
  EXPECT_NEAR(s.integral, 0.2, 1e-15);  // 5.0 - 5.4 is -0.4 to within rounding
  // Zero error: the command is the integral, which holds.
  s = model::pi_sample(c, 1.3, 5.0, 5.0, 0.55, 0.4);
  EXPECT_DOUBLE_EQ(s.command, 0.55);
  EXPECT_DOUBLE_EQ(s.integral, 0.55);
}

std::string control_text() {
  std::ifstream in(testing::source_path("model/engines/re400_pc_control.toml"));
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = "../data/", to = testing::source_path("model/data/");
  s.replace(s.find(from), from.size(), to);
  return s;
}

std::string load_error(const std::string& text, const std::string& name) {
  const std::string p = testing::scratch_path("control") + "/" + name + ".toml";
  std::ofstream(p) << text;
  try {
    model::load_engine(p);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

TEST(Controller, BadValuesAreLocatedInputErrors) {
  const std::string t = control_text();
  std::string e = load_error(replaced(t, "element = \"rv\"", "element = \"cc_ox_inj\""), "not_valve");
  EXPECT_NE(e.find("controller.element"), std::string::npos) << e;
  EXPECT_NE(e.find("is not a valve"), std::string::npos) << e;
  e = load_error(replaced(t, "chamber = \"cc\"  ", "chamber = \"nope\"  "), "no_chamber");
  EXPECT_NE(e.find("no chamber named 'nope'"), std::string::npos) << e;
  e = load_error(replaced(t, "u_min = 0.05", "u_min = 1.0"), "limits");
  EXPECT_NE(e.find("controller.u_max"), std::string::npos) << e;
  e = load_error(replaced(t, "[5.0, 5.6e6]", "[5.0, -5.6e6]"), "setpoint");
  EXPECT_NE(e.find("controller.setpoint"), std::string::npos) << e;
  EXPECT_NE(e.find("must be > 0 Pa"), std::string::npos) << e;
  e = load_error(replaced(t, "sample_s = 5.0e-3", "sample_s = 0.0"), "sample");
  EXPECT_NE(e.find("controller.sample_s"), std::string::npos) << e;
  e = load_error(replaced(t, "sample_s = 5.0e-3", "sampl_s = 5.0e-3"), "typo");
  EXPECT_NE(e.find("sampl_s"), std::string::npos) << e;
}

// The time events: a sample is due at the first instant, then every Ts on the grid it set.
TEST(Controller, SampleInstantsAreTimeEventsOfTheHybridModel) {
  const std::string p = testing::scratch_path("control") + "/ok.toml";
  std::ofstream(p) << control_text();
  auto m = model::load_engine(p);
  const model::Hybrid h(*m);
  std::vector<double> y = m->initial_states();
  EXPECT_TRUE(std::isinf(h.next_sample(y.data())) && h.next_sample(y.data()) < 0);
  EXPECT_TRUE(h.sample(0.0, y.data()));
  EXPECT_DOUBLE_EQ(h.next_sample(y.data()), 5e-3);
  EXPECT_FALSE(h.sample(4e-3, y.data()));  // not yet: the held states stay
  EXPECT_TRUE(h.sample(5e-3, y.data()));
  const auto ts = h.sample_times(y.data(), 5e-3, 0.03);
  ASSERT_EQ(ts.size(), 4u);  // 0.01, 0.015, 0.02, 0.025
  EXPECT_NEAR(ts.front(), 0.01, 1e-15);
  EXPECT_NEAR(ts.back(), 0.025, 1e-15);
}

// The controller's rate equations: zero at the design point (the sensor reads p_c, the actuator
// sits at its command, the held states hold); the actuator's rate limited; prepared residuals
// bit for bit the templated ones.
TEST(Controller, RateEquationsAtDesignAndUnderTheRateLimit) {
  const std::string p = testing::scratch_path("control") + "/rates.toml";
  std::ofstream(p) << control_text();
  auto m = model::load_engine(p);
  std::vector<double> y = m->design_states(), x = m->design_unknowns();
  const model::Mode mode = m->mode_from_states(y.data());
  model::Context c{&mode, m->design_time(), nullptr};
  std::vector<double> delayed(m->delay_sources().size(), 0.0);
  c.delayed = delayed.data();
  const int pos = m->find_state("pc_ctrl.position"), cmd = m->find_state("pc_ctrl.command");
  ASSERT_GE(pos, 0);
  ASSERT_GE(cmd, 0);
  EXPECT_DOUBLE_EQ(y[pos], 0.7);  // the valve's design opening
  EXPECT_DOUBLE_EQ(x[m->find_unknown("rv.opening")], 0.7);
  for (int i = 0; i < m->n_unknowns(); ++i) {
    if (m->equation_names()[i].rfind("pc_ctrl:", 0) == 0) {
      EXPECT_EQ(m->reference_residual(i, x.data(), y.data(), c), 0.0) << m->equation_names()[i];
    }
  }
  std::string first;
  EXPECT_EQ(testing::mismatches(*m, y, x, mode, c.t, &first), 0) << first;
  // Command 1, position 0.2: (1 - 0.2) / 20 ms = 40 /s, limited to 2 /s.
  y[cmd] = 1.0;
  y[pos] = 0.2;
  const int rate = m->state_rate_var()[pos];
  for (int i = 0; i < m->n_unknowns(); ++i)
    if (m->equations()[i].kind == model::EqKind::CtrlActRate) {
      ASSERT_TRUE(m->solve_for(i, rate, x.data(), y.data(), c));
      EXPECT_DOUBLE_EQ(x[rate], 2.0);
    }
  EXPECT_EQ(testing::mismatches(*m, y, x, mode, c.t, &first), 0) << first;
}

double at(const experiments::History& h, double t, const std::string& col) {
  const size_t nc = h.columns.size(), c = std::find(h.columns.begin(), h.columns.end(), col) - h.columns.begin();
  EXPECT_LT(c, nc) << col;
  for (size_t r = 0; r * nc < h.data.size(); ++r)
    if (h.data[r * nc] >= t - 1e-9) return h.data[r * nc + c];
  return NAN;
}

TEST(ScenarioControl, ReachesEachSetpointWithinHalfPercentOnEulerAndIda) {
  const std::string p = testing::scratch_path("control") + "/run.toml";
  std::ofstream(p) << control_text();
  auto m = model::load_engine(p);
  experiments::RunConfig cfg;
  cfg.t_end_s = 5.0;
  experiments::History h;
  const auto s = experiments::run_euler(*m, cfg, h);
  ASSERT_TRUE(s.converged) << s.failure_reason;
  EXPECT_NEAR(at(h, 2.99, "p_cc_Pa"), 7.0e6, 0.005 * 7.0e6);
  EXPECT_NEAR(at(h, 4.99, "p_cc_Pa"), 6.3e6, 0.005 * 6.3e6);
  EXPECT_DOUBLE_EQ(at(h, 4.99, "p_cc_setpoint_Pa"), 6.3e6);
  EXPECT_DOUBLE_EQ(at(h, 0.5, "rv_opening"), 0.7);  // open loop: the valve's schedule
  EXPECT_LT(at(h, 4.99, "rv_opening"), 0.6);        // closed loop: less GG flow for 90 %
  // A step that does not divide Ts is split at each sample inside it: the samples stay on the
  // 5 ms grid, and the trajectory agrees with the finer run.
  experiments::RunConfig coarse;
  coarse.dt_s = 3e-4;
  coarse.output_interval_s = 3e-3;
  coarse.t_end_s = 3.0;
  experiments::History hc;
  ASSERT_TRUE(experiments::run_euler(*m, coarse, hc).converged);
  for (double t : {1.5, 2.4, 2.99}) {
    const double ts = at(hc, t, "pc_ctrl.t_sample_s");
    EXPECT_NEAR(ts / 5e-3, std::round(ts / 5e-3), 1e-6) << t;
    EXPECT_GT(ts, t - 5e-3 - 3e-3);
  }
  EXPECT_NEAR(at(hc, 2.99, "p_cc_Pa"), at(h, 2.99, "p_cc_Pa"), 1e-3 * 7.0e6);
  // IDA runs the same controller (its samples are breakpoints where it re-initialises).
  cfg.solver = "ida";
  cfg.t_end_s = 3.0;
  experiments::History hi;
  const auto si = experiments::run_ida(*m, cfg, hi);
  ASSERT_TRUE(si.converged) << si.failure_reason;
  EXPECT_NEAR(at(hi, 2.99, "p_cc_Pa"), at(h, 2.99, "p_cc_Pa"), 1e-3 * 7.0e6);
  // The adaptive integrator too: its steps land on every sample instant and take the sample.
  cfg.solver = "nested";
  experiments::AdaptiveOptions ao;
  ao.rtol = 1e-4;
  experiments::History ha;
  const auto sa = experiments::run_adaptive(*m, cfg, ao, ha);
  ASSERT_TRUE(sa.converged) << sa.failure_reason;
  for (double t : {1.5, 2.4, 2.99}) {
    const double ts = at(ha, t, "pc_ctrl.t_sample_s");
    EXPECT_NEAR(ts / 5e-3, std::round(ts / 5e-3), 1e-6) << t;
    EXPECT_GT(ts, t - 5e-3 - 1e-3) << t;  // no sample skipped (rows every 1 ms)
  }
  EXPECT_NEAR(at(ha, 2.99, "p_cc_Pa"), at(h, 2.99, "p_cc_Pa"), 1e-3 * 7.0e6);
}

}  // namespace
}  // namespace lpesim
