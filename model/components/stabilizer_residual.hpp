#pragma once
// A stabilizer (components/stabilizer.cpp): the forces on its sensing diaphragm and its motion.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

namespace stabilizer {
// The forces on the diaphragm: the metering orifice's drop on its area, its spring about the
// free position, its damping (x, v are states: values, or Jets of their own).
template <class T>
[[gnu::always_inline]] inline T pressure_force(double area, const T& dp) { return area * dp; }
template <class P>
[[gnu::always_inline]] inline P spring_force(double k, double x_free, const P& x) { return k * (x_free - x); }
template <class P>
[[gnu::always_inline]] inline P damping_force(double c, const P& v) { return c * v; }
// Its motion: at a stop the diaphragm rests.
template <class T, class P>
[[gnu::always_inline]] inline T position_rate(bool at_stop, const P& v) { return at_stop ? T(0.0) : v; }
template <class T>
[[gnu::always_inline]] inline T velocity_rate(bool at_stop, const T& Fs, const T& Fp, const T& Fd, double mass) {
  return at_stop ? T(0.0) : T((Fs - Fp - Fd) / mass);
}
}  // namespace stabilizer

template <class T, class X>
T EngineModel::stabilizer_value(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  switch (q.kind) {
    case EqKind::StabFp: { const Elem& e = el_[q.comp]; return stabilizer::pressure_force(e.spec->stabilizer.diaphragm_area_m2, U(e.meter_dp)); }
    case EqKind::StabFs: {
      const Elem& e = el_[q.comp]; const StabilizerSpec& s = e.spec->stabilizer;
      return stabilizer::spring_force(s.spring_N_m, s.free_position_m, x.y(e.x_state));
    }
    case EqKind::StabFd: { const Elem& e = el_[q.comp]; return stabilizer::damping_force(e.spec->stabilizer.damping_N_s_m, x.y(e.v_state)); }
    case EqKind::StabXRate:
      return stabilizer::position_rate<T>(md.stop[q.comp] != 0, x.y(el_[q.comp].v_state));
    case EqKind::StabVRate: {
      const Elem& e = el_[q.comp];
      return stabilizer::velocity_rate(md.stop[q.comp] != 0, U(e.Fs), U(e.Fp), U(e.Fd), e.spec->stabilizer.mass_kg);
    }
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
