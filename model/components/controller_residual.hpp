#pragma once
// [controller] (model/controller.hpp): the rates of its states. f of each equation that defines
// its first unknown, U(v[0]) = f (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

template <class T, class X>
T EngineModel::controller_value(const Eq& q, const X& x, const Context&) const {
  const ControllerSpec& c = spec_.controller;
  switch (q.kind) {
    case EqKind::CtrlSensorRate:  // dp_m/dt = (p_c - p_m) / tau_s
      return (x.y(ch_[ctrl_.chamber].p_state) - x.y(ctrl_.p_meas)) / c.sensor_tau_s;
    case EqKind::CtrlActRate: {  // dz/dt = clamp((u - z) / tau_a, -R, R)
      const T v = (x.y(ctrl_.command) - x.y(ctrl_.pos)) / c.actuator_tau_s;
      return max_of(min_of(v, c.rate_limit_1_s), -c.rate_limit_1_s);
    }
    default:  // CtrlHold: changed only by the sample (Hybrid::sample)
      return T(0.0);
  }
}

}  // namespace lpesim::model
