// Study scenarios: every committed scenario file applies to the reference engine; a steady
// start is steady; an area step changes nothing before it and moves the engine the way the
// physics says after it; the Monte Carlo scatter is reproducible; bad files are located errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>

#include "engine_fixture.hpp"
#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/run.hpp"
#include "experiments/scenario.hpp"

using namespace lpesim;
using namespace lpesim::experiments;
using lpesim::testing::source_path;

namespace {

const std::string kEngine = source_path("model/engines/re400.toml");

std::string write_temp(const std::string& name, const std::string& text) {
  auto dir = std::filesystem::temp_directory_path() / "lpesim_scenario_test";
  std::filesystem::create_directories(dir);
  std::string p = (dir / name).string();
  std::ofstream(p) << text;
  return p;
}

std::string error_of(const std::string& text) {
  try {
    Scenario s = read_scenario(write_temp("bad.toml", text));
    prepare_scenario_run(kEngine, s, 0);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

History run(const Scenario& s, int engine, double t_end_after_start, double dt = 1e-4) {
  ScenarioRun sr = prepare_scenario_run(kEngine, s, engine);
  RunConfig cfg;
  cfg.solver = "nested";
  cfg.dt_s = dt;
  sr.start(cfg);
  cfg.t_end_s = sr.t_start_s + t_end_after_start;
  History h;
  RunSummary sum = run_euler(*sr.model, cfg, h);
  EXPECT_TRUE(sum.converged) << sum.failure_reason;
  return h;
}

// Calls f on every committed scenario (on the reference engine) and every engine file's
// start-up: its name, its prepared run and a nested Euler configuration of that run.
void for_every_scenario_and_startup(const std::function<void(const std::string&, ScenarioRun&, RunConfig&)>& f) {
  std::vector<std::pair<std::string, std::filesystem::path>> runs;  // engine file, scenario ("": start-up)
  for (auto& e : std::filesystem::directory_iterator(source_path("experiments/scenarios")))
    if (e.path().extension() == ".toml") runs.emplace_back(kEngine, e.path());
  for (auto& e : std::filesystem::directory_iterator(source_path("model/engines")))
    if (e.path().extension() == ".toml") runs.emplace_back(e.path().string(), "");
  ASSERT_GE(runs.size(), 15u);
  for (const auto& [engine, scenario] : runs) {
    const Scenario s = scenario.empty() ? Scenario{} : read_scenario(scenario.string());
    ScenarioRun sr = prepare_scenario_run(engine, s, 0);
    RunConfig cfg;
    cfg.solver = "nested";
    sr.start(cfg);
    f((scenario.empty() ? std::filesystem::path(engine) : scenario).filename().string(), sr, cfg);
  }
}

}  // namespace

TEST(Scenario, EveryCommittedScenarioAppliesToTheReferenceEngine) {
  int n = 0;
  for (auto& e : std::filesystem::directory_iterator(source_path("experiments/scenarios"))) {
    if (e.path().extension() != ".toml") continue;
    Scenario s = read_scenario(e.path().string());
    EXPECT_NO_THROW(prepare_scenario_run(kEngine, s, 0)) << e.path();
    ++n;
  }
  EXPECT_GE(n, 6);  // nominal, shutdown, four regulator steps, cold guesses, dt sweep, Monte Carlo
}

// The model's bounds are a box that must hold every root its equations have: a back end that
// honours bounds (every global adapter, solvers/backends/scaled_system.hpp) cannot reach a root
// outside them. Nested clamps only the unknowns its loops iterate on and assigns the rest by
// closed forms, unclamped, so its solution at every step of every committed scenario and engine
// start-up is checked against the box. (The shutdown's gas-generator O/F, -0.15 at 2.1 s, the
// chamber's O/F before its fuel arrives, 1.3e6, and a closed valve's drop were outside an
// earlier box: newton and broyden then failed the shutdown.)
TEST(Scenario, EveryRootOfEveryScenarioLiesInsideTheModelBounds) {
  for_every_scenario_and_startup([](const std::string& name, ScenarioRun& sr, RunConfig& cfg) {
    const std::vector<model::Variable>& v = sr.model->unknowns();
    int outside = 0;
    std::string first;
    cfg.observer = [&](long, double t, const double*, const double* x, const model::Mode&) {
      for (size_t j = 0; j < v.size(); ++j)
        if (!(x[j] >= v[j].lower && x[j] <= v[j].upper) && outside++ == 0)
          first = v[j].name + " = " + std::to_string(x[j]) + " at t = " + std::to_string(t) + " s, bounds [" +
                  std::to_string(v[j].lower) + ", " + std::to_string(v[j].upper) + "]";
      return true;
    };
    History h;
    RunSummary sum = run_euler(*sr.model, cfg, h);
    EXPECT_TRUE(sum.converged) << name << ": " << sum.failure_reason;
    EXPECT_EQ(outside, 0) << name << ": " << outside << " values outside their bounds, first " << first;
  });
}

// Nested's final check skips the rows its plan proves exactly zero (a definition assigned by
// its own closed form after every unknown it reads: nested_solver.cpp, prove_exact_rows);
// verify_exact_rows evaluates them too and fails the step if one is not exactly 0.0. Every
// committed scenario and engine start-up, every step.
TEST(Scenario, EveryRowNestedSkipsIsExactlyZeroInEveryScenario) {
  for_every_scenario_and_startup([](const std::string& name, ScenarioRun& sr, RunConfig& cfg) {
    cfg.options.set("verify_exact_rows", "true");
    History h;
    RunSummary sum = run_euler(*sr.model, cfg, h);
    EXPECT_TRUE(sum.converged) << name << ": " << sum.failure_reason;
  });
}

// The Jacobians keep the rows whose partials hold while the mode does (EngineStepSystem,
// EngineModel::constant_partials). Along every committed scenario and engine start-up, one
// system follows the run (its mode changing in place, as the integrators' does) and its
// Jacobians equal the reference evaluation every 50th step.
TEST(Scenario, EveryKeptPartialHoldsAlongEveryScenario) {
  for_every_scenario_and_startup([](const std::string& name, ScenarioRun& sr, RunConfig& cfg) {
    const model::EngineModel& m = *sr.model;
    experiments::EngineStepSystem sys(m);
    std::vector<double> delayed(m.delay_sources().size(), 0.0);
    const auto& sp = sys.sparsity();
    const auto& spy = sys.state_sparsity();
    std::vector<double> J(sp.nnz()), Jr(sp.nnz()), Jy(spy.nnz()), Jyr(spy.nnz());
    int checked = 0, bad = 0;
    std::string first;
    cfg.observer = [&](long step, double t, const double* y, const double* x, const model::Mode& mode) {
      if (step % 50 != 0) return true;
      sys.set_step(y, t, &mode, delayed.data());
      sys.jacobian(x, J.data());
      sys.jacobian_reference(x, Jr.data());
      sys.state_jacobian(x, Jy.data());
      sys.state_jacobian_reference(x, Jyr.data());
      for (int k = 0; k < sp.nnz(); ++k)
        if (!(J[k] == Jr[k]) && bad++ == 0) first = "unknowns' entry " + std::to_string(k) + " at t = " + std::to_string(t);
      for (int k = 0; k < spy.nnz(); ++k)
        if (!(Jy[k] == Jyr[k]) && bad++ == 0) first = "states' entry " + std::to_string(k) + " at t = " + std::to_string(t);
      ++checked;
      return true;
    };
    History h;
    RunSummary sum = run_euler(m, cfg, h);
    EXPECT_TRUE(sum.converged) << name << ": " << sum.failure_reason;
    EXPECT_GE(checked, 10) << name;
    EXPECT_EQ(bad, 0) << name << ": first " << first;
  });
}

TEST(Scenario, SteadyStartStaysAtTheDesignPoint) {
  // No event: the engine sized to its design point must stay there under the Euler loop (the
  // sizing, the design unknowns at the design time and the loop's start agree).
  Scenario s = read_scenario(write_temp("steady.toml", "name = \"steady\"\nstart = \"steady\"\nduration_s = 0.2\n"));
  History h = run(s, 0, 0.2);
  const auto& spec = lpesim::testing::reference_model().spec();
  const int last = h.rows() - 1;
  EXPECT_NEAR(h.at(last, "p_cc_Pa") / spec.design_chamber_pressure.at("cc"), 1.0, 1e-6);
  EXPECT_NEAR(h.at(last, "omega_rad_s") / spec.shaft.design_speed_rad_s, 1.0, 1e-6);
}

TEST(Scenario, AreaStepChangesNothingBeforeItAndRaisesTheSpeedAfterIt) {
  Scenario plain = read_scenario(write_temp("plain.toml", "name = \"plain\"\nstart = \"steady\"\nduration_s = 0.5\n"));
  Scenario step = read_scenario(source_path("experiments/scenarios/regulator_plus10.toml"));
  History a = run(plain, 0, 0.5), b = run(step, 0, 0.5);
  ASSERT_EQ(a.rows(), b.rows());
  // Before the step (0.1 s after the start) the enlarged area at the reduced opening is the
  // same effective area: identical to rounding.
  const double t0 = a.at(0, "t_s");
  for (int r = 0; r < a.rows() && a.at(r, "t_s") < t0 + 0.1; ++r)
    EXPECT_NEAR(a.at(r, "omega_rad_s"), b.at(r, "omega_rad_s"), 1e-9 * 1500) << r;
  // After it: more oxidizer to the fuel-rich gas generator, hotter gas, more turbine power.
  const int last = a.rows() - 1;
  EXPECT_GT(b.at(last, "p_gg_Pa"), a.at(last, "p_gg_Pa") * 1.001);
  EXPECT_GT(b.at(last, "omega_rad_s"), a.at(last, "omega_rad_s") * 1.001);
}

TEST(Scenario, MonteCarloEnginesAreReproducibleAndDistinct) {
  Scenario s = read_scenario(source_path("experiments/scenarios/monte_carlo.toml"));
  ASSERT_GT(s.mc_engines, 1);
  auto inertia = [&](int i) { return prepare_scenario_run(kEngine, s, i).model->spec().shaft.inertia_kg_m2; };
  const double nominal = lpesim::testing::reference_model().spec().shaft.inertia_kg_m2;
  EXPECT_EQ(inertia(0), inertia(0));
  EXPECT_NE(inertia(0), inertia(1));
  for (int i = 0; i < s.mc_engines; ++i)  // truncated at 3 sigma
    EXPECT_LE(std::abs(inertia(i) / nominal - 1.0), 3.0 * s.mc_scatter_percent / 100.0 + 1e-12) << i;
  // `engines` is a study's default count, not a limit (lpesim study --engines N goes beyond it).
  EXPECT_NE(inertia(s.mc_engines), inertia(0));
  EXPECT_THROW(prepare_scenario_run(kEngine, s, -1), model::InputError);
}

TEST(Scenario, BadFilesAreLocatedErrors) {
  std::string e = error_of("name = \"x\"\nstrat = \"steady\"\n");
  EXPECT_NE(e.find("bad.toml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'start'"), std::string::npos) << e;
  EXPECT_NE(e.find("allowed here"), std::string::npos) << e;
  e = error_of("name = \"x\"\nstart = \"warm\"\n");
  EXPECT_NE(e.find("bad.toml:2: key 'start'"), std::string::npos) << e;
  e = error_of("name = \"x\"\nduration_s = \"long\"\n");
  EXPECT_NE(e.find("key 'duration_s': expected a number"), std::string::npos) << e;
  e = error_of("name = \"x\"\nduration_s = -1.0\n");
  EXPECT_NE(e.find("outside"), std::string::npos) << e;
  e = error_of("name = \"x\"\nstart = \"steady\"\n[[area_step]]\nelement = \"cc_ox_line\"\nt_s = 0.1\nfactor = 1.1\n");
  EXPECT_NE(e.find("'cc_ox_line' is not a valve"), std::string::npos) << e;
  e = error_of("name = \"x\"\n[[area_step]]\nelement = \"rv\"\nt_s = 0.1\nfactor = 1.1\n");
  EXPECT_NE(e.find("set start = \"steady\""), std::string::npos) << e;
  e = error_of("name = \"x\"\n[[valve]]\nelement = \"nope\"\nopening = [[0.0, 1.0]]\n");
  EXPECT_NE(e.find("'nope' is not an element"), std::string::npos) << e;
  e = error_of("name = \"x\"\n[[valve]]\nelement = \"cv11\"\nopening = [[0.0, 1.5]]\n");
  EXPECT_NE(e.find("bad.toml:4"), std::string::npos) << e;
  e = error_of("name = \"x\"\n[monte_carlo]\nengines = 3\nscatter = 1.0\n");
  EXPECT_NE(e.find("did you mean 'scatter_percent'"), std::string::npos) << e;
}

TEST(Scenario, RunCommandRejectsABadScenarioWithExitCode2) {
  RunRequest req;
  req.engine_file = kEngine;
  req.scenario_file = write_temp("bad2.toml", "name = \"x\"\nstart = 3\n");
  req.out_dir = (std::filesystem::temp_directory_path() / "lpesim_scenario_test" / "out").string();
  req.progress = false;
  std::ostringstream out, err;
  EXPECT_EQ(run_command(req, out, err), 2);
  EXPECT_NE(err.str().find("bad2.toml:2"), std::string::npos) << err.str();
}

TEST(Scenario, ColdGuessesStartEveryStepFromRest) {
  // Full-step Newton from the rest guess at every step of the first 20 ms: it needs more
  // iterations than from the previous step's solution, and reaches the same states.
  Scenario s = read_scenario(source_path("experiments/scenarios/nominal.toml"));
  ScenarioRun sr = prepare_scenario_run(kEngine, s, 0);
  auto go = [&](const std::string& guess, long& iters) {
    RunConfig cfg;
    cfg.solver = "newton";
    cfg.options.set("line_search", "none");
    cfg.dt_s = 1e-4;
    cfg.t_end_s = 0.02;
    cfg.guess = guess;
    History h;
    RunSummary r = run_euler(*sr.model, cfg, h);
    EXPECT_TRUE(r.converged) << guess << ": " << r.failure_reason;
    iters = r.nonlinear_iterations;
    return h.at(h.rows() - 1, "omega_rad_s");
  };
  long cold = 0, warm = 0;
  double wc = go("cold", cold), ww = go("previous", warm);
  EXPECT_GT(cold, warm);
  EXPECT_NEAR(wc, ww, 1e-6 * ww);
}

TEST(Scenario, TwoRunsOfTheSameInputWriteByteIdenticalHistories) {
  // Determinism: the results of a run are a function of its input; times live in summary.json
  // only (wall_time_s), never in history.csv.
  auto once = [&](const std::string& name) {
    RunRequest req;
    req.engine_file = kEngine;
    req.scenario_file = source_path("experiments/scenarios/regulator_plus10.toml");
    req.out_dir = (std::filesystem::temp_directory_path() / "lpesim_scenario_test" / name).string();
    req.progress = false;
    std::ostringstream out, err;
    EXPECT_EQ(run_command(req, out, err), 0) << err.str();
    std::ifstream in(req.out_dir + "/history.csv", std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string a = once("det_a"), b = once("det_b");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, b);
}
