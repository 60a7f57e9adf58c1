#pragma once
// `lpesim study`: back ends x configurations x scenarios, each case one `lpesim run` process
// (so that a case that crashes or hangs ends alone, and every row can be rerun by hand with the
// command it records), up to --jobs at a time.
//
// Stage 0, references: the reference back end of the sweep file (IDA at rtol 1e-10) on every
// scenario and engine, the yardstick of every error.
// Stage 1, the sweep: every back end on the nominal scenario in every configuration of the
// sweep file; the best configuration of a back end is the one that gets furthest, then, among
// those that complete, the one with the fewest residual evaluations.
// Stage 2: each back end as shipped and in its best configuration on every other scenario, at
// every setting of it (the steps of a dt sweep, IDA's tolerances there, the engines of a Monte
// Carlo). Converged runs are repeated for their timing (medians).
//
// DIR/runs/ID/ holds each case's run (log.txt, summary.json, row.tsv: its result row, written
// last and atomically); a study that is stopped and started again skips every case whose row
// exists, when DIR/fingerprint.txt says its rows were made by the same program from the same
// inputs (study_fingerprint.hpp), and refuses the folder (exit code 2) when not. DIR/{runs,convergence,work_precision,sweep,best}.csv and tables.md are written from
// the rows at the end; plots by experiments/plot_study.py.
#include <ostream>
#include <string>
#include <vector>

namespace lpesim::experiments {

struct StudyRequest {
  std::string out_dir;
  bool quick = false;
  std::vector<std::string> scenarios, solvers;  // empty: all (quick: those marked quick)
  int jobs = 1;
  std::string engine_file, scenario_dir, sweep_file;  // empty: the source tree's
  std::string lpesim_exe;                            // the program each case runs
  bool progress = true;
  bool plots = true;
  bool keep_histories = false;
  // The Monte Carlo at scale (study_population.hpp): > 0 runs engines 0 .. engines-1 of each
  // Monte Carlo scenario with one method, in this process ("threads") or one `lpesim run` each
  // ("processes"); dt_s / rtol / output_interval_s (0 / "": the method's and engine's) override
  // the [[solver]]'s shipped configuration.
  int engines = 0;
  std::string cases = "threads", rtol;
  double dt_s = 0, output_interval_s = 0;
  bool mpi = false;  // --mpi: MPI is required (an error if this program was built without it)
};

// 0: done; 1: some case could not be run at all (its row says why); 2: bad input.
int study_command(const StudyRequest& req, std::ostream& out, std::ostream& err);

}  // namespace lpesim::experiments
