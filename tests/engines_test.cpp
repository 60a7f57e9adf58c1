// The model is general: two more engines, from their input files alone (model/engines/
// pressure_fed.toml without turbomachinery, twin_chamber.toml with two thrust chambers on one
// turbopump), load, size, start up from rest and reach their own design points. What is zero by
// construction (the design residual) is checked, and so is what is not: the unknowns and
// states that the topology implies, the start-up trajectory's end, mass conservation at the
// pump manifolds, and the input errors of the propellant roles and of a half-given turbopump.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "experiments/euler_run.hpp"
#include "experiments/ida_run.hpp"
#include "model/engine_loader.hpp"
#include "tests/engine_fixture.hpp"
#include "tests/residual_match.hpp"

using namespace lpesim;
using lpesim::testing::source_path;

namespace {

model::EngineModel load(const std::string& rel) {
  model::EngineSpec s = model::read_engine_file(source_path(rel));
  model::CombustionTable t = model::CombustionTable::load(s.table_path);
  model::size_engine(s, t);
  return model::EngineModel(s, t);
}

const model::EngineModel& pressure_fed() {
  static const model::EngineModel m = load("model/engines/pressure_fed.toml");
  return m;
}
const model::EngineModel& twin_chamber() {
  static const model::EngineModel m = load("model/engines/twin_chamber.toml");
  return m;
}

// The start-up from rest (the model's rest state and guess) to the file's t_end, nested Euler.
experiments::History startup(const model::EngineModel& m, const std::string& solver = "nested") {
  experiments::RunConfig cfg;
  cfg.solver = solver;
  cfg.dt_s = m.spec().simulation.dt_s;
  cfg.t_end_s = m.spec().simulation.t_end_s;
  cfg.output_interval_s = 0.01;
  experiments::History h;
  auto sum = solver == "ida" ? experiments::run_ida(m, cfg, h) : experiments::run_euler(m, cfg, h);
  EXPECT_TRUE(sum.converged) << sum.failure_reason;
  EXPECT_FALSE(sum.failed) << sum.failure_reason;
  return h;
}
const experiments::History& pressure_fed_run() {
  static const experiments::History h = startup(pressure_fed());
  return h;
}
const experiments::History& twin_chamber_run() {
  static const experiments::History h = startup(twin_chamber());
  return h;
}

double design_thrust(const model::EngineModel& m, const std::string& chamber) {
  for (auto& c : m.spec().chambers) if (c.name == chamber) return c.design_thrust_N;
  ADD_FAILURE() << "no chamber " << chamber;
  return 0;
}

// Every equation's residual at the design unknowns and states, at the design time.
double max_design_residual(const model::EngineModel& m, std::string* worst) {
  std::vector<double> x = m.design_unknowns(), y = m.design_states();
  model::Mode mode = m.mode_from_states(y.data());
  std::vector<double> delayed;
  for (auto& d : m.delay_sources()) delayed.push_back(x[d.var]);
  model::Context c{&mode, m.design_time(), delayed.data()};
  double r_max = 0;
  for (int i = 0; i < m.n_unknowns(); ++i) {
    const double r = std::abs(m.residual(i, x.data(), y.data(), c));
    if (r > r_max) { r_max = r; *worst = m.equation_names()[i]; }
  }
  return r_max;
}

bool has_unknown_with_prefix(const model::EngineModel& m, const std::string& prefix) {
  for (auto& v : m.unknowns()) if (v.name.rfind(prefix, 0) == 0) return true;
  return false;
}

// The states the topology implies: a pressure per chamber, a fill fraction per element with a
// volume, position and velocity per stabilizer, the shaft speed if there is a turbopump.
int states_from_topology(const model::EngineSpec& s) {
  int n = static_cast<int>(s.chambers.size()) + (s.turbopump ? 1 : 0);
  for (auto& e : s.elements) n += (e.volume_m3 > 0) + 2 * (e.type == model::ElementType::Stabilizer);
  return n;
}

void expect_within(const experiments::History& h, const std::string& col, double design, double rel) {
  const int last = h.rows() - 1;
  EXPECT_NEAR(h.at(last, col), design, rel * std::abs(design)) << col << " at t = " << h.at(last, "t_s");
}

std::string read_text(const std::string& rel) {
  std::ifstream in(source_path(rel));
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

// The message of the InputError that reading text as the file rel throws ("" if it reads).
std::string input_error(const std::string& text, const std::string& rel) {
  try {
    model::read_engine_text(text, source_path(rel));
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// ---------------- pressure-fed: no turbomachinery ----------------

TEST(PressureFedEngine, HasNoShaftNoTurbineAndTheStatesOfItsTopology) {
  const auto& m = pressure_fed();
  EXPECT_FALSE(m.spec().turbopump);
  EXPECT_LT(m.find_state("turbopump.omega_rad_s"), 0);
  EXPECT_FALSE(has_unknown_with_prefix(m, "turbine."));
  EXPECT_FALSE(has_unknown_with_prefix(m, "starter."));
  EXPECT_FALSE(has_unknown_with_prefix(m, "shaft."));
  for (auto& n : m.equation_names()) EXPECT_EQ(n.find("turbine"), std::string::npos) << n;
  // tc.p_Pa and the fills of ox_valve, ox_line, fu_valve, fu_line, jacket.
  EXPECT_EQ(m.n_states(), 6);
  EXPECT_EQ(m.n_states(), states_from_topology(m.spec()));
  EXPECT_GE(m.find_state("tc.p_Pa"), 0);
  EXPECT_EQ(static_cast<int>(m.equations().size()), m.n_unknowns());
  // Neither a starter profile nor a turbine: the inputs' kinks are the valves' alone.
  EXPECT_EQ(m.breakpoints(), (std::vector<double>{0.0, 0.05, 0.1, 0.15, 0.2}));
}

TEST(PressureFedEngine, HistoryColumnsAreNamedFromTheFile) {
  std::vector<std::string> cols;
  for (auto& c : pressure_fed().history_columns()) cols.push_back(c.name);
  for (const char* c : {"p_tc_Pa", "mdot_ox_tc_kg_s", "mdot_fu_tc_kg_s", "thrust_N", "T_tc_K", "of_tc", "jacket.fill"})
    EXPECT_NE(std::find(cols.begin(), cols.end(), c), cols.end()) << c;
  for (const char* c : {"omega_rad_s", "power_turbine_W", "starter_mdot_kg_s"})
    EXPECT_EQ(std::find(cols.begin(), cols.end(), c), cols.end()) << c;
}

TEST(PressureFedEngine, DesignPointIsASteadyState) {
  const auto& m = pressure_fed();
  std::string worst;
  EXPECT_LT(max_design_residual(m, &worst), 1e-9) << worst;
  const auto x = m.design_unknowns();
  // The sizing's nozzle gives the file's thrust at the file's pressure and flows.
  EXPECT_NEAR(x[m.find_unknown("tc.thrust_N")], 30e3, 1e-6 * 30e3);
  EXPECT_NEAR(x[m.find_unknown("tc.of")], 12.8 / 3.2, 1e-12);
}

TEST(PressureFedEngine, StartsFromRestAndReachesItsDesignPoint) {
  const auto& h = pressure_fed_run();
  ASSERT_GT(h.rows(), 10);
  // From rest: ambient chamber, no flow, no thrust; ignition only after both valves open.
  EXPECT_DOUBLE_EQ(h.at(0, "p_tc_Pa"), 101325.0);
  EXPECT_EQ(h.at(0, "mdot_ox_tc_kg_s"), 0.0);
  EXPECT_EQ(h.at(0, "thrust_N"), 0.0);
  double t_light = -1;
  for (int i = 0; i < h.rows() && t_light < 0; ++i)
    if (h.at(i, "p_tc_Pa") > 3 * 101325.0) t_light = h.at(i, "t_s");
  EXPECT_GT(t_light, 0.2);  // the fuel valve is fully open at 0.2 s, its lines fill after
  EXPECT_LT(t_light, 1.5);
  // ... and ends within 0.5 % of the design point.
  expect_within(h, "p_tc_Pa", 1.0e6, 0.005);
  expect_within(h, "mdot_ox_tc_kg_s", 12.8, 0.005);
  expect_within(h, "mdot_fu_tc_kg_s", 3.2, 0.005);
  expect_within(h, "thrust_N", design_thrust(pressure_fed(), "tc"), 0.005);
}

TEST(PressureFedEngine, IdaReachesTheSameDesignPoint) {
  const auto h = startup(pressure_fed(), "ida");
  ASSERT_GT(h.rows(), 10);
  expect_within(h, "p_tc_Pa", 1.0e6, 0.005);
  expect_within(h, "mdot_ox_tc_kg_s", 12.8, 0.005);
  expect_within(h, "mdot_fu_tc_kg_s", 3.2, 0.005);
  expect_within(h, "thrust_N", 30e3, 0.005);
}

// ---------------- two thrust chambers on one turbopump ----------------

TEST(TwinChamberEngine, HasTwoThrustChamberPressuresOneShaftAndTheStatesOfItsTopology) {
  const auto& m = twin_chamber();
  EXPECT_TRUE(m.spec().turbopump);
  EXPECT_GE(m.find_state("turbopump.omega_rad_s"), 0);
  for (const char* st : {"cc_a.p_Pa", "cc_b.p_Pa", "gg.p_Pa"}) EXPECT_GE(m.find_state(st), 0) << st;
  EXPECT_EQ(m.n_states(), states_from_topology(m.spec()));
  // Two stages: the gas generator's and the starter's; thrust, nozzle and Isp per thrust chamber.
  EXPECT_TRUE(has_unknown_with_prefix(m, "turbine.gg."));
  EXPECT_TRUE(has_unknown_with_prefix(m, "turbine.starter."));
  for (const char* v : {"cc_a.thrust_N", "cc_b.thrust_N", "cc_a.exit_mach", "cc_b.exit_mach"})
    EXPECT_GE(m.find_unknown(v), 0) << v;
  EXPECT_LT(m.find_unknown("gg.thrust_N"), 0);
  // Each chamber added is the reference's chamber: the same unknowns per chamber, so the twin
  // has the reference's count plus one thrust chamber's and its four extra feed elements'.
  const auto& ref = lpesim::testing::reference_model();
  int per_tc = 0;
  for (auto& v : m.unknowns()) per_tc += v.name.rfind("cc_b.", 0) == 0;
  int per_extra_elements = 0;
  for (auto& v : m.unknowns())
    for (const char* e : {"cc_b_ox_line.", "cc_b_ox_inj.", "cc_b_fu_line.", "jacket_b.", "cc_b_fu_inj."})
      per_extra_elements += v.name.rfind(e, 0) == 0;
  const int extra_nodes = 3;  // cc_b_ox_inj_in, jacket_b_in, cc_b_fu_inj_in
  EXPECT_EQ(m.n_unknowns(), ref.n_unknowns() + per_tc + per_extra_elements + extra_nodes);
}

TEST(TwinChamberEngine, HistoryNamesEachChamberAndKeepsThePumpColumns) {
  std::vector<std::string> cols;
  for (auto& c : twin_chamber().history_columns()) cols.push_back(c.name);
  for (const char* c : {"omega_rad_s", "p_cc_a_Pa", "p_cc_b_Pa", "p_gg_Pa", "mdot_ox_cc_b_kg_s", "thrust_cc_a_N",
                        "thrust_cc_b_N", "mdot_ox_pump_kg_s", "p_fu_pump_out_Pa", "power_turbine_W"})
    EXPECT_NE(std::find(cols.begin(), cols.end(), c), cols.end()) << c;
  EXPECT_EQ(std::find(cols.begin(), cols.end(), "thrust_N"), cols.end());  // ambiguous with two chambers
  std::vector<std::string> sorted = cols;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "a column name repeats";
}

TEST(TwinChamberEngine, DesignPointIsASteadyState) {
  const auto& m = twin_chamber();
  std::string worst;
  EXPECT_LT(max_design_residual(m, &worst), 1e-9) << worst;
  const auto x = m.design_unknowns();
  const double P_t = x[m.find_unknown("turbine.power_W")];
  EXPECT_NEAR(P_t, x[m.find_unknown("ox_pump.power_W")] + x[m.find_unknown("fu_pump.power_W")], 1e-6 * P_t);
}

TEST(TwinChamberEngine, StartsFromRestAndReachesItsDesignPoint) {
  const auto& m = twin_chamber();
  const auto& h = twin_chamber_run();
  ASSERT_GT(h.rows(), 10);
  EXPECT_DOUBLE_EQ(h.at(0, "omega_rad_s"), m.spec().shaft.initial_speed_rad_s);
  EXPECT_DOUBLE_EQ(h.at(0, "p_cc_a_Pa"), 101325.0);
  EXPECT_DOUBLE_EQ(h.at(0, "p_cc_b_Pa"), 101325.0);
  const double rel = 0.005;
  expect_within(h, "omega_rad_s", m.spec().shaft.design_speed_rad_s, rel);
  expect_within(h, "p_cc_a_Pa", 7.0e6, rel);
  expect_within(h, "p_cc_b_Pa", 6.6e6, rel);
  expect_within(h, "p_gg_Pa", 4.0e6, rel);
  expect_within(h, "mdot_ox_cc_a_kg_s", 77.0, rel);
  expect_within(h, "mdot_fu_cc_a_kg_s", 19.0, rel);
  expect_within(h, "mdot_ox_cc_b_kg_s", 59.0, rel);
  expect_within(h, "mdot_fu_cc_b_kg_s", 15.0, rel);
  expect_within(h, "mdot_ox_gg_kg_s", 0.828, rel);
  expect_within(h, "mdot_fu_gg_kg_s", 2.760, rel);
  expect_within(h, "thrust_cc_a_N", design_thrust(m, "cc_a"), rel);
  expect_within(h, "thrust_cc_b_N", design_thrust(m, "cc_b"), rel);
  // Mass conservation at the manifolds, steady at the end: each pump's flow splits into the two
  // chambers and the gas generator (not imposed as such: the pumps sit upstream of filled lines).
  const int last = h.rows() - 1;
  const double ox = h.at(last, "mdot_ox_cc_a_kg_s") + h.at(last, "mdot_ox_cc_b_kg_s") + h.at(last, "mdot_ox_gg_kg_s");
  const double fu = h.at(last, "mdot_fu_cc_a_kg_s") + h.at(last, "mdot_fu_cc_b_kg_s") + h.at(last, "mdot_fu_gg_kg_s");
  EXPECT_NEAR(h.at(last, "mdot_ox_pump_kg_s"), ox, 1e-3 * ox);
  EXPECT_NEAR(h.at(last, "mdot_fu_pump_kg_s"), fu, 1e-3 * fu);
}

// ---------------- the echo of each new engine reads back to it ----------------

TEST(NewEngines, EchoReadsBackToTheSameEngine) {
  for (const model::EngineModel* m : {&pressure_fed(), &twin_chamber()}) {
    const std::string dir = lpesim::testing::scratch_path("test-inputs");
    std::filesystem::create_directories(dir);
    const std::string p = dir + "/" + m->spec().name + "_echo.toml";
    std::ofstream(p) << model::echo_engine(m->spec());
    auto back = model::load_engine(p);
    EXPECT_EQ(back->spec().turbopump, m->spec().turbopump) << p;
    EXPECT_EQ(back->spec().turbine.gas_generators, m->spec().turbine.gas_generators) << p;
    EXPECT_EQ(back->spec().role, m->spec().role) << p;
    ASSERT_EQ(back->n_unknowns(), m->n_unknowns()) << p;
    ASSERT_EQ(back->n_states(), m->n_states()) << p;
    const auto xa = m->design_unknowns(), xb = back->design_unknowns();
    for (int i = 0; i < m->n_unknowns(); ++i)
      EXPECT_NEAR(xb[i], xa[i], 1e-12 * (std::abs(xa[i]) + 1e-300)) << m->unknowns()[i].name;
  }
}

// The fast path (prepared ops) was written for the reference engine's shape: on these two it
// must still be bit for bit the templated residual, through their start-ups and off them.
TEST(NewEngines, PreparedResidualsMatchTheTemplatedResidualThroughTheStartUp) {
  for (const model::EngineModel* mp : {&pressure_fed(), &twin_chamber()}) {
    const model::EngineModel& m = *mp;
    experiments::RunConfig cfg;
    cfg.t_end_s = 1.0;
    int checked = 0, bad = 0;
    std::string what;
    std::vector<model::Mode> modes_seen;
    cfg.observer = [&](long k, double t, const double* yp, const double* xp, const model::Mode& mode) {
      if (k % 200 != 0) return true;
      std::vector<double> y(yp, yp + m.n_states()), x(xp, xp + m.n_unknowns());
      bad += lpesim::testing::mismatches(m, y, x, mode, t, &what);
      for (int i = 0; i < m.n_unknowns(); ++i) x[i] += 1.5 * m.unknowns()[i].scale * std::sin(0.7 * i + k);
      bad += lpesim::testing::mismatches(m, y, x, mode, t, &what);
      ++checked;
      if (std::find(modes_seen.begin(), modes_seen.end(), mode) == modes_seen.end()) modes_seen.push_back(mode);
      return true;
    };
    experiments::History h;
    auto sum = experiments::run_euler(m, cfg, h);
    ASSERT_FALSE(sum.failed) << sum.failure_reason;
    EXPECT_GE(checked, 40) << m.spec().name;
    EXPECT_GE(modes_seen.size(), 4u) << m.spec().name;  // closed, filling, lit
    EXPECT_EQ(bad, 0) << m.spec().name << ": " << what;
  }
}

// ---------------- the propellant roles and the turbopump tables, misdeclared ----------------

TEST(PropellantRoles, AMissingRoleIsALocatedError) {
  const std::string t = replace(read_text("model/engines/re400.toml"), R"(fu = { density_kg_m3 = 830.0, role = "fuel" })",
                                R"(fu = { density_kg_m3 = 830.0 })");
  const std::string e = input_error(t, "model/engines/re400.toml");
  EXPECT_NE(e.find("re400.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("propellants.fu.role"), std::string::npos) << e;
  EXPECT_EQ(e.find("re400.toml:0:"), std::string::npos) << e;  // a line, not 0
}

TEST(PropellantRoles, TwoOxidizersAreALocatedErrorNamingBoth) {
  const std::string text = read_text("model/engines/re400.toml");
  const std::string t = replace(text, R"(role = "fuel")", R"(role = "oxidizer")");
  const std::string e = input_error(t, "model/engines/re400.toml");
  EXPECT_NE(e.find("propellants."), std::string::npos) << e;
  EXPECT_NE(e.find("a second oxidizer"), std::string::npos) << e;
  // The line of the first oxidizer is named, and the error is at the second one's line.
  int line_ox = 0, line_fu = 0, n = 0;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) {
    ++n;
    if (l.rfind("ox = {", 0) == 0) line_ox = n;
    if (l.rfind("fu = {", 0) == 0) line_fu = n;
  }
  ASSERT_GT(line_ox, 0);
  ASSERT_GT(line_fu, 0);
  // The error is at one declaration's line and names the other's (which is which is the order
  // in which toml++ visits the table's keys).
  const std::string at_ox = "re400.toml:" + std::to_string(line_ox) + ":", at_fu = "re400.toml:" + std::to_string(line_fu) + ":";
  const bool ox_second = e.find(at_ox) != std::string::npos && e.find("line " + std::to_string(line_fu)) != std::string::npos;
  const bool fu_second = e.find(at_fu) != std::string::npos && e.find("line " + std::to_string(line_ox)) != std::string::npos;
  EXPECT_TRUE(ox_second || fu_second) << e;
}

TEST(PropellantRoles, AnUnknownRoleListsTheAllowedOnes) {
  const std::string t = replace(read_text("model/engines/re400.toml"), R"(role = "fuel")", R"(role = "propellant")");
  const std::string e = input_error(t, "model/engines/re400.toml");
  EXPECT_NE(e.find("unknown role 'propellant' (oxidizer, fuel)"), std::string::npos) << e;
}

TEST(PropellantRoles, NoFuelAtAllIsALocatedError) {
  std::string t = read_text("model/engines/pressure_fed.toml");
  t = replace(t, "fu = { density_kg_m3 = 830.0, role = \"fuel\" }", "");
  const std::string e = input_error(t, "model/engines/pressure_fed.toml");
  EXPECT_NE(e.find("key 'propellants'"), std::string::npos) << e;
  EXPECT_NE(e.find("no propellant has role = \"fuel\""), std::string::npos) << e;
  EXPECT_EQ(e.find("pressure_fed.toml:0:"), std::string::npos) << e;
}

TEST(TurbopumpTables, HalfAGivenTurbopumpIsALocatedError) {
  const std::string text = read_text("model/engines/re400.toml");
  const size_t a = text.find("[starter]"), b = text.find("[turbopump]");
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  const std::string t = text.substr(0, a) + text.substr(b);
  const std::string e = input_error(t, "model/engines/re400.toml");
  EXPECT_NE(e.find("key 'starter'"), std::string::npos) << e;
  EXPECT_NE(e.find("go together"), std::string::npos) << e;
}

TEST(TurbopumpTables, APumpWithoutAShaftIsALocatedError) {
  std::string t = read_text("model/engines/pressure_fed.toml");
  t = replace(t, "name = \"ox_line\"\ntype = \"orifice\"", "name = \"ox_line\"\ntype = \"pump\"\nefficiency = 0.7");
  const std::string e = input_error(t, "model/engines/pressure_fed.toml");
  EXPECT_NE(e.find("pressure_fed.toml:"), std::string::npos) << e;
  EXPECT_NE(e.find("'element 'ox_line'.type': a pump needs a shaft"), std::string::npos) << e;
}
