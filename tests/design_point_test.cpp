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

// design_unknowns() assigns every defined quantity by its own definition (zero residual by
// construction) but takes the flows, drops and pressures of the liquid network from the design
// data: that the network's laws (orifices, pumps, node balances, fills) hold there tests the
// sizing's inverted formulas (sizing.cpp) against the residuals, two independent codings.
TEST(DesignPoint, TheNetworksLawsHoldAtTheSizedDesignPoint) {
  DesignEval d;
  std::vector<uint8_t> defined(d.m.n_unknowns(), 0);
  for (auto [eq, var] : d.m.definitions()) defined[eq] = 1;
  int network = 0;
  for (int i = 0; i < d.m.n_unknowns(); ++i) {
    if (defined[i]) continue;
    ++network;
    EXPECT_NEAR(d.r(i), 0.0, 1e-9) << d.m.equation_names()[i];
  }
  EXPECT_GE(network, 40);  // every element's law and every inner node's balance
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
  EXPECT_NEAR(P_t, 1.817e6, 0.0003 * 1.817e6);  // reference-engine.md, to its four digits
  EXPECT_NEAR(d.x[d.m.state_rate_var()[0]], 0.0, 1e-9);  // d omega / dt
}

TEST(DesignPoint, TurbineMatchesReferenceNumbers) {
  DesignEval d;
  EXPECT_NEAR(d.at("turbine.gg.velocity_ratio"), 0.251, 0.002);
  EXPECT_NEAR(d.at("turbine.gg.eta"), 0.491, 0.003);
  EXPECT_NEAR(d.at("turbine.gg.work_J_kg"), 1.033e6, 0.01e6);
  EXPECT_NEAR(d.at("cc.cstar_m_s"), 1582.7, 0.1);
}

// The nozzle, from gas dynamics rather than from the sizing target it was sized to (which the
// thrust equals by construction): the exit Mach number satisfies the area-Mach relation of the
// area ratio, and the thrust F = Cf p A_t is the momentum thrust m v_e + (p_e - p_a) A_e of the
// nozzle's flow m = p A_t / c*, once the jet term is rescaled by the ideal c* = sqrt(R T) / Gamma
// over the table's (the model takes c* from CEA and Cf from the isentropic relations).
TEST(DesignPoint, TheNozzleObeysIsentropicFlow) {
  DesignEval d;
  const model::ChamberSpec& cs = d.m.spec().chambers[0];
  const double k = d.at("cc.gamma"), M = d.at("cc.exit_mach"), eps = cs.area_ratio, At = cs.throat_area_m2;
  const double area_mach = std::pow(2.0 / (k + 1.0) * (1.0 + 0.5 * (k - 1.0) * M * M), 0.5 * (k + 1.0) / (k - 1.0)) / M;
  EXPECT_NEAR(area_mach, eps, 1e-9 * eps);
  const double pc = d.y[d.m.find_state("cc.p_Pa")], pe = d.at("cc.exit_pressure_Pa"), pa = d.m.spec().p_amb_Pa;
  EXPECT_NEAR(pe / pc, std::pow(1.0 + 0.5 * (k - 1.0) * M * M, -k / (k - 1.0)), 1e-12);
  const double R = d.at("cc.R_J_kgK"), T = d.at("cc.T_K"), cstar = d.at("cc.cstar_m_s"), Gam = d.at("cc.Gamma");
  EXPECT_NEAR(d.at("cc.mdot_out_kg_s"), pc * At / cstar, 1e-9 * pc * At / cstar);
  const double ve = std::sqrt(2.0 * k / (k - 1.0) * R * T * (1.0 - std::pow(pe / pc, (k - 1.0) / k)));
  const double jet = d.at("cc.mdot_out_kg_s") * ve * (cstar * Gam / std::sqrt(R * T));
  EXPECT_NEAR(d.at("cc.thrust_N"), jet + (pe - pa) * eps * At, 1e-8 * d.at("cc.thrust_N"));
}
