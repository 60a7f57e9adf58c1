// The combustion chamber's pressure responds to a step of its inflow with the time constant
// L*/(Gamma^2 c*) of Eq. 23 (1.69 ms at the design point of reference-engine.md).
#include <gtest/gtest.h>

#include <cmath>

#include "tests/engine_fixture.hpp"

using namespace lpesim;

TEST(Chamber, PressureStepResponseHasTheTimeConstantOfEq23) {
  const auto& m = lpesim::testing::reference_model();
  std::vector<double> x = m.design_unknowns(), y = m.design_states(), delayed(m.delay_sources().size(), 0.0);
  model::Mode mode = m.mode_from_states(y.data());
  const int p = m.find_state("cc.p_Pa");
  const int mox = m.find_unknown("cc_ox_inj.mdot_in_kg_s"), mfu = m.find_unknown("cc_fu_inj.mdot_in_kg_s");
  const double p0 = y[p];
  // A 1 % step of both injector flows (O/F unchanged); the chamber's own equations follow.
  x[mox] *= 1.01;
  x[mfu] *= 1.01;
  std::vector<int> chamber_eqs;
  for (int i = 0; i < m.n_unknowns(); ++i)
    if (m.equation_names()[i].rfind("cc:", 0) == 0) chamber_eqs.push_back(i);
  ASSERT_GE(chamber_eqs.size(), 10u);
  const int rate = m.state_rate_var()[p];
  const double dt = 1e-7;
  double t = 0, t63 = -1;
  const double target = p0 + (1.0 - std::exp(-1.0)) * 0.01 * p0;  // linear response: final +1 %
  for (int k = 0; k < 200000 && t63 < 0; ++k) {
    model::Context c{&mode, m.design_time(), delayed.data()};
    for (int pass = 0; pass < 3; ++pass)
      for (int i : chamber_eqs) m.solve_for(i, m.equations()[i].v[0], x.data(), y.data(), c);
    y[p] += dt * x[rate];
    t += dt;
    if (y[p] >= target) t63 = t;
  }
  const double expected = 1.69e-3;  // reference-engine.md
  ASSERT_GT(t63, 0);
  // c* varies a little with pressure (the table), so the response is close to, not exactly, exponential.
  EXPECT_NEAR(t63, expected, 0.03 * expected);
  const double k = x[m.find_unknown("cc.gamma")], cstar = x[m.find_unknown("cc.cstar_m_s")];
  const double G = x[m.find_unknown("cc.Gamma")];
  EXPECT_NEAR(m.spec().chambers[0].Lstar_m / (G * G * cstar), expected, 0.01 * expected) << "k = " << k;
}
