#include "model/engine_model.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "model/engine_input.hpp"
#include "model/plain_x.hpp"

namespace lpesim::model {

EngineModel::EngineModel(EngineSpec sized_spec, CombustionTable table)
    : spec_(std::move(sized_spec)), table_(std::move(table)) {
  build();
}

int EngineModel::add_var(const std::string& name, const std::string& unit, double scale, double lo, double hi) {
  vars_.push_back({name, unit, scale, lo, hi});
  return static_cast<int>(vars_.size()) - 1;
}

int EngineModel::add_state(const std::string& name, const std::string& unit, double scale, double lo, double hi,
                           double rate_time_s) {
  states_.push_back({name, unit, scale, lo, hi});
  rate_var_.push_back(add_var(name + "_rate", unit + "/s", scale / rate_time_s));
  return static_cast<int>(states_.size()) - 1;
}

int EngineModel::add_eq(EqKind k, int comp, std::initializer_list<int> vars, std::initializer_list<int> sts,
                        double scale, const std::string& name, int aux) {
  Eq q;
  q.kind = k;
  q.comp = comp;
  q.aux = aux;
  for (int v : vars) {
    if (v < 0) continue;
    if (q.nv == kMaxEqVars) throw std::logic_error("equation " + name + " has too many unknowns");
    q.v[q.nv++] = v;
  }
  for (int s : sts) {
    if (s < 0) continue;
    if (q.ns == kMaxEqStates) throw std::logic_error("equation " + name + " has too many states");
    q.s[q.ns++] = s;
  }
  q.scale = scale;
  eqs_.push_back(q);
  eq_names_.push_back(name);
  return static_cast<int>(eqs_.size()) - 1;
}

void EngineModel::build() {
  const EngineSpec& s = spec_;
  std::map<std::string, int> node_index;
  auto node = [&](const std::string& name) {
    auto it = node_index.find(name);
    if (it != node_index.end()) return it->second;
    Node n;
    n.name = name;
    for (size_t i = 0; i < s.tanks.size(); ++i) if (s.tanks[i].name == name) n.tank = static_cast<int>(i);
    for (size_t i = 0; i < s.chambers.size(); ++i) if (s.chambers[i].name == name) n.chamber = static_cast<int>(i);
    nd_.push_back(n);
    return node_index[name] = static_cast<int>(nd_.size()) - 1;
  };
  for (auto& t : s.tanks) node(t.name);
  el_.resize(s.elements.size());
  for (size_t i = 0; i < s.elements.size(); ++i) {
    Elem& e = el_[i];
    e.spec = &s.elements[i];
    e.node_from = node(e.spec->from);
    e.node_to = node(e.spec->to);
    if (nd_[e.node_to].tank >= 0) throw InputError(s.source_path + ":" + std::to_string(e.spec->line) + ": element '" + e.spec->name + "' flows into a tank");
    // A node has one inflow, except a regulator's outlet, where its main port and its pilot
    // meet again (components/regulator.cpp): the one merge the model has.
    auto group = [](const ElementSpec& x) { return x.part_of.empty() ? x.name : x.part_of; };
    if (nd_[e.node_to].in_elem >= 0 && nd_[e.node_to].chamber < 0 &&
        group(*el_[nd_[e.node_to].in_elem].spec) != group(*e.spec))
      throw InputError(s.source_path + ":" + std::to_string(e.spec->line) + ": node '" + e.spec->to + "' has two inflows; liquid networks must be trees");
    if (nd_[e.node_to].chamber < 0) {
      if (nd_[e.node_to].in_elem < 0) nd_[e.node_to].in_elem = static_cast<int>(i);
      nd_[e.node_to].in_elems.push_back(static_cast<int>(i));
    }
    nd_[e.node_from].out_elems.push_back(static_cast<int>(i));
    e.rho = s.density.at(e.spec->propellant);
    e.m_s = std::max(e.spec->design_flow_kg_s, 0.1);
    e.m_t = s.laminar_fraction * e.spec->design_flow_kg_s;
    e.dp_s = std::max(std::abs(e.spec->design_dp_Pa), 1e4);
    e.a_fixed = e.spec->a_m2;
    e.pump_rise = e.spec->type == ElementType::Pump;
  }
  for (auto& n : nd_)
    if (n.tank < 0 && n.chamber < 0 && n.out_elems.empty())
      throw InputError(s.source_path + ": node '" + n.name + "' is a dead end (no element leaves it, and it is no chamber)");
  // Liquid order: breadth-first from the tanks ("following the liquid"); a merge's outflows
  // once its last inflow is reached (for a tree, at its one inflow).
  std::vector<size_t> reached(nd_.size(), 0);
  for (size_t t = 0; t < nd_.size(); ++t) {
    if (nd_[t].tank < 0) continue;
    std::vector<int> q = nd_[t].out_elems;
    for (size_t h = 0; h < q.size(); ++h) {
      order_.push_back(q[h]);
      const Node& to = nd_[el_[q[h]].node_to];
      if (to.chamber < 0 && ++reached[el_[q[h]].node_to] < to.in_elems.size()) continue;
      for (int o : to.out_elems) q.push_back(o);
    }
  }
  if (order_.size() != el_.size()) throw InputError(s.source_path + ": some elements are not reachable from a tank");
  // Dry-node pressure: the chambers downstream.

  // ---- states ----
  const double w_d = s.shaft.design_speed_rad_s;
  if (s.turbopump) {  // the shaft's speed, Eq. 9; a pressure-fed engine has none
    w_state_ = add_state("turbopump.omega_rad_s", "rad/s", w_d, 0.0, 5.0 * w_d, 1.0);
    w_rate_ = rate_var_.back();
  }
  ch_.resize(s.chambers.size());
  for (size_t i = 0; i < s.chambers.size(); ++i) add_chamber_state(static_cast<int>(i));
  for (auto& n : nd_) if (n.chamber >= 0) n.p_s = ch_[n.chamber].spec->design_pressure_Pa;
  add_controller_states();  // [controller], if the file has one
  std::function<void(int, std::vector<int>&)> downstream = [&](int ni, std::vector<int>& out) {
    if (nd_[ni].chamber >= 0) {
      int st = ch_[nd_[ni].chamber].p_state;
      if (std::find(out.begin(), out.end(), st) == out.end()) out.push_back(st);
      return;
    }
    for (int o : nd_[ni].out_elems) downstream(el_[o].node_to, out);
  };
  for (size_t ni = 0; ni < nd_.size(); ++ni) downstream(static_cast<int>(ni), nd_[ni].term_states);

  // ---- liquid network: per element, then per node ----
  for (int i : order_) {
    const ElementType type = el_[i].spec->type;
    add_line_unknowns(i);
    if (type == ElementType::Valve || type == ElementType::Stabilizer || type == ElementType::Regulator) add_valve_unknowns(i);
    if (type == ElementType::Stabilizer) add_stabilizer_unknowns(i);
    if (type == ElementType::Regulator) add_regulator_unknowns(i);
    if (type == ElementType::Pump) add_pump_unknowns(i);
  }
  for (size_t ni = 0; ni < nd_.size(); ++ni) add_node_unknown(static_cast<int>(ni));
  auto pref = [&](int ni) {
    PRef r;
    const Node& n = nd_[ni];
    if (n.tank >= 0) r.value = s.tanks[n.tank].pressure_Pa;
    else if (n.chamber >= 0) r.state = ch_[n.chamber].p_state;
    else r.var = n.p_var;
    return r;
  };
  for (auto& e : el_) { e.p_in = pref(e.node_from); e.p_out = pref(e.node_to); e.dp_ref.var = e.dp; }
  // Equations of the network, with each element's march order recorded for the graph view.
  net_.elements.resize(el_.size());
  network_eq_.clear();
  for (int i : order_) {
    const Elem& e = el_[i];
    const ElementType type = e.spec->type;
    NetworkElement& ne = net_.elements[i];
    ne.name = e.spec->name;
    ne.from = e.node_from;
    ne.to = e.node_to;
    ne.m_in = e.m_in;
    ne.m_out = e.m_out;
    ne.dp = e.dp;
    ne.mode_elem = i;
    if (type == ElementType::Valve || type == ElementType::Stabilizer || type == ElementType::Regulator) add_valve_equations(i);
    if (type == ElementType::Pump) add_pump_flow_equations(i, ne);
    else add_orifice_equation(i, ne);
    add_line_equations(i, ne);
    if (type == ElementType::Pump) add_pump_power_equations(i);
  }
  net_.nodes.resize(nd_.size());
  for (size_t ni = 0; ni < nd_.size(); ++ni) add_node_equation(static_cast<int>(ni));
  // Stabilizer diaphragm, once the metering element's drop exists.
  for (size_t i = 0; i < el_.size(); ++i)
    if (el_[i].spec->type == ElementType::Stabilizer) add_stabilizer_equations(static_cast<int>(i));
  for (size_t i = 0; i < el_.size(); ++i)
    if (el_[i].spec->type == ElementType::Regulator) add_regulator_equations(static_cast<int>(i));

  // ---- chambers ----
  for (size_t ci = 0; ci < ch_.size(); ++ci) add_chamber(static_cast<int>(ci));
  add_controller_equations();  // [controller]

  if (s.turbopump) build_turbopump();

  // ---- engine-level performance ----
  double mo = 0, mf = 0;
  for (auto& e : el_) {
    if (nd_[e.node_from].tank < 0) continue;
    int idx = static_cast<int>(&e - el_.data());
    (s.oxidizer(e.spec->propellant) ? tank_elems_ox_ : tank_elems_fu_).push_back(idx);
    (s.oxidizer(e.spec->propellant) ? mo : mf) += e.m_s;
  }
  of_e_ = add_var("engine.of", "1", mf > 0 ? mo / mf : 1.0);
  isp_e_ = add_var("engine.isp_m_s", "m/s", 2500.0);
  {
    Eq q;
    q.kind = EqKind::EngOF;
    q.v[q.nv++] = of_e_;
    for (int i : tank_elems_ox_) q.v[q.nv++] = el_[i].m_in;
    for (int i : tank_elems_fu_) q.v[q.nv++] = el_[i].m_in;
    q.scale = vars_[of_e_].scale;
    eqs_.push_back(q);
    eq_names_.push_back("engine: overall mixture ratio");
    Eq r = q;
    r.kind = EqKind::EngIsp;
    r.v[0] = isp_e_;
    for (auto& c : ch_) if (c.F >= 0 && r.nv < kMaxEqVars) r.v[r.nv++] = c.F;
    r.scale = 2500.0;
    eqs_.push_back(r);
    eq_names_.push_back("engine: specific impulse incl. the gas generator flow");
  }

  if (eqs_.size() != vars_.size())
    throw std::logic_error("model is not square: " + std::to_string(eqs_.size()) + " equations, " +
                           std::to_string(vars_.size()) + " unknowns");
  for (auto& q : eqs_) q.inv_scale = 1.0 / q.scale;
  prepare_residuals();
  std::vector<uint8_t> inflow_seen(nd_.size(), 0);
  for (int i : order_) {
    const Elem& e = el_[i];
    mode_steps_.push_back({i, e.node_from, e.node_to, e.fill_state, nd_[e.node_to].chamber >= 0, !inflow_seen[e.node_to]});
    inflow_seen[e.node_to] = 1;
  }
  for (auto& n : nd_) tank_node_.push_back(n.tank >= 0);
  for (const ModeStep& st : mode_steps_) if (st.fill_state >= 0) fill_states_.push_back(st.fill_state);
  for (auto& v : states_) { state_lo_.push_back(v.lower); state_hi_.push_back(v.upper); }
  network_eq_.assign(eqs_.size(), 0);
  for (auto& ne : net_.elements) {
    for (int q : {ne.flow_eq, ne.dp_eq, ne.outflow_eq}) if (q >= 0) network_eq_[q] = 1;
    for (auto& [q, v] : ne.internal) network_eq_[q] = 1;
  }
  for (auto& nn : net_.nodes) if (nn.eq >= 0) network_eq_[nn.eq] = 1;
  if (spec_.scaling == "startup") apply_startup_scaling();
}

// The turbine, the starter and the shaft (components/turbine.cpp, starter.cpp, shaft.cpp), after
// the chambers, whose gas the stages expand.
void EngineModel::build_turbopump() {
  add_turbine_speed();
  add_starter();
  double P_d = 0;  // the pumps' design power: the typical size of the stages' powers and torques
  for (auto& e : el_) if (e.power >= 0) P_d += vars_[e.power].scale;
  add_turbine_stages(P_d);
  add_shaft(P_d);
}

// Start-up scaling. The design scales (add_var, add_eq) make every scaled unknown and residual
// O(1) at the design point; during the first milliseconds of the start-up most quantities are
// orders of magnitude smaller (flows, works, powers, spouting velocities, speeds, rates), some
// are not (pressures sit near 1 atm, gas properties, efficiencies, velocity ratios). The rule:
//   unknown j:   s_j' = min(s_j, max(0.01 s_j, |x_rest_j|)),
// x_rest the model's rest guess (initial_unknowns: flows 0, pressures ambient, speed at its
// initial value, every definition evaluated there), i.e. the rest magnitude where it is
// not negligible, 1 % of the design magnitude where it is, never above the design magnitude;
//   equation i:  its scale times s_v'/s_v for the unknown v it defines (a law that defines none:
// the unknown its residual is written in: the pressure rise's dp, a node balance's inflow, the
// velocity ratio's u; the nozzle's area-Mach relation, dimensionless, unchanged), recomputed from
// the new scale for the two laws quadratic in that unknown: the orifice law, s'(s' + m_t), and
// C^2 = 2 W + 1, s_C'^2.
// Bounds, the model's constants and the states' scales are not changed: the equations and their
// solutions are the same, only what a back end sees as "typical" is.
void EngineModel::apply_startup_scaling() {
  constexpr double kFloor = 0.01;
  const std::vector<double> rest = initial_unknowns();
  std::vector<double> f(vars_.size(), 1.0);
  for (size_t j = 0; j < vars_.size(); ++j) {
    const double s0 = vars_[j].scale;
    const double r = std::isfinite(rest[j]) ? std::abs(rest[j]) : 0.0;
    const double s1 = std::min(s0, std::max(kFloor * s0, r));
    if (!(s1 > 0)) continue;
    vars_[j].scale = s1;
    f[j] = s1 / s0;
  }
  for (auto& q : eqs_) {
    switch (q.kind) {
      case EqKind::Orifice: { const double s = vars_[q.v[0]].scale; q.scale = s * (s + q.k[1]); break; }
      case EqKind::StSpout: { const double s = vars_[q.v[0]].scale; q.scale = s * s; break; }
      case EqKind::PumpRise: q.scale *= f[el_[q.comp].dp]; break;
      case EqKind::NodeBalance: q.scale *= f[q.v[1]]; break;
      case EqKind::StRatio: q.scale *= f[u_]; break;
      case EqKind::ChMach: break;
      default: q.scale *= f[q.v[0]]; break;
    }
    q.inv_scale = 1.0 / q.scale;
  }
  prepare_residuals();  // the prepared residuals carry 1/scale
}

std::vector<std::pair<int, int>> EngineModel::definitions() const {
  std::vector<std::pair<int, int>> d;
  for (size_t i = 0; i < eqs_.size(); ++i)
    if (!network_eq_[i]) d.push_back({static_cast<int>(i), eqs_[i].v[0]});
  return d;
}

int EngineModel::find_unknown(const std::string& name) const {
  for (size_t i = 0; i < vars_.size(); ++i) if (vars_[i].name == name) return static_cast<int>(i);
  return -1;
}
int EngineModel::find_state(const std::string& name) const {
  for (size_t i = 0; i < states_.size(); ++i) if (states_[i].name == name) return static_cast<int>(i);
  return -1;
}

Mode EngineModel::mode_from_states(const double* y) const {
  Mode m;
  update_mode(y, m);
  return m;
}

bool EngineModel::update_mode(const double* y, Mode& m) const {
  // The mode is a function of which elements are full (tanks are always wet): while no fill
  // fraction crosses 1 there is nothing to redo. This runs once per time step.
  const size_t nf = fill_states_.size();
  bool same = m.full.size() == nf && m.active.size() == el_.size();
  m.full.resize(nf);
  for (size_t i = 0; i < nf; ++i) {
    const uint8_t f = y[fill_states_[i]] >= 1.0;
    same = same && m.full[i] == f;
    m.full[i] = f;
  }
  if (same) return false;
  // Every entry is written below (order_ holds every element), so a Mode that is reused from
  // step to step keeps its storage.
  const Mode before = m;
  m.active.resize(el_.size());
  m.filled.resize(el_.size());
  m.wet.resize(nd_.size());
  m.lit.resize(ch_.size());
  if (m.stop.size() != el_.size()) m.stop.assign(el_.size(), 0);
  uint8_t *active = m.active.data(), *filled = m.filled.data(), *wet = m.wet.data();
  std::copy(tank_node_.begin(), tank_node_.end(), wet);
  for (const ModeStep& s : mode_steps_) {  // liquid order: an element's inlet is settled before it
    const uint8_t a = wet[s.from];
    const uint8_t f = a && (s.fill_state < 0 || y[s.fill_state] >= 1.0);
    active[s.elem] = a;
    filled[s.elem] = f;
    if (!s.to_chamber) wet[s.to] = s.first_in ? f : static_cast<uint8_t>(wet[s.to] | f);
  }
  for (size_t c = 0; c < ch_.size(); ++c) m.lit[c] = active[ch_[c].ox_inj] && active[ch_[c].fu_inj];
  return !(m == before);
}

int EngineModel::apply_limits(double* y, long* counts) const {
  // The diaphragms' stops are not limits but events of the hybrid model (hybrid.hpp).
  int moved = 0;
  const size_t n = state_lo_.size();
  size_t k = 0;
#if defined(__SSE2__)
  // Two states at a time (every Euler step runs this on every state): MINPD(hi, y) is
  // "hi < y ? hi : y" and MAXPD(lo, that) "lo > . ? lo : .", which is std::clamp(y, lo, hi) bit
  // for bit, NaN included (it stays); a lane moved where the clamp differs from y, unordered
  // (a NaN state counts as moved, as c != y says of it below).
  for (; k + 2 <= n; k += 2) {
    const __m128d v = _mm_loadu_pd(y + k);
    const __m128d c = _mm_max_pd(_mm_loadu_pd(&state_lo_[k]), _mm_min_pd(_mm_loadu_pd(&state_hi_[k]), v));
    const int changed = _mm_movemask_pd(_mm_cmpneq_pd(c, v));
    if (!changed) continue;
    _mm_storeu_pd(y + k, c);
    for (int lane = 0; lane < 2; ++lane)
      if (changed & (1 << lane)) {
        ++moved;
        if (counts) ++counts[k + static_cast<size_t>(lane)];
      }
  }
#endif
  for (; k < n; ++k) {
    const double c = std::clamp(y[k], state_lo_[k], state_hi_[k]);
    if (c != y[k]) {
      y[k] = c;
      ++moved;
      if (counts) ++counts[k];
    }
  }
  return moved;
}

std::vector<double> EngineModel::initial_states() const {
  std::vector<double> y(states_.size(), 0.0);
  if (w_state_ >= 0) y[w_state_] = spec_.shaft.initial_speed_rad_s;
  for (auto& c : ch_) y[c.p_state] = spec_.p_amb_Pa;
  for (auto& e : el_) {
    if (e.x_state < 0) continue;  // the spring holds a diaphragm or a regulator's piston open at rest
    y[e.x_state] = e.spec->type == ElementType::Regulator ? e.spec->regulator.stroke_m : e.spec->stabilizer.stroke_m;
    if (e.ps_state >= 0) y[e.ps_state] = spec_.p_amb_Pa;
  }
  controller_initial(y.data(), false);  // [controller]
  return y;
}

double EngineModel::design_time() const {
  // After the inputs' start transients (the starter, the valve schedules): the corners of
  // breakpoints() less a regulator's setpoint steps, which are no start transient (the design
  // point is at its setpoint before them; the file's setpoint starts at 1, its design).
  double t = 0;
  if (spec_.turbopump) for (double k : spec_.starter.kinks()) t = std::max(t, k);
  for (auto& e : spec_.elements)
    if (e.type == ElementType::Valve) for (double k : e.opening.kinks()) t = std::max(t, k);
  return t + 1.0;
}

std::vector<double> EngineModel::breakpoints() const {
  std::vector<double> b;
  if (spec_.turbopump) b = spec_.starter.kinks();
  for (auto& e : spec_.elements)
    if (e.type == ElementType::Valve)
      for (double k : e.opening.kinks()) b.push_back(k);
    else if (e.type == ElementType::Regulator)
      for (double k : e.regulator.setpoint.kinks()) b.push_back(k);
  std::sort(b.begin(), b.end());
  b.erase(std::unique(b.begin(), b.end()), b.end());
  return b;
}

namespace {
// Explicit definitions evaluated in sweeps until they settle (they form a DAG); the nozzle's
// implicit Mach relation is left at its guess, which is its design value.
void sweep(const EngineModel& m, double* x, const double* y, const Context& c) {
  auto defs = m.definitions();
  for (auto& ne : m.network().elements) defs.insert(defs.begin(), ne.internal.begin(), ne.internal.end());
  for (int pass = 0; pass < 12; ++pass)
    for (auto& [eq, var] : defs) m.solve_for(eq, var, x, y, c);
}
}  // namespace

std::vector<double> EngineModel::initial_unknowns() const {
  std::vector<double> x(vars_.size(), 0.0), y = initial_states();
  for (size_t i = 0; i < vars_.size(); ++i)
    if (vars_[i].lower > 0) x[i] = vars_[i].lower;
  for (auto& n : nd_) if (n.p_var >= 0) x[n.p_var] = spec_.p_amb_Pa;
  for (auto& c : ch_) if (c.Me >= 0) x[c.Me] = vars_[c.Me].scale;
  Mode md = mode_from_states(y.data());
  Context c{&md, 0.0, nullptr};
  std::vector<double> zeros(delays_.size(), 0.0);
  c.delayed = zeros.data();
  sweep(*this, x.data(), y.data(), c);
  return x;
}

std::vector<double> EngineModel::design_states() const {
  std::vector<double> y(states_.size(), 1.0);
  if (w_state_ >= 0) y[w_state_] = spec_.shaft.design_speed_rad_s;
  for (auto& c : ch_) y[c.p_state] = c.spec->design_pressure_Pa;
  for (auto& e : el_) {
    if (e.x_state < 0) continue;
    if (e.spec->type == ElementType::Regulator) {
      y[e.x_state] = e.spec->regulator.design_opening * e.spec->regulator.stroke_m;
      y[e.ps_state] = e.spec->regulator.design_pressure_Pa;
    } else {
      y[e.x_state] = e.spec->stabilizer.design_opening * e.spec->stabilizer.stroke_m;
    }
    y[e.v_state] = 0.0;
  }
  controller_initial(y.data(), true);  // [controller]
  return y;
}

std::vector<double> EngineModel::design_unknowns() const { return design_unknowns_at(design_time()); }

std::vector<double> EngineModel::design_unknowns_at(double t) const {
  std::vector<double> x(vars_.size(), 0.0), y = design_states();
  for (auto& e : el_) {
    x[e.m_in] = x[e.m_out] = e.spec->design_flow_kg_s;
    x[e.dp] = std::abs(e.spec->design_dp_Pa);
  }
  for (auto& n : nd_) if (n.p_var >= 0) x[n.p_var] = spec_.design_node_pressure.at(n.name);
  for (auto& c : ch_) if (c.Me >= 0) x[c.Me] = gas::supersonic_mach(c.spec->area_ratio, table_.at(c.spec->design_pressure_Pa, c.spec->design_of).gamma * c.spec->corr_gamma);
  Mode md = mode_from_states(y.data());
  std::vector<double> delayed(delays_.size());  // at steady state the past equals the present
  for (size_t k = 0; k < delays_.size(); ++k) delayed[k] = x[delays_[k].var];
  Context c{&md, t, delayed.data()};
  sweep(*this, x.data(), y.data(), c);
  return x;
}

double EngineModel::reference_residual(int i, const double* x, const double* y, const Context& c) const {
  return residual<double>(eqs_[i], PlainX{x, y}, c);
}

inline bool EngineModel::solve_closed_form(int i, int var, double* x, const double* y, const Context& c) const {
  // Closed forms (each kind's, next to its laws in model/components/<kind>_residual.hpp): the
  // laws of the liquid network for whichever unknown the plan asks (the steps of every loop
  // body, so kept small), and every definition U(v[0]) = f for v[0].
  const Eq& q = eqs_[i];
  switch (q.kind) {
    case EqKind::DpDef: case EqKind::Orifice: case EqKind::Outflow: return line_solve(q, var, x, y, c);
    case EqKind::PumpRise: case EqKind::PumpQ: return pump_solve(q, var, x, y, c);
    case EqKind::NodeBalance: return node_solve(i, q, var, x, y, c);
    case EqKind::StSpout: case EqKind::StRatio: return turbine_solve(q, var, x, y, c);
    case EqKind::ChMach: return false;  // implicit: the nested back end iterates it
    default:
      if (var != q.v[0]) return false;
      x[var] = defined_value<double>(q, PlainX{x, y}, c);
      return true;
  }
}

bool EngineModel::defines(int i, int var, const Mode* mode) const {
  const Eq& q = eqs_[i];
  switch (q.kind) {  // the laws: residual() writes them out, they define no unknown
    case EqKind::NodeBalance: {
      // Wet, its residual is node_law's net inflow, in - out: exactly zero once node_solve (or
      // the SeriesNode op) has set out = in, which holds for the one inflow v[1] and the one
      // outflow v[2] of a series node.
      const Node& n = nd_[q.comp];
      return mode && passes_on(q, var, *mode) && q.aux == 1 && q.nv == 3 && q.v[1] == el_[n.in_elem].m_out &&
             q.v[2] == var;
    }
    case EqKind::DpDef: case EqKind::Orifice: case EqKind::PumpRise: case EqKind::ChMach:
    case EqKind::StSpout: case EqKind::StRatio:
      return false;
    default:
      return var == q.v[0];
  }
}

bool EngineModel::solve_for(int i, int var, double* x, const double* y, const Context& c) const {
  return solve_closed_form(i, var, x, y, c);
}

int EngineModel::solve_sequence(const int* eq, const int* var, int n, double* x, const double* y,
                                const Context& c) const {
  int k = 0;
  while (k < n && solve_closed_form(eq[k], var[k], x, y, c)) ++k;
  return k;
}

// Named from the file's own names: p_<chamber>_Pa, mdot_<propellant>_<chamber>_kg_s (the
// injector flows), mdot_<pump>_kg_s, p_<pump>_out_Pa, power_<pump>_W, T_<chamber>_K,
// of_<chamber>; thrust_N for a single thrust chamber, thrust_<chamber>_N for each of several;
// with a turbopump omega_rad_s, power_turbine_W and starter_mdot_kg_s.
std::vector<EngineModel::HistoryColumn> EngineModel::history_columns() const {
  std::vector<HistoryColumn> h;
  if (w_state_ >= 0) h.push_back({"omega_rad_s", -1, w_state_});
  for (auto& c : ch_) h.push_back({"p_" + c.spec->name + "_Pa", -1, c.p_state});
  for (auto& c : ch_) {
    h.push_back({"mdot_" + el_[c.ox_inj].spec->propellant + "_" + c.spec->name + "_kg_s", el_[c.ox_inj].m_in, -1});
    h.push_back({"mdot_" + el_[c.fu_inj].spec->propellant + "_" + c.spec->name + "_kg_s", el_[c.fu_inj].m_in, -1});
  }
  for (auto& e : el_) if (e.Q >= 0) h.push_back({"mdot_" + e.spec->name + "_kg_s", e.m_in, -1});
  for (auto& e : el_) if (e.Q >= 0) h.push_back({"p_" + e.spec->name + "_out_Pa", e.p_out.var, -1});
  if (P_turb_ >= 0) h.push_back({"power_turbine_W", P_turb_, -1});
  for (auto& e : el_) if (e.Q >= 0) h.push_back({"power_" + e.spec->name + "_W", e.power, -1});
  int n_thrust = 0;
  for (auto& c : ch_) n_thrust += c.F >= 0;
  for (auto& c : ch_)
    if (c.F >= 0) h.push_back({n_thrust == 1 ? std::string("thrust_N") : "thrust_" + c.spec->name + "_N", c.F, -1});
  if (m3_ >= 0) h.push_back({"starter_mdot_kg_s", m3_, -1});
  for (auto& c : ch_) {
    h.push_back({"T_" + c.spec->name + "_K", c.T, -1});
    h.push_back({"of_" + c.spec->name, c.of, -1});
  }
  if (ctrl_.elem >= 0) {  // [controller]: the held setpoint and the driven valve's opening
    h.push_back({"p_" + ch_[ctrl_.chamber].spec->name + "_setpoint_Pa", -1, ctrl_.setpoint});
    h.push_back({el_[ctrl_.elem].spec->name + "_opening", el_[ctrl_.elem].opening, -1});
  }
  for (auto& e : el_)  // a regulator: its setpoint and opening (as the controller's columns)
    if (e.spec->type == ElementType::Regulator) {
      if (ctrl_.elem < 0) h.push_back({"p_" + e.spec->regulator.chamber + "_setpoint_Pa", e.setpoint, -1});
      if (ctrl_.elem != static_cast<int>(&e - el_.data())) h.push_back({e.spec->name + "_opening", e.opening, -1});
    }
  for (size_t k = 0; k < states_.size(); ++k) {
    if (static_cast<int>(k) == w_state_) continue;
    bool chamber = false;
    for (auto& c : ch_) chamber = chamber || c.p_state == static_cast<int>(k);
    if (!chamber) h.push_back({states_[k].name, -1, static_cast<int>(k)});
  }
  return h;
}

}  // namespace lpesim::model
