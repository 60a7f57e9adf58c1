// A hydromechanical regulator (the paper's Fig. 7 regulator valve, issue 11): a throttling valve
// on a gas generator's oxidizer line whose opening is the position of a spring-loaded sensing
// piston. The piston compares the pressure of a chamber, felt through a sensing line, with the
// preload of its spring (the setpoint); inside the valve the liquid divides at an internal node
// into a main throttle port and a fixed pilot (bypass) orifice that meet again at the outlet.
//
// The network (sizing.cpp expands the file's one element into three):
//   inlet --NAME.inlet--> NAME.div --NAME (main port)--> outlet
//                                  \--NAME.pilot-------/
// Liquid (incompressible, no volume in the valve, so no fill state), per branch j in
// {inlet, main, pilot}, mass: m_in,j = m_out,j; momentum, the quasi-steady orifice law of
// line_residual.hpp (Eqs. 24-26 with the laminar floor):
//   2 rho a_j^2 dp_j = m_j (|m_j| + m_t,j),   dp_j = p_from,j - p_to,j,
// with a_inlet, a_pilot fixed and a_main = opening * A_main (valve_residual.hpp). Node balance at
// the division (node_residual.hpp): m_inlet - m_main - m_pilot = 0; at the outlet, the merge,
// m_main + m_pilot - (outflows) = 0. So the main port and the pilot see one drop and split the
// flow as their areas: m_pilot / m_main = A_pilot / (opening A_main) (turbulent limit).
//
// Piston (position x from the closed stop, 0 <= x <= stroke; opening = max(x/stroke, min_opening)):
//   sensing line   d p_s/dt = (p_c - p_s) / tau_s
//   pressure force F_p = A_p (p_s - p_amb)                 (closes; the back is vented)
//   spring force   F_s = F0(t) - k x,  F0(t) = A_p (r(t) p_d - p_amb) + k x_d   (opens)
//   damping        F_d = c v
//   Newton         dx/dt = v,  m dv/dt = F_s - F_p - F_d
// At rest F_s = F_p: p_s = r p_d + (k / A_p) (x_d - x): the piston sits at x_d only at the
// setpoint; away from x_d a steady error remains, (k stroke / A_p) per full stroke = droop
// (p_d - p_amb) (sizing.cpp): the droop of proportional hydromechanical feedback.
// Stops at x = 0 and x = stroke: hybrid.hpp, as the stabilizer's diaphragm (guard, inelastic
// reset, held while the net force pushes into the stop), read through Mode::stop.
#include <cmath>

#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_regulator_unknowns(int i) {
  Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  const RegulatorSpec& r = e.spec->regulator;
  const double wn = 2 * M_PI * r.natural_frequency_Hz, F = r.piston_area_m2 * (r.design_pressure_Pa - spec_.p_amb_Pa);
  e.x_state = add_state(nm + ".x_m", "m", r.stroke_m, 0.0, r.stroke_m, 1.0 / wn);
  e.xrate = rate_var_.back();
  e.v_state = add_state(nm + ".v_m_s", "m/s", r.stroke_m * wn, -1e3, 1e3, 1.0 / wn);
  e.vrate = rate_var_.back();
  e.ps_state = add_state(nm + ".p_sensed_Pa", "Pa", r.design_pressure_Pa, 0.0, 1e10, r.sensing_tau_s);
  e.ps_rate = rate_var_.back();
  e.setpoint = add_var(nm + ".setpoint_Pa", "Pa", r.design_pressure_Pa);
  e.Fp = add_var(nm + ".force_pressure_N", "N", F);
  e.Fs = add_var(nm + ".force_spring_N", "N", F);
  e.Fd = add_var(nm + ".force_damping_N", "N", F);
}

// After the chambers' states exist: the sensing line reads the chamber's pressure.
void EngineModel::add_regulator_equations(int i) {
  Elem& e = el_[i];
  const RegulatorSpec& r = e.spec->regulator;
  for (auto& c : ch_) if (c.spec->name == r.chamber) e.sensed_p = c.p_state;
  const std::string& nm = e.spec->name;
  const double F = vars_[e.Fp].scale, wn = 2 * M_PI * r.natural_frequency_Hz;
  add_eq(EqKind::RegSetpoint, i, {e.setpoint}, {}, r.design_pressure_Pa, nm + ": setpoint of the spring's preload");
  add_eq(EqKind::RegSenseRate, i, {e.ps_rate}, {e.ps_state, e.sensed_p}, r.design_pressure_Pa / r.sensing_tau_s,
         nm + ": sensing line lag");
  add_eq(EqKind::RegFp, i, {e.Fp}, {e.ps_state}, F, nm + ": piston pressure force");
  add_eq(EqKind::RegFs, i, {e.Fs, e.setpoint}, {e.x_state}, F, nm + ": spring force (preload at the setpoint)");
  add_eq(EqKind::RegFd, i, {e.Fd}, {e.v_state}, F, nm + ": damping force");
  add_eq(EqKind::RegXRate, i, {e.xrate}, {e.v_state}, r.stroke_m * wn, nm + ": dx/dt = v");
  add_eq(EqKind::RegVRate, i, {e.vrate, e.Fs, e.Fp, e.Fd}, {}, F / r.mass_kg, nm + ": piston motion");
}

}  // namespace lpesim::model
