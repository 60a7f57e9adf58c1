#include "model/engine_input.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "model/toml_reader.hpp"

namespace lpesim::model {
namespace {

using Reader = TomlReader;

ElementType element_type(const Reader& rd, const toml::table& t, const std::string& prefix) {
  std::string s = rd.str(t, prefix, "type");
  if (s == "orifice") return ElementType::Orifice;
  if (s == "valve") return ElementType::Valve;
  if (s == "pump") return ElementType::Pump;
  if (s == "stabilizer") return ElementType::Stabilizer;
  if (s == "regulator") return ElementType::Regulator;
  rd.fail(t.get("type"), prefix + ".type", "unknown element type '" + s + "' (orifice, valve, pump, stabilizer, regulator)");
}

// [turbine], [starter], [turbopump]; the chambers are read already (gas_generator names them).
void read_turbopump(const Reader& rd, const toml::table& root, EngineSpec& s) {
  const toml::table& tu = rd.table(root, "", "turbine", true);
  rd.only(tu, "turbine", {"mean_diameter_m", "exit_pressure_Pa", "efficiency_coefficients", "gas_generator"});
  s.turbine.mean_diameter_m = rd.req(tu, "turbine", "mean_diameter_m", 1e-3, 10.0);
  s.turbine.exit_pressure_Pa = rd.req(tu, "turbine", "exit_pressure_Pa", 1.0);
  if (const toml::node* n = tu.get("efficiency_coefficients")) {
    const toml::array* a = n->as_array();
    if (!a || a->size() != 3) rd.fail(n, "turbine.efficiency_coefficients", "expected three numbers [c0, c1, c2]");
    for (int k = 0; k < 3; ++k) {
      auto v = a->get(k)->value<double>();
      if (!v) rd.fail(n, "turbine.efficiency_coefficients", "expected numbers");
      s.turbine.eta_c[k] = *v;
    }
  }
  // gas_generator: one name, a list of names, or absent (a stage per gas generator; the starter's
  // stage is always there).
  if (const toml::node* n = tu.get("gas_generator")) {
    std::vector<const toml::node*> items;
    if (const toml::array* a = n->as_array()) for (auto& it : *a) items.push_back(&it);
    else items.push_back(n);
    for (const toml::node* it : items) {
      auto name = it->value<std::string>();
      if (!name || !it->is_string()) rd.fail(it, "turbine.gas_generator", "expected a chamber name or a list of them");
      bool found = false;
      for (auto& c : s.chambers) found = found || (c.name == *name && c.kind == ChamberKind::GasGenerator);
      if (!found) rd.fail(it, "turbine.gas_generator", "no gas_generator chamber named '" + *name + "'");
      if (std::count(s.turbine.gas_generators.begin(), s.turbine.gas_generators.end(), *name))
        rd.fail(it, "turbine.gas_generator", "'" + *name + "' is named twice");
      s.turbine.gas_generators.push_back(*name);
    }
  }
  for (auto& c : s.chambers)
    if (c.kind == ChamberKind::GasGenerator &&
        !std::count(s.turbine.gas_generators.begin(), s.turbine.gas_generators.end(), c.name))
      rd.fail(&tu, "turbine.gas_generator", "gas generator '" + c.name + "' drives no stage: name it here");

  const toml::table& st = rd.table(root, "", "starter", true);
  rd.only(st, "starter", {"flow_kg_s", "ignition_s", "rise_s", "burn_s", "tailoff_s", "T_K", "gamma", "R_J_kgK",
                          "pressure_Pa", "throat_area_m2"});
  s.starter.flow_kg_s = rd.req(st, "starter", "flow_kg_s", 0.0);
  s.starter.ignition_s = rd.num(st, "starter", "ignition_s", 0.0, 0.0);
  s.starter.rise_s = rd.num(st, "starter", "rise_s", 0.05, 1e-6);
  s.starter.burn_s = rd.req(st, "starter", "burn_s", 0.0);
  s.starter.tailoff_s = rd.num(st, "starter", "tailoff_s", 0.2, 1e-6);
  s.starter.T_K = rd.req(st, "starter", "T_K", 100.0, 5000.0);
  s.starter.gamma = rd.req(st, "starter", "gamma", 1.01, 1.7);
  s.starter.R_J_kgK = rd.req(st, "starter", "R_J_kgK", 50.0, 5000.0);
  s.starter.pressure_Pa = rd.req(st, "starter", "pressure_Pa", 1.0);
  s.starter.throat_area_m2 = rd.num(st, "starter", "throat_area_m2", -1.0);

  const toml::table& tp = rd.table(root, "", "turbopump", true);
  rd.only(tp, "turbopump", {"inertia_kg_m2", "design_speed_rad_s", "initial_speed_rad_s", "min_speed_in_torque_rad_s"});
  s.shaft.inertia_kg_m2 = rd.req(tp, "turbopump", "inertia_kg_m2", 1e-6);
  s.shaft.design_speed_rad_s = rd.req(tp, "turbopump", "design_speed_rad_s", 1.0);
  s.shaft.initial_speed_rad_s = rd.num(tp, "turbopump", "initial_speed_rad_s", 1.0, 1e-6);
  s.shaft.min_speed_in_torque_rad_s = rd.num(tp, "turbopump", "min_speed_in_torque_rad_s", 10.0, 1e-6);
}

// A schedule [[t_s, v], ...] of values that are not openings (pressures, fractions), so not
// TomlReader::schedule, which bounds them to [0, 1]: times that do not decrease, and each value
// accepted by check (which returns what is wrong, or null).
template <class Check>
Schedule value_schedule(const Reader& rd, const toml::node& n, const std::string& key, const char* what, Check check) {
  const toml::array* a = n.as_array();
  if (!a || a->empty()) rd.fail(&n, key, std::string("expected a non-empty array of [t_s, ") + what + "] pairs");
  Schedule out;
  for (auto& e : *a) {
    const toml::array* pr = e.as_array();
    if (!pr || pr->size() != 2 || !pr->get(0)->value<double>() || !pr->get(1)->value<double>())
      rd.fail(&e, key, std::string("each point must be [t_s, ") + what + "]");
    const double tt = *pr->get(0)->value<double>(), v = *pr->get(1)->value<double>();
    if (!out.points.empty() && tt < out.points.back().first) rd.fail(&e, key, "times must not decrease");
    if (const char* bad = check(v)) rd.fail(&e, key, bad);
    out.points.push_back({tt, v});
  }
  return out;
}

// [controller] (model/controller.hpp): after the elements and chambers, which it names.
void read_controller(const Reader& rd, const toml::table& root, EngineSpec& s) {
  const toml::node* node = root.get("controller");
  if (!node) return;
  const toml::table& t = rd.table(root, "", "controller", true);
  const std::string p = "controller";
  rd.only(t, p, {"name", "element", "chamber", "kp_1_Pa", "ki_1_Pa_s", "sample_s", "sensor_tau_s", "actuator_tau_s",
                 "rate_limit_1_s", "u_min", "u_max", "start_s", "setpoint"});
  ControllerSpec& c = s.controller;
  c.enabled = true;
  c.line = static_cast<int>(t.source().begin.line);
  const std::string def_name = "controller";
  c.name = rd.str(t, p, "name", &def_name);
  c.element = rd.str(t, p, "element");
  c.chamber = rd.str(t, p, "chamber");
  const ElementSpec* el = nullptr;
  for (auto& e : s.elements) if (e.name == c.element) el = &e;
  if (!el) rd.fail(t.get("element"), p + ".element", "no element named '" + c.element + "'");
  if (el->type != ElementType::Valve)
    rd.fail(t.get("element"), p + ".element", "element '" + c.element + "' is not a valve (the controller sets a valve's opening)");
  bool chamber = false;
  for (auto& ch : s.chambers) chamber = chamber || ch.name == c.chamber;
  if (!chamber) rd.fail(t.get("chamber"), p + ".chamber", "no chamber named '" + c.chamber + "'");
  c.kp_1_Pa = rd.req(t, p, "kp_1_Pa", 0.0, 1e-3);
  c.ki_1_Pa_s = rd.req(t, p, "ki_1_Pa_s", 0.0, 1e-2);
  c.sample_s = rd.num(t, p, "sample_s", 5e-3, 1e-6, 1.0);
  c.sensor_tau_s = rd.num(t, p, "sensor_tau_s", 5e-3, 1e-6, 10.0);
  c.actuator_tau_s = rd.num(t, p, "actuator_tau_s", 20e-3, 1e-6, 10.0);
  c.rate_limit_1_s = rd.num(t, p, "rate_limit_1_s", 2.0, 1e-6, 1e6);
  c.u_min = rd.num(t, p, "u_min", 0.05, 0.0, 1.0);
  c.u_max = rd.num(t, p, "u_max", 1.0, 0.0, 1.0);
  if (c.u_min >= c.u_max) rd.fail(t.get("u_max") ? t.get("u_max") : &t, p + ".u_max", "must be greater than u_min");
  c.start_s = rd.num(t, p, "start_s", 0.0, 0.0);
  // The setpoint: pressures, not openings, so not TomlReader::schedule (which bounds to [0, 1]).
  const toml::node* sp = t.get("setpoint");
  if (!sp) rd.fail(&t, p + ".setpoint", "required schedule [[t_s, p_Pa], ...] is missing");
  c.setpoint = value_schedule(rd, *sp, p + ".setpoint", "p_Pa", [](double v) {
    return v > 0.0 && std::isfinite(v) ? nullptr : "a pressure setpoint must be > 0 Pa";
  });
}

}  // namespace

EngineSpec read_engine_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open engine file");
  std::ostringstream text;
  text << in.rdbuf();
  return read_engine_text(text.str(), path);
}

