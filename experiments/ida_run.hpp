#pragma once
// The DAE path: SUNDIALS IDA on the whole semi-explicit DAE of the model.
#include "experiments/euler_run.hpp"

namespace lpesim::experiments {

// The step log lpesim run writes beside summary.json with the ida option step_limits.
inline constexpr char kIdaStepsFile[] = "ida_steps.csv";

RunSummary run_ida(const model::EngineModel& m, const RunConfig& cfg, History& h);

}  // namespace lpesim::experiments
