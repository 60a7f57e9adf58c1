// The cost of one time step with every back end, side by side, on the same two steps of the
// nominal start-up: at the design point (a converged step moved as one time step moves it) and
// at a filling event (the step after the cutoff valve CV11 has filled and the oxidizer starts
// into the branches, from the previous step's solution). A back end that fails the step is
// reported as an error, not timed.
// Run: taskset -c 0 build/lpesim_bench_backends --benchmark_filter=Step/ --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>

#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "model/engine_loader.hpp"
#include "solvers/nested/nested_solver.hpp"
#include "solvers/registry.hpp"

using namespace lpesim;

namespace {

const model::EngineModel& engine() {
  static auto m = model::load_engine(std::string(LPESIM_SOURCE_DIR) + "/model/engines/re400.toml");
  return *m;
}

struct StepCase {
  std::vector<double> y, guess;
  model::Mode mode;
  double t = 0;
};

StepCase design_step() {
  const auto& m = engine();
  StepCase c;
  c.y = m.design_states();
  c.guess = m.design_unknowns();
  for (double& v : c.guess) v *= 1.0 + 1e-6;
  c.mode = m.mode_from_states(c.y.data());
  c.t = m.design_time();
  return c;
}

// The first step at which the element named `filled` holds liquid, from a nested run.
StepCase filling_step(const std::string& filled) {
  const auto& m = engine();
  StepCase c;
  int elem = -1;
  for (size_t e = 0; e < m.spec().elements.size(); ++e) if (m.spec().elements[e].name == filled) elem = static_cast<int>(e);
  std::vector<double> x_prev;
  experiments::RunConfig cfg;
  cfg.t_end_s = 5.0;
  cfg.output_interval_s = 1.0;
  cfg.observer = [&](long, double t, const double* y, const double* x, const model::Mode& mode) {
    if (mode.filled[elem] && !x_prev.empty()) {
      c.y.assign(y, y + m.n_states());
      c.guess = x_prev;
      c.mode = mode;
      c.t = t;
      return false;
    }
    x_prev.assign(x, x + m.n_unknowns());
    return true;
  };
  experiments::History h;
  experiments::run_euler(m, cfg, h);
  return c;
}

void run_step(benchmark::State& st, const std::string& name, const StepCase& c,
              const solvers::OptionMap& options = solvers::OptionMap()) {
  const auto& m = engine();
  const auto* info = solvers::find_backend(name);
  experiments::EngineStepSystem sys(m);
  std::vector<double> delayed(m.delay_sources().size(), 0.0);
  sys.set_step(c.y.data(), c.t, &c.mode, delayed.data());
  std::unique_ptr<solvers::AlgebraicSolver> solver = info->make(options);
  std::vector<double> x;
  solvers::SolveReport rep;
  for (auto _ : st) {
    x = c.guess;
    rep = solver->solve(sys, x.data());
    if (!rep.converged) {
      st.SkipWithError((name + ": " + rep.reason).c_str());
      break;
    }
    benchmark::DoNotOptimize(x.data());
  }
  st.counters["iterations"] = rep.iterations;
  st.counters["residual_evals"] = rep.residual_evaluations;
  st.counters["jacobian_evals"] = rep.jacobian_evaluations;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  static const StepCase design = design_step();
  static const StepCase filling = filling_step("cv11");
  for (auto& b : solvers::backends()) {
    if (b.kind == solvers::BackendKind::Dae) continue;  // IDA has no single step: see its start-up run
    benchmark::RegisterBenchmark(("Step/design/" + b.name).c_str(), [n = b.name](benchmark::State& s) { run_step(s, n, design); })
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("Step/filling_cv11/" + b.name).c_str(), [n = b.name](benchmark::State& s) { run_step(s, n, filling); })
        ->Unit(benchmark::kMicrosecond);
  }
  // The back ends on SparseJacobianLU with their other method (newton, broyden, homotopy:
  // Eigen::SparseLU, a numeric factorisation every time, where the default is KLU with
  // refactorisations; ptc: KLU, where its default is Eigen): the before and after of the KLU
  // change, in the same binary.
  for (const char* name : {"newton", "broyden", "ptc", "homotopy"}) {
    const std::string n = name;
    const std::string other = n == "ptc" ? "klu" : "eigen";
    solvers::OptionMap eigen_lu;
    eigen_lu.set("linear_solver", other);
    benchmark::RegisterBenchmark(("Step/design/" + n + "[linear_solver=" + other + "]").c_str(),
                                 [n, eigen_lu](benchmark::State& s) { run_step(s, n, design, eigen_lu); })
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("Step/filling_cv11/" + n + "[linear_solver=" + other + "]").c_str(),
                                 [n, eigen_lu](benchmark::State& s) { run_step(s, n, filling, eigen_lu); })
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
