#pragma once
// The time grid of a run (RunConfig: t_start_s, t_end_s, dt_s, output_interval_s), checked
// before the run starts. Every integrator of the harness calls it, and `lpesim run` calls it
// before it writes anything, so that a grid no run can take is a bad input that names the
// value, not an overflowing count, a vector that cannot be reserved, or a misleading message.
namespace lpesim::experiments {

struct RunConfig;  // euler_run.hpp

// Counts a run may reach: steps are counted in an int (RunSummary::steps, failure_step);
// 1e8 history rows are some 17 GB for the reference engine's 21 columns.
inline constexpr double kMaxGridSteps = 2147483647.0;
inline constexpr double kMaxHistoryRows = 1e8;

// Throws std::invalid_argument unless t_start_s and t_end_s are finite with
// t_end_s >= t_start_s, output_interval_s is positive and finite, the history has at most
// kMaxHistoryRows rows and, for the fixed-step loop (fixed_step: dt_s is its step), dt_s is
// positive and finite and the run has at most kMaxGridSteps steps.
void check_time_grid(const RunConfig& cfg, bool fixed_step);

}  // namespace lpesim::experiments
