#include "experiments/run.hpp"

#include <filesystem>
#include <fstream>

#include "experiments/adaptive_run.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/ida_run.hpp"
#include "experiments/scenario.hpp"
#include "experiments/time_grid.hpp"
#include "model/engine_input.hpp"
#include "model/engine_loader.hpp"
#include "solvers/integrators/embedded_rk.hpp"
#include "solvers/registry.hpp"

namespace lpesim::experiments {

int run_command(const RunRequest& req, std::ostream& out, std::ostream& err) {
  std::unique_ptr<model::EngineModel> m;
  RunConfig cfg;
  try {
    Scenario sc;
    const bool scenario = !req.scenario_file.empty();
    if (!scenario && req.engine_index != 0)
      throw model::InputError("--engine-index " + std::to_string(req.engine_index) +
                              " picks an engine of a Monte Carlo scenario: it needs --scenario FILE");
    if (scenario) {
      sc = read_scenario(req.scenario_file);
      if (req.engine_index != 0 && sc.mc_engines <= 0)
        throw model::InputError("--engine-index " + std::to_string(req.engine_index) + ": scenario '" + sc.name +
                                "' has no [monte_carlo] population to pick an engine from");
      ScenarioRun sr = prepare_scenario_run(req.engine_file, sc, req.engine_index);
      m = std::move(sr.model);
      std::move(sr).start(cfg);
    } else {
      m = model::load_engine(req.engine_file);
    }
    const auto& sim = m->spec().simulation;
    cfg.solver = req.solver;
    cfg.dt_s = req.dt_s > 0 ? req.dt_s : scenario && sc.dt_s > 0 ? sc.dt_s : sim.dt_s;
    if (!scenario) cfg.t_end_s = sim.t_end_s;
    if (req.t_end_s > 0) cfg.t_end_s = req.t_end_s;
    if (cfg.t_end_s < cfg.t_start_s)
      throw model::InputError("--t-end " + std::to_string(cfg.t_end_s) + " s is before the scenario's start at " +
                              std::to_string(cfg.t_start_s) + " s");
    cfg.output_interval_s = req.output_interval_s > 0 ? req.output_interval_s : sim.output_interval_s;
    cfg.progress = req.progress;
    cfg.max_wall_s = req.max_wall_s;
    cfg.guess = req.guess == "auto" && scenario && !sc.guess.empty() ? sc.guess : req.guess;
    cfg.events = req.events;
    if (req.integrator != "euler" && req.integrator != "adaptive")
      throw model::InputError("--integrator must be 'euler' or 'adaptive', got '" + req.integrator + "'");
    if (req.integrator == "adaptive" && !solvers::find_tableau(req.rk_pair))
      throw model::InputError("--rk-pair must be 'bs32', 'dp54' or 'ros23', got '" + req.rk_pair + "'");
    if (req.integrator == "euler" && (req.rtol > 0 || req.atol > 0 || req.rk_pair != "bs32"))
      throw model::InputError("--rtol, --atol and --rk-pair are the adaptive integrator's (--integrator adaptive)");
    const solvers::BackendInfo* info = solvers::find_backend(cfg.solver);
    // The grid before anything is written (the loops check it again, for their other callers).
    try {
      check_time_grid(cfg, req.integrator == "euler" && !(info && info->kind == solvers::BackendKind::Dae));
    } catch (const std::invalid_argument& e) {
      throw model::InputError(e.what());
    }
    // What only the Euler loop reads is refused where it would be ignored.
    if (info && info->kind == solvers::BackendKind::Dae) {
      if (req.dt_s > 0)
        throw model::InputError("--dt is the Euler step; '" + cfg.solver +
                                "' chooses its own steps (its accuracy is --solver-option rtol=..., atol=...)");
      if (req.guess != "auto")
        throw model::InputError("--guess is the Euler step's initial guess; '" + cfg.solver +
                                "' finds a consistent start itself (after an event: --solver-option reinit_guess=...)");
      if (req.events != "locate")
        throw model::InputError("--events is the Euler loop's; '" + cfg.solver + "' locates every event by its root finding");
    } else if (req.integrator == "adaptive" && req.dt_s > 0) {
      throw model::InputError("--dt is the Euler step; the adaptive integrator chooses its own steps (--rtol, --atol)");
    }
    if (info && info->kind == solvers::BackendKind::Dae && req.integrator == "adaptive")
      throw model::InputError("--integrator adaptive drives an algebraic back end; '" + cfg.solver +
                              "' integrates the DAE itself (its tolerances are --solver-option rtol=..., atol=...)");
    if (!info) {
      std::string names;
      for (auto& b : solvers::backends()) names += " " + b.name;
      err << "lpesim: unknown solver '" << cfg.solver << "' (known:" << names << ")\n";
      return 2;
    }
    auto fo = m->spec().solver_options.find(cfg.solver);
    if (fo != m->spec().solver_options.end())
      for (auto& [k, v] : fo->second) cfg.options.set(k, v);
    if (scenario)
      if (auto so = sc.solver_options.find(cfg.solver); so != sc.solver_options.end())
        for (auto& [k, v] : so->second) cfg.options.set(k, v);
    for (auto& [k, v] : req.cli_options) cfg.options.set(k, v);
    solvers::check_options(*info, cfg.options);  // before anything is written
    std::filesystem::create_directories(req.out_dir);
    // A result of an earlier run in this folder must not pass for this one's if this one dies.
    for (const char* f : {"history.csv", "summary.json", kIdaStepsFile}) std::filesystem::remove(req.out_dir + "/" + f);
    try {
      write_file_atomically(req.out_dir + "/input_echo.toml", model::echo_engine(m->spec()));
    } catch (const std::runtime_error& e) {
      throw model::InputError(req.out_dir + ": cannot write the output folder (" + e.what() + ")");
    }
  } catch (const model::InputError& e) {
    err << "lpesim: bad input: " << e.what() << "\n";
    return 2;
  } catch (const solvers::OptionError& e) {
    err << "lpesim: bad solver option: " << e.what() << "\n";
    return 2;
  } catch (const std::filesystem::filesystem_error& e) {
    err << "lpesim: cannot create output folder: " << e.what() << "\n";
    return 2;
  }

  History h;
  RunSummary s;
  try {
    if (solvers::find_backend(cfg.solver)->kind == solvers::BackendKind::Dae) {
      s = run_ida(*m, cfg, h);
      s.integrator = "ida";
    } else if (req.integrator == "adaptive") {
      AdaptiveOptions ao;
      ao.pair = req.rk_pair;
      if (req.rtol > 0) ao.rtol = req.rtol;
      if (req.atol > 0) ao.atol = req.atol;
      s = run_adaptive(*m, cfg, ao, h);
    } else {
      s = run_euler(*m, cfg, h);
    }
  } catch (const solvers::OptionError& e) {
    err << "lpesim: bad solver option: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    err << "lpesim: bad input: " << e.what() << "\n";
    return 2;
  }
  try {
    // The summary last: its presence says the run's results are complete.
    h.write_csv(req.out_dir + "/history.csv");
    for (const auto& [name, text] : s.files) write_file_atomically(req.out_dir + "/" + name, text);
    write_file_atomically(req.out_dir + "/summary.json", s.to_json());
  } catch (const std::runtime_error& e) {
    err << "lpesim: cannot write the results: " << e.what() << "\n";
    return 2;
  }
  if (s.failed) {
    err << "lpesim: the simulation failed at t = " << s.failure_t_s << " s (step " << s.failure_step
        << "): " << s.failure_reason << "\n";
    return 1;
  }
  out << "lpesim: " << cfg.solver << (req.integrator == "adaptive" ? " (" + s.integrator + ")" : std::string()) << " reached t = " << s.t_end_s << " s in " << s.steps << " steps, "
      << s.wall_time_s << " s wall; max scaled residual " << s.max_scaled_residual << "; results in " << req.out_dir
      << "\n";
  return 0;
}

}  // namespace lpesim::experiments
