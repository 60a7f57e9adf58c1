#pragma once
// A hydromechanical regulator (components/regulator.cpp): its setpoint, sensing line, the forces
// on its piston and the piston's motion. The liquid's laws are line_residual.hpp's (its three
// ports are orifices, its internal node a node). f of each equation that defines its first
// unknown, U(v[0]) = f: written once, templated on the scalar (EngineModel::defined_value
// dispatches here; engine_residual.hpp).

namespace lpesim::model {

namespace regulator {
// Sensing line, a first-order lag: d p_s / dt = (p_c - p_s) / tau.
template <class T>
[[gnu::always_inline]] inline T sense_rate(const T& p_c, const T& p_s, double tau) { return (p_c - p_s) / tau; }
// Pressure force on the piston (its back vented to ambient), closing: F_p = A_p (p_s - p_amb).
template <class T>
[[gnu::always_inline]] inline T pressure_force(const T& p_s, double A_p, double p_amb) { return A_p * (p_s - p_amb); }
// Spring force, opening: F_s = F0 - k x, with the preload F0 = A_p (p_set - p_amb) + k x_d that
// balances F_p at x = x_d when p_s = p_set (sizing.cpp).
template <class T>
[[gnu::always_inline]] inline T spring_force(const T& p_set, const T& x, double A_p, double p_amb, double k, double x_d) {
  return A_p * (p_set - p_amb) + k * x_d - k * x;
}
// Newton's law of the piston: m dv/dt = F_s - F_p - F_d.
template <class T>
[[gnu::always_inline]] inline T acceleration(const T& Fs, const T& Fp, const T& Fd, double m) { return (Fs - Fp - Fd) / m; }
}  // namespace regulator

template <class T, class X>
T EngineModel::regulator_value(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  const Elem& e = el_[q.comp];
  const RegulatorSpec& r = e.spec->regulator;
  switch (q.kind) {
    case EqKind::RegSetpoint: return T(r.setpoint.at(c.t) * r.design_pressure_Pa);
    case EqKind::RegSenseRate: return regulator::sense_rate(x.y(e.sensed_p), x.y(e.ps_state), r.sensing_tau_s);
    case EqKind::RegFp: return regulator::pressure_force(x.y(e.ps_state), r.piston_area_m2, spec_.p_amb_Pa);
    case EqKind::RegFs:
      return regulator::spring_force(U(e.setpoint), x.y(e.x_state), r.piston_area_m2, spec_.p_amb_Pa, r.spring_N_m,
                                     r.design_opening * r.stroke_m);
    case EqKind::RegFd: return r.damping_N_s_m * x.y(e.v_state);
    case EqKind::RegXRate: return md.stop[q.comp] ? T(0.0) : x.y(e.v_state);  // at a stop the piston rests
    case EqKind::RegVRate:
      return md.stop[q.comp] ? T(0.0) : regulator::acceleration(U(e.Fs), U(e.Fp), U(e.Fd), r.mass_kg);
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
