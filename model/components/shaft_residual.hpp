#pragma once
// The shaft (components/shaft.cpp): net torque and Eq. 9.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

template <class T, class X>
T EngineModel::shaft_value(const Eq& q, const X& x, const Context&) const {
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
    case EqKind::ShaftRate: return U(TQ_net_) / spec_.shaft.inertia_kg_m2;
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
