#pragma once
// The shaft (components/shaft.cpp): net torque, Eq. 9, and the speed in the torques of the pumps
// and stages (Eqs. 10, 13). Written once, templated on the scalar, for the templated residual,
// the closed-form solves and the prepared ops (prepared_ops.cpp).

namespace lpesim::model {

namespace shaft {
// The speed in the torques, bounded below so that they stay finite at rest.
template <class T>
[[gnu::always_inline]] inline T speed_in_torque(const T& w, double w_min, double width) { return smooth_max(w, w_min, width); }
// Eqs. 10, 13: torque = power / speed.
template <class T>
[[gnu::always_inline]] inline T torque(const T& P, const T& w_eff) { return P / w_eff; }
// Eq. 9: d omega / dt = net torque / I.
template <class T>
[[gnu::always_inline]] inline T acceleration(const T& TQ_net, double I) { return TQ_net / I; }
}  // namespace shaft

template <class T, class X>
T EngineModel::w_eff(const X& x) const {
  return shaft::speed_in_torque(T(x.y(w_state_)), spec_.shaft.min_speed_in_torque_rad_s, spec_.smoothing_scale * 1.0);
}

template <class T, class X>
T EngineModel::shaft_value(const Eq& q, const X& x, const Context& c) const {
  auto U = [&](int i) -> T { return x.u(i); };
  switch (q.kind) {
    case EqKind::ShaftNet: {  // the stages drive, the pumps load
      // v = {net, stage torques..., pump torques...}
      T tq(0.0);
      const int n_st = static_cast<int>(st_.size());
      for (int k = 1; k <= n_st; ++k) tq = tq + U(q.v[k]);
      for (int k = n_st + 1; k < q.nv; ++k) tq = tq - U(q.v[k]);
      return tq;
    }
    case EqKind::ShaftRate:  // held at rest by its stop (model/hybrid.hpp): no acceleration
      return c.mode->shaft_held ? T(0.0) : shaft::acceleration(U(TQ_net_), spec_.shaft.inertia_kg_m2);
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
