// Bad input gets a clear message naming file, line and key, and exit code 2; the echo of an
// input reads back to the same engine.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "experiments/run.hpp"
#include "model/engine_input.hpp"
#include "model/engine_loader.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;

namespace {

std::string reference_text() {
  std::ifstream in(lpesim::testing::source_path("model/engines/re400.toml"));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Writes a variant of the reference input next to it (so the table path still resolves).
std::string variant(const std::string& name, const std::string& text) {
  std::string p = lpesim::testing::scratch_path("test-inputs");
  std::filesystem::create_directories(p);
  p += "/" + name + ".toml";
  std::string t = text;
  const std::string key = "combustion_table = \"../data/rp1_irfna.csv\"";
  auto pos = t.find(key);
  if (pos != std::string::npos)
    t.replace(pos, key.size(), "combustion_table = \"" + lpesim::testing::source_path("model/data/rp1_irfna.csv") + "\"");
  std::ofstream(p) << t;
  return p;
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  auto p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

int line_of(const std::string& text, const std::string& needle) {
  auto p = text.find(needle);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + p, '\n'));
}

std::string load_error(const std::string& path) {
  try {
    model::load_engine(path);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Input, UnknownKeyNamesFileLineAndKey) {
  std::string t = replace(reference_text(), "volume_m3 = 0.010", "volume_m3 = 0.010\nvolum_m3 = 3");
  std::string p = variant("typo", t);
  std::string e = load_error(p);
  EXPECT_NE(e.find(p + ":" + std::to_string(line_of(t, "volum_m3"))), std::string::npos) << e;
  EXPECT_NE(e.find("volum_m3"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
}

TEST(Input, WrongTypeAndOutOfRangeValuesAreNamed) {
  std::string t = replace(reference_text(), "inertia_kg_m2 = 0.5", "inertia_kg_m2 = \"heavy\"");
  std::string e = load_error(variant("type", t));
  EXPECT_NE(e.find(":" + std::to_string(line_of(t, "inertia_kg_m2")) + ": key 'turbopump.inertia_kg_m2': expected a number"), std::string::npos) << e;
  t = replace(reference_text(), "density_kg_m3 = 1550.0", "density_kg_m3 = -5.0");
  e = load_error(variant("range", t));
  EXPECT_NE(e.find("propellants.ox.density_kg_m3"), std::string::npos) << e;
}

TEST(Input, SyntaxErrorAndMissingReferencesAreInputErrors) {
  std::string e = load_error(variant("syntax", replace(reference_text(), "[turbine]", "[turbine")));
  EXPECT_NE(e.find("syntax.toml:"), std::string::npos) << e;
  e = load_error(variant("meter", replace(reference_text(), "metering = \"sv8_meter\"", "metering = \"nowhere\"")));
  EXPECT_NE(e.find("nowhere"), std::string::npos) << e;
  e = load_error(variant("design", replace(reference_text(), "cv11_in = 8.5e6, ", "")));
  EXPECT_NE(e.find("cv11_in"), std::string::npos) << e;
  EXPECT_NE(load_error("/nonexistent/engine.toml").find("/nonexistent/engine.toml"), std::string::npos);
}

TEST(Input, RunCommandExitsWith2OnBadInputAndBadOptions) {
  std::ostringstream out, err;
  experiments::RunRequest r;
  r.engine_file = variant("syntax2", replace(reference_text(), "[turbine]", "[turbine"));
  r.out_dir = lpesim::testing::scratch_path("test-out/bad");
  EXPECT_EQ(experiments::run_command(r, out, err), 2);
  EXPECT_NE(err.str().find("bad input"), std::string::npos);
  r.engine_file = lpesim::testing::source_path("model/engines/re400.toml");
  r.cli_options = {{"no_such_option", "1"}};
  EXPECT_EQ(experiments::run_command(r, out, err), 2);
  EXPECT_NE(err.str().find("no_such_option"), std::string::npos) << err.str();
  r.cli_options.clear();
  r.solver = "no-such-solver";
  EXPECT_EQ(experiments::run_command(r, out, err), 2);
  // A bad value of a known option (here out of range, for an algebraic and the DAE back end) is
  // found before the run writes anything: no echo, no summary, and the key is named.
  for (const char* solver : {"newton", "ida"}) {
    std::filesystem::remove_all(r.out_dir);
    std::ostringstream e2;
    r.solver = solver;
    r.cli_options = {{solver == std::string("ida") ? "rtol" : "tolerance", "-1"}};
    EXPECT_EQ(experiments::run_command(r, out, e2), 2) << solver;
    EXPECT_NE(e2.str().find(solver == std::string("ida") ? "'rtol'" : "'tolerance'"), std::string::npos) << e2.str();
    EXPECT_FALSE(std::filesystem::exists(r.out_dir + "/input_echo.toml")) << solver;
    EXPECT_FALSE(std::filesystem::exists(r.out_dir + "/summary.json")) << solver;
  }
  r.solver = "newton";
  r.cli_options = {{"max_iteration", "3"}};  // a typo: the nearest known name is offered
  std::ostringstream e3;
  EXPECT_EQ(experiments::run_command(r, out, e3), 2);
  EXPECT_NE(e3.str().find("did you mean 'max_iterations'?"), std::string::npos) << e3.str();
}

// --engine-index picks an engine of a Monte Carlo population: without a scenario, or with one
// that has no [monte_carlo], it was silently ignored and the nominal engine ran.
TEST(Input, EngineIndexNeedsAMonteCarloScenario) {
  experiments::RunRequest r;
  r.engine_file = lpesim::testing::source_path("model/engines/re400.toml");
  r.out_dir = lpesim::testing::scratch_path("test-out/engine-index");
  r.progress = false;
  r.engine_index = 3;
  std::ostringstream out, err;
  EXPECT_EQ(experiments::run_command(r, out, err), 2);
  EXPECT_NE(err.str().find("--engine-index 3 picks an engine of a Monte Carlo scenario: it needs --scenario FILE"),
            std::string::npos) << err.str();
  r.scenario_file = lpesim::testing::source_path("experiments/scenarios/nominal.toml");
  std::ostringstream err2;
  EXPECT_EQ(experiments::run_command(r, out, err2), 2);
  EXPECT_NE(err2.str().find("scenario 'nominal' has no [monte_carlo] population"), std::string::npos) << err2.str();
  r.scenario_file = lpesim::testing::source_path("experiments/scenarios/monte_carlo.toml");
  r.t_end_s = 0.01;
  std::ostringstream err3;
  EXPECT_EQ(experiments::run_command(r, out, err3), 0) << err3.str();
}

// What only the Euler loop reads (--dt, --guess, --events) was silently ignored by IDA, and --dt
// by the adaptive integrator; it is refused, before anything is written.
TEST(Input, EulerOnlyOptionsAreRefusedWhereTheyWouldBeIgnored) {
  struct Case {
    const char* solver;
    const char* integrator;
    double dt;
    const char* guess;
    const char* events;
    const char* says;
  };
  for (const Case& c : {Case{"ida", "euler", 1e-4, "auto", "locate", "--dt is the Euler step; 'ida' chooses its own steps"},
                        Case{"ida", "euler", 0, "cold", "locate", "--guess is the Euler step's initial guess"},
                        Case{"ida", "euler", 0, "auto", "step", "--events is the Euler loop's"},
                        Case{"nested", "adaptive", 1e-4, "auto", "locate", "the adaptive integrator chooses its own steps"}}) {
    experiments::RunRequest r;
    r.engine_file = lpesim::testing::source_path("model/engines/re400.toml");
    r.out_dir = lpesim::testing::scratch_path("test-out/euler-only");
    std::filesystem::remove_all(r.out_dir);
    r.progress = false;
    r.solver = c.solver;
    r.integrator = c.integrator;
    r.dt_s = c.dt;
    r.guess = c.guess;
    r.events = c.events;
    std::ostringstream out, err;
    EXPECT_EQ(experiments::run_command(r, out, err), 2) << c.says;
    EXPECT_NE(err.str().find(c.says), std::string::npos) << err.str();
    EXPECT_FALSE(std::filesystem::exists(r.out_dir + "/input_echo.toml")) << c.says;
  }
}

TEST(Input, EchoReadsBackToTheSameEngine) {
  const auto& m = lpesim::testing::reference_model();
  std::string p = variant("echo", model::echo_engine(m.spec()));
  auto back = model::load_engine(p);
  ASSERT_EQ(back->n_unknowns(), m.n_unknowns());
  for (size_t i = 0; i < m.spec().elements.size(); ++i)
    EXPECT_DOUBLE_EQ(back->spec().elements[i].a_m2, m.spec().elements[i].a_m2) << m.spec().elements[i].name;
  EXPECT_DOUBLE_EQ(back->spec().chambers[1].corr_T, m.spec().chambers[1].corr_T);
  EXPECT_DOUBLE_EQ(back->spec().chambers[0].area_ratio, m.spec().chambers[0].area_ratio);
}

TEST(Run, WritesHistorySummaryAndEcho) {
  std::ostringstream out, err;
  experiments::RunRequest r;
  r.engine_file = lpesim::testing::source_path("model/engines/re400.toml");
  r.out_dir = lpesim::testing::scratch_path("test-out/short");
  r.t_end_s = 0.05;
  r.progress = false;
  ASSERT_EQ(experiments::run_command(r, out, err), 0) << err.str();
  std::ifstream h(r.out_dir + "/history.csv");
  std::string header;
  std::getline(h, header);
  for (const char* c : {"t_s", "omega_rad_s", "p_cc_Pa", "p_gg_Pa", "mdot_ox_cc_kg_s", "mdot_fu_cc_kg_s",
                        "mdot_ox_gg_kg_s", "mdot_fu_gg_kg_s", "mdot_ox_pump_kg_s", "mdot_fu_pump_kg_s",
                        "p_ox_pump_out_Pa", "p_fu_pump_out_Pa", "power_turbine_W", "power_ox_pump_W",
                        "power_fu_pump_W", "thrust_N"})
    EXPECT_NE(header.find(c), std::string::npos) << c;
  int rows = 0;
  for (std::string l; std::getline(h, l);) ++rows;
  EXPECT_EQ(rows, 51);  // 0 .. 50 ms at the default 1 ms output interval
  std::ifstream s(r.out_dir + "/summary.json");
  std::stringstream ss;
  ss << s.rdbuf();
  for (const char* k : {"\"solver\": \"nested\"", "\"converged\": true", "\"steps\"", "\"nonlinear_iterations\"",
                        "\"residual_evaluations\"", "\"jacobian_evaluations\"", "\"failed_steps\": 0",
                        "\"max_scaled_residual\"", "\"wall_time_s\"", "\"n_unknowns\": 180", "\"n_states\"",
                        "\"failure\": null"})
    EXPECT_NE(ss.str().find(k), std::string::npos) << k;
  EXPECT_TRUE(std::filesystem::exists(r.out_dir + "/input_echo.toml"));
}