EngineSpec read_engine_text(const std::string& text, const std::string& path) {
  toml::table root = parse_toml(text, path);
  Reader rd(path);
  EngineSpec s;
  s.source_path = path;
  rd.only(root, "", {"engine", "simulation", "propellants", "tank", "element", "chamber", "turbine", "starter",
                     "turbopump", "design", "solver", "controller"});

  const toml::table& en = rd.table(root, "", "engine", true);
  rd.only(en, "engine", {"name", "combustion_table", "ambient_pressure_Pa", "gravity_m_s2", "laminar_transition_fraction",
                         "smoothing_scale", "scaling"});
  s.name = rd.str(en, "engine", "name");
  std::string table = rd.str(en, "engine", "combustion_table");
  std::filesystem::path tp(table);
  if (tp.is_relative()) tp = std::filesystem::path(path).parent_path() / tp;
  s.table_path = tp.lexically_normal().string();
  if (!std::filesystem::exists(s.table_path))
    rd.fail(en.get("combustion_table"), "engine.combustion_table", "file not found: " + s.table_path);
  s.p_amb_Pa = rd.num(en, "engine", "ambient_pressure_Pa", 101325.0, 1.0);
  s.g_m_s2 = rd.num(en, "engine", "gravity_m_s2", 9.81, 0.1);
  s.laminar_fraction = rd.num(en, "engine", "laminar_transition_fraction", 0.01, 1e-6, 0.5);
  // Formulation experiments (engine_spec.hpp); the defaults are the model as it always was.
  s.smoothing_scale = rd.num(en, "engine", "smoothing_scale", 1.0, 1e-3, 1e3);
  const std::string design = "design";
  s.scaling = rd.str(en, "engine", "scaling", &design);
  if (s.scaling != "design" && s.scaling != "startup")
    rd.fail(en.get("scaling"), "engine.scaling", "must be 'design' or 'startup', not '" + s.scaling + "'");

  const toml::table& sim = rd.table(root, "", "simulation", false);
  rd.only(sim, "simulation", {"dt_s", "t_end_s", "output_interval_s"});
  s.simulation.dt_s = rd.num(sim, "simulation", "dt_s", 1e-4, 1e-8, 1.0);
  s.simulation.t_end_s = rd.num(sim, "simulation", "t_end_s", 5.0, 0.0, 1e5);
  s.simulation.output_interval_s = rd.num(sim, "simulation", "output_interval_s", 1e-3, 1e-8);

  // Each propellant says its role: which one is O in the table's O/F. Exactly one of each.
  const toml::table& pr = rd.table(root, "", "propellants", true);
  const toml::node* role_node[2] = {nullptr, nullptr};
  for (auto& [k, v] : pr) {
    const std::string name(k.str()), p = "propellants." + name;
    if (!v.is_table()) rd.fail(&v, p, "expected a table { density_kg_m3 = ..., role = \"oxidizer\" or \"fuel\" }");
    const toml::table& t = *v.as_table();
    rd.only(t, p, {"density_kg_m3", "role"});
    s.density[name] = rd.req(t, p, "density_kg_m3", 1.0, 1e5);
    const std::string role = rd.str(t, p, "role");
    if (role != "oxidizer" && role != "fuel")
      rd.fail(t.get("role"), p + ".role", "unknown role '" + role + "' (oxidizer, fuel)");
    const int r = role == "oxidizer" ? 0 : 1;
    if (role_node[r])
      rd.fail(t.get("role"), p + ".role",
              "a second " + role + " (line " + std::to_string(role_node[r]->source().begin.line) +
                  " declares one already); give exactly one propellant each role");
    role_node[r] = t.get("role");
    s.role[name] = r == 0 ? PropellantRole::Oxidizer : PropellantRole::Fuel;
  }
  for (int r = 0; r < 2; ++r)
    if (!role_node[r])
      rd.fail(&pr, "propellants", std::string("no propellant has role = \"") + (r == 0 ? "oxidizer" : "fuel") +
                                      "\"; give exactly one propellant each role");

  auto array_of_tables = [&](const char* key) {
    std::vector<const toml::table*> out;
    const toml::node* n = root.get(key);
    if (!n) rd.fail(&root, key, "required array of tables [[" + std::string(key) + "]] is missing");
    const toml::array* a = n->as_array();
    if (!a) rd.fail(n, key, "expected [[" + std::string(key) + "]] entries");
    for (auto& e : *a) {
      if (!e.is_table()) rd.fail(&e, key, "expected a table");
      out.push_back(e.as_table());
    }
    return out;
  };

  std::set<std::string> names;
  auto unique_name = [&](const toml::table& t, const std::string& p) {
    std::string nm = rd.str(t, p, "name");
    if (!names.insert(nm).second) rd.fail(t.get("name"), p + ".name", "name '" + nm + "' is used twice");
    return nm;
  };
  auto propellant = [&](const toml::table& t, const std::string& p) {
    std::string pn = rd.str(t, p, "propellant");
    if (!s.density.count(pn)) rd.fail(t.get("propellant"), p + ".propellant", "unknown propellant '" + pn + "'");
    return pn;
  };

  int i = 0;
  for (auto* t : array_of_tables("tank")) {
    std::string p = "tank[" + std::to_string(i++) + "]";
    rd.only(*t, p, {"name", "propellant", "pressure_Pa"});
    TankSpec tk;
    tk.name = unique_name(*t, p);
    tk.propellant = propellant(*t, p);
    tk.pressure_Pa = rd.req(*t, p, "pressure_Pa", 1.0);
    s.tanks.push_back(tk);
  }

  i = 0;
  for (auto* t : array_of_tables("element")) {
    std::string p = "element[" + std::to_string(i++) + "]";
    ElementSpec e;
    e.line = static_cast<int>(t->source().begin.line);
    e.type = element_type(rd, *t, p);
    switch (e.type) {
      case ElementType::Orifice: rd.only(*t, p, {"name", "type", "from", "to", "volume_m3", "a_m2"}); break;
      case ElementType::Valve: rd.only(*t, p, {"name", "type", "from", "to", "volume_m3", "a_m2", "opening"}); break;
      case ElementType::Pump:
        rd.only(*t, p, {"name", "type", "from", "to", "volume_m3", "efficiency", "efficiency_curvature", "q_p",
                        "blade_factor_Kz", "hydraulic_efficiency_zp", "H_p_J_kg", "Q_p_m3_s"});
        break;
      case ElementType::Stabilizer:
        rd.only(*t, p, {"name", "type", "from", "to", "volume_m3", "a_m2", "metering", "design_opening",
                        "diaphragm_area_m2", "stroke_m", "droop", "natural_frequency_Hz", "damping_ratio",
                        "min_opening"});
        break;
      case ElementType::Regulator:  // always sized: no a_m2
        rd.only(*t, p, {"name", "type", "from", "to", "chamber", "design_opening", "piston_area_m2", "stroke_m",
                        "droop", "natural_frequency_Hz", "damping_ratio", "sensing_tau_s", "min_opening",
                        "pilot_fraction", "inlet_dp_fraction", "setpoint"});
        break;
    }
    e.name = unique_name(*t, p);
    p = "element '" + e.name + "'";
    e.from = rd.str(*t, p, "from");
    e.to = rd.str(*t, p, "to");
    if (e.from == e.to) rd.fail(t->get("to"), p + ".to", "an element cannot end where it starts");
    e.volume_m3 = rd.num(*t, p, "volume_m3", 0.0, 0.0);
    e.a_m2 = rd.num(*t, p, "a_m2", -1.0);
    if (t->get("a_m2") && e.a_m2 <= 0) rd.fail(t->get("a_m2"), p + ".a_m2", "must be > 0");
    if (e.type == ElementType::Valve) e.opening = rd.schedule(*t, p, "opening");
    if (e.type == ElementType::Pump) {
      e.pump.efficiency = rd.req(*t, p, "efficiency", 0.01, 1.0);
      e.pump.efficiency_curvature = rd.num(*t, p, "efficiency_curvature", 0.5, 0.0, 0.9);
      e.pump.q_p = rd.num(*t, p, "q_p", 0.35, 0.01, 0.99);
      e.pump.Kz = rd.num(*t, p, "blade_factor_Kz", 0.8, 0.01, 2.0);
      e.pump.eta_zp = rd.num(*t, p, "hydraulic_efficiency_zp", 0.9, 0.01, 1.0);
      e.pump.H_p = rd.num(*t, p, "H_p_J_kg", 0.0, 0.0);
      e.pump.Q_p = rd.num(*t, p, "Q_p_m3_s", 0.0, 0.0);
    }
    if (e.type == ElementType::Stabilizer) {
      auto& st = e.stabilizer;
      st.metering = rd.str(*t, p, "metering");
      st.design_opening = rd.num(*t, p, "design_opening", 0.6, 0.05, 0.95);
      st.diaphragm_area_m2 = rd.num(*t, p, "diaphragm_area_m2", 2e-3, 1e-6);
      st.stroke_m = rd.num(*t, p, "stroke_m", 0.01, 1e-5);
      st.droop = rd.num(*t, p, "droop", 0.1, 1e-3, 1.0);
      st.natural_frequency_Hz = rd.num(*t, p, "natural_frequency_Hz", 25.0, 0.1, 1e4);
      st.damping_ratio = rd.num(*t, p, "damping_ratio", 0.8, 0.01, 10.0);
      st.min_opening = rd.num(*t, p, "min_opening", 0.02, 0.0, 0.5);
    }
    if (e.type == ElementType::Regulator) {
      auto& r = e.regulator;
      r.chamber = rd.str(*t, p, "chamber");
      r.design_opening = rd.num(*t, p, "design_opening", 0.7, 0.05, 0.95);
      r.piston_area_m2 = rd.num(*t, p, "piston_area_m2", 1e-3, 1e-7);
      r.stroke_m = rd.num(*t, p, "stroke_m", 0.005, 1e-5);
      r.droop = rd.num(*t, p, "droop", 0.1, 1e-3, 1.0);
      r.natural_frequency_Hz = rd.num(*t, p, "natural_frequency_Hz", 30.0, 0.1, 1e4);
      r.damping_ratio = rd.num(*t, p, "damping_ratio", 0.7, 0.01, 10.0);
      r.sensing_tau_s = rd.num(*t, p, "sensing_tau_s", 5e-3, 1e-5, 10.0);
      r.min_opening = rd.num(*t, p, "min_opening", 0.02, 0.0, 0.5);
      r.pilot_fraction = rd.num(*t, p, "pilot_fraction", 0.2, 0.01, 0.9);
      r.inlet_dp_fraction = rd.num(*t, p, "inlet_dp_fraction", 0.2, 0.01, 0.9);
      if (const toml::node* sp = t->get("setpoint")) {
        r.setpoint = value_schedule(rd, *sp, p + ".setpoint", "fraction of the design pressure", [](double v) {
          return v > 0.05 && v < 2.0 ? nullptr : "a fraction of the design pressure must lie in (0.05, 2)";
        });
      } else {
        r.setpoint.points = {{0.0, 1.0}};
      }
    }
    s.elements.push_back(e);
  }

  i = 0;
  for (auto* t : array_of_tables("chamber")) {
    std::string p = "chamber[" + std::to_string(i++) + "]";
    rd.only(*t, p, {"name", "kind", "Lstar_m", "delay_s", "throat_area_m2", "area_ratio", "design_thrust_N",
                    "correction_T", "correction_cstar", "correction_gamma", "correction_R",
                    "size_temperature_correction"});
    ChamberSpec c;
    c.name = unique_name(*t, p);
    p = "chamber '" + c.name + "'";
    std::string kind = rd.str(*t, p, "kind");
    if (kind == "thrust_chamber") c.kind = ChamberKind::ThrustChamber;
    else if (kind == "gas_generator") c.kind = ChamberKind::GasGenerator;
    else rd.fail(t->get("kind"), p + ".kind", "unknown kind '" + kind + "' (thrust_chamber, gas_generator)");
    c.Lstar_m = rd.req(*t, p, "Lstar_m", 1e-3, 100.0);
    c.delay_s = rd.num(*t, p, "delay_s", 0.0, 0.0, 1.0);
    c.throat_area_m2 = rd.num(*t, p, "throat_area_m2", -1.0);
    c.area_ratio = rd.num(*t, p, "area_ratio", -1.0);
    if (t->get("area_ratio") && c.area_ratio <= 1.0) rd.fail(t->get("area_ratio"), p + ".area_ratio", "must be > 1");
    c.design_thrust_N = rd.num(*t, p, "design_thrust_N", 0.0, 0.0);
    if (c.kind == ChamberKind::ThrustChamber && c.area_ratio < 0 && c.design_thrust_N <= 0)
      rd.fail(t, p, "a thrust chamber needs area_ratio or design_thrust_N");
    c.corr_T = rd.num(*t, p, "correction_T", 1.0, 0.1, 10.0);
    c.corr_cstar = rd.num(*t, p, "correction_cstar", 1.0, 0.1, 10.0);
    c.corr_gamma = rd.num(*t, p, "correction_gamma", 1.0, 0.5, 2.0);
    c.corr_R = rd.num(*t, p, "correction_R", 1.0, 0.1, 10.0);
    c.size_temperature_correction = rd.boolean(*t, p, "size_temperature_correction", false);
    s.chambers.push_back(c);
  }

  // The turbopump: [turbine], [starter] and [turbopump] together, or none (pressure-fed).
  const toml::node* tp_node[3] = {root.get("turbine"), root.get("starter"), root.get("turbopump")};
  s.turbopump = tp_node[0] || tp_node[1] || tp_node[2];
  if (s.turbopump) {
    const char* tp_name[3] = {"turbine", "starter", "turbopump"};
    for (int k = 0; k < 3; ++k)
      if (!tp_node[k])
        rd.fail(tp_node[0] ? tp_node[0] : tp_node[1] ? tp_node[1] : tp_node[2], tp_name[k],
                "required table is missing: [turbine], [starter] and [turbopump] go together (or none of them, "
                "for an engine without turbomachinery)");
    read_turbopump(rd, root, s);
  } else {
    for (auto& e : s.elements)
      if (e.type == ElementType::Pump)
        throw InputError(path + ":" + std::to_string(e.line) + ": key 'element '" + e.name +
                         "'.type': a pump needs a shaft; this engine has no [turbine], [starter], [turbopump]");
    for (auto& c : s.chambers)
      if (c.kind == ChamberKind::GasGenerator)
        throw InputError(path + ": key 'chamber '" + c.name +
                         "'.kind': a gas generator drives a turbine; this engine has no [turbine]");
  }

  const toml::table& de = rd.table(root, "", "design", true);
  rd.only(de, "design", {"node_pressure_Pa", "chamber_pressure_Pa", "injector_flow_kg_s"});
  s.design_node_pressure = rd.number_map(de, "design", "node_pressure_Pa", 0.0);
  s.design_chamber_pressure = rd.number_map(de, "design", "chamber_pressure_Pa", 1.0);
  s.design_injector_flow = rd.number_map(de, "design", "injector_flow_kg_s", 0.0);

  const toml::table& so = rd.table(root, "", "solver", false);
  for (auto& [k, v] : so) {
    std::string p = "solver." + std::string(k.str());
    if (!v.is_table()) rd.fail(&v, p, "expected a table of options");
    for (auto& [ok, ov] : *v.as_table()) {
      std::string val;
      if (auto sv = ov.value<std::string>(); sv && ov.is_string()) val = *sv;
      else if (ov.is_boolean()) val = *ov.value<bool>() ? "true" : "false";
      else if (ov.is_integer()) val = std::to_string(*ov.value<int64_t>());
      else if (ov.is_floating_point()) { std::ostringstream o; o.precision(17); o << *ov.value<double>(); val = o.str(); }
      else rd.fail(&ov, p + "." + std::string(ok.str()), "expected a string, number or boolean");
      s.solver_options[std::string(k.str())][std::string(ok.str())] = val;
    }
  }

  read_controller(rd, root, s);

  // Cross-references: every design key and every metering reference must name something.
  std::set<std::string> elem_names;
  for (auto& e : s.elements) elem_names.insert(e.name);
  std::set<std::string> chamber_names;
  for (auto& c : s.chambers) chamber_names.insert(c.name);
  for (auto& e : s.elements)
    if (e.type == ElementType::Regulator && !chamber_names.count(e.regulator.chamber))
      throw InputError(path + ":" + std::to_string(e.line) + ": key 'element '" + e.name +
                       "'.chamber': no chamber named '" + e.regulator.chamber + "'");
  for (auto& e : s.elements)
    if (e.type == ElementType::Stabilizer && !elem_names.count(e.stabilizer.metering))
      throw InputError(path + ":" + std::to_string(e.line) + ": key 'element '" + e.name +
                       "'.metering': no element named '" + e.stabilizer.metering + "'");
  return s;
}

