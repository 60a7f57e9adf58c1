// [controller]: its states and rate equations in the model (the law is model/controller.hpp's).
#include "model/controller.hpp"

#include <algorithm>

#include "model/engine_input.hpp"
#include "model/engine_model.hpp"

namespace lpesim::model {

PiSample pi_sample(const ControllerSpec& c, double t, double p_meas, double setpoint, double integral,
                   double open_loop) {
  const double e = setpoint - p_meas;
  if (t < c.start_s) return {open_loop - c.kp_1_Pa * e, open_loop};  // open loop, integral tracking
  const double u = std::clamp(c.kp_1_Pa * e + integral, c.u_min, c.u_max);
  const double i_next =
      std::clamp(integral + c.ki_1_Pa_s * c.sample_s * e, c.u_min - c.kp_1_Pa * e, c.u_max - c.kp_1_Pa * e);
  return {i_next, u};
}

// States: the sensed pressure and the actuator's position (continuous), then the held ones
// (zero rate; Hybrid::sample sets them at the sample instants): integral, command, setpoint,
// and the time of the last sample (t_sample_s, -1e30 before the first: due at once).
void EngineModel::add_controller_states() {
  const ControllerSpec& c = spec_.controller;
  if (!c.enabled) return;
  for (size_t i = 0; i < el_.size(); ++i) if (el_[i].spec->name == c.element) ctrl_.elem = static_cast<int>(i);
  for (size_t i = 0; i < ch_.size(); ++i) if (ch_[i].spec->name == c.chamber) ctrl_.chamber = static_cast<int>(i);
  if (ctrl_.elem < 0 || ctrl_.chamber < 0) throw InputError(spec_.source_path + ": [controller] names no valve or chamber");
  const double p_s = ch_[ctrl_.chamber].spec->design_pressure_Pa;
  const std::string& n = c.name;
  ctrl_.p_meas = add_state(n + ".p_meas_Pa", "Pa", p_s, 0.0, 1e300, c.sensor_tau_s);
  ctrl_.pos = add_state(n + ".position", "1", 1.0, 0.0, 1.0, c.actuator_tau_s);
  ctrl_.integral = add_state(n + ".integral", "1", 1.0, -1e300, 1e300, c.sample_s);
  ctrl_.command = add_state(n + ".command", "1", 1.0, 0.0, 1.0, c.sample_s);
  ctrl_.setpoint = add_state(n + ".setpoint_Pa", "Pa", p_s, 0.0, 1e300, c.sample_s);
  ctrl_.t_sample = add_state(n + ".t_sample_s", "s", 1.0, -1e300, 1e300, c.sample_s);
}

// At rest (design = false): the sensor reads the chamber's initial pressure, the actuator and
// the command sit at the valve's schedule at t = 0. At the design point: the sensor reads the
// design pressure, the actuator and the command sit at the valve's final (design) opening.
// Either way no sample has been taken: the first is due at the first instant of the run.
void EngineModel::controller_initial(double* y, bool design) const {
  if (ctrl_.elem < 0) return;
  const ControllerSpec& c = spec_.controller;
  const ElementSpec& v = *el_[ctrl_.elem].spec;
  const double u = design ? v.opening.points.back().second : v.opening.at(0.0);
  y[ctrl_.p_meas] = design ? ch_[ctrl_.chamber].spec->design_pressure_Pa : y[ch_[ctrl_.chamber].p_state];
  y[ctrl_.pos] = y[ctrl_.command] = u;
  y[ctrl_.integral] = u;
  y[ctrl_.setpoint] = design ? ch_[ctrl_.chamber].spec->design_pressure_Pa : c.setpoint.at(0.0);
  y[ctrl_.t_sample] = -1e30;
}

void EngineModel::add_controller_equations() {
  if (ctrl_.elem < 0) return;
  const ControllerSpec& c = spec_.controller;
  const int p_c = ch_[ctrl_.chamber].p_state;
  const auto rate = [&](int st) { return rate_var_[st]; };
  add_eq(EqKind::CtrlSensorRate, 0, {rate(ctrl_.p_meas)}, {ctrl_.p_meas, p_c}, vars_[rate(ctrl_.p_meas)].scale,
         c.name + ": pressure sensor lag");
  add_eq(EqKind::CtrlActRate, 0, {rate(ctrl_.pos)}, {ctrl_.pos, ctrl_.command}, vars_[rate(ctrl_.pos)].scale,
         c.name + ": actuator position lag and rate limit");
  for (int st : {ctrl_.integral, ctrl_.command, ctrl_.setpoint, ctrl_.t_sample})
    add_eq(EqKind::CtrlHold, st, {rate(st)}, {}, vars_[rate(st)].scale, c.name + ": " + states_[st].name + " held between samples");
}

}  // namespace lpesim::model
