#pragma once
// The model's private parts (included by engine_residual.hpp, after EngineModel): the equation
// kinds, the prepared-op kinds, and what the model keeps of each element, node, chamber and
// turbine stage. Nothing outside model/ reads these; engine_model.hpp only names them.
//
// Adding a component kind K (a regulator, say):
//   1. here: its EqKinds (and its fields in Elem, or a struct of its own next to Elem's);
//   2. components/K_residual.hpp: its laws as [[gnu::always_inline]] functions templated on the
//      scalar (namespace K), then EngineModel::K_value<T> (the definitions U(v[0]) = f, calling
//      them), and, for laws that define no unknown, K_law<T> and their closed forms K_solve;
//      included by engine_residual.hpp;
//   3. components/K.cpp (listed in model/CMakeLists.txt): add_K_unknowns / add_K_equations
//      (add_var, add_state, add_eq with the unknowns and states each equation reads: its
//      sparsity), declared next to the others in EngineModel's private section;
//   4. one line in each dispatch: EngineModel::build (engine_model.cpp) calls add_K_*;
//      defined_value (and residual, for K_law) in engine_residual.hpp; solve_closed_form
//      (engine_model.cpp), for K_solve.
// Nothing more is needed: a definition without an OpKind of its own runs as a Defined op
// (defined_value itself), a law without one falls back to the templated residual. An OpKind
// (below, prepared_ops.cpp's prepare and op_value) is only for a law hot enough to skip the
// lookups, and it calls the same law function with the indices and constants it resolved.
#include <cstdint>
#include <string>
#include <vector>

#include "model/engine_spec.hpp"

