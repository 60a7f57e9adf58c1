#pragma once
// `lpesim run --integrator adaptive`: the states integrated by an embedded explicit Runge-Kutta
// pair (solvers/integrators/embedded_rk.hpp) with error control, the algebraic system solved by
// the chosen back end at every stage (as the Euler loop solves it at every step), the hybrid
// model's guards located on the step's dense output and reset there, the inputs' time corners
// (EngineModel::breakpoints) stepped to exactly, and history.csv written at its fixed output
// interval from the dense output. Same RunConfig, History and RunSummary as the Euler loop.
//
// On the RE-400 start-up the explicit pairs are limited by stiffness, not accuracy: from rtol
// 3e-3 to 1e-5 BS32 takes 2060-2390 steps (about 2.2 ms each, near its stability boundary
// 2.51 / |lambda| for the engine's fastest poles), and 1 % on p_cc and omega outside the
// ignitions needs rtol <= 3e-4 (5.9e-3 there; 1.9e-2 at 1e-3). BS32 beats DP54 (about 1600
// steps but 6 solves each) at every tolerance. Each stage solve starts farther from its root
// than an Euler step's (2 ms apart, not 0.1 ms), so it costs about 3x the instructions: the
// whole run is about 2.3x cheaper than nested Euler at dt 1e-4, not 10x (callgrind). With
// --guess quadratic at rtol 1e-2 the stage solves converged to another root of the algebraic
// system after the main ignition (0.72 s) and the run ended on a wrong, clamped trajectory
// without failing (limited_states shows cc.p_Pa and omega limited); the default guess did not.
// ros23 (solvers/integrators/rosenbrock.hpp), the linearly implicit pair, is L-stable and takes
// its steps by accuracy: 104-323 steps from rtol 1e-2 to 1e-4, 1 % on p_cc and omega outside
// the ignitions from rtol 3e-3 (135 steps, 1378 solves: 0.075e9 instructions for the whole
// command against 1.055e9 for nested Euler at dt 1e-4; BM_StartupAdaptive 8.7 ms CPU against
// BM_StartupNested's 153 ms on a loaded machine). Its J is differenced from stage solves, one
// for each state an equation reads (5 of 23: no equation reads a fill fraction) and one for
// T at every step start; a forward difference that the solve refuses
// (nested fails at rest with p_cc 7 Pa above ambient: "loops converged but the full residual is
// 2.3e-5 at 'cc_fu_line: pressure drop definition'") is taken backward.
// Time events (a digital controller's samples) enter where the corners are collected: the
// loop steps to each exactly; a reset there belongs with the mode-change branch after a step.
#include <string>

#include "experiments/euler_run.hpp"

namespace lpesim::experiments {

struct AdaptiveOptions {
  // "bs32" (Bogacki-Shampine 3(2)), "dp54" (Dormand-Prince 5(4)) or "ros23" (ode23s' Rosenbrock 2(3))
  std::string pair = "bs32";
  double rtol = 1e-3;
  // Absolute tolerance relative to each state's scale (EngineModel::states()[k].scale):
  // atol_k = atol * scale_k; <= 0: equal to rtol.
  double atol = 0;
  double h_initial_s = 0;        // <= 0: estimated from the first rates
  double h_min_s = 1e-10;        // below this the run fails (step size underflow), located
  double h_max_s = 0;            // <= 0: no limit but t_end, the corners and the delays
  double event_tol_s = 1e-7;     // width of the bracket a guard's crossing is located to
  // Reject a step whose h times the stiffness estimate (solvers::stiffness_estimate) exceeds
  // 1.5 times the pair's real stability boundary, and keep the next step below that.
  bool stability_limit = true;
  // Reject a step that carries a state from inside its range to beyond it by more than its
  // tolerance (the limits would hide the overshoot from the error estimate).
  bool limit_rejection = true;
  // ros23: J and T re-estimated at least every this many steps (1: at every step, as ode23s
  // does; 0: only at a restart or after a rejection of a step made with an older one). ros23 is
  // not a W-method: with an old J its error estimate misjudged a step (0 on the RE-400 start-up
  // at rtol 3e-3: p_cc 21 % off the reference at 1.32 s, not rejected), so 1 is the default.
  long jacobian_age_max = 1;
};

// Throws solvers::OptionError for a bad option or pair, std::invalid_argument for an unknown
// solver (the Euler loop's contract).
RunSummary run_adaptive(const model::EngineModel& m, const RunConfig& cfg, const AdaptiveOptions& opt, History& h);

}  // namespace lpesim::experiments
