#pragma once
// `lpesim run`: load the engine, echo the input, run the chosen back end, write
// history.csv, summary.json and input_echo.toml into the output folder. Returns the exit code.
#include <map>
#include <ostream>
#include <string>

namespace lpesim::experiments {

struct RunRequest {
  std::string engine_file, solver = "nested", out_dir = "results/run";
  double dt_s = 0, t_end_s = 0, output_interval_s = 0;  // 0: from the input file
  double max_wall_s = 0;                                // 0: no limit
  std::string guess = "auto";                           // initial guess of each Euler step
  std::string events = "locate";                        // Euler: events located inside a step, or "step"
  // The time integrator of the algebraic back ends: "euler" (the paper's fixed step) or
  // "adaptive" (adaptive_run.hpp: embedded RK pair `rk_pair`, tolerances rtol and atol, atol
  // relative to each state's scale; 0: the defaults of AdaptiveOptions).
  std::string integrator = "euler", rk_pair = "bs32";
  double rtol = 0, atol = 0;
  std::map<std::string, std::string> cli_options;       // override [solver.NAME] of the file
  // A study scenario applied to the engine (scenario.hpp): its start, duration, patches and
  // options; engine_index picks the engine of a Monte Carlo scenario. Command-line values win.
  std::string scenario_file;
  int engine_index = 0;
  bool progress = true;
};

int run_command(const RunRequest& req, std::ostream& out, std::ostream& err);

}  // namespace lpesim::experiments
