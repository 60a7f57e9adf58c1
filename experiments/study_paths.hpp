#pragma once
// The files a study reads, as both study modes (study.cpp, study_population.cpp) take them from
// a request: each given one, or the source tree's default.
#include <string>

#include "experiments/study.hpp"

namespace lpesim::experiments {

struct StudyPaths {
  std::string engine, scenarios, sweep, exe, source;
};

inline StudyPaths study_paths(const StudyRequest& req) {
  StudyPaths p;
  p.source = LPESIM_SOURCE_DIR;
  p.engine = req.engine_file.empty() ? p.source + "/model/engines/re400.toml" : req.engine_file;
  p.scenarios = req.scenario_dir.empty() ? p.source + "/experiments/scenarios" : req.scenario_dir;
  p.sweep = req.sweep_file.empty() ? p.source + "/experiments/study/sweep.toml" : req.sweep_file;
  p.exe = req.lpesim_exe;
  return p;
}

}  // namespace lpesim::experiments
