#pragma once
// The turbine (components/turbine.cpp): blade speed and stages, Eqs. 10-12, and their total power.
// Each law is written once below (or in components/gas.hpp), templated on the scalar, and
// called by the templated residual (double and ceres::Jet, EngineModel::defined_value dispatches
// here; engine_residual.hpp), by the closed-form solves and by the prepared ops alike.
#include "model/components/gas.hpp"

namespace lpesim::model {

namespace turbine {
// Eq. 10's blade speed u = (D/2) w, from the mean radius D/2.
template <class T>
[[gnu::always_inline]] inline T blade_speed(double radius, const T& w) { return radius * w; }
// Eq. 10: a stage's power m W eta.
template <class T>
[[gnu::always_inline]] inline T stage_power(const T& m, const T& W, const T& eta) { return m * W * eta; }
// C^2 = 2 W (+1 m^2/s^2 floor, gas::spouting_velocity_squared) as a residual: polynomial, no
// infinite slope at W = 0. Its closed form in C is gas::spouting_velocity (the positive root).
template <class T>
[[gnu::always_inline]] inline T spout_residual(const T& C, const T& W, double width) {
  return C * C - gas::spouting_velocity_squared(W, width);
}
// The velocity ratio u/C, multiplied out as a residual: no pole while the starter's gas barely
// expands. Its closed form needs C != 0.
template <class T>
[[gnu::always_inline]] inline T ratio_residual(const T& ratio, const T& C, const T& u) { return ratio * C - u; }
[[gnu::always_inline]] inline double velocity_ratio(double u, double C) { return u / C; }
}  // namespace turbine

template <class T, class X>
T EngineModel::turbine_value(const Eq& q, const X& x, const Context&) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  switch (q.kind) {
    case EqKind::TurbU: return turbine::blade_speed(0.5 * spec_.turbine.mean_diameter_m, T(x.y(w_state_)));
    case EqKind::StWork: {
      const Stage& s = st_[q.comp];
      const double p4 = spec_.turbine.exit_pressure_Pa;
      if (s.chamber >= 0) {
        const Chamber& ch = ch_[s.chamber];
        return gas::adiabatic_work(U(ch.k), U(ch.R), U(ch.T), x.y(ch.p_state), p4, sw * 1e3);
      }
      const StarterSpec& st = spec_.starter;
      return gas::adiabatic_work(T(st.gamma), T(st.R_J_kgK), T(st.T_K), U(p3_), p4, sw * 1e3);
    }
    case EqKind::StEta: return gas::turbine_efficiency(U(st_[q.comp].ratio), spec_.turbine.eta_c, sw * 1e-3);
    case EqKind::StPower: {
      const Stage& s = st_[q.comp];
      T m = s.chamber >= 0 ? U(ch_[s.chamber].m_out) : U(m3_);
      return turbine::stage_power(m, U(s.W), U(s.eta));
    }
    case EqKind::StTorque: return shaft::torque(U(st_[q.comp].power), w_eff<T>(x));
    case EqKind::TurbPower: {
      T p(0.0);
      for (auto& s : st_) p = p + U(s.power);
      return p;
    }
    default:
      return T(0.0);
  }
}

// The stage's two laws that define no unknown (residual form, before the equation's 1/scale).
template <class T, class X>
T EngineModel::turbine_law(const Eq& q, const X& x, const Context&) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const Stage& s = st_[q.comp];
  if (q.kind == EqKind::StSpout) return turbine::spout_residual(U(s.C), U(s.W), spec_.smoothing_scale * 1.0);
  return turbine::ratio_residual(U(s.ratio), U(s.C), U(u_));  // StRatio
}

// Closed forms: the spouting velocity from the work, the velocity ratio while C is not zero.
inline bool EngineModel::turbine_solve(const Eq& q, int var, double* x, const double*, const Context&) const {
  const Stage& s = st_[q.comp];
  if (q.kind == EqKind::StSpout) {
    if (var != s.C) return false;
    x[var] = gas::spouting_velocity(x[s.W], spec_.smoothing_scale * 1.0);
    return true;
  }
  if (var != s.ratio || x[s.C] == 0.0) return false;  // StRatio
  x[var] = turbine::velocity_ratio(x[u_], x[s.C]);
  return true;
}

}  // namespace lpesim::model
