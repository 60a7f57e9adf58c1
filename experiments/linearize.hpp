#pragma once
// `lpesim linearize`: the engine's linear state-space model (A, B, C, D) about its steady
// state (the design point, which the sizing makes an exact steady state) or about the state a
// nested start-up reaches at a given time, from the model's exact Jacobians (the generic
// elimination is solvers/linearize.hpp). Inputs are unknowns set by a schedule alone (a valve's
// opening: "rv.opening"); outputs are history columns ("p_cc_Pa", "omega_rad_s"). Delayed
// injector flows (Eq. 23, tau > 0) are held at their present value: the delay itself is not
// part of the linear model.
#include <ostream>
#include <string>
#include <vector>

#include "model/engine_model.hpp"
#include "solvers/linearize.hpp"

namespace lpesim::experiments {

struct LinearizeRequest {
  std::string engine_file, out_dir;
  bool steady = true;     // else at_time_s
  double at_time_s = 0;
  double dt_s = 0;        // the start-up's step for --at-time (0: the file's)
  std::vector<std::string> inputs, outputs;
  bool plot = true;
};

struct EngineLinearization {
  solvers::LinearModel lm;
  std::vector<std::string> states, frozen, inputs, outputs;
  double t_s = 0;
};

// About (y, x) in mode at time t. Throws std::invalid_argument naming a bad input or output.
EngineLinearization linearize_engine(const model::EngineModel& m, const std::vector<double>& y,
                                     const std::vector<double>& x, const model::Mode& mode, double t,
                                     const std::vector<std::string>& inputs, const std::vector<std::string>& outputs);

// Writes DIR/A.csv, B.csv, C.csv, D.csv (numbers only) and DIR/linearization.json.
void write_linearization(const EngineLinearization& e, const std::string& dir);

int linearize_command(const LinearizeRequest& req, std::ostream& out, std::ostream& err);

}  // namespace lpesim::experiments
