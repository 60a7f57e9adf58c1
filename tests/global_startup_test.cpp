// The nominal start-up with the global back ends: IDA on the whole DAE, and Newton (full
// steps) inside the same Euler loop as nested, reach the same steady state as nested within
// 1 % on the paper's Table 1 variables. A back end that fails ends the run with a located
// reason instead of crashing.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "experiments/euler_run.hpp"
#include "experiments/ida_run.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;

namespace {

const char* kTable1[] = {"omega_rad_s", "p_gg_Pa", "mdot_fu_gg_kg_s", "mdot_ox_gg_kg_s", "p_cc_Pa",
                         "mdot_fu_cc_kg_s", "mdot_ox_cc_kg_s", "p_fu_pump_out_Pa", "p_ox_pump_out_Pa",
                         "power_turbine_W"};

const experiments::History& nested_run() {
  static experiments::History h = [] {
    experiments::History hh;
    experiments::run_euler(reference_model(), experiments::RunConfig{}, hh);
    return hh;
  }();
  return h;
}

void expect_same_end(const experiments::History& a, const experiments::History& b, double rel) {
  ASSERT_GT(a.rows(), 0);
  ASSERT_GT(b.rows(), 0);
  const int ia = a.rows() - 1, ib = b.rows() - 1;
  EXPECT_NEAR(a.at(ia, "t_s"), b.at(ib, "t_s"), 1e-9);
  for (const char* k : kTable1) EXPECT_NEAR(a.at(ia, k), b.at(ib, k), rel * std::abs(b.at(ib, k))) << k;
}

}  // namespace

TEST(GlobalStartup, IdaReachesNestedSteadyState) {
  experiments::RunConfig cfg;
  cfg.solver = "ida";
  experiments::History h;
  auto s = experiments::run_ida(reference_model(), cfg, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  // The same steady state of the same equations (measured 2.8e-8 at IDA's default rtol 1e-6):
  // what is left is IDA's local error on a state that has stopped moving.
  expect_same_end(h, nested_run(), 1e-6);
}

// The stabilizer's diaphragm slams to its open stop while the lines fill and must come off it
// once its net force reverses (a root at which that force is zero to rounding): held there,
// SV8 stops regulating and the engine settles 0.1 % high. At two tolerances, since which
// side of zero the located root lands on depends on rounding.
TEST(GlobalStartup, IdaReleasesTheStabilizerFromItsStopAndRegulates) {
  const auto& m = reference_model();
  double stroke = 0;
  for (const auto& e : m.spec().elements)
    if (e.name == "sv8") stroke = e.stabilizer.stroke_m;
  ASSERT_GT(stroke, 0);
  for (const char* rtol : {"1e-6", "1e-8"}) {
    experiments::RunConfig cfg;
    cfg.solver = "ida";
    cfg.options.set("rtol", rtol);
    experiments::History h;
    auto s = experiments::run_ida(m, cfg, h);
    ASSERT_FALSE(s.failed) << rtol << ": " << s.failure_reason;
    const int last = h.rows() - 1;
    EXPECT_LT(h.at(last, "sv8.x_m"), 0.9 * stroke) << "rtol " << rtol;
    expect_same_end(h, nested_run(), 1e-5);
  }
}

TEST(GlobalStartup, NewtonWithFullStepsReachesNestedSteadyState) {
  experiments::RunConfig cfg;
  cfg.solver = "newton";
  cfg.options.set("line_search", "none");
  experiments::History h;
  auto s = experiments::run_euler(reference_model(), cfg, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_LE(s.max_scaled_residual, 1e-8);
  // Same equations, same Euler steps, both converged to a scaled residual of 1e-8: the
  // trajectories coincide to what that residual leaves (measured 6.7e-9 of omega's design value).
  expect_same_end(h, nested_run(), 1e-7);
  const auto& n = nested_run();
  for (int i = 0; i < h.rows(); i += 97)
    EXPECT_NEAR(h.at(i, "omega_rad_s"), n.at(i, "omega_rad_s"), 1e-6 * 1500.0) << "t = " << h.at(i, "t_s");
}

TEST(GlobalStartup, AFailingBackEndEndsTheRunWithALocatedReason) {
  experiments::RunConfig cfg;
  cfg.solver = "newton";
  cfg.options.set("max_iterations", "1");
  cfg.t_end_s = 1.0;
  experiments::History h;
  auto s = experiments::run_euler(reference_model(), cfg, h);
  ASSERT_TRUE(s.failed);
  EXPECT_EQ(s.failed_steps, 1);
  EXPECT_GE(s.failure_t_s, 0.0);
  EXPECT_LE(s.failure_t_s, 1.0);
  EXPECT_NE(s.failure_reason.find("newton: "), std::string::npos) << s.failure_reason;
  EXPECT_GT(s.failure_residual, 1e-8);
  const nlohmann::json failure = nlohmann::json::parse(s.to_json()).at("failure");
  ASSERT_TRUE(failure.is_object());
  EXPECT_EQ(failure.at("t_s").get<double>(), s.failure_t_s);
}
