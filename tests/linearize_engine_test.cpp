// The engine's linear model about its steady state (experiments/linearize.hpp): every pole of
// the steady engine is stable, the filled elements are left out as frozen, and the DC gain from
// the regulator's opening to the chamber pressure matches the steady change the nonlinear model
// shows after a 1 % step of that opening (within 10 %).
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "experiments/euler_run.hpp"
#include "experiments/linearize.hpp"
#include "model/engine_loader.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;

namespace {

experiments::EngineLinearization steady(const std::vector<std::string>& in, const std::vector<std::string>& out) {
  const auto& m = reference_model();
  const double t = m.design_time();
  std::vector<double> y = m.design_states(), x = m.design_unknowns_at(t);
  model::Mode mode;
  m.update_mode(y.data(), mode);
  return experiments::linearize_engine(m, y, x, mode, t, in, out);
}

}  // namespace

TEST(LinearizeEngine, TheSteadyEngineIsStableAndItsFilledElementsAreFrozen) {
  auto e = steady({"rv.opening"}, {"p_cc_Pa", "omega_rad_s"});
  ASSERT_FALSE(e.lm.poles.empty());
  for (auto p : e.lm.poles) EXPECT_LT(p.real(), 0.0) << p;
  for (auto& s : e.frozen) EXPECT_NE(s.find(".fill"), std::string::npos) << s << " frozen";
  for (auto& s : e.states) EXPECT_EQ(s.find(".fill"), std::string::npos) << s << " kept";
  EXPECT_EQ(e.lm.A.rows(), static_cast<int>(e.states.size()));
  EXPECT_EQ(e.lm.dc_gain.rows(), 2);
}

TEST(LinearizeEngine, ABadInputOrOutputIsNamed) {
  try {
    steady({"cc.p_Pa_rate"}, {"p_cc_Pa"});
    FAIL();
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("'cc.p_Pa_rate' is not an input"), std::string::npos) << ex.what();
  }
  EXPECT_THROW(steady({"rv.opening"}, {"p_nowhere_Pa"}), std::invalid_argument);
  EXPECT_THROW(steady({"rv.openin"}, {"p_cc_Pa"}), std::invalid_argument);
  // --dt belongs to --at-time: with --steady it was silently ignored.
  experiments::LinearizeRequest r;
  r.engine_file = lpesim::testing::source_path("model/engines/re400.toml");
  r.out_dir = lpesim::testing::scratch_path("test-out/linearize-steady-dt");
  r.dt_s = 1e-5;
  r.inputs = {"rv.opening"};
  r.outputs = {"p_cc_Pa"};
  r.plot = false;
  std::ostringstream out, err;
  EXPECT_EQ(experiments::linearize_command(r, out, err), 2);
  EXPECT_NE(err.str().find("--dt is the step of the start-up to --at-time"), std::string::npos) << err.str();
}

// A step up, not down: the design O/F of both chambers lies on a node of the CEA table, whose
// bilinear interpolation has a kink there, and the exact Jacobian takes the slope of the cell
// above the node (a 1 % step down gives 2.34e6 Pa per unit opening, 12 % more than the 2.10e6
// up; a step up gives 2.09e6).
TEST(StartupLinearizeEngine, TheDcGainMatchesTheNonlinearSteadyChangeAfterAOnePercentStep) {
  auto e = steady({"rv.opening"}, {"p_cc_Pa"});
  const double gain = e.lm.dc_gain(0, 0);  // Pa per unit opening
  const auto& nominal = reference_model();
  const double t0 = nominal.design_time();
  auto stepped = model::load_engine(lpesim::testing::source_path("model/engines/re400.toml"), [](model::EngineSpec& s) {
    for (auto& el : s.elements)
      if (el.name == "rv") el.opening.points = {{0.0, 1.01}};  // the regulator's area 1 % larger
  });
  experiments::RunConfig cfg;
  cfg.t_start_s = t0;
  cfg.t_end_s = t0 + 5.0;  // ten times the slowest time constant (the turbopump's, ~0.46 s)
  cfg.y0 = nominal.design_states();
  cfg.x0 = nominal.design_unknowns_at(t0);
  // The same run without the step: the change is measured against it, not against the design
  // value, so that what the Euler loop does at rest is not counted as the response.
  auto end_pressure = [&](const model::EngineModel& m) {
    experiments::History h;
    auto s = experiments::run_euler(m, cfg, h);
    EXPECT_FALSE(s.failed) << s.failure_reason;
    return h.at(h.rows() - 1, "p_cc_Pa");
  };
  const double dp = end_pressure(*stepped) - end_pressure(nominal);
  EXPECT_NEAR(dp / 0.01, gain, 0.10 * std::abs(gain)) << "nonlinear " << dp / 0.01 << " Pa/unit, linear " << gain;
}
