// A combustion chamber, thrust chamber or gas generator (Eqs. 14-23): its pressure state, the
// delayed injector flows (Eq. 23's tau), the mixture ratio, the table's gas properties, the throat
// flow, the gas mass and the pressure rate; a thrust chamber adds its nozzle, thrust and Isp.
#include <algorithm>

#include "model/engine_input.hpp"
#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_chamber_state(int ci) {
  Chamber& c = ch_[ci];
  c.spec = &spec_.chambers[ci];
  c.p_state = add_state(c.spec->name + ".p_Pa", "Pa", c.spec->design_pressure_Pa, spec_.p_amb_Pa, 3.0 * c.spec->design_pressure_Pa, 0.01);
  c.prate = rate_var_.back();
  c.Vc = c.spec->Lstar_m * c.spec->throat_area_m2;
  const ChamberSpec& cs = *c.spec;
  const double corr[4] = {cs.corr_T, cs.corr_cstar, cs.corr_gamma, cs.corr_R};
  std::copy(corr, corr + 4, c.corr);
}

// After the liquid network: the injectors are the elements that end in the chamber, one per role.
void EngineModel::add_chamber(int ci) {
  const EngineSpec& s = spec_;
  Chamber& c = ch_[ci];
  const ChamberSpec& cs = *c.spec;
  const std::string& nm = cs.name;
  for (size_t i = 0; i < el_.size(); ++i) {
    if (el_[i].spec->to != nm) continue;
    int& slot = s.oxidizer(el_[i].spec->propellant) ? c.ox_inj : c.fu_inj;
    if (slot >= 0) throw InputError(s.source_path + ":" + std::to_string(el_[i].spec->line) + ": chamber '" + nm + "' has two injectors of one propellant; merge them");
    slot = static_cast<int>(i);
  }
  if (c.ox_inj < 0 || c.fu_inj < 0) throw InputError(s.source_path + ": chamber '" + nm + "' needs an oxidizer and a fuel injector");
  GasProperties g = table_.at(cs.design_pressure_Pa, cs.design_of);
  double md = cs.design_flow_kg_s, mo = el_[c.ox_inj].m_s, mf = el_[c.fu_inj].m_s;
  c.m_ox_del = add_var(nm + ".mdot_ox_delayed_kg_s", "kg/s", mo);
  c.m_fu_del = add_var(nm + ".mdot_fu_delayed_kg_s", "kg/s", mf);
  c.m_in = add_var(nm + ".mdot_in_kg_s", "kg/s", md);
  // Unbounded: O/F is the ratio of the delayed inflows, and the model lets the oxidizer flow back
  // out through its injector (shutdown scenario: gg O/F -0.15 at 2.1 s), so a root can have any
  // sign; the table lookup clamps O/F to its range, so the residual is finite everywhere.
  c.of = add_var(nm + ".of", "1", cs.design_of);
  c.T = add_var(nm + ".T_K", "K", g.T_K * cs.corr_T);
  c.cstar = add_var(nm + ".cstar_m_s", "m/s", g.cstar_m_s * cs.corr_cstar);
  c.k = add_var(nm + ".gamma", "1", g.gamma);
  c.R = add_var(nm + ".R_J_kgK", "J/(kg K)", g.R_J_kgK);
  c.Gam = add_var(nm + ".Gamma", "1", 0.65);
  c.m_out = add_var(nm + ".mdot_out_kg_s", "kg/s", md);
  c.m_gas = add_var(nm + ".gas_mass_kg", "kg", cs.design_pressure_Pa * c.Vc / (g.R_J_kgK * g.T_K));
  c.mrate = add_var(nm + ".gas_mass_rate_kg_s", "kg/s", md);
  const int ii = ci;
  c.delay_slot[0] = static_cast<int>(delays_.size());  // oxidizer, fuel (tau may be 0)
  delays_.push_back({el_[c.ox_inj].m_in, cs.delay_s});
  c.delay_slot[1] = static_cast<int>(delays_.size());
  delays_.push_back({el_[c.fu_inj].m_in, cs.delay_s});
  add_eq(EqKind::Delayed, ii, {c.m_ox_del, el_[c.ox_inj].m_in}, {}, mo, nm + ": delayed ox inflow (Eq. 23, tau)", 0);
  add_eq(EqKind::Delayed, ii, {c.m_fu_del, el_[c.fu_inj].m_in}, {}, mf, nm + ": delayed fuel inflow (Eq. 23, tau)", 1);
  add_eq(EqKind::ChIn, ii, {c.m_in, c.m_ox_del, c.m_fu_del}, {}, md, nm + ": Eq. 15 inflow");
  add_eq(EqKind::ChOF, ii, {c.of, c.m_ox_del, c.m_fu_del}, {}, cs.design_of, nm + ": mixture ratio");
  const char* pn[4] = {"T", "c*", "k", "R"};
  const int out[4] = {c.T, c.cstar, c.k, c.R};
  for (int a = 0; a < 4; ++a)
    add_eq(EqKind::ChProp, ii, {out[a], c.of}, {c.p_state}, vars_[out[a]].scale, nm + ": table " + pn[a] + "(p, O/F)", a);
  add_eq(EqKind::ChGammaFn, ii, {c.Gam, c.k}, {}, 1.0, nm + ": Eq. 21 Gamma(k)");
  add_eq(EqKind::ChOut, ii, {c.m_out, c.cstar, c.m_in}, {c.p_state}, md, nm + ": Eq. 16 throat flow");
  add_eq(EqKind::ChGasMass, ii, {c.m_gas, c.R, c.T}, {c.p_state}, vars_[c.m_gas].scale, nm + ": Eq. 17 gas mass");
  add_eq(EqKind::ChMassRate, ii, {c.mrate, c.m_in, c.m_out}, {}, md, nm + ": Eq. 15 mass accumulation");
  add_eq(EqKind::ChPRate, ii, {c.prate, c.Gam, c.cstar, c.mrate}, {}, vars_[c.prate].scale, nm + ": Eq. 22 pressure rate");
  if (cs.kind == ChamberKind::ThrustChamber) {
    double Me = gas::supersonic_mach(cs.area_ratio, g.gamma);
    c.Me = add_var(nm + ".exit_mach", "1", Me, 1.0, 20.0);
    c.pe = add_var(nm + ".exit_pressure_Pa", "Pa", cs.design_pressure_Pa * gas::exit_pressure_ratio(Me, g.gamma));
    c.Cf = add_var(nm + ".thrust_coefficient", "1", 1.6);
    c.F = add_var(nm + ".thrust_N", "N", std::max(cs.design_thrust_N, 1e3));
    c.Isp = add_var(nm + ".isp_m_s", "m/s", 2500.0);
    add_eq(EqKind::ChMach, ii, {c.Me, c.k}, {}, cs.area_ratio, nm + ": nozzle area-Mach relation");
    add_eq(EqKind::ChPe, ii, {c.pe, c.Me, c.k}, {c.p_state}, vars_[c.pe].scale, nm + ": nozzle exit pressure");
    add_eq(EqKind::ChCf, ii, {c.Cf, c.k, c.pe, c.Gam, c.Me}, {c.p_state}, 1.0, nm + ": thrust coefficient");
    add_eq(EqKind::ChThrust, ii, {c.F, c.Cf}, {c.p_state}, vars_[c.F].scale, nm + ": thrust F = Cf p A_t");
    add_eq(EqKind::ChIsp, ii, {c.Isp, c.F, c.m_out}, {}, 2500.0, nm + ": specific impulse");
  }
}

}  // namespace lpesim::model
