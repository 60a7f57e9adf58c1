#pragma once
// The engine's hybrid behaviour, defined once: every discrete change of the model as a guard
// (a function that is positive while the mode holds and crosses zero where it changes), a reset
// (what the change does to the states) and the mode it leaves (Mode's flags). The Euler loop
// and IDA use the same definitions: IDA's root functions are guards(), its re-initialisation
// starts from reset(); the Euler loop calls reset() after each step's solve and solves again
// when it changed something, so that both integrate the same hybrid system.
//
//   fill        guard 1 - f (element not yet full)      reset f = 1; mode: full, so liquid flows
//                                                        through it (Eq. 27) and the chambers it
//                                                        feeds light when both propellants arrive
//   stop impact guard x / s (closed), (s - x) / s (open)  reset: inelastic, v = 0 and x on the stop,
//                                                        held if the net force pushes into it
//   stop release guard  pushing force (held stop)      reset none; mode: free, so it moves off
//   shaft at rest guard omega / scale (turning)         reset omega = 0, held (its rate 0) if the
//                                                        net torque would turn it backwards
//   shaft release guard -net torque / scale (held)      reset none; mode: free, so it spins up
//                (the speed's lower limit 0 as a stop: the Euler loop once only clamped it, and
//                IDA, which knows no state limits, turned the turbopump backwards)
//
//   sample      time event at t_k = t_0 + k Ts of [controller] (model/controller.hpp): reset
//               integral, command and setpoint by the discrete PI law, t_sample_s = t_k. These
//               states have zero rate, so between samples they hold (the zero-order hold).
//               The Euler loop samples at the start of each step and splits a step at a sample
//               inside it; IDA stops at each (sample_times) and re-initialises there.
//
// Valve schedules and the starter's ignition and burn-out are functions of time (Schedule,
// StarterSpec::flow_at); their corners are EngineModel::breakpoints(), where IDA stops and
// restarts. Fixed-step Euler steps over them, as the paper does.
#include <vector>

#include "model/engine_model.hpp"

namespace lpesim::model {

// A stabilizer's diaphragm or a regulator's piston (element elem): its position and velocity states, the unknowns of
// its spring, pressure and damping forces, and its stroke; 0 is its closed stop.
struct DiaphragmStop {
  int elem, x_state, v_state, Fs, Fp, Fd;
  double stroke;
};
struct FillGuard {
  int elem, state;
};

class Hybrid {
 public:
  explicit Hybrid(const EngineModel& m);

  int n_guards() const { return static_cast<int>(fills_.size() + 3 * stops_.size() + (shaft_.w >= 0 ? 2 : 0)); }
  // g[j] > 0 while the mode holds; a guard of an inactive change (an element already full, a
  // free diaphragm's release, a held one's impacts) is 1.
  void guards(const double* y, const double* x, const Mode& m, double* g) const;
  // Applies the reset of every change whose guard has crossed (g <= 0) at (y, x) and settles the
  // stops' flags in m (update_mode runs on what it moved; m must be current for y before):
  // true if y or the mode changed, so that the algebraic unknowns must be solved again.
  bool reset(double* y, const double* x, Mode& m) const;
  // The flags of diaphragms that start on a stop at rest (the spring holds them open).
  void initial_stops(const double* y, Mode& m) const;

  const std::vector<DiaphragmStop>& stops() const { return stops_; }

  // [controller] time events. next_sample: the next sample instant after the last one taken
  // in y (-inf: none taken yet, due now; +inf: no controller).
  double next_sample(const double* y) const;
  // Takes the sample due at t, if one is (t >= next_sample(y) - 1e-9 s): sets the held states by
  // the law (pi_sample). True if it took one (the algebraic unknowns must then be solved again).
  bool sample(double t, double* y) const;
  // The sample instants in (t0, t1) after the last one in y, as sample() will take them.
  std::vector<double> sample_times(const double* y, double t0, double t1) const;

 private:
  // The net force on a diaphragm, and how much of it pushes into the stop s (+1 open, -1 closed)
  // relative to its pressure force: a held stop is released when this falls to kRelease.
  // at_rest: without the damping force (just stopped by an impact, it does not move).
  static double push(const DiaphragmStop& d, const double* x, int s, bool at_rest = false);
  static constexpr double kRelease = 1e-9;

  const EngineModel& m_;
  std::vector<FillGuard> fills_;
  std::vector<DiaphragmStop> stops_;
  struct ShaftStop {
    int w = -1, tq = -1;  // the speed (state) and the net torque (unknown); -1: no turbopump
    double w_scale = 1, tq_scale = 1;
  };
  ShaftStop shaft_;
  struct Sampler {
    int p_meas = -1, integral = -1, command = -1, setpoint = -1, t_sample = -1;
    const ControllerSpec* spec = nullptr;
    const Schedule* open_loop = nullptr;  // the driven valve's own schedule
  };
  Sampler ctl_;
  static constexpr double kSampleTol = 1e-9;  // s: a sample due within this is due now
};

}  // namespace lpesim::model
