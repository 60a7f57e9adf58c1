#include "experiments/time_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "experiments/euler_run.hpp"
#include "experiments/number_text.hpp"

namespace lpesim::experiments {

namespace {
// A count in full where it is a whole number a reader can take in.
std::string count(double v) {
  char b[40];
  std::snprintf(b, sizeof b, v < 1e15 ? "%.0f" : "%.3g", v);
  return b;
}
}  // namespace

void check_time_grid(const RunConfig& cfg, bool fixed_step) {
  const double t0 = cfg.t_start_s, t1 = cfg.t_end_s;
  if (!std::isfinite(t0) || !std::isfinite(t1))
    throw std::invalid_argument("the run's start and end must be finite times, got t_start_s = " + short_number(t0) +
                                " s, t_end_s = " + short_number(t1) + " s");
  if (t1 < t0) throw std::invalid_argument("the run ends before it starts (t_end_s " + short_number(t1) + " s < t_start_s " + short_number(t0) + " s)");
  const double span = t1 - t0;
  if (!(cfg.output_interval_s > 0) || !std::isfinite(cfg.output_interval_s))
    throw std::invalid_argument("the output interval must be a positive, finite number of seconds, got " +
                                short_number(cfg.output_interval_s));
  double rows = std::floor(span / cfg.output_interval_s) + 1;
  if (fixed_step) {
    if (!(cfg.dt_s > 0) || !std::isfinite(cfg.dt_s))
      throw std::invalid_argument("the time step must be a positive, finite number of seconds, got dt_s = " + short_number(cfg.dt_s));
    const double steps = std::round(span / cfg.dt_s);
    if (!(steps <= kMaxGridSteps))
      throw std::invalid_argument("dt_s = " + short_number(cfg.dt_s) + " s over the " + short_number(span) + " s from t_start_s to t_end_s is " +
                                  count(steps) + " steps; the Euler loop takes at most " + count(kMaxGridSteps));
    rows = std::min(rows, steps + 1);  // the loop writes a row at a step, at most every step
  }
  if (!(rows <= kMaxHistoryRows))
    throw std::invalid_argument("output_interval_s = " + short_number(cfg.output_interval_s) + " s over the " + short_number(span) +
                                " s of the run is " + count(rows) + " history rows; at most " + count(kMaxHistoryRows) +
                                " (give a longer --output-interval)");
}

}  // namespace lpesim::experiments
