#pragma once
// The engine as a whole: overall mixture ratio and specific impulse.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

namespace performance {
// A ratio to the propellant flow (O/F, Isp), the flow floored at 1 g/s (a smooth floor `width`
// wide).
template <class T>
[[gnu::always_inline]] inline T per_flow(const T& num, const T& flow, double width) {
  return num / smooth_max(flow, 1e-3, width);
}
}  // namespace performance

template <class T, class X>
T EngineModel::performance_value(const Eq& q, const X& x, const Context&) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  switch (q.kind) {
    case EqKind::EngOF: {
      T mo(0.0), mf(0.0);
      for (int i : tank_elems_ox_) mo = mo + U(el_[i].m_in);
      for (int i : tank_elems_fu_) mf = mf + U(el_[i].m_in);
      return performance::per_flow(mo, mf, sw * 1e-3);
    }
    case EqKind::EngIsp: {
      T m(0.0), F(0.0);
      for (int i : tank_elems_ox_) m = m + U(el_[i].m_in);
      for (int i : tank_elems_fu_) m = m + U(el_[i].m_in);
      for (auto& ch : ch_) if (ch.F >= 0) F = F + U(ch.F);
      return performance::per_flow(F, m, sw * 1e-3);
    }
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
