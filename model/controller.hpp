#pragma once
// The digital chamber-pressure controller of [controller] (the paper's Fig. 7: a microprocessor
// that replaces the regulator valve's hydromechanical feedback).
//
// Signal path, continuous parts as states of the model, the discrete law at the sample instants:
//   sensor     dp_m/dt = (p_c - p_m) / tau_s                    (transducer lag; state p_meas_Pa)
//   sampler    at t_k = t_0 + k Ts: e_k = r(t_k) - p_m(t_k)     (r: the setpoint schedule)
//   PI law     v_k = Kp e_k + I_k,   u_k = clamp(v_k, u_min, u_max)
//   integrator I_{k+1} = clamp(I_k + Ki Ts e_k, u_min - Kp e_k, u_max - Kp e_k)
//              anti-windup by integrator clamping: the integral never grows past the value that
//              keeps the command on its limit, so leaving the limit takes no unwinding
//   ZOH        the command u and the sampled setpoint are held until t_{k+1}: states with zero
//              rate, changed only by the sample (Hybrid::sample, model/hybrid.hpp)
//   actuator   dz/dt = clamp((u - z) / tau_a, -R, R)            (position lag, rate limit R)
//   valve      opening = z                                      (the driven valve's opening)
// Before start_s the loop is open: the command follows the valve's own opening schedule and the
// integral tracks it (I = u - Kp e), so that the switch to closed loop is bumpless.
// There is no D term: the sensor lag and the sample delay leave it nothing to add at the chosen
// crossover (results/control/README.md).
//
// Default gains (model/engines/re400_pc_control.toml; results/control/README.md has the numbers
// and the commands; experiments/control_design.py computes them): from `lpesim linearize` of the
// engine with the valve at its design opening, the plant from opening to p_c is nearly
// G(s) = K / (1 + s / a), a = 2.18 rad/s (the turbopump's pole; the others are at 127+-258i,
// 347 and 1090 rad/s), K = 3.0e6 Pa per unit opening. A PI zero Ki / Kp = a would cancel the
// slow pole (L = Kp K a / s), but a cancelled pole stays in the response to the integrator's
// state: after the command saturates on a large step, p_c then creeps back at e^{-a t}
// (measured: 1.9 s to settle within 0.5 % after the 80 -> 105 % step). So the zero is put at
// 2a, and Kp chosen for the crossover wc = 8 rad/s on G's exact frequency response, with the
// sensor and actuator lags and the hold's delay Ts/2 in the loop: phase margin 62 degrees, gain
// margin 21.6 dB (at 57 rad/s).
#include "model/engine_spec.hpp"

namespace lpesim::model {

struct PiSample {
  double integral;  // I_{k+1}
  double command;   // u_k, held until the next sample
};

// One sample of the law above at time t: the measured pressure p_meas, the setpoint, the
// integral I_k and the open-loop command (the valve's schedule at t, used before start_s).
PiSample pi_sample(const ControllerSpec& c, double t, double p_meas, double setpoint, double integral,
                   double open_loop);

}  // namespace lpesim::model
