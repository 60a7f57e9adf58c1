#pragma once
// A pump (components/pump_element.cpp): Eqs. 1-8, 13. Its laws are written once in
// components/pump.hpp, templated on the scalar, and called from here by the templated residual
// (double and ceres::Jet) and the closed-form solves, and by the prepared ops (prepared_ops.cpp).
#include "model/components/pump.hpp"

namespace lpesim::model {

template <class T, class X>
T EngineModel::pump_value(const Eq& q, const X& x, const Context&) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  const Elem& e = el_[q.comp];
  switch (q.kind) {
    case EqKind::PumpQ: return pump::volume_flow(U(e.m_in), e.rho);
    case EqKind::PumpA: return pump::coef_a(e.spec->pump.A, T(x.y(w_state_)));
    case EqKind::PumpB: return pump::coef_b(e.spec->pump.B, T(x.y(w_state_)));
    case EqKind::PumpHead: return pump::head(U(e.acoef), U(e.bcoef), e.spec->pump.C, U(e.Q));
    case EqKind::PumpEta: {
      const PumpSpec& p = e.spec->pump;
      return pump::efficiency(U(e.Q), w_eff<T>(x), p.efficiency, p.Q_p / p.w_p, p.efficiency_curvature);
    }
    case EqKind::PumpPhyd: return pump::hydraulic_power(U(e.m_in), U(e.H));
    case EqKind::PumpPower: return pump::shaft_power(U(e.phyd), U(e.eta), sw * e.power_width);
    case EqKind::PumpTorque: return shaft::torque(U(e.power), w_eff<T>(x));
    default:
      return T(0.0);
  }
}

// The pressure rise, dp = rho H (residual form, before the equation's 1/scale).
template <class T, class X>
T EngineModel::pump_law(const Eq& q, const X& x, const Context& c) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const Elem& e = el_[q.comp];
  if (!(*c.mode).active[q.comp]) return pump::closed_rise_residual(U(e.m_in), e.dp_s / e.m_s);
  return U(e.dp) - pump::rise(e.rho, U(e.H));
}

// Closed forms of the rise (the drop or the head; no flow while dry) and of Q = m / rho.
inline bool EngineModel::pump_solve(const Eq& q, int var, double* x, const double*, const Context& c) const {
  const Elem& e = el_[q.comp];
  if (q.kind == EqKind::PumpRise) {
    if (!(*c.mode).active[q.comp]) { if (var != e.m_in) return false; x[var] = 0.0; return true; }
    if (var == e.dp) { x[var] = pump::rise(e.rho, x[e.H]); return true; }
    if (var == e.H) { x[var] = pump::head_of_rise(x[e.dp], e.rho); return true; }
    return false;
  }
  // PumpQ: Q = m / rho
  if (var == e.Q) { x[var] = pump::volume_flow(x[e.m_in], e.rho); return true; }
  if (var == e.m_in) { x[var] = pump::mass_flow(x[e.Q], e.rho); return true; }
  return false;
}

}  // namespace lpesim::model
