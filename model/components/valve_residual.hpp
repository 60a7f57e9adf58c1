#pragma once
// A valve (components/valve.cpp): its opening, from its schedule or its diaphragm, and its effective area.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

namespace valve {
// The effective area Cd*A: the full area times the opening.
template <class T>
[[gnu::always_inline]] inline T area(double a_full, const T& opening) { return a_full * opening; }
}  // namespace valve

template <class T, class X>
T EngineModel::valve_value(const Eq& q, const X& x, const Context& c) const {
  auto U = [&](int i) -> T { return x.u(i); };
  switch (q.kind) {
    case EqKind::ValveOpening: {
      const Elem& e = el_[q.comp];
      if (e.spec->type == ElementType::Stabilizer) {
        T open = x.y(e.x_state) / e.spec->stabilizer.stroke_m;
        return min_of(max_of(open, e.spec->stabilizer.min_opening), 1.0);
      }
      if (e.spec->type == ElementType::Regulator) {  // its piston (regulator_residual.hpp)
        T open = x.y(e.x_state) / e.spec->regulator.stroke_m;
        return min_of(max_of(open, e.spec->regulator.min_opening), 1.0);
      }
      if (q.comp == ctrl_.elem) return x.y(ctrl_.pos);  // [controller]: its actuator's position
      return T(e.spec->opening.at(c.t));
    }
    case EqKind::ValveArea: { const Elem& e = el_[q.comp]; return valve::area(e.a_fixed, U(e.opening)); }
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
