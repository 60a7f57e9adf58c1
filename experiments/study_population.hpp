#pragma once
// `lpesim study --engines N`: a Monte Carlo at scale. One method (a [[solver]] of the sweep
// file as shipped, or with --dt / --rtol) on engines 0 .. N-1 of every Monte Carlo scenario
// asked for (scenario.hpp: engine i is the same in every study), without the comparison
// study's references, sweep and repeats: what a population of engines does, not how a back end
// compares.
//
// Cases run in this process on --jobs worker threads (--cases threads, the default: no process
// start, no history.csv written and read back) or as one `lpesim run` process each (--cases
// processes, the comparison study's way). Both give the same per-engine numbers: the in-process
// history is rounded to the 9 significant digits history.csv holds before it is measured.
// Under mpirun (study_mpi.hpp) the engines are dealt to the ranks in turn and rank 0 writes
// the results, identical to a local run's but for the wall-time columns.
//
// DIR/runs.csv: one row per engine (the run's counters, its failure, the values of the
// design-point columns at the end and the event times: ignitions interpolated between the
// output rows around them, fills). DIR/aggregate.csv:
// their distributions over the engines (n, mean, sd, min, percentiles, max). DIR/tables.md:
// counts, failures and the aggregate, with the wall time of the study.
#include <ostream>

#include "experiments/study.hpp"

namespace lpesim::experiments {

// req.engines > 0. Returns 0 when every engine ran (whether or not it converged), 1 when a
// case could not be run at all, 2 for bad input.
int population_study(const StudyRequest& req, std::ostream& out, std::ostream& err);

}  // namespace lpesim::experiments
