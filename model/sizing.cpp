#include "model/sizing.hpp"

#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <vector>

#include "model/components/gas.hpp"
#include "model/components/orifice.hpp"
#include "model/components/pump.hpp"
#include "model/engine_input.hpp"

namespace lpesim::model {
namespace {

[[noreturn]] void fail(const EngineSpec& s, int line, const std::string& what) {
  throw InputError(s.source_path + ":" + std::to_string(line) + ": " + what);
}

double bisect(const std::function<double(double)>& f, double lo, double hi, int iters = 200) {
  double flo = f(lo);
  for (int i = 0; i < iters; ++i) {
    double mid = 0.5 * (lo + hi), fm = f(mid);
    if ((fm < 0) == (flo < 0)) { lo = mid; flo = fm; } else { hi = mid; }
  }
  return 0.5 * (lo + hi);
}

const ChamberSpec* chamber(const EngineSpec& s, const std::string& name) {
  for (auto& c : s.chambers) if (c.name == name) return &c;
  return nullptr;
}
const TankSpec* tank(const EngineSpec& s, const std::string& name) {
  for (auto& t : s.tanks) if (t.name == name) return &t;
  return nullptr;
}

}  // namespace

std::string propellant_of_element(const EngineSpec& s, const ElementSpec& e) {
  std::string node = e.from;
  for (int guard = 0; guard < 10000; ++guard) {
    if (auto* t = tank(s, node)) return t->propellant;
    const ElementSpec* up = nullptr;
    for (auto& u : s.elements) if (u.to == node) { if (up) fail(s, e.line, "node '" + node + "' has two inflows: liquid networks must be trees from their tank"); up = &u; }
    if (!up) fail(s, e.line, "element '" + e.name + "' is not reachable from a tank (node '" + node + "' has no inflow)");
    node = up->from;
  }
  fail(s, e.line, "element '" + e.name + "': the liquid network has a cycle");
}

void size_engine(EngineSpec& s, const CombustionTable& table) {
  // Design flow of each element: injector flows, summed up the tree (mass balance, assumption 16).
  std::function<double(const ElementSpec&)> flow = [&](const ElementSpec& e) -> double {
    if (chamber(s, e.to)) {
      auto it = s.design_injector_flow.find(e.name);
      if (it == s.design_injector_flow.end()) fail(s, e.line, "element '" + e.name + "' ends in chamber '" + e.to + "' but [design].injector_flow_kg_s has no '" + e.name + "'");
      return it->second;
    }
    double m = 0;
    int n = 0;
    for (auto& d : s.elements) if (d.from == e.to) { m += flow(d); ++n; }
    if (n == 0) fail(s, e.line, "element '" + e.name + "' ends at '" + e.to + "', which is neither a node with outflow nor a chamber");
    return m;
  };
  auto pressure = [&](const std::string& node, int line) -> double {
    if (auto* t = tank(s, node)) return t->pressure_Pa;
    if (chamber(s, node)) {
      auto it = s.design_chamber_pressure.find(node);
      if (it == s.design_chamber_pressure.end()) fail(s, line, "[design].chamber_pressure_Pa has no '" + node + "'");
      return it->second;
    }
    auto it = s.design_node_pressure.find(node);
    if (it == s.design_node_pressure.end()) fail(s, line, "[design].node_pressure_Pa has no node '" + node + "'");
    return it->second;
  };
  for (auto& e : s.elements) {
    e.propellant = propellant_of_element(s, e);
    e.design_flow_kg_s = flow(e);
    e.design_dp_Pa = pressure(e.from, e.line) - pressure(e.to, e.line);
  }
  for (auto& [k, v] : s.design_injector_flow) {
    bool ok = false;
    for (auto& e : s.elements) ok = ok || e.name == k;
    if (!ok) fail(s, 0, "[design].injector_flow_kg_s names no element '" + k + "'");
  }

  const double w_d = s.shaft.design_speed_rad_s;
  double pump_power = 0;
  for (auto& e : s.elements) {
    const double rho = s.density.at(e.propellant), m = e.design_flow_kg_s, dp = e.design_dp_Pa;
    const double m_t = s.laminar_fraction * m;
    if (e.type == ElementType::Pump) {
      if (dp >= 0) fail(s, e.line, "pump '" + e.name + "': design outlet pressure must exceed inlet pressure");
      auto& p = e.pump;
      if (p.H_p <= 0) p.H_p = -dp / (rho * 0.999);  // H(Q_p, w_p) = 0.999 H_p must equal the design rise
      if (p.Q_p <= 0) p.Q_p = m / rho;
      p.w_p = w_d;
      auto c = pump::coefficients(p.H_p, p.Q_p, p.w_p, p.q_p);
      p.A = c.A; p.B = c.B; p.C = c.C;
      p.b2_tan_beta2_m = pump::b2_tan_beta2(p.q_p, p.H_p, p.Q_p, p.w_p, p.Kz, p.eta_zp);
      pump_power += m * (-dp / rho) / p.efficiency;
      continue;
    }
    if (dp <= 0) fail(s, e.line, "element '" + e.name + "': design pressure drop must be positive (got " + std::to_string(dp) + " Pa)");
    if (e.type == ElementType::Regulator) continue;  // its ports: expand_regulators, below
    double open = 1.0;
    if (e.type == ElementType::Valve) open = e.opening.points.back().second;
    if (e.type == ElementType::Stabilizer) open = e.stabilizer.design_opening;
    if (open <= 0) fail(s, e.line, "valve '" + e.name + "': its final opening is 0, so it cannot pass the design flow");
    if (e.a_m2 <= 0) e.a_m2 = orifice::area_for(m, dp, rho, m_t) / open;
  }

  for (auto& e : s.elements) {
    if (e.type != ElementType::Stabilizer) continue;
    auto& st = e.stabilizer;
    double dp_m = 0;
    for (auto& m : s.elements) if (m.name == st.metering) dp_m = m.design_dp_Pa;
    double force = st.diaphragm_area_m2 * dp_m;
    st.spring_N_m = force * st.droop / st.stroke_m;
    st.free_position_m = st.design_opening * st.stroke_m + force / st.spring_N_m;
    double wn = 2.0 * 3.14159265358979323846 * st.natural_frequency_Hz;
    st.mass_kg = st.spring_N_m / (wn * wn);
    st.damping_N_s_m = 2.0 * st.damping_ratio * std::sqrt(st.spring_N_m * st.mass_kg);
  }

  // Regulators: the piston's spring, mass and damping, and the three elements of the network
  // (the inlet passage, the main port, the pilot) that hold the design point exactly.
  //   Piston at rest at x_d = design_opening * stroke with the sensed pressure at p_d (the
  //   chamber's design pressure): spring force = pressure force, F_d = A_p (p_d - p_amb) (the
  //   piston's back is vented to ambient). The spring rate makes a full stroke change the
  //   equilibrium pressure by droop (p_d - p_amb): k = droop F_d / stroke (the proportional band
  //   of the hydromechanical feedback); m = k / wn^2; c = 2 zeta sqrt(k m).
  //   Flows: the inlet passage carries m_d and drops inlet_dp_fraction of the design drop dp_d;
  //   main port and pilot see the rest, dp_p = (1 - inlet_dp_fraction) dp_d, between the internal
  //   node and the outlet; the pilot carries pilot_fraction m_d, the main port the rest at
  //   design_opening: A_main = area_for(m_main, dp_p) / design_opening, A_pilot = area_for(m_pilot, dp_p).
  {
    std::vector<ElementSpec> out;
    for (auto& e : s.elements) {
      if (e.type != ElementType::Regulator || e.regulator.expanded) { out.push_back(e); continue; }
      auto& r = e.regulator;
      const double rho = s.density.at(e.propellant), m = e.design_flow_kg_s, dp = e.design_dp_Pa;
      r.design_pressure_Pa = pressure(r.chamber, e.line);
      const double F_d = r.piston_area_m2 * (r.design_pressure_Pa - s.p_amb_Pa);
      if (F_d <= 0) fail(s, e.line, "regulator '" + e.name + "': chamber '" + r.chamber + "' design pressure must exceed ambient");
      r.spring_N_m = r.droop * F_d / r.stroke_m;
      const double wn = 2.0 * 3.14159265358979323846 * r.natural_frequency_Hz;
      r.mass_kg = r.spring_N_m / (wn * wn);
      r.damping_N_s_m = 2.0 * r.damping_ratio * std::sqrt(r.spring_N_m * r.mass_kg);
      r.inlet_node = e.from;
      r.expanded = true;
      const std::string div = e.name + ".div";
      const double dp_in = r.inlet_dp_fraction * dp, dp_p = dp - dp_in;
      const double m_pilot = r.pilot_fraction * m, m_main = m - m_pilot;
      s.design_node_pressure[div] = pressure(e.from, e.line) - dp_in;
      ElementSpec in = e, pilot = e;
      in.type = pilot.type = ElementType::Orifice;
      in.part_of = pilot.part_of = e.name;
      in.name = e.name + ".inlet";
      in.to = div;
      in.design_flow_kg_s = m;
      in.design_dp_Pa = dp_in;
      in.a_m2 = orifice::area_for(m, dp_in, rho, s.laminar_fraction * m);
      pilot.name = e.name + ".pilot";
      pilot.from = div;
      pilot.design_flow_kg_s = m_pilot;
      pilot.design_dp_Pa = dp_p;
      pilot.a_m2 = orifice::area_for(m_pilot, dp_p, rho, s.laminar_fraction * m_pilot);
      e.from = div;
      e.design_flow_kg_s = m_main;
      e.design_dp_Pa = dp_p;
      e.a_m2 = orifice::area_for(m_main, dp_p, rho, s.laminar_fraction * m_main) / r.design_opening;
      out.push_back(in);
      out.push_back(e);
      out.push_back(pilot);
    }
    s.elements = std::move(out);
  }

  for (auto& c : s.chambers) {
    double mo = 0, mf = 0;
    int line = 0;
    for (auto& e : s.elements) {
      if (e.to != c.name) continue;
      line = e.line;
      (s.oxidizer(e.propellant) ? mo : mf) += e.design_flow_kg_s;
    }
    if (mo <= 0 || mf <= 0) fail(s, line, "chamber '" + c.name + "' needs an oxidizer and a fuel injector with design flow");
    c.design_flow_kg_s = mo + mf;
    c.design_of = mo / mf;
    c.design_pressure_Pa = pressure(c.name, line);
  }

  // GG temperature correction (the paper's correction factor): turbine power = pump power. The
  // starter's stage gives nothing at the design point (its flow has ended); the stages of the
  // gas generators not sized give their design power, and the one sized gives the rest.
  const TurbineSpec& tu = s.turbine;
  const double u = 0.5 * tu.mean_diameter_m * w_d;
  auto stage_power = [&](const ChamberSpec& c, const GasProperties& g, double fT) {
    double W = gas::adiabatic_work(g.gamma * c.corr_gamma, g.R_J_kgK * c.corr_R, g.T_K * fT, c.design_pressure_Pa,
                                   tu.exit_pressure_Pa);
    return c.design_flow_kg_s * W * gas::turbine_efficiency(u / gas::spouting_velocity(W), tu.eta_c);
  };
  ChamberSpec* sized = nullptr;
  double other_power = 0;
  for (auto& c : s.chambers) {
    if (c.kind != ChamberKind::GasGenerator) continue;
    if (!c.size_temperature_correction) {
      other_power += stage_power(c, table.at(c.design_pressure_Pa, c.design_of), c.corr_T);
      continue;
    }
    if (sized) fail(s, 0, "chambers '" + sized->name + "' and '" + c.name + "' both size_temperature_correction: one power balance sizes one gas generator");
    sized = &c;
  }
  if (sized) {
    ChamberSpec& c = *sized;
    GasProperties g = table.at(c.design_pressure_Pa, c.design_of);
    auto power_gap = [&](double fT) { return stage_power(c, g, fT) + other_power - pump_power; };
    if (power_gap(0.2) > 0 || power_gap(5.0) < 0)
      fail(s, 0, "chamber '" + c.name + "': no temperature correction in [0.2, 5] balances turbine and pump power");
    c.corr_T = bisect(power_gap, 0.2, 5.0);
    c.corr_cstar = std::sqrt(c.corr_T);  // c* = sqrt(R T)/Gamma (Eq. 20) moves with sqrt(T)
    c.size_temperature_correction = false;
  }

  for (auto& c : s.chambers) {
    GasProperties g = table.at(c.design_pressure_Pa, c.design_of);
    if (c.throat_area_m2 <= 0) c.throat_area_m2 = c.design_flow_kg_s * g.cstar_m_s * c.corr_cstar / c.design_pressure_Pa;
    if (c.kind == ChamberKind::ThrustChamber && c.area_ratio <= 0) {
      double k = g.gamma * c.corr_gamma, pa = s.p_amb_Pa / c.design_pressure_Pa;
      double cf_target = c.design_thrust_N / (c.design_pressure_Pa * c.throat_area_m2);
      auto cf = [&](double eps) {
        double M = gas::supersonic_mach(eps, k);
        return gas::thrust_coefficient(k, gas::Gamma(k), M, gas::exit_pressure_ratio(M, k), eps, pa) - cf_target;
      };
      // Cf rises with eps until the exit pressure equals ambient; search below that optimum.
      double hi = 1.5;
      while (hi < 500 && gas::exit_pressure_ratio(gas::supersonic_mach(hi, k), k) > pa) hi *= 1.1;
      if (cf(1.01) > 0 || cf(hi) < 0)
        fail(s, 0, "chamber '" + c.name + "': design_thrust_N is not reachable with any nozzle at this pressure");
      c.area_ratio = bisect(cf, 1.01, hi);
    }
  }

  auto& st = s.starter;
  if (s.turbopump && st.throat_area_m2 <= 0) {
    double cstar = std::sqrt(st.R_J_kgK * st.T_K) / gas::Gamma(st.gamma);
    st.throat_area_m2 = st.flow_kg_s * cstar / st.pressure_Pa;
  }
}

}  // namespace lpesim::model
