#pragma once
// A stabilizer (components/stabilizer.cpp): the forces on its sensing diaphragm and its motion.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

template <class T, class X>
T EngineModel::stabilizer_value(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  switch (q.kind) {
    case EqKind::StabFp: { const Elem& e = el_[q.comp]; return e.spec->stabilizer.diaphragm_area_m2 * U(e.meter_dp); }
    case EqKind::StabFs: {
      const Elem& e = el_[q.comp]; const StabilizerSpec& s = e.spec->stabilizer;
      return s.spring_N_m * (s.free_position_m - x.y(e.x_state));
    }
    case EqKind::StabFd: { const Elem& e = el_[q.comp]; return e.spec->stabilizer.damping_N_s_m * x.y(e.v_state); }
    case EqKind::StabXRate:  // at a stop the diaphragm rests
      return md.stop[q.comp] ? T(0.0) : x.y(el_[q.comp].v_state);
    case EqKind::StabVRate: {
      const Elem& e = el_[q.comp];
      return md.stop[q.comp] ? T(0.0) : T((U(e.Fs) - U(e.Fp) - U(e.Fd)) / e.spec->stabilizer.mass_kg);
    }
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