namespace {
toml::array schedule_array(const Schedule& s) {
  toml::array a;
  for (auto& [t, v] : s.points) a.push_back(toml::array{t, v});
  return a;
}
}  // namespace

std::string echo_engine(const EngineSpec& s) {
  toml::table root;
  root.insert("engine", toml::table{{"name", s.name}, {"combustion_table", s.table_path},
                                    {"ambient_pressure_Pa", s.p_amb_Pa}, {"gravity_m_s2", s.g_m_s2},
                                    {"laminar_transition_fraction", s.laminar_fraction},
                                    {"smoothing_scale", s.smoothing_scale}, {"scaling", s.scaling}});
  root.insert("simulation", toml::table{{"dt_s", s.simulation.dt_s}, {"t_end_s", s.simulation.t_end_s},
                                        {"output_interval_s", s.simulation.output_interval_s}});
  toml::table props;
  for (auto& [k, v] : s.density)
    props.insert(k, toml::table{{"density_kg_m3", v}, {"role", s.oxidizer(k) ? "oxidizer" : "fuel"}});
  root.insert("propellants", props);
  toml::array tanks;
  for (auto& t : s.tanks) tanks.push_back(toml::table{{"name", t.name}, {"propellant", t.propellant}, {"pressure_Pa", t.pressure_Pa}});
  root.insert("tank", tanks);
  toml::array els;
  for (auto& e : s.elements) {
    if (!e.part_of.empty()) continue;  // a regulator's parts: the regulator echoes itself
    const bool reg = e.type == ElementType::Regulator && e.regulator.expanded;
    toml::table t{{"name", e.name}, {"from", reg ? e.regulator.inlet_node : e.from}, {"to", e.to}, {"volume_m3", e.volume_m3}};
    switch (e.type) {
      case ElementType::Orifice: t.insert("type", "orifice"); t.insert("a_m2", e.a_m2); break;
      case ElementType::Valve:
        t.insert("type", "valve"); t.insert("a_m2", e.a_m2); t.insert("opening", schedule_array(e.opening)); break;
      case ElementType::Pump:
        t.insert("type", "pump");
        t.insert("efficiency", e.pump.efficiency); t.insert("efficiency_curvature", e.pump.efficiency_curvature);
        t.insert("q_p", e.pump.q_p); t.insert("blade_factor_Kz", e.pump.Kz);
        t.insert("hydraulic_efficiency_zp", e.pump.eta_zp); t.insert("H_p_J_kg", e.pump.H_p);
        t.insert("Q_p_m3_s", e.pump.Q_p);
        break;
      case ElementType::Stabilizer: {
        auto& st = e.stabilizer;
        t.insert("type", "stabilizer"); t.insert("a_m2", e.a_m2); t.insert("metering", st.metering);
        t.insert("design_opening", st.design_opening); t.insert("diaphragm_area_m2", st.diaphragm_area_m2);
        t.insert("stroke_m", st.stroke_m); t.insert("droop", st.droop);
        t.insert("natural_frequency_Hz", st.natural_frequency_Hz); t.insert("damping_ratio", st.damping_ratio);
        t.insert("min_opening", st.min_opening);
        break;
      }
      case ElementType::Regulator: {
        auto& r = e.regulator;
        t.erase("volume_m3");
        t.insert("type", "regulator"); t.insert("chamber", r.chamber);
        t.insert("design_opening", r.design_opening); t.insert("piston_area_m2", r.piston_area_m2);
        t.insert("stroke_m", r.stroke_m); t.insert("droop", r.droop);
        t.insert("natural_frequency_Hz", r.natural_frequency_Hz); t.insert("damping_ratio", r.damping_ratio);
        t.insert("sensing_tau_s", r.sensing_tau_s); t.insert("min_opening", r.min_opening);
        t.insert("pilot_fraction", r.pilot_fraction); t.insert("inlet_dp_fraction", r.inlet_dp_fraction);
        t.insert("setpoint", schedule_array(r.setpoint));
        break;
      }
    }
    els.push_back(t);
  }
  root.insert("element", els);
  toml::array chs;
  for (auto& c : s.chambers) {
    toml::table t{{"name", c.name}, {"kind", c.kind == ChamberKind::ThrustChamber ? "thrust_chamber" : "gas_generator"},
                  {"Lstar_m", c.Lstar_m}, {"delay_s", c.delay_s}, {"throat_area_m2", c.throat_area_m2},
                  {"correction_T", c.corr_T}, {"correction_cstar", c.corr_cstar},
                  {"correction_gamma", c.corr_gamma}, {"correction_R", c.corr_R}};
    if (c.kind == ChamberKind::ThrustChamber) t.insert("area_ratio", c.area_ratio);
    // Not used for sizing once area_ratio is given, but it sets the thrust's typical scale.
    if (c.design_thrust_N > 0) t.insert("design_thrust_N", c.design_thrust_N);
    chs.push_back(t);
  }
  root.insert("chamber", chs);
  if (s.turbopump) {
    toml::array ggs;
    for (auto& g : s.turbine.gas_generators) ggs.push_back(g);
    root.insert("turbine", toml::table{{"mean_diameter_m", s.turbine.mean_diameter_m},
                                       {"exit_pressure_Pa", s.turbine.exit_pressure_Pa},
                                       {"efficiency_coefficients", toml::array{s.turbine.eta_c[0], s.turbine.eta_c[1], s.turbine.eta_c[2]}},
                                       {"gas_generator", ggs}});
    auto& st = s.starter;
    root.insert("starter", toml::table{{"flow_kg_s", st.flow_kg_s}, {"ignition_s", st.ignition_s}, {"rise_s", st.rise_s},
                                       {"burn_s", st.burn_s}, {"tailoff_s", st.tailoff_s}, {"T_K", st.T_K},
                                       {"gamma", st.gamma}, {"R_J_kgK", st.R_J_kgK}, {"pressure_Pa", st.pressure_Pa},
                                       {"throat_area_m2", st.throat_area_m2}});
    root.insert("turbopump", toml::table{{"inertia_kg_m2", s.shaft.inertia_kg_m2},
                                         {"design_speed_rad_s", s.shaft.design_speed_rad_s},
                                         {"initial_speed_rad_s", s.shaft.initial_speed_rad_s},
                                         {"min_speed_in_torque_rad_s", s.shaft.min_speed_in_torque_rad_s}});
  }
  auto num_table = [](const std::map<std::string, double>& m) {
    toml::table t;
    for (auto& [k, v] : m) t.insert(k, v);
    return t;
  };
  std::map<std::string, double> design_nodes = s.design_node_pressure;
  for (auto& e : s.elements)  // a regulator's internal node: the sizing step makes it again
    if (e.type == ElementType::Regulator && e.regulator.expanded) design_nodes.erase(e.from);
  root.insert("design", toml::table{{"node_pressure_Pa", num_table(design_nodes)},
                                    {"chamber_pressure_Pa", num_table(s.design_chamber_pressure)},
                                    {"injector_flow_kg_s", num_table(s.design_injector_flow)}});
  if (s.controller.enabled) {
    const ControllerSpec& c = s.controller;
    toml::array sp;
    for (auto& [t, v] : c.setpoint.points) sp.push_back(toml::array{t, v});
    root.insert("controller", toml::table{{"name", c.name}, {"element", c.element}, {"chamber", c.chamber},
                                          {"kp_1_Pa", c.kp_1_Pa}, {"ki_1_Pa_s", c.ki_1_Pa_s}, {"sample_s", c.sample_s},
                                          {"sensor_tau_s", c.sensor_tau_s}, {"actuator_tau_s", c.actuator_tau_s},
                                          {"rate_limit_1_s", c.rate_limit_1_s}, {"u_min", c.u_min},
                                          {"u_max", c.u_max}, {"start_s", c.start_s}, {"setpoint", sp}});
  }
  if (!s.solver_options.empty()) {
    toml::table so;
    for (auto& [name, kv] : s.solver_options) {
      toml::table t;
      for (auto& [k, v] : kv) t.insert(k, v);
      so.insert(name, t);
    }
    root.insert("solver", so);
  }
  std::ostringstream out;
  out << "# Echo of " << s.source_path << " as read by lpesim, with defaults and derived (sized)\n"
      << "# coefficients filled in. It reads back to the same engine.\n\n"
      << toml::toml_formatter(root) << "\n";
  return out.str();
}

}  // namespace lpesim::model
