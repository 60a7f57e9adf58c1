// The hydromechanical regulator (model/components/regulator.cpp): its force balance and flow
// split at hand-computed states, its design point, the nested plan's third loop level that its
// internal division makes, and the regulator engine's start-up (run under the sanitizer build
// too: scripts/ci_extra.sh leaves out the group Startup only).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "engine_fixture.hpp"
#include "experiments/adaptive_run.hpp"
#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "model/engine_loader.hpp"
#include "model/hybrid.hpp"
#include "solvers/nested/nested_solver.hpp"
#include "tests/residual_match.hpp"

namespace lpesim {
namespace {

std::string regulator_text() {
  std::ifstream in(testing::source_path("model/engines/re400_regulator.toml"));
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = "../data/", to = testing::source_path("model/data/");
  s.replace(s.find(from), from.size(), to);
  return s;
}

std::unique_ptr<model::EngineModel> regulator_model(const std::string& text = regulator_text(), const std::string& name = "reg") {
  const std::string p = testing::scratch_path("regulator") + "/" + name + ".toml";
  std::ofstream(p) << text;
  return model::load_engine(p);
}

int eq_named(const model::EngineModel& m, const std::string& name) {
  const auto& n = m.equation_names();
  const auto it = std::find(n.begin(), n.end(), name);
  EXPECT_NE(it, n.end()) << name;
  return static_cast<int>(it - n.begin());
}

// The file's own numbers (re400_regulator.toml, re400.toml's [design]), by hand.
constexpr double kAp = 1.0e-3, kStroke = 0.005, kDroop = 0.05, kPd = 7.0e6, kPamb = 101325.0, kXd = 0.7 * kStroke;
constexpr double kK = kDroop * kAp * (kPd - kPamb) / kStroke;  // spring rate, N/m: 68986.75

TEST(Regulator, ForceBalanceAtAHandComputedState) {
  auto m = regulator_model();
  std::vector<double> y = m->design_states(), x = m->design_unknowns();
  const model::Mode mode = m->mode_from_states(y.data());
  std::vector<double> delayed(m->delay_sources().size(), 0.0);
  model::Context c{&mode, 0.5, delayed.data()};
  const int xs = m->find_state("rv.x_m"), vs = m->find_state("rv.v_m_s"), ps = m->find_state("rv.p_sensed_Pa");
  ASSERT_GE(xs, 0);
  ASSERT_GE(vs, 0);
  ASSERT_GE(ps, 0);
  // A state off the design point: piston at 3 mm moving at 0.02 m/s, sensed 6.5 MPa, p_cc 6.6 MPa.
  y[xs] = 3.0e-3;
  y[vs] = 0.02;
  y[ps] = 6.5e6;
  y[m->find_state("cc.p_Pa")] = 6.6e6;
  const double Fp = kAp * (6.5e6 - kPamb);                  // 6398.675 N
  const double Fs = kAp * (1.0 * kPd - kPamb) + kK * (kXd - 3.0e-3);  // 6898.675 + 34.493 N
  const double m_kg = kK / std::pow(2 * M_PI * 30.0, 2), c_Ns = 2 * 0.7 * std::sqrt(kK * m_kg);
  const double Fd = c_Ns * 0.02;
  x[m->find_unknown("rv.setpoint_Pa")] = kPd;
  x[m->find_unknown("rv.force_pressure_N")] = Fp;
  x[m->find_unknown("rv.force_spring_N")] = Fs;
  x[m->find_unknown("rv.force_damping_N")] = Fd;
  x[m->state_rate_var()[xs]] = 0.02;
  x[m->state_rate_var()[vs]] = (Fs - Fp - Fd) / m_kg;
  x[m->state_rate_var()[ps]] = (6.6e6 - 6.5e6) / 5.0e-3;  // 2e7 Pa/s
  x[m->find_unknown("rv.opening")] = 0.6;                 // 3 mm of 5
  for (const char* e : {"rv: setpoint of the spring's preload", "rv: sensing line lag", "rv: piston pressure force",
                        "rv: spring force (preload at the setpoint)", "rv: damping force", "rv: dx/dt = v",
                        "rv: piston motion", "rv: opening (schedule, diaphragm or [controller] actuator)"})
    EXPECT_NEAR(m->reference_residual(eq_named(*m, e), x.data(), y.data(), c), 0.0, 1e-12) << e;
  // The net force opens it: (6933.17 - 6398.68 - Fd) > 0.
  EXPECT_GT(Fs - Fp - Fd, 500.0);
  // The setpoint's preload moves with the schedule: at 4 s, 90 % of 7 MPa.
  model::Context c4{&mode, 4.0, delayed.data()};
  x[m->find_unknown("rv.setpoint_Pa")] = 0.9 * kPd;
  EXPECT_NEAR(m->reference_residual(eq_named(*m, "rv: setpoint of the spring's preload"), x.data(), y.data(), c4), 0.0, 1e-12);
}

TEST(Regulator, FlowSplitAndDesignPointHold) {
  auto m = regulator_model();
  std::vector<double> y = m->design_states(), x = m->design_unknowns();
  const model::Mode mode = m->mode_from_states(y.data());
  std::vector<double> delayed(m->delay_sources().size());
  for (size_t k = 0; k < delayed.size(); ++k) delayed[k] = x[m->delay_sources()[k].var];
  model::Context c{&mode, m->design_time(), delayed.data()};
  // Every residual vanishes at the design point (the sizing holds it exactly).
  for (int i = 0; i < m->n_unknowns(); ++i)
    EXPECT_NEAR(m->reference_residual(i, x.data(), y.data(), c), 0.0, 1e-9) << m->equation_names()[i];
  // The flow split by hand: 0.828 kg/s into the GG's oxidizer injector; the pilot carries 20 %,
  // the main port 80 %, the inlet passage all of it; the main and pilot see one drop, 80 % of
  // 8.3 - 4.8 MPa, and the internal node sits 20 % of it below rv_in.
  const double md = 0.828;
  EXPECT_NEAR(x[m->find_unknown("rv.inlet.mdot_in_kg_s")], md, 1e-12);
  EXPECT_NEAR(x[m->find_unknown("rv.mdot_in_kg_s")], 0.8 * md, 1e-12);
  EXPECT_NEAR(x[m->find_unknown("rv.pilot.mdot_in_kg_s")], 0.2 * md, 1e-12);
  EXPECT_NEAR(x[m->find_unknown("rv.div.p_Pa")], 8.3e6 - 0.2 * 3.5e6, 1e-3);
  EXPECT_NEAR(x[m->find_unknown("rv.dp_Pa")], 0.8 * 3.5e6, 1e-3);
  EXPECT_NEAR(x[m->find_unknown("rv.pilot.dp_Pa")], 0.8 * 3.5e6, 1e-3);
  EXPECT_NEAR(x[m->find_unknown("rv.opening")], 0.7, 1e-15);
  // At the design point the spring holds the piston: F_s = F_p = A_p (p_d - p_amb).
  EXPECT_NEAR(x[m->find_unknown("rv.force_spring_N")], kAp * (kPd - kPamb), 1e-9);
  EXPECT_NEAR(x[m->find_unknown("rv.force_pressure_N")], kAp * (kPd - kPamb), 1e-9);
  // Closing the main port to half its opening at the same drop: the orifice law (Eq. 26,
  // turbulent part) halves the main flow, the pilot's is unchanged, so the balance at rv.div is
  // off by half the main flow; the merge at gg_ox_inj_in sums both inflows.
  const int div = eq_named(*m, "rv.div: mass balance (dry: downstream pressure)");
  const double r0 = m->reference_residual(div, x.data(), y.data(), c);
  x[m->find_unknown("rv.mdot_in_kg_s")] *= 0.5;
  EXPECT_LT(m->find_unknown("rv.mdot_out_kg_s"), 0);  // no volume in the valve: m_out is m_in
  const double r1 = m->reference_residual(div, x.data(), y.data(), c) * m->equations()[div].scale;
  EXPECT_NEAR(r0, 0.0, 1e-12);
  EXPECT_NEAR(r1, 0.4 * md, 1e-12);
  const int merge = eq_named(*m, "gg_ox_inj_in: mass balance (dry: downstream pressure)");
  EXPECT_NEAR(m->reference_residual(merge, x.data(), y.data(), c) * m->equations()[merge].scale, -0.4 * md, 1e-12);
  std::string first;
  EXPECT_EQ(testing::mismatches(*m, y, x, mode, c.t, &first), 0) << first;
}

TEST(Regulator, NestedPlanHasDepthThreeFromTheTopology) {
  auto m = regulator_model();
  std::vector<double> y = m->design_states(), x = m->design_unknowns();
  model::Mode mode;
  m->update_mode(y.data(), mode);
  std::vector<double> delayed(m->delay_sources().size(), 0.0);
  experiments::EngineStepSystem sys(*m);
  sys.set_step(y.data(), m->design_time(), &mode, delayed.data());
  solvers::nested::NestedSolver ns;
  ns.plan_for(sys);
  int depth = 0;
  for (auto& L : ns.plan().loops) depth = std::max(depth, L.depth + 1);
  EXPECT_EQ(depth, 3) << ns.plan().describe(sys);
  const solvers::Details det = ns.run_details();  // what summary.json's backend reports
  const auto it = std::find_if(det.begin(), det.end(), [](const auto& d) { return d.key == "plan_depth"; });
  ASSERT_NE(it, det.end());
  EXPECT_EQ(std::get<long>(it->value), 3);
  EXPECT_NE(ns.plan().describe(sys).find("closed by the mass balance at rv.div"), std::string::npos) << ns.plan().describe(sys);
  // The reference engine (rv a fixed orifice) has two levels.
  const auto& r = testing::reference_model();
  std::vector<double> yr = r.design_states();
  model::Mode mr;
  r.update_mode(yr.data(), mr);
  std::vector<double> dr(r.delay_sources().size(), 0.0);
  experiments::EngineStepSystem sr(r);
  sr.set_step(yr.data(), r.design_time(), &mr, dr.data());
  solvers::nested::NestedSolver nr;
  nr.plan_for(sr);
  int dref = 0;
  for (auto& L : nr.plan().loops) dref = std::max(dref, L.depth + 1);
  EXPECT_EQ(dref, 2);
}

TEST(Regulator, BadInputsAreLocatedErrors) {
  const std::string t = regulator_text();
  auto err = [&](const std::string& from, const std::string& to, const std::string& name) {
    std::string s = t;
    const auto p = s.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    s.replace(p, from.size(), to);
    try {
      regulator_model(s, name);
    } catch (const model::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  std::string e = err("chamber = \"cc\"     ", "chamber = \"nope\"   ", "nochamber");
  EXPECT_NE(e.find("no chamber named 'nope'"), std::string::npos) << e;
  e = err("[7.0, 1.05]", "[7.0, -1.0]", "setpoint");
  EXPECT_NE(e.find("setpoint"), std::string::npos) << e;
  e = err("droop = 0.05", "drop = 0.05", "typo");
  EXPECT_NE(e.find("drop"), std::string::npos) << e;
}

TEST(StartupRegulator, StartsUpSettlesAndShowsItsDroopAfterASetpointStep) {
  auto m = regulator_model();
  experiments::RunConfig cfg;
  cfg.t_end_s = 4.9;
  experiments::History h;
  const auto s = experiments::run_euler(*m, cfg, h);
  ASSERT_TRUE(s.converged) << s.failure_reason;
  const size_t nc = h.columns.size();
  auto at = [&](double t, const std::string& n) {
    const size_t c = std::find(h.columns.begin(), h.columns.end(), n) - h.columns.begin();
    EXPECT_LT(c, nc) << n;
    for (size_t r = 0; r * nc < h.data.size(); ++r)
      if (h.data[r * nc] >= t - 1e-9) return h.data[r * nc + c];
    return std::nan("");
  };
  // Started and settled at the design point (setpoint 100 %, design opening 0.7): 2.5 to 2.99 s.
  EXPECT_NEAR(at(2.99, "p_cc_Pa"), kPd, 1e-4 * kPd);
  EXPECT_NEAR(at(2.99, "rv_opening"), 0.7, 1e-3);
  EXPECT_NEAR(at(2.5, "p_cc_Pa"), at(2.99, "p_cc_Pa"), 1e-4 * kPd);
  // After the 90 % step (3 s): settled (4.5 to 4.9 s), with the main port closed further and a
  // steady error above the setpoint, the droop: droop (p_d - p_amb) (x_d - x) / stroke
  // (regulator.cpp's static balance), more than 1 % of nominal, so not within the 0.5 % a PI holds.
  const double p = at(4.89, "p_cc_Pa"), open = at(4.89, "rv_opening");
  EXPECT_DOUBLE_EQ(at(4.89, "p_cc_setpoint_Pa"), 0.9 * kPd);
  EXPECT_NEAR(at(4.5, "p_cc_Pa"), p, 1e-4 * kPd);
  EXPECT_LT(open, 0.6);
  EXPECT_GT(open, 0.3);
  EXPECT_NEAR(p - 0.9 * kPd, kDroop * (kPd - kPamb) * (0.7 - open), 1e-4 * kPd);
  EXPECT_GT(p - 0.9 * kPd, 0.01 * kPd);
  // The adaptive integrator through the same setpoint step, a jump of the preload at a time
  // corner: the step ending there sees the old preload, the next the new one (it underflowed
  // when the corner's own stage saw the new one). Same droop.
  experiments::AdaptiveOptions ao;
  ao.rtol = 1e-4;
  experiments::History ha;
  const auto sa = experiments::run_adaptive(*m, cfg, ao, ha);
  ASSERT_TRUE(sa.converged) << sa.failure_reason;
  std::swap(h, ha);
  EXPECT_NEAR(at(4.89, "p_cc_Pa"), p, 1e-3 * kPd);
  EXPECT_NEAR(at(2.99, "p_cc_Pa"), kPd, 1e-3 * kPd);
}

}  // namespace
}  // namespace lpesim
