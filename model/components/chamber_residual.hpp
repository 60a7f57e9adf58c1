#pragma once
// A chamber, thrust chamber or gas generator (components/chamber.cpp): Eqs. 14-23 and the nozzle.
// Each law is written once below (or in components/gas.hpp), templated on the scalar, and
// called by the templated residual (double and ceres::Jet, EngineModel::defined_value dispatches
// here; engine_residual.hpp), by the closed-form solves and by the prepared ops alike.
#include "model/components/gas.hpp"

namespace lpesim::model {

namespace chamber {
// Eq. 15: what enters, oxidizer plus fuel (each as it arrives, tau late).
template <class T>
[[gnu::always_inline]] inline T inflow(const T& m_ox, const T& m_fu) { return m_ox + m_fu; }
// A gas property: the table's value v at (p, O/F) times the input's correction factor.
template <class T>
[[gnu::always_inline]] inline T property(double corr, const T& v) { return corr * v; }
// Eq. 16: the throat flow p A_t / c*; an unlit chamber passes what enters it.
template <class T>
[[gnu::always_inline]] inline T outflow(bool lit, const T& p, double A_t, const T& cstar, const T& m_in) {
  return lit ? T(p * A_t / cstar) : m_in;
}
// Eq. 17 with V = L* A_t (Eq. 19): the gas mass p V / (R T).
template <class T>
[[gnu::always_inline]] inline T gas_mass(const T& p, double V, const T& R, const T& Tgas) { return p * V / (R * Tgas); }
// Eq. 15: the gas mass accumulates what enters and does not leave (not before ignition).
template <class T>
[[gnu::always_inline]] inline T mass_rate(bool lit, const T& m_in, const T& m_out) {
  return lit ? T(m_in - m_out) : T(0.0);
}
// Eq. 22 solved for dP/dt (with Eq. 15 this is Eq. 23): (Gamma c*)^2 / (L* A_t) times the
// mass rate.
template <class T>
[[gnu::always_inline]] inline T pressure_rate(const T& Gam, const T& cstar, double LA_t, const T& mrate) {
  T g = Gam * cstar;
  return g * g / LA_t * mrate;
}
// The mixture ratio O/F of what arrives, the fuel flow floored at eps (a smooth floor w_eps
// wide) and the ratio capped at 100 (w_cap wide).
template <class T>
[[gnu::always_inline]] inline T mixture_ratio(const T& m_ox, const T& m_fu, double eps, double w_eps, double w_cap) {
  T mf = smooth_max(m_fu, eps, w_eps);
  return smooth_min(T(m_ox / mf), 100.0, w_cap);
}
// F = Cf p1 A_t; no separated-flow model, so no negative thrust (a smooth floor `width` wide);
// none before ignition. p is the chamber's pressure state, a value or a Jet of its own.
template <class T, class P>
[[gnu::always_inline]] inline T thrust(bool lit, const T& Cf, const P& p, double A_t, double width) {
  return lit ? smooth_max(T(Cf * p * A_t), 0.0, width) : T(0.0);
}
// Isp = F / m, the flow floored at eps (a smooth floor w_eps wide).
template <class T>
[[gnu::always_inline]] inline T specific_impulse(const T& F, const T& m_out, double eps, double w_eps) {
  return F / smooth_max(m_out, eps, w_eps);
}
// The isentropic area-Mach relation at the nozzle's exit (supersonic root), as a residual.
template <class T>
[[gnu::always_inline]] inline T mach_residual(const T& M, const T& k, double area_ratio) {
  return gas::area_ratio(M, k) - area_ratio;
}
}  // namespace chamber

template <class T, class X>
T EngineModel::chamber_value(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  switch (q.kind) {
    case EqKind::Delayed: {  // the paper's table of delayed values; tau = 0 reads the present
      const Chamber& ch = ch_[q.comp];
      int src = el_[q.aux == 0 ? ch.ox_inj : ch.fu_inj].m_in;
      return ch.spec->delay_s > 0 ? T(c.delayed[ch.delay_slot[q.aux]]) : U(src);
    }
    case EqKind::ChIn: { const Chamber& ch = ch_[q.comp]; return chamber::inflow(U(ch.m_ox_del), U(ch.m_fu_del)); }
    case EqKind::ChOF: {
      const Chamber& ch = ch_[q.comp];
      const double eps = 1e-6 * ch.spec->design_flow_kg_s;
      return chamber::mixture_ratio(U(ch.m_ox_del), U(ch.m_fu_del), eps, sw * eps, sw * 1.0);
    }
    case EqKind::ChProp: {  // table lookup at (p, O/F) times the input's correction factors
      const Chamber& ch = ch_[q.comp];
      return chamber::property(ch.corr[q.aux], T(table_.lookup(q.aux, x.y(ch.p_state), U(ch.of))));
    }
    case EqKind::ChGammaFn: return gas::Gamma(U(ch_[q.comp].k));
    case EqKind::ChOut: {  // Eq. 16; an unlit chamber passes what enters it
      const Chamber& ch = ch_[q.comp];
      return chamber::outflow<T>(md.lit[q.comp], x.y(ch.p_state), ch.spec->throat_area_m2, U(ch.cstar), U(ch.m_in));
    }
    case EqKind::ChGasMass: {  // Eq. 17 with V = L* A_t (Eq. 19)
      const Chamber& ch = ch_[q.comp];
      return chamber::gas_mass<T>(x.y(ch.p_state), ch.Vc, U(ch.R), U(ch.T));
    }
    case EqKind::ChMassRate: {  // Eq. 15
      const Chamber& ch = ch_[q.comp];
      return chamber::mass_rate<T>(md.lit[q.comp], U(ch.m_in), U(ch.m_out));
    }
    case EqKind::ChPRate: {  // Eq. 22 solved for dP/dt (with Eq. 15 this is Eq. 23)
      const Chamber& ch = ch_[q.comp];
      return chamber::pressure_rate(U(ch.Gam), U(ch.cstar), ch.spec->Lstar_m * ch.spec->throat_area_m2, U(ch.mrate));
    }
    case EqKind::ChPe: {
      const Chamber& ch = ch_[q.comp];
      return x.y(ch.p_state) * gas::exit_pressure_ratio(U(ch.Me), U(ch.k));
    }
    case EqKind::ChCf: {
      const Chamber& ch = ch_[q.comp];
      T p = x.y(ch.p_state);
      return gas::thrust_coefficient(U(ch.k), U(ch.Gam), U(ch.Me), T(U(ch.pe) / p), ch.spec->area_ratio,
                                     T(spec_.p_amb_Pa / p));
    }
    case EqKind::ChThrust: {  // F = Cf p1 A_t; no separated-flow model, so no negative thrust
      const Chamber& ch = ch_[q.comp];
      return chamber::thrust(md.lit[q.comp] != 0, U(ch.Cf), x.y(ch.p_state), ch.spec->throat_area_m2, sw * 100.0);
    }
    case EqKind::ChIsp: {
      const Chamber& ch = ch_[q.comp];
      const double eps = 1e-6 * ch.spec->design_flow_kg_s;
      return chamber::specific_impulse(U(ch.F), U(ch.m_out), eps, sw * eps);
    }
    default:
      return T(0.0);
  }
}

// The nozzle's area-Mach relation (residual form, before the equation's 1/scale): implicit in
// M, so no closed form; the nested back end iterates it.
template <class T, class X>
T EngineModel::chamber_law(const Eq& q, const X& x, const Context&) const {
  const Chamber& ch = ch_[q.comp];
  return chamber::mach_residual(T(x.u(ch.Me)), T(x.u(ch.k)), ch.spec->area_ratio);
}

}  // namespace lpesim::model
