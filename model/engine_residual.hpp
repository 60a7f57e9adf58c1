#pragma once
// The templated residual of every equation kind (included by engine_model.hpp).
// X provides u(i) (unknown i) and y(k) (state k) as scalars of type T.
// Most equations define their first unknown: U(v[0]) = f(...). Their f is defined_value, their
// residual is (U(v[0]) - f) / scale, and solve_for sets x[v[0]] = f without the residual. The
// laws that define no unknown (the liquid network's, the nozzle's Mach relation and the
// turbine's two polynomial forms) are each component's <kind>_law.
// Each component kind's formulas, closed forms and laws are in model/components/<kind>_residual.hpp;
// this file only dispatches by kind. Every residual is multiplied by the equation's 1/scale.
// Equation numbers refer to the seed paper.
#include "model/components/parts.hpp"
// The shaft first: pumps and stages take its speed in their torques.
#include "model/components/shaft_residual.hpp"
#include "model/components/line_residual.hpp"
#include "model/components/node_residual.hpp"
#include "model/components/valve_residual.hpp"
#include "model/components/pump_residual.hpp"
#include "model/components/stabilizer_residual.hpp"
#include "model/components/regulator_residual.hpp"
#include "model/components/chamber_residual.hpp"
#include "model/components/turbine_residual.hpp"
#include "model/components/starter_residual.hpp"
#include "model/components/performance_residual.hpp"
#include "model/components/controller_residual.hpp"

namespace lpesim::model {

template <class T, class X>
T EngineModel::pressure(const PRef& p, const X& x) const {
  if (p.var >= 0) return x.u(p.var);
  if (p.state >= 0) return x.y(p.state);
  return T(p.value);
}

template <class T, class X>
T EngineModel::residual(const Eq& q, const X& x, const Context& c) const {
  T r;
  switch (q.kind) {
    case EqKind::DpDef: case EqKind::Orifice: r = line_law<T>(q, x, c); break;
    case EqKind::PumpRise: r = pump_law<T>(q, x, c); break;
    case EqKind::NodeBalance: r = node_law<T>(q, x, c); break;
    case EqKind::ChMach: r = chamber_law<T>(q, x, c); break;
    case EqKind::StSpout: case EqKind::StRatio: r = turbine_law<T>(q, x, c); break;
    default: r = x.u(q.v[0]) - defined_value<T>(q, x, c); break;
  }
  return r * q.inv_scale;
}

template <class T, class X>
T EngineModel::defined_value(const Eq& q, const X& x, const Context& c) const {
  switch (q.kind) {
    case EqKind::Outflow: case EqKind::FillRate:
      return line_value<T>(q, x, c);
    case EqKind::ValveOpening: case EqKind::ValveArea:
      return valve_value<T>(q, x, c);
    case EqKind::PumpQ: case EqKind::PumpA: case EqKind::PumpB: case EqKind::PumpHead: case EqKind::PumpEta: case EqKind::PumpPhyd: case EqKind::PumpPower: case EqKind::PumpTorque:
      return pump_value<T>(q, x, c);
    case EqKind::StabFp: case EqKind::StabFs: case EqKind::StabFd: case EqKind::StabXRate: case EqKind::StabVRate:
      return stabilizer_value<T>(q, x, c);
    case EqKind::RegSetpoint: case EqKind::RegSenseRate: case EqKind::RegFp: case EqKind::RegFs: case EqKind::RegFd: case EqKind::RegXRate: case EqKind::RegVRate:
      return regulator_value<T>(q, x, c);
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
    default:  // the laws (residual) define nothing
      return T(0.0);
  }
}

}  // namespace lpesim::model
