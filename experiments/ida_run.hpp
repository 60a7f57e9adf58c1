#pragma once
// The DAE path: SUNDIALS IDA on the whole semi-explicit DAE of the model.
#include "experiments/euler_run.hpp"

namespace lpesim::experiments {

RunSummary run_ida(const model::EngineModel& m, const RunConfig& cfg, History& h);

}  // namespace lpesim::experiments
