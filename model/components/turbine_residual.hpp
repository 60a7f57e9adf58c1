#pragma once
// The turbine (components/turbine.cpp): blade speed and stages, Eqs. 10-12, and their total power.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

template <class T, class X>
T EngineModel::turbine_value(const Eq& q, const X& x, const Context&) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  switch (q.kind) {
    case EqKind::TurbU: return 0.5 * spec_.turbine.mean_diameter_m * x.y(w_state_);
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
      return m * U(s.W) * U(s.eta);
    }
    case EqKind::StTorque: return U(st_[q.comp].power) / w_eff<T>(x);
    case EqKind::TurbPower: {
      T p(0.0);
      for (auto& s : st_) p = p + U(s.power);
      return p;
    }
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
