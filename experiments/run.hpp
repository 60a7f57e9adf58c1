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
  std::map<std::string, std::string> cli_options;       // override [solver.NAME] of the file
  bool progress = true;
};

int run_command(const RunRequest& req, std::ostream& out, std::ostream& err);

}  // namespace lpesim::experiments
