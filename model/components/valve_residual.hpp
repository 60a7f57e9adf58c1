#pragma once
// A valve (components/valve.cpp): its opening, from its schedule or its diaphragm, and its effective area.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

namespace valve {
// The effective area Cd*A: the full area times the opening.
template <class T>
[[gnu::always_inline]] inline T area(double a_full, const T& opening) { return a_full * opening; }
// A diaphragm's or a piston's valve: its position x over its stroke, between its least opening
// and fully open (x is a state: a value, or a Jet of its own).
template <class T, class P>
[[gnu::always_inline]] inline T stroke_opening(const P& x, double stroke, double min_opening) {
  T open = x / stroke;
  return min_of(max_of(open, min_opening), 1.0);
}
}  // namespace valve

template <class T, class X>
T EngineModel::valve_value(const Eq& q, const X& x, const Context& c) const {
  auto U = [&](int i) -> T { return x.u(i); };
  switch (q.kind) {
    case EqKind::ValveOpening: {
      const Elem& e = el_[q.comp];
      if (e.spec->type == ElementType::Stabilizer)
        return valve::stroke_opening<T>(x.y(e.x_state), e.spec->stabilizer.stroke_m, e.spec->stabilizer.min_opening);
      if (e.spec->type == ElementType::Regulator)  // its piston (regulator_residual.hpp)
        return valve::stroke_opening<T>(x.y(e.x_state), e.spec->regulator.stroke_m, e.spec->regulator.min_opening);
      if (q.comp == ctrl_.elem) return x.y(ctrl_.pos);  // [controller]: its actuator's position
      return T(e.spec->opening.at(c.t));
    }
    case EqKind::ValveArea: { const Elem& e = el_[q.comp]; return valve::area(e.a_fixed, U(e.opening)); }
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
