#pragma once
// A line, orifice or injector (components/line.cpp): the drop's definition, the orifice law
// (Eqs. 24-26 with the laminar floor, components/orifice.hpp), the outflow rule while it fills
// (assumption 18) and the fill rate (Eq. 27). Each law is written once below (or in
// orifice.hpp), templated on the scalar, and called by the templated residual (double and
// ceres::Jet), by the closed-form solves and by the prepared ops (prepared_ops.cpp) alike.
#include "model/components/orifice.hpp"

namespace lpesim::model {

namespace line {
// The drop's definition, dp = p_in - p_out (p_out - p_in across a pump), in every arrangement
// the closed forms need: a + sign b (EngineModel::drop_form says which a, b and sign).
template <class T>
[[gnu::always_inline]] inline T linear_form(const T& a, double sign, const T& b) { return a + sign * b; }
// Assumption 18: nothing leaves an element while it fills.
template <class T>
[[gnu::always_inline]] inline T outflow(bool filled, const T& m_in) { return filled ? m_in : T(0.0); }
// Eq. 27: the fill fraction's rate while liquid enters an element not yet full; rhoV = rho V.
template <class T>
[[gnu::always_inline]] inline T fill_rate(bool filling, const T& m_in, double rhoV) {
  return filling ? T(m_in / rhoV) : T(0.0);
}
}  // namespace line

// Which form of the drop's definition gives unknown var: var = a + sign b. False if var is not
// in the definition. For var = dp it is the definition itself.
inline bool EngineModel::drop_form(const Elem& e, int var, const PRef*& a, double& sign, const PRef*& b) const {
  const bool pump = e.pump_rise;
  if (var == e.dp) { a = pump ? &e.p_out : &e.p_in; b = pump ? &e.p_in : &e.p_out; sign = -1.0; return true; }
  if (var == e.p_out.var) { a = &e.p_in; b = &e.dp_ref; sign = pump ? 1.0 : -1.0; return true; }
  if (var == e.p_in.var) { a = &e.p_out; b = &e.dp_ref; sign = pump ? -1.0 : 1.0; return true; }
  return false;
}

template <class T, class X>
T EngineModel::line_value(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  switch (q.kind) {
    case EqKind::Outflow: return line::outflow<T>(md.filled[q.comp], U(el_[q.comp].m_in));
    case EqKind::FillRate: {
      const Elem& e = el_[q.comp];
      return line::fill_rate<T>(md.active[q.comp] && !md.filled[q.comp], U(e.m_in), e.rho * e.spec->volume_m3);
    }
    default:
      return T(0.0);
  }
}

// The laws that define no unknown (residual form, before the equation's 1/scale).
template <class T, class X>
T EngineModel::line_law(const Eq& q, const X& x, const Context& c) const {
  auto U = [&](int i) -> T { return x.u(i); };
  if (q.kind == EqKind::DpDef) {
    const Elem& e = el_[q.comp];
    const PRef *a = nullptr, *b = nullptr;
    double sign = 1;
    drop_form(e, e.dp, a, sign, b);
    return line::linear_form(pressure<T>(*a, x), sign, pressure<T>(*b, x)) - U(e.dp);
  }
  // Orifice: v = {m_in, dp[, area]}, k = {rho, m_t, fixed area, m_s}: all inline in q.
  if (!(*c.mode).active[q.comp]) return orifice::closed_residual(U(q.v[0]), q.k[3], q.k[1]);
  return orifice::residual(U(q.v[0]), U(q.v[1]), q.nv > 2 ? U(q.v[2]) : T(q.k[2]), q.k[0], q.k[1]);
}

namespace line {
[[gnu::always_inline]] inline double pressure_value(const PRef& p, const double* x, const double* y) {
  return p.var >= 0 ? x[p.var] : p.state >= 0 ? y[p.state] : p.value;
}
}  // namespace line

// Closed forms of the drop's definition (any of its unknowns), the orifice law (the drop or the
// flow) and the outflow rule.
inline bool EngineModel::line_solve(const Eq& q, int var, double* x, const double* y, const Context& c) const {
  const Mode& md = *c.mode;
  const Elem& e = el_[q.comp];
  switch (q.kind) {
    case EqKind::DpDef: {
      const PRef *a = nullptr, *b = nullptr;
      double sign = 1;
      if (!drop_form(e, var, a, sign, b)) return false;
      x[var] = line::linear_form(line::pressure_value(*a, x, y), sign, line::pressure_value(*b, x, y));
      return true;
    }
    case EqKind::Orifice: {
      if (!md.active[q.comp]) { if (var != e.m_in) return false; x[var] = 0.0; return true; }
      const double a = e.area >= 0 ? x[e.area] : e.a_fixed;
      if (var == e.dp) {
        if (a <= 0) return false;
        x[var] = orifice::dp_from_flow(x[e.m_in], a, e.rho, e.m_t);
        return true;
      }
      if (var == e.m_in) { x[var] = orifice::flow_from_dp(x[e.dp], a, e.rho, e.m_t); return true; }
      return false;
    }
    case EqKind::Outflow:
      if (var == e.m_out) { x[var] = line::outflow(md.filled[q.comp], x[e.m_in]); return true; }
      if (var == e.m_in && md.filled[q.comp]) { x[var] = x[e.m_out]; return true; }
      return false;
    default:
      return false;
  }
}

}  // namespace lpesim::model
