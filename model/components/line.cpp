// A line, orifice or injector (and the liquid part of every element): its flows, its pressure
// drop, and, with a volume, its fill fraction. Equations: the orifice law (Eqs. 24-26 with the
// laminar floor, components/orifice.hpp), the drop's definition, the outflow rule while it
// fills (assumption 18) and the fill rate (Eq. 27). Their formulas and closed forms are
// line_residual.hpp's (the orifice law's, orifice.hpp's).
#include <cmath>

#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_line_unknowns(int i) {
  Elem& e = el_[i];
  const ElementSpec& es = *e.spec;
  const std::string& nm = es.name;
  const double m_s = e.m_s, lim = 20.0 * m_s;
  e.m_in = add_var(nm + ".mdot_in_kg_s", "kg/s", m_s, -lim, lim);
  if (es.volume_m3 > 0) {
    e.m_out = add_var(nm + ".mdot_out_kg_s", "kg/s", m_s, -lim, lim);
    e.fill_state = add_state(nm + ".fill", "1", 1.0, 0.0, 1.0, es.volume_m3 * e.rho / m_s);
    e.fill_rate = rate_var_.back();
  } else {
    e.m_out = e.m_in;
  }
  // A drop of 50 design drops bounds what flow can cause; a valve that closes holds the whole
  // pressure upstream (cv11 before it opens: 5.26 MPa against 50 x 0.1 MPa), so its drop has no
  // bound: a bound that excludes the physical root makes every back end that honours bounds fail.
  const double dp_lim = es.type == ElementType::Valve ? 1e300 : 50.0 * e.dp_s;
  e.dp = add_var(nm + (es.type == ElementType::Pump ? ".dp_rise_Pa" : ".dp_Pa"), "Pa", e.dp_s, -dp_lim, dp_lim);
}

void EngineModel::add_orifice_equation(int i, NetworkElement& ne) {
  const Elem& e = el_[i];
  ne.flow_eq = add_eq(EqKind::Orifice, i, {e.m_in, e.dp, e.area}, {}, e.m_s * (e.m_s + e.m_t), e.spec->name + ": Eq. 26 orifice law");
  eqs_.back().k = {e.rho, e.m_t, e.a_fixed, e.m_s};
}

void EngineModel::add_line_equations(int i, NetworkElement& ne) {
  const Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  ne.dp_eq = add_eq(EqKind::DpDef, i, {e.dp, e.p_in.var, e.p_out.var}, {e.p_in.state, e.p_out.state}, e.dp_s, nm + ": pressure drop definition");
  if (e.fill_state >= 0) {
    ne.outflow_eq = add_eq(EqKind::Outflow, i, {e.m_out, e.m_in}, {}, e.m_s, nm + ": outflow (assumption 18)");
    add_eq(EqKind::FillRate, i, {e.fill_rate, e.m_in}, {}, e.m_s / (e.rho * e.spec->volume_m3), nm + ": Eq. 27 fill rate");
  }
}

}  // namespace lpesim::model
