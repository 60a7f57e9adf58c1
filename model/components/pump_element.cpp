// A pump on the shaft: its head from the speed and the flow (Eqs. 1-8, formulas in
// components/pump.hpp), its pressure rise, efficiency, power and torque (Eq. 13).
#include <cmath>

#include "model/components/pump.hpp"
#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_pump_unknowns(int i) {
  Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  const auto& p = e.spec->pump;
  e.Q = add_var(nm + ".Q_m3_s", "m^3/s", p.Q_p, -20 * p.Q_p, 20 * p.Q_p);
  e.H = add_var(nm + ".head_J_kg", "J/kg", p.H_p);
  e.acoef = add_var(nm + ".a_coef_J_kg", "J/kg", p.H_p);
  e.bcoef = add_var(nm + ".b_coef_J_s_kg_m3", "J s/(kg m^3)", std::abs(p.B) * p.w_p + 1e-12);
  // Bounded by the efficiency law's floor, not by 0: shaft_power divides by eta, so a bound at 0
  // let a projected trial point have an infinite residual (newton, cold_guess, line_search=none).
  e.eta = add_var(nm + ".eta", "1", p.efficiency, pump::kEfficiencyFloor * p.efficiency, 1.0);
  double P = e.m_s * p.H_p / p.efficiency;
  e.phyd = add_var(nm + ".power_hydraulic_W", "W", P * p.efficiency);
  e.power_width = 1e-3 * vars_[e.phyd].scale;  // a model constant: kept whatever the scaling
  e.power = add_var(nm + ".power_W", "W", P);
  e.torque = add_var(nm + ".torque_N_m", "N m", P / p.w_p);
}

// The head and the rise, in the liquid's march order (Q and H before the rise: ne.internal).
void EngineModel::add_pump_flow_equations(int i, NetworkElement& ne) {
  const Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  const auto& p = e.spec->pump;
  add_eq(EqKind::PumpA, i, {e.acoef}, {w_state_}, p.H_p, nm + ": Eq. 2 a = A w^2");
  add_eq(EqKind::PumpB, i, {e.bcoef}, {w_state_}, std::abs(p.B) * p.w_p + 1e-12, nm + ": Eq. 5 b = B w");
  int qe = add_eq(EqKind::PumpQ, i, {e.Q, e.m_in}, {}, p.Q_p, nm + ": Q = mdot/rho");
  int he = add_eq(EqKind::PumpHead, i, {e.H, e.acoef, e.bcoef, e.Q}, {}, p.H_p, nm + ": Eq. 1 head");
  ne.internal = {{qe, e.Q}, {he, e.H}};
  ne.flow_eq = add_eq(EqKind::PumpRise, i, {e.m_in, e.dp, e.H}, {}, e.dp_s, nm + ": pressure rise = rho H");
}

void EngineModel::add_pump_power_equations(int i) {
  const Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  add_eq(EqKind::PumpEta, i, {e.eta, e.Q}, {w_state_}, 1.0, nm + ": efficiency(Q/w)");
  add_eq(EqKind::PumpPhyd, i, {e.phyd, e.m_in, e.H}, {}, vars_[e.phyd].scale, nm + ": hydraulic power");
  add_eq(EqKind::PumpPower, i, {e.power, e.phyd, e.eta}, {}, vars_[e.power].scale, nm + ": shaft power");
  add_eq(EqKind::PumpTorque, i, {e.torque, e.power}, {w_state_}, vars_[e.torque].scale, nm + ": Eq. 13 torque");
}

}  // namespace lpesim::model
