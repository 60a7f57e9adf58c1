#include "experiments/ida_run.hpp"

namespace lpesim::experiments {

RunSummary run_ida(const model::EngineModel& m, const RunConfig& cfg, History& h) {
  RunSummary s;
  s.solver = cfg.solver;
  s.failed = true;
  s.failure_reason = "ida: the DAE adapter of the engine model is not built yet";
  h.columns = history_column_names(m);
  return s;
}

}  // namespace lpesim::experiments
