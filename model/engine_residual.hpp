#pragma once
// The templated residual of every equation kind (included by engine_model.hpp).
// X provides u(i) (unknown i) and y(k) (state k) as scalars of type T.
// Most equations define their first unknown: U(v[0]) = f(...). Their f is defined_value, their
// residual is (U(v[0]) - f) / scale, and solve_for sets x[v[0]] = f without the residual. The
// laws of the liquid network, the nozzle's Mach relation and the turbine's two polynomial forms
// are written out in residual.
// Every residual is multiplied by the equation's 1/scale. Equation numbers refer to the seed paper.

namespace lpesim::model {

template <class T, class X>
T EngineModel::pressure(const PRef& p, const X& x) const {
  if (p.var >= 0) return x.u(p.var);
  if (p.state >= 0) return x.y(p.state);
  return T(p.value);
}

template <class T, class X>
T EngineModel::residual(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  T r;
  switch (q.kind) {
    // ---------------- liquid network ----------------
    case EqKind::DpDef: {
      const Elem& e = el_[q.comp];
      T pin = pressure<T>(e.p_in, x), pout = pressure<T>(e.p_out, x);
      r = (e.pump_rise ? pout - pin : pin - pout) - U(e.dp);
      break;
    }
    case EqKind::Orifice: {  // Eqs. 24-26 with the laminar floor (components/orifice.hpp)
      // v = {m_in, dp[, area]}, k = {rho, m_t, fixed area, m_s}: all inline in q.
      const double rho = q.k[0], m_t = q.k[1];
      if (!md.active[q.comp]) { r = U(q.v[0]) * (q.k[3] + m_t); break; }
      T a = q.nv > 2 ? U(q.v[2]) : T(q.k[2]);
      r = 2.0 * rho * a * a * U(q.v[1]) - orifice::flow_term(U(q.v[0]), m_t);
      break;
    }
    case EqKind::PumpRise: {
      const Elem& e = el_[q.comp];
      if (!md.active[q.comp]) { r = U(e.m_in) * (e.dp_s / e.m_s); break; }
      r = U(e.dp) - e.rho * U(e.H);
      break;
    }
    case EqKind::NodeBalance: {
      const Node& n = nd_[q.comp];
      if (md.wet[q.comp]) {  // v = {p, inflow, outflows...}
        r = U(q.v[1]);
        for (int k = 2; k < q.nv; ++k) r = r - U(q.v[k]);
      } else {
        // Dry node: it sits at the pressure of what lies downstream (1 atm before ignition).
        T pt = x.y(n.term_states[0]);
        for (size_t k = 1; k < n.term_states.size(); ++k) {
          T o = x.y(n.term_states[k]);
          if (value_of(o) < value_of(pt)) pt = o;
        }
        r = (U(n.p_var) - pt) * (el_[n.in_elem].m_s / n.p_s);
      }
      break;
    }
    case EqKind::ChMach: {  // isentropic area-Mach relation, supersonic root
      const Chamber& ch = ch_[q.comp];
      r = gas::area_ratio(U(ch.Me), U(ch.k)) - ch.spec->area_ratio;
      break;
    }
    case EqKind::StSpout: {  // C^2 = 2 W (+1 m^2/s^2 floor): polynomial, no infinite slope at W = 0
      const Stage& s = st_[q.comp];
      r = U(s.C) * U(s.C) - (2.0 * smooth_max(U(s.W), 0.0, spec_.smoothing_scale * 1.0) + 1.0);
      break;
    }
    case EqKind::StRatio: {  // u/C multiplied out: no pole while the starter's gas barely expands
      const Stage& s = st_[q.comp];
      r = U(s.ratio) * U(s.C) - U(u_);
      break;
    }
    default:
      r = U(q.v[0]) - defined_value<T>(q, x, c);
      break;
  }
  return r * q.inv_scale;
}

template <class T, class X>
T EngineModel::w_eff(const X& x) const {
  // The speed in the torques (Eqs. 10, 13), bounded below so that they stay finite at rest.
  return smooth_max(x.y(w_state_), spec_.shaft.min_speed_in_torque_rad_s, spec_.smoothing_scale * 1.0);
}

template <class T, class X>
T EngineModel::defined_value(const Eq& q, const X& x, const Context& c) const {
  // Each component kind's definitions are in its own header, model/components/*_residual.hpp.
  switch (q.kind) {
    case EqKind::Outflow: case EqKind::FillRate:
      return line_value<T>(q, x, c);
    case EqKind::ValveOpening: case EqKind::ValveArea:
      return valve_value<T>(q, x, c);
    case EqKind::PumpQ: case EqKind::PumpA: case EqKind::PumpB: case EqKind::PumpHead: case EqKind::PumpEta: case EqKind::PumpPhyd: case EqKind::PumpPower: case EqKind::PumpTorque:
      return pump_value<T>(q, x, c);
    case EqKind::StabFp: case EqKind::StabFs: case EqKind::StabFd: case EqKind::StabXRate: case EqKind::StabVRate:
      return stabilizer_value<T>(q, x, c);
    case EqKind::Delayed: case EqKind::ChIn: case EqKind::ChOF: case EqKind::ChProp: case EqKind::ChGammaFn: case EqKind::ChOut: case EqKind::ChGasMass: case EqKind::ChMassRate: case EqKind::ChPRate: case EqKind::ChPe: case EqKind::ChCf: case EqKind::ChThrust: case EqKind::ChIsp:
      return chamber_value<T>(q, x, c);
    case EqKind::TurbU: case EqKind::StWork: case EqKind::StEta: case EqKind::StPower: case EqKind::StTorque: case EqKind::TurbPower:
      return turbine_value<T>(q, x, c);
    case EqKind::StarterFlow: case EqKind::StarterP:
      return starter_value<T>(q, x, c);
    case EqKind::ShaftNet: case EqKind::ShaftRate:
      return shaft_value<T>(q, x, c);
    case EqKind::EngOF: case EqKind::EngIsp:
      return performance_value<T>(q, x, c);
    case EqKind::CtrlSensorRate: case EqKind::CtrlActRate: case EqKind::CtrlHold:  // [controller]
      return controller_value<T>(q, x, c);
    default:  // the kinds written out in residual define nothing
      return T(0.0);
  }
}

}  // namespace lpesim::model

#include "model/components/line_residual.hpp"
#include "model/components/valve_residual.hpp"
#include "model/components/pump_residual.hpp"
#include "model/components/stabilizer_residual.hpp"
#include "model/components/chamber_residual.hpp"
#include "model/components/turbine_residual.hpp"
#include "model/components/starter_residual.hpp"
#include "model/components/shaft_residual.hpp"
#include "model/components/performance_residual.hpp"
#include "model/components/controller_residual.hpp"
