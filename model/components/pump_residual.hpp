#pragma once
// A pump (components/pump_element.cpp): Eqs. 1-8, 13, formulas in components/pump.hpp.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

template <class T, class X>
T EngineModel::pump_value(const Eq& q, const X& x, const Context&) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  switch (q.kind) {
    case EqKind::PumpQ: { const Elem& e = el_[q.comp]; return U(e.m_in) / e.rho; }
    case EqKind::PumpA: { T w = x.y(w_state_); return el_[q.comp].spec->pump.A * w * w; }
    case EqKind::PumpB: return el_[q.comp].spec->pump.B * x.y(w_state_);
    case EqKind::PumpHead: {
      const Elem& e = el_[q.comp];
      return pump::head(U(e.acoef), U(e.bcoef), e.spec->pump.C, U(e.Q));
    }
    case EqKind::PumpEta: {
      const Elem& e = el_[q.comp]; const PumpSpec& p = e.spec->pump;
      return pump::efficiency(U(e.Q), w_eff<T>(x), p.efficiency, p.Q_p / p.w_p, p.efficiency_curvature);
    }
    case EqKind::PumpPhyd: { const Elem& e = el_[q.comp]; return U(e.m_in) * U(e.H); }
    case EqKind::PumpPower: {
      // Shaft power: P_hyd / eta while the pump works the liquid; a pump driven by the liquid
      // (negative head at low speed) returns only eta of it. The two branches are joined C1
      // (smooth_max + smooth_min of the same argument add up to it exactly).
      const Elem& e = el_[q.comp]; T ph = U(e.phyd);
      const double w = sw * e.power_width;  // 1e-3 of the design hydraulic power
      return smooth_max(ph, 0.0, w) / U(e.eta) + smooth_min(ph, 0.0, w) * U(e.eta);
    }
    case EqKind::PumpTorque: return U(el_[q.comp].power) / w_eff<T>(x);
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
