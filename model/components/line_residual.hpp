#pragma once
// A line, orifice or injector (components/line.cpp): the outflow rule while it fills (assumption 18) and the fill rate (Eq. 27).
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

template <class T, class X>
T EngineModel::line_value(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  switch (q.kind) {
    case EqKind::Outflow:  // assumption 18: nothing leaves an element while it fills
      return md.filled[q.comp] ? U(el_[q.comp].m_in) : T(0.0);
    case EqKind::FillRate: {  // Eq. 27
      const Elem& e = el_[q.comp];
      bool filling = md.active[q.comp] && !md.filled[q.comp];
      return filling ? T(U(e.m_in) / (e.rho * e.spec->volume_m3)) : T(0.0);
    }
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
