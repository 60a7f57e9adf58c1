// A stabilizer (the SV8 throttle): a valve (valve.cpp) whose opening is the position of a
// spring-loaded diaphragm that senses the pressure drop of a metering element; position and
// velocity are states. Its stops are hybrid behaviour (EngineModel::apply_limits, Mode::stop).
#include <cmath>

#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_stabilizer_unknowns(int i) {
  Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  const auto& st = e.spec->stabilizer;
  double wn = 2 * M_PI * st.natural_frequency_Hz, F = st.spring_N_m * st.stroke_m / st.droop;
  e.x_state = add_state(nm + ".x_m", "m", st.stroke_m, 0.0, st.stroke_m, 1.0 / wn);
  e.xrate = rate_var_.back();
  e.v_state = add_state(nm + ".v_m_s", "m/s", st.stroke_m * wn, -1e3, 1e3, 1.0 / wn);
  e.vrate = rate_var_.back();
  e.Fp = add_var(nm + ".force_pressure_N", "N", F);
  e.Fs = add_var(nm + ".force_spring_N", "N", F);
  e.Fd = add_var(nm + ".force_damping_N", "N", F);
}

// After every element's unknowns exist: the diaphragm reads the metering element's drop.
void EngineModel::add_stabilizer_equations(int i) {
  Elem& e = el_[i];
  for (auto& m : el_) if (m.spec->name == e.spec->stabilizer.metering) e.meter_dp = m.dp;
  const auto& st = e.spec->stabilizer;
  double F = vars_[e.Fp].scale, wn = 2 * M_PI * st.natural_frequency_Hz;
  add_eq(EqKind::StabFp, i, {e.Fp, e.meter_dp}, {}, F, e.spec->name + ": diaphragm pressure force");
  add_eq(EqKind::StabFs, i, {e.Fs}, {e.x_state}, F, e.spec->name + ": spring force");
  add_eq(EqKind::StabFd, i, {e.Fd}, {e.v_state}, F, e.spec->name + ": damping force");
  add_eq(EqKind::StabXRate, i, {e.xrate}, {e.v_state}, st.stroke_m * wn, e.spec->name + ": dx/dt = v");
  add_eq(EqKind::StabVRate, i, {e.vrate, e.Fs, e.Fp, e.Fd}, {}, F / st.mass_kg, e.spec->name + ": diaphragm motion");
}

}  // namespace lpesim::model
