#pragma once
// The starter (components/starter.cpp): its flow profile and chamber pressure.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

namespace starter {
// Its chamber pressure m c* / A_t, not below the ambient (a smooth floor `width` wide).
template <class T>
[[gnu::always_inline]] inline T pressure(const T& m, double cstar, double A_t, double p_amb, double width) {
  return smooth_max(T(m * cstar / A_t), p_amb, width);
}
}  // namespace starter

template <class T, class X>
T EngineModel::starter_value(const Eq& q, const X& x, const Context& c) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  switch (q.kind) {
    case EqKind::StarterFlow: return T(spec_.starter.flow_at(c.t));
    case EqKind::StarterP: return starter::pressure(U(m3_), cstar3_, spec_.starter.throat_area_m2, spec_.p_amb_Pa, sw * 1e3);
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
