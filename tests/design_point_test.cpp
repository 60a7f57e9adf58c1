// The design point of reference-engine.md is an exact steady state of the sized model.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/engine_fixture.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;

namespace {
struct DesignEval {
  const model::EngineModel& m = reference_model();
  std::vector<double> x = m.design_unknowns(), y = m.design_states();
  model::Mode mode = m.mode_from_states(y.data());
  std::vector<double> delayed;
  model::Context ctx;
  DesignEval() {
    delayed.assign(4, 0.0);
    ctx = {&mode, m.design_time(), delayed.data()};
  }
  double r(int i) const { return m.residual(i, x.data(), y.data(), ctx); }
  double at(const std::string& name) const { return x[m.find_unknown(name)]; }
};
}  // namespace

TEST(DesignPoint, ModelSizeIsThePapersOrder) {
  const auto& m = reference_model();
  EXPECT_GE(m.n_unknowns(), 180);
  EXPECT_LE(m.n_unknowns(), 240);
  EXPECT_EQ(static_cast<int>(m.equations().size()), m.n_unknowns());
}

TEST(DesignPoint, EveryResidualIsZero) {
  DesignEval d;
  for (int i = 0; i < d.m.n_unknowns(); ++i)
    EXPECT_NEAR(d.r(i), 0.0, 1e-9) << d.m.equation_names()[i];
}

TEST(DesignPoint, AllElementsFilledAndChambersLit) {
  DesignEval d;
  for (auto f : d.mode.filled) EXPECT_TRUE(f);
  for (auto l : d.mode.lit) EXPECT_TRUE(l);
}

TEST(DesignPoint, ShaftPowerBalancesAndMatchesTable) {
  DesignEval d;
  double P_t = d.at("turbine.power_W");
  double P_p = d.at("ox_pump.power_W") + d.at("fu_pump.power_W");
  EXPECT_NEAR(P_t, P_p, 1e-6 * P_p);
  EXPECT_NEAR(P_t, 1.817e6, 0.005 * 1.817e6);  // reference-engine.md
  EXPECT_NEAR(d.x[d.m.state_rate_var()[0]], 0.0, 1e-9);  // d omega / dt
}

TEST(DesignPoint, TurbineMatchesReferenceNumbers) {
  DesignEval d;
  EXPECT_NEAR(d.at("turbine.gg.velocity_ratio"), 0.251, 0.002);
  EXPECT_NEAR(d.at("turbine.gg.eta"), 0.491, 0.003);
  EXPECT_NEAR(d.at("turbine.gg.work_J_kg"), 1.033e6, 0.01e6);
  EXPECT_NEAR(d.at("cc.thrust_N"), 430e3, 1.0);
  EXPECT_NEAR(d.at("cc.cstar_m_s"), 1582.7, 0.1);
}
