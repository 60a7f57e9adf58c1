#pragma once
// A study scenario: what happens to an engine, read from an editable TOML file
// (experiments/scenarios/*.toml), and how one run of it is set up. A scenario names elements
// of the engine file it is applied to (a valve to close, a valve whose area steps), never a
// fixed engine: the same file applies to any engine that has those elements.
//
//   name, description          what the study tables call it
//   start = "rest" | "steady"  from rest at t = 0 (the start-up), or from the design point at
//                              the design time of the unmodified engine (model::design_time)
//   duration_s                 simulated time after the start
//   dt_s                       the Euler step (0: the engine file's)
//   dt_sweep_s = [...]         work-precision settings: one run per step size
//   guess                      the Euler loop's guess for every back end ("" = each back end's
//                              default; "cold": every step from the rest guess)
//   quick                      part of `lpesim study --quick`
//   [[valve]] element, opening = [[t_s, opening], ...]   replaces a valve's opening schedule;
//                              times relative to the start
//   [[area_step]] element, t_s, factor, ramp_s           a valve's effective area multiplied by
//                              factor from t_s (relative), ramped linearly over ramp_s
//   [monte_carlo] engines, seed, scatter_percent, quick_engines    engines whose pump
//                              coefficients (A, B, C), orifice and valve areas, shaft inertia and
//                              chamber L* are each scattered by a normal factor 1 + s N(0,1)
//                              (s = scatter_percent / 100, truncated at 3 s), after sizing
//   [solver_options.NAME] KEY = "VALUE"                   back-end options this scenario needs
//                              (e.g. nested predict = "false" for cold guesses)
//   [engine] smoothing_scale, scaling                      the engine file's formulation options
//                              of the same names (engine_spec.hpp), set after sizing
// Every error names the file, the line and the key (model::InputError).
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "model/engine_model.hpp"

namespace lpesim::experiments {

struct Scenario {
  std::string name, description, path;
  bool steady_start = false;
  double duration_s = 5.0, dt_s = 0.0;
  std::vector<double> dt_sweep_s;
  std::string guess;
  bool quick = false;
  struct Valve {
    std::string element;
    std::vector<std::pair<double, double>> opening;  // (t relative to the start, opening)
  };
  struct AreaStep {
    std::string element;
    double t_s = 0, factor = 1, ramp_s = 0;
  };
  std::vector<Valve> valves;
  std::vector<AreaStep> area_steps;
  int mc_engines = 0, mc_quick_engines = 0;  // 0: not a Monte Carlo scenario
  std::uint64_t mc_seed = 1;
  double mc_scatter_percent = 0;
  std::map<std::string, std::map<std::string, std::string>> solver_options;
  // [engine]: 0 / "" leave the engine file's value.
  double smoothing_scale = 0;
  std::string scaling;
};

Scenario read_scenario(const std::string& path);

// The scenario files (*.toml) of a folder, sorted by path; throws model::InputError if the
// folder cannot be listed.
std::vector<std::string> scenario_files(const std::string& dir);

// One run of a scenario: the (patched, perhaps scattered) model and where it starts.
struct RunConfig;  // euler_run.hpp

struct ScenarioRun {
  std::unique_ptr<model::EngineModel> model;
  double t_start_s = 0, t_end_s = 0;
  std::vector<double> y0, x0;  // empty: the model's rest state and guess
  // Where the run starts and ends, into cfg (t_start_s, t_end_s, y0, x0; the rest of cfg as it
  // was): copying y0 and x0, or, from an rvalue, moving them.
  void start(RunConfig& cfg) const&;
  void start(RunConfig& cfg) &&;
};

// engine_index: which engine of a Monte Carlo scenario (0 .. mc_engines-1); ignored otherwise.
// Throws model::InputError (an element the scenario names is not a valve of this engine...).
ScenarioRun prepare_scenario_run(const std::string& engine_file, const Scenario& s, int engine_index);

// An engine file read and sized once (model::load_engine up to its after-sizing patch), for
// many runs: the Monte Carlo at scale applies each engine's scatter to a copy. The same model
// as prepare_scenario_run(engine_file, ...) builds, number for number.
struct SizedEngine {
  std::string path;
  model::EngineSpec spec;
  model::CombustionTable table;
};
SizedEngine read_sized_engine(const std::string& engine_file);
ScenarioRun prepare_scenario_run(const SizedEngine& engine, const Scenario& s, int engine_index);

}  // namespace lpesim::experiments
