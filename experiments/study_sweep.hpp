#pragma once
// The sweep of `lpesim study`: which configurations each back end is tried in
// (experiments/study/sweep.toml; its comments say how the stages use it).
#include <map>
#include <string>
#include <vector>

#include "experiments/number_text.hpp"  // short_number, for the sweep's labels

namespace lpesim::experiments {

// One way of running a back end: its options, the Euler loop's guess and step.
struct StudyConfig {
  std::string solver;
  std::map<std::string, std::string> options;
  std::string guess = "auto";
  double dt_s = 0;  // 0: the scenario's or engine's
  // The time integrator (lpesim run --integrator): "euler", or "adaptive" with its --rtol
  // (empty: its default); an adaptive method is named BACKEND+adaptive ("nested+adaptive").
  std::string integrator = "euler", rtol;
  std::string pair = "bs32";  // the adaptive integrator's pair (lpesim run --rk-pair)
  std::string backend() const { return integrator == "euler" ? solver : solver.substr(0, solver.find('+')); }
  // A name that is also the command-line fragment that reruns it with `lpesim run`.
  std::string label() const;
  std::vector<std::string> args() const;  // the same, as separate arguments
  bool operator==(const StudyConfig& o) const {
    return solver == o.solver && options == o.options && guess == o.guess && dt_s == o.dt_s &&
           integrator == o.integrator && rtol == o.rtol && pair == o.pair;
  }
};

struct SolverSweep {
  std::string name;
  bool quick = false;
  std::vector<std::map<std::string, std::string>> options;
  std::vector<std::string> guesses;
  std::vector<double> dts;
  int quick_options = 1, quick_guesses = 1;
  std::vector<std::string> rtol_sweep;  // a DAE back end's or an adaptive method's work-precision settings
  std::string integrator = "euler";     // "adaptive": name is BACKEND+adaptive, or BACKEND+PAIR
  std::string pair = "bs32";            // the adaptive integrator's pair (key `pair`)
  std::string backend() const { return integrator == "euler" ? name : name.substr(0, name.find('+')); }
  // Every combination (the first is the back end as shipped); quick: the reduced set.
  std::vector<StudyConfig> configs(bool quick_mode) const;
};

struct SweepFile {
  std::string path;
  double max_wall_s = 60, quick_max_wall_s = 15;
  int repeats = 3;
  StudyConfig reference;
  std::vector<SolverSweep> solvers;
};

// Throws model::InputError naming file, line and key.
SweepFile read_sweep(const std::string& path);

}  // namespace lpesim::experiments