namespace lpesim::model {

enum class EqKind : uint8_t {
  DpDef, Orifice, PumpRise, Outflow, FillRate, NodeBalance, ValveOpening, ValveArea,
  PumpQ, PumpA, PumpB, PumpHead, PumpEta, PumpPhyd, PumpPower, PumpTorque,
  StabFp, StabFs, StabFd, StabXRate, StabVRate,
  Delayed, ChIn, ChOF, ChProp, ChGammaFn, ChOut, ChGasMass, ChMassRate, ChPRate,
  ChMach, ChPe, ChCf, ChThrust, ChIsp,
  TurbU, StWork, StSpout, StRatio, StEta, StPower, StTorque, StarterFlow, StarterP,
  TurbPower, ShaftNet, ShaftRate, EngOF, EngIsp,
  // [controller] (model/controller.cpp, components/controller_residual.hpp)
  CtrlSensorRate, CtrlActRate, CtrlHold,
  // regulator (components/regulator.cpp, regulator_residual.hpp)
  RegSetpoint, RegSenseRate, RegFp, RegFs, RegFd, RegXRate, RegVRate,
};

// What a PreparedOp computes (prepared_ops.cpp). Every kind calls one law of its component's
// header (components/<kind>_residual.hpp) on the operands it names, the same function the
// templated residual and the closed-form solve call: the op holds indices and constants only.
enum class OpKind : uint8_t {
  // Line, orifice (line_residual.hpp):
  Linear,       // DpDef: x[out] = line::linear_form(A, sign, B); A, B an unknown, a state or a constant
  LinearUU,     // Linear with A = x[a], B = x[b] (most drops and pressures)
  OrificeDp,    // active: orifice::dp_from_flow(m = x[a], area x[b] (b >= 0) or k[0]); else none
  OrificeFlow,  // active: orifice::flow_from_dp(dp = x[a], area as above); else none
  Outflow,      // line::outflow(filled, x[a])
  FillRate,     // line::fill_rate(active && !filled, x[a], k[0] = rho V)
  // Node (node_residual.hpp):
  SeriesNode,   // wet: x[out] = x[a] (one inflow, one outflow); dry: the general form
  // Valve (valve_residual.hpp):
  ValveArea,    // valve::area(k[0] = a_fixed, x[a])
  // Pump (pump_residual.hpp):
  PumpRiseDp,   // active: pump::rise(k[0] = rho, x[a] = H); else none
  PumpRiseHead, // active: pump::head_of_rise(x[a] = dp, k[0]); else none
  PumpVolume,   // pump::volume_flow(x[a] = m, k[0] = rho)
  PumpMass,     // pump::mass_flow(x[a] = Q, k[0] = rho)
  PumpHead,     // pump::head(x[a], x[b], k[0] = C, x[c])
  PumpA,        // pump::coef_a(k[0], y[a])
  PumpB,        // pump::coef_b(k[0], y[a])
  PumpPhyd,     // pump::hydraulic_power(x[a], x[b])
  // Shaft (shaft_residual.hpp):
  Torque,       // shaft::torque(x[a], shaft::speed_in_torque(y[b], k[0], k[1]))  (pumps, stages)
  ShaftRate,    // shaft::acceleration(x[a], k[0]); 0 while the mode holds the shaft at rest
  // Chamber (chamber_residual.hpp):
  DelayedPast,  // x[out] = c.delayed[a]
  Copy,         // x[out] = x[a]  (undelayed injector flow)
  ChIn,         // chamber::inflow(x[a], x[b])
  ChProp,       // chamber::property(k[0], table column c at (y[a], x[b]))
  ChOut,        // chamber::outflow(lit, y[a], k[0], x[b], x[c])
  ChGasMass,    // chamber::gas_mass(y[a], k[0], x[b], x[c])
  ChMassRate,   // chamber::mass_rate(lit, x[a], x[b])
  ChPRate,      // chamber::pressure_rate(x[a], x[b], k[0], x[c])
  // Turbine (turbine_residual.hpp):
  TurbU,        // turbine::blade_speed(k[0] = D/2, y[a])
  StPower,      // turbine::stage_power(x[a], x[b], x[c])
  Spout,        // gas::spouting_velocity(x[a], k[0])
  Ratio,        // turbine::velocity_ratio(x[a], x[b]); none if x[b] = 0
  // Definitions that defined_value would reach through two switches and the specs:
  PumpEta,      // pump::efficiency(x[a] = Q, shaft::speed_in_torque(y[b], k[0], k[1]), ka, kb, k[2])
  PumpPower,    // pump::shaft_power(x[a] = phyd, x[b] = eta, k[0])
  ShaftNet,     // 0 + x[a] + x[b] - x[c] - x[d]: stage torques less pump torques (b, d < 0: absent)
  ChOF,         // chamber::mixture_ratio(x[a] = m_ox, x[b] = m_fu, k[0], k[1], k[2])
  ChGamma,      // gas::Gamma(x[a] = k)
  ChPe,         // y[b] * gas::exit_pressure_ratio(x[a] = Me, x[c] = k)
  ChThrust,     // chamber::thrust(lit, x[a] = Cf, y[b], k[0], k[1])
  ChIsp,        // chamber::specific_impulse(x[a] = F, x[b] = m_out, k[0], k[1])
  StWorkCh,     // gas::adiabatic_work(x[a] = k, x[b] = R, x[c] = T, y[d] = p, k[0] = p4, k[1])
  StWorkSt,     // gas::adiabatic_work(k[0], k[1], k[2], x[a] = p3, ka = p4, kb): the starter's gas
  StEta,        // gas::turbine_efficiency(x[a] = u/C, k[0..2], ka)
  TurbPower,    // 0 + x[a] + x[b] + x[c]: the stages' powers (b, c < 0: absent)
  StarterP,     // starter::pressure(x[a] = m, k[0] = c*, k[1] = A_t, k[2] = p_amb, ka)
  EngOF,        // performance::per_flow(0 + x[a] + x[b], 0 + x[c] + x[d], k[0]) (b, d < 0: absent)
  EngIsp,       // performance::per_flow(0 + x[c], 0 + x[a] + x[b], k[0])
  StrokeOpening,  // valve::stroke_opening(y[a] = x, k[0] = stroke, k[1]): a stabilizer's or regulator's valve
  StabFp,       // stabilizer::pressure_force(k[0], x[a] = metering drop)
  StabFs,       // stabilizer::spring_force(k[0], k[1], y[a] = x)
  StabFd,       // stabilizer::damping_force(k[0], y[a] = v)
  StabXRate,    // stabilizer::position_rate(stop, y[a] = v)
  StabVRate,    // stabilizer::velocity_rate(stop, x[a] = Fs, x[b] = Fp, x[c] = Fd, k[0] = mass)
  ScheduleOpening,  // element comp's opening schedule at t
  StarterFlow,  // the starter's flow profile at t
  Defined,      // x[out] = defined_value of the equation
  General,      // anything else: EngineModel::solve_for (a default PreparedOp's kind, kOpGeneral)
  // Residual-only forms (EngineModel::residuals), for laws that define no unknown:
  ROrifice,     // orifice::residual(x[a], x[b], area x[c] or k[2], k[0], k[1]); closed: orifice::closed_residual
  RNodeWet,     // wet: node::net_inflow of x[a] less x[b], x[c] (node::drain), c < 0 for one outflow; dry: the general form
  RSpout,       // turbine::spout_residual(x[a], x[b], k[0])
  RRatio,       // turbine::ratio_residual(x[a], x[b], x[c])
  RMach,        // chamber::mach_residual(x[a] = M, x[b] = k, k[0] = area ratio)
  End,          // the end of a prepared sequence (EngineModel::solve_prepared_to_end)
  KindCount
};
// After every assigning kind, so that the dispatch table of solve_prepared sends it and the
// R kinds, which follow it, to its general path.
static_assert(OpKind::General == kOpGeneral, "engine_model.hpp's kOpGeneral must be OpKind::General");
static_assert(OpKind::End == kOpEnd, "engine_model.hpp's kOpEnd must be OpKind::End");

// A pressure that is an unknown (a liquid node), a state (a chamber) or a constant (a tank).
struct PRef {
  int var = -1, state = -1;
  double value = 0;
};

struct EngineModel::Elem {
  const ElementSpec* spec;
  double rho = 0, m_t = 0, m_s = 1, dp_s = 1, a_fixed = 0;
  double power_width = 0;  // pumps: 1e-3 of the design hydraulic power (PumpPower's smooth join)
  bool pump_rise = false;  // the drop is a rise: p_out - p_in
  int node_from = -1, node_to = -1;
  PRef p_in, p_out;
  PRef dp_ref;             // the drop as a PRef (var = dp), for drop_form
  int m_in = -1, m_out = -1, dp = -1, opening = -1, area = -1;
  int Q = -1, H = -1, acoef = -1, bcoef = -1, eta = -1, phyd = -1, power = -1, torque = -1;
  int Fp = -1, Fs = -1, Fd = -1, x_state = -1, v_state = -1, xrate = -1, vrate = -1, meter_dp = -1;
  int fill_state = -1, fill_rate = -1;
  int ps_state = -1, ps_rate = -1, setpoint = -1, sensed_p = -1;  // regulator: sensing line, its chamber's p state
};

struct EngineModel::Node {
  std::string name;
  int tank = -1, chamber = -1;
  int p_var = -1, eq = -1, in_elem = -1;
  std::vector<int> in_elems;     // every inflow (more than one only at a regulator's outlet, a merge)
  std::vector<int> out_elems;
  std::vector<int> term_states;  // chamber pressure states downstream (dry-node pressure)
  double p_s = 1;
};

struct EngineModel::Chamber {
  const ChamberSpec* spec;
  int p_state = -1, ox_inj = -1, fu_inj = -1;  // injectors of the oxidizer and the fuel (roles)
  int delay_slot[2] = {-1, -1};                 // their delay_sources() entries
  int m_ox_del, m_fu_del, m_in, of, T, cstar, k, R, Gam, m_out, m_gas, mrate, prate;
  int Me = -1, pe = -1, Cf = -1, F = -1, Isp = -1;
  double Vc = 0;
  double corr[4] = {1, 1, 1, 1};  // the input's factors on the table's T, c*, k, R
};

struct EngineModel::Stage {
  int chamber = -1;  // gas generator index, or -1 for the starter
  int W, C, ratio, eta, power, torque;
};

// What one pass over prepared ops reads of the mode, and its last run of table lookups.
struct EngineModel::OpScratch {
  const uint8_t *active, *filled, *wet, *lit;
  const int8_t* stop;
  double props[4];
  bool have_props = false;
  explicit OpScratch(const Mode& m)
      : active(m.active.data()), filled(m.filled.data()), wet(m.wet.data()), lit(m.lit.data()), stop(m.stop.data()) {}
};

}  // namespace lpesim::model
