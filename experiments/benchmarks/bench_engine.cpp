// Speed of the model and of the nested back end (Google Benchmark; quote medians):
//   one residual evaluation of the whole model, its exact Jacobian, KLU's refactorisation and
//   solve of it (by KLU and by its replay), one nested step at the design point, and the whole
//   nominal 5 s start-up at dt = 1e-4 s.
// Run: bash scripts/bench.sh (pinned to one core, 10 repetitions; writes results/benchmarks.txt)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include "experiments/adaptive_run.hpp"
#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/ida_run.hpp"
#include "model/engine_loader.hpp"
#include "solvers/backends/klu_replay.hpp"
#include "solvers/nested/nested_solver.hpp"

using namespace lpesim;

namespace {

const model::EngineModel& engine() {
  static auto m = model::load_engine(std::string(LPESIM_SOURCE_DIR) + "/model/engines/re400.toml");
  return *m;
}

struct DesignStep {
  const model::EngineModel& m = engine();
  std::vector<double> y = m.design_states(), x = m.design_unknowns(), r, delayed;
  model::Mode mode = m.mode_from_states(y.data());
  experiments::EngineStepSystem sys{m};
  DesignStep() : r(m.n_unknowns()), delayed(m.delay_sources().size(), 0.0) {
    sys.set_step(y.data(), m.design_time(), &mode, delayed.data());
  }
};

void BM_ResidualEvaluation(benchmark::State& st) {
  DesignStep d;
  for (auto _ : st) {
    d.sys.residual(d.x.data(), d.r.data());
    benchmark::DoNotOptimize(d.r.data());
  }
  st.counters["equations"] = d.m.n_unknowns();
}
BENCHMARK(BM_ResidualEvaluation);

void BM_JacobianEvaluation(benchmark::State& st) {
  DesignStep d;
  std::vector<double> v(d.sys.sparsity().nnz());
  for (auto _ : st) {
    d.sys.jacobian(d.x.data(), v.data());
    benchmark::DoNotOptimize(v.data());
  }
  st.counters["nonzeros"] = d.sys.sparsity().nnz();
}
BENCHMARK(BM_JacobianEvaluation);

// The first Jacobian in a mode: the kept rows' partials are found (EngineModel::
// constant_partials) and evaluated too. Alternates the design mode with one whose main
// chamber is unlit, so every call is a first.
void BM_JacobianFirstInMode(benchmark::State& st) {
  DesignStep d;
  model::Mode unlit = d.mode;
  unlit.lit[0] = 0;
  std::vector<double> v(d.sys.sparsity().nnz());
  bool flip = false;
  for (auto _ : st) {
    d.sys.set_step(d.y.data(), d.m.design_time(), flip ? &unlit : &d.mode, d.delayed.data());
    flip = !flip;
    d.sys.jacobian(d.x.data(), v.data());
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_JacobianFirstInMode);

// The same by the original width-14 Jet per equation (jacobian_reference): the before of the
// narrow-Jet evaluation, measured in the same binary.
void BM_JacobianReferenceEvaluation(benchmark::State& st) {
  DesignStep d;
  std::vector<double> v(d.sys.sparsity().nnz());
  for (auto _ : st) {
    d.sys.jacobian_reference(d.x.data(), v.data());
    benchmark::DoNotOptimize(v.data());
  }
  st.counters["nonzeros"] = d.sys.sparsity().nnz();
}
BENCHMARK(BM_JacobianReferenceEvaluation);

// d r / d y at the design point (implicit integrators), narrow Jets and the width-14 reference.
void BM_StateJacobianEvaluation(benchmark::State& st) {
  DesignStep d;
  std::vector<double> v(d.sys.state_sparsity().nnz());
  for (auto _ : st) {
    d.sys.state_jacobian(d.x.data(), v.data());
    benchmark::DoNotOptimize(v.data());
  }
  st.counters["nonzeros"] = d.sys.state_sparsity().nnz();
}
BENCHMARK(BM_StateJacobianEvaluation);
void BM_StateJacobianReferenceEvaluation(benchmark::State& st) {
  DesignStep d;
  std::vector<double> v(d.sys.state_sparsity().nnz());
  for (auto _ : st) {
    d.sys.state_jacobian_reference(d.x.data(), v.data());
    benchmark::DoNotOptimize(v.data());
  }
}
BENCHMARK(BM_StateJacobianReferenceEvaluation);

// KLU's numeric work on the design point's Jacobian, CSR, which KLU reads as the CSC matrix of
// J^T (as the IDA back end gives it its DAE's): a refactorisation on the pivots of one
// klu_factor with the condition estimate IDA's adapter checks, and a transposed solve. By KLU,
// and by its replay (solvers/backends/klu_replay.hpp), whose results are KLU's bit for bit.
struct KluAtDesign {
  DesignStep d;
  std::vector<long> ptr, idx;
  std::vector<double> val, b, x;
  klu_l_common c{};
  klu_l_symbolic* s = nullptr;
  klu_l_numeric* num = nullptr;
  solvers::KluReplay replay;
  std::string why;
  KluAtDesign() {
    const solvers::SparsityPattern& p = d.sys.sparsity();
    ptr.assign(p.row_ptr.begin(), p.row_ptr.end());
    idx.assign(p.col.begin(), p.col.end());
    val.resize(p.nnz());
    d.sys.jacobian(d.x.data(), val.data());
    klu_l_defaults(&c);
    c.ordering = 0;  // AMD, as the IDA back end chooses
    s = klu_l_analyze(p.rows, ptr.data(), idx.data(), &c);
    num = s ? klu_l_factor(ptr.data(), idx.data(), val.data(), s, &c) : nullptr;
    if (!num) why = "klu_l_factor failed at the design point";
    else replay.build(s, num, &c, p.rows, ptr.data(), idx.data(), why);
    b.assign(p.rows, 1.0);
    x.resize(p.rows);
  }
  ~KluAtDesign() {
    if (num) klu_l_free_numeric(&num, &c);
    if (s) klu_l_free_symbolic(&s, &c);
  }
};

void BM_KluRefactor(benchmark::State& st, bool replayed) {
  KluAtDesign k;
  if (!k.replay.built()) return st.SkipWithError(k.why.c_str());
  for (auto _ : st) {
    const bool ok = replayed ? k.replay.refactor(k.val.data()) && k.replay.rcond() > 0
                             : klu_l_refactor(k.ptr.data(), k.idx.data(), k.val.data(), k.s, k.num, &k.c) &&
                                   klu_l_rcond(k.s, k.num, &k.c) && k.c.rcond > 0;
    benchmark::DoNotOptimize(ok);
  }
  st.counters["eliminations"] = static_cast<double>(k.replay.eliminations());
}
BENCHMARK_CAPTURE(BM_KluRefactor, klu, false);
BENCHMARK_CAPTURE(BM_KluRefactor, replay, true);

void BM_KluTransposedSolve(benchmark::State& st, bool replayed) {
  KluAtDesign k;
  if (!k.replay.built()) return st.SkipWithError(k.why.c_str());
  for (auto _ : st) {
    if (replayed) {
      k.replay.tsolve(k.b.data(), k.x.data());
    } else {
      std::copy(k.b.begin(), k.b.end(), k.x.begin());
      klu_l_tsolve(k.s, k.num, static_cast<long>(k.x.size()), 1, k.x.data(), &k.c);
    }
    benchmark::DoNotOptimize(k.x.data());
  }
}
BENCHMARK_CAPTURE(BM_KluTransposedSolve, klu, false);
BENCHMARK_CAPTURE(BM_KluTransposedSolve, replay, true);

// One nested step at the design point, from the previous step's solution (slightly moved,
// as a time step moves it).
void BM_NestedStep(benchmark::State& st) {
  DesignStep d;
  solvers::nested::NestedSolver ns;
  ns.plan_for(d.sys);
  std::vector<double> x0 = d.x, x;
  for (double& v : x0) v *= 1.0 + 1e-6;
  for (auto _ : st) {
    x = x0;
    auto rep = ns.solve(d.sys, x.data());
    if (!rep.converged) st.SkipWithError(rep.reason.c_str());
    benchmark::DoNotOptimize(x.data());
  }
}
BENCHMARK(BM_NestedStep);

// The reference start-up by nested Euler at dt 1e-4 s, history at 1 ms, with nested option
// (key, value) if key is given.
void startup_nested(benchmark::State& st, const char* key = nullptr, const char* value = nullptr) {
  experiments::RunConfig cfg;
  cfg.dt_s = 1e-4;
  cfg.t_end_s = 5.0;
  cfg.output_interval_s = 1e-3;
  if (key) cfg.options.set(key, value);
  for (auto _ : st) {
    experiments::History h;
    auto s = experiments::run_euler(engine(), cfg, h);
    if (s.failed) st.SkipWithError(s.failure_reason.c_str());
    benchmark::DoNotOptimize(h.data.data());
  }
}
void BM_StartupNested(benchmark::State& st) { startup_nested(st); }
// The machine is shared: besides the median, the fastest repetition (what the code takes when
// nothing else runs on its core).
BENCHMARK(BM_StartupNested)->Unit(benchmark::kMillisecond)->MinTime(2.0)->ComputeStatistics("min", [](const std::vector<double>& v) {
  return *std::min_element(v.begin(), v.end());
});

// The same with nested's final check on every row (skip_exact_rows=false): the check as it was
// before the rows its plan proves exactly zero were skipped (the same history, bit for bit).
void BM_StartupNestedEveryRow(benchmark::State& st) { startup_nested(st, "skip_exact_rows", "false"); }
BENCHMARK(BM_StartupNestedEveryRow)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// The same start-up by the adaptive integrator (issue 12's target: 1 % on p_cc and omega at
// most 5 ms and at least 10x faster than BM_StartupNested in the same run): the linearly
// implicit ros23 at rtol 3e-3 (1 %, adaptive_run.hpp) and the explicit BS32 at rtol 3e-4.
void BM_StartupAdaptive(benchmark::State& st, const char* pair, double rtol) {
  experiments::RunConfig cfg;
  cfg.t_end_s = 5.0;
  cfg.output_interval_s = 1e-3;
  experiments::AdaptiveOptions ao;
  ao.pair = pair;
  ao.rtol = rtol;
  for (auto _ : st) {
    experiments::History h;
    auto s = experiments::run_adaptive(engine(), cfg, ao, h);
    if (s.failed) st.SkipWithError(s.failure_reason.c_str());
    benchmark::DoNotOptimize(h.data.data());
  }
}
BENCHMARK_CAPTURE(BM_StartupAdaptive, ros23_rtol3e-3, "ros23", 3e-3)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_StartupAdaptive, bs32_rtol3e-4, "bs32", 3e-4)->Unit(benchmark::kMillisecond)->MinTime(1.0);

// And by SUNDIALS IDA on the whole DAE at rtol 1e-4 (issue 12's target: at most half of
// BM_StartupNested in the same run, with today's accuracy).
// Both history.csv's default 1 ms and the 0.1 s of the callgrind command: IDA takes the same
// steps at both (outputs are interpolated within its steps), so the difference is the work per
// output (interpolation, the output's residual check, the row).
void BM_StartupIda(benchmark::State& st, double output_interval_s) {
  experiments::RunConfig cfg;
  cfg.solver = "ida";
  cfg.t_end_s = 5.0;
  cfg.output_interval_s = output_interval_s;
  cfg.options.set("rtol", "1e-4");
  for (auto _ : st) {
    experiments::History h;
    auto s = experiments::run_ida(engine(), cfg, h);
    if (s.failed) st.SkipWithError(s.failure_reason.c_str());
    benchmark::DoNotOptimize(h.data.data());
  }
}
BENCHMARK_CAPTURE(BM_StartupIda, output_1ms, 1e-3)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_StartupIda, output_100ms, 0.1)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace


