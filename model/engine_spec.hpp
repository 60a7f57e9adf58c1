#pragma once
// The engine as described by its input file (after defaults and sizing): plain data, no physics.
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace lpesim::model {

// Piecewise-linear function of time, held constant outside its points.
struct Schedule {
  std::vector<std::pair<double, double>> points;  // (t_s, value)
  double at(double t) const;
  std::vector<double> kinks() const;
};

enum class ElementType { Orifice, Valve, Pump, Stabilizer, Regulator };

struct PumpSpec {
  double efficiency = 0.0;           // eta at the design flow coefficient
  double efficiency_curvature = 0.5; // eta = eta_d (1 - kappa (phi/phi_d - 1)^2), floored at 0.1 eta_d
  double q_p = 0.35;                 // Eq. 4
  double Kz = 0.8, eta_zp = 0.9;     // Eq. 4
  // Derived (sizing): nominal specific energy H_p (J/kg), flow Q_p, speed w_p; Eqs. 3, 6, 8.
  double H_p = 0, Q_p = 0, w_p = 0, A = 0, B = 0, C = 0, b2_tan_beta2_m = 0;
};

struct StabilizerSpec {
  std::string metering;              // element whose drop the diaphragm senses
  double design_opening = 0.6, diaphragm_area_m2 = 2e-3, stroke_m = 0.01, droop = 0.1;
  double natural_frequency_Hz = 25, damping_ratio = 0.8;
  double min_opening = 0.02;         // mechanical stop: the throttle never shuts completely
  // Derived: spring rate, free position (preload), moving mass, damping coefficient.
  double spring_N_m = 0, free_position_m = 0, mass_kg = 0, damping_N_s_m = 0;
};

// A hydromechanical regulator (components/regulator.cpp): a throttling valve whose opening is the
// position of a spring-loaded sensing piston that compares a chamber's pressure (through a
// first-order sensing line) with its spring's preload; inside it the liquid divides at an
// internal node into a main throttle port and a fixed pilot (bypass) orifice that meet again at
// its outlet. The file names one element of type "regulator" from its inlet to its outlet; the
// sizing step (sizing.cpp, expand_regulators) makes it three elements of the network:
//   NAME.inlet  (orifice, inlet -> NAME.div)  the inlet passage, inlet_dp_fraction of the drop;
//   NAME        (the main port, NAME.div -> outlet) area = opening * A_main;
//   NAME.pilot  (orifice, NAME.div -> outlet)  the fixed bypass, pilot_fraction of the flow.
struct RegulatorSpec {
  std::string chamber;               // whose pressure the piston senses
  double design_opening = 0.7, piston_area_m2 = 1e-3, stroke_m = 0.005, droop = 0.1;
  double natural_frequency_Hz = 30, damping_ratio = 0.7, sensing_tau_s = 5e-3;
  double min_opening = 0.02;         // mechanical stop: the main port never shuts completely
  double pilot_fraction = 0.2;       // of the design flow through the pilot
  double inlet_dp_fraction = 0.2;    // of the design drop across the inlet passage
  // Setpoint of the preload, as the fraction r(t) of the chamber's design pressure at which the
  // piston sits at its design opening: preload F0(t) = A_p (r(t) p_d - p_amb) + k x_d.
  Schedule setpoint;
  // Derived (sizing): spring rate, moving mass, damping, design chamber pressure, the inlet node
  // the file named (the element's own 'from' becomes NAME.div), whether it was expanded.
  double spring_N_m = 0, mass_kg = 0, damping_N_s_m = 0, design_pressure_Pa = 0;
  std::string inlet_node;
  bool expanded = false;
};

struct ElementSpec {
  std::string name;
  ElementType type = ElementType::Orifice;
  std::string from, to, propellant;
  double volume_m3 = 0.0;
  double a_m2 = -1.0;                // Cd*A at full opening; < 0: sized
  Schedule opening;                  // valves
  PumpSpec pump;
  StabilizerSpec stabilizer;
  RegulatorSpec regulator;
  std::string part_of;               // a regulator's inlet passage or pilot: that regulator's name
  double design_flow_kg_s = 0, design_dp_Pa = 0;  // derived from [design]
  int line = 0;                      // where it was declared, for messages
};

struct TankSpec {
  std::string name, propellant;
  double pressure_Pa = 0;
};

enum class ChamberKind { ThrustChamber, GasGenerator };

struct ChamberSpec {
  std::string name;
  ChamberKind kind = ChamberKind::ThrustChamber;
  double Lstar_m = 1.0, delay_s = 0.0;
  double throat_area_m2 = -1;        // < 0: sized from the design flow and pressure (Eq. 16)
  double area_ratio = -1;            // thrust chambers; < 0: sized from design_thrust_N
  double design_thrust_N = 0;
  // Correction factors on the table values (the paper's GG corrections); default 1.
  double corr_T = 1, corr_cstar = 1, corr_gamma = 1, corr_R = 1;
  bool size_temperature_correction = false;
  double design_pressure_Pa = 0, design_of = 0, design_flow_kg_s = 0;
};

struct TurbineSpec {
  double mean_diameter_m = 0.48, exit_pressure_Pa = 0.12e6;
  double eta_c[3] = {0.004, 2.676, -2.928};  // Eq. 12
  // The gas generators that drive a stage each, in the order of the file (zero or more); the
  // starter drives one more stage, always.
  std::vector<std::string> gas_generators;
};

struct StarterSpec {
  double flow_kg_s = 3, ignition_s = 0, rise_s = 0.05, burn_s = 1.2, tailoff_s = 0.2;
  double T_K = 1400, gamma = 1.25, R_J_kgK = 320, pressure_Pa = 5e6;
  double throat_area_m2 = -1;        // sized from pressure_Pa at full flow
  double flow_at(double t) const;
  std::vector<double> kinks() const;
};

struct ShaftSpec {
  double inertia_kg_m2 = 0.5, design_speed_rad_s = 1500, initial_speed_rad_s = 1.0;
  double min_speed_in_torque_rad_s = 10.0;
};

// [controller]: a digital PI controller of a chamber's pressure acting on a valve's opening
// (model/controller.hpp has its law, its states and how its default gains were chosen).
struct ControllerSpec {
  bool enabled = false;
  std::string name = "controller";
  std::string element, chamber;      // the valve it drives, the chamber whose pressure it measures
  double kp_1_Pa = 0, ki_1_Pa_s = 0; // opening per Pa of error; per Pa s
  double sample_s = 5e-3;            // Ts: sampled and held (zero-order hold) at t0 + k Ts
  double sensor_tau_s = 5e-3;        // first-order lag of the pressure transducer
  double actuator_tau_s = 20e-3;     // first-order position lag of the valve actuator
  double rate_limit_1_s = 2.0;       // |d opening / dt| of the actuator at most this
  double u_min = 0.05, u_max = 1.0;  // command limits (anti-windup: integrator clamping)
  double start_s = 0.0;              // closed loop from here; before it the valve's own schedule
  Schedule setpoint;                 // (t_s, p_Pa), piecewise linear, held outside its points
  int line = 0;
};

struct SimulationSpec {
  double dt_s = 1e-4, t_end_s = 5.0, output_interval_s = 1e-3;
};

// What a propellant does in the combustion table's mixture ratio O/F: the oxidizer's flow is O.
enum class PropellantRole { Oxidizer, Fuel };

struct EngineSpec {
  std::string name, source_path, table_path;
  double p_amb_Pa = 101325.0, g_m_s2 = 9.81, laminar_fraction = 0.01;
  // Formulation experiments ([engine] smoothing_scale, scaling); the defaults are the model as
  // it has always been, bit for bit. smoothing_scale multiplies the width of every smooth_max /
  // smooth_min of the residuals (the pump efficiency floor of components/pump.hpp excepted).
  // scaling: the typical scales of the unknowns and residuals, "design" (design-point
  // magnitudes) or "startup" (start-up magnitudes; the rule is EngineModel::apply_startup_scaling's).
  double smoothing_scale = 1.0;
  std::string scaling = "design";
  std::map<std::string, double> density;  // propellant -> kg/m^3
  std::map<std::string, PropellantRole> role;  // propellant -> role; exactly one oxidizer, one fuel
  bool oxidizer(const std::string& propellant) const { return role.at(propellant) == PropellantRole::Oxidizer; }
  // [turbine], [starter] and [turbopump] are given together or not at all: a pressure-fed engine
  // has no shaft, no turbine stages and no pumps.
  bool turbopump = false;
  std::vector<TankSpec> tanks;
  std::vector<ElementSpec> elements;
  std::vector<ChamberSpec> chambers;
  TurbineSpec turbine;
  StarterSpec starter;
  ShaftSpec shaft;
  SimulationSpec simulation;
  ControllerSpec controller;
  std::map<std::string, double> design_node_pressure, design_chamber_pressure, design_injector_flow;
  // Solver options from [solver.NAME] tables, as strings.
  std::map<std::string, std::map<std::string, std::string>> solver_options;
};

}  // namespace lpesim::model
