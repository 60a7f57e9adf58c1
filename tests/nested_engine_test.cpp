// The nested back end on the reference engine: the plan follows the liquid, its solutions
// satisfy the full residual system and the conservation laws, and the start-up reaches the
// design point of reference-engine.md.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "solvers/nested/nested_solver.hpp"
#include "tests/design_point.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;

namespace {

struct Step {
  const model::EngineModel& m = reference_model();
  std::vector<double> y, x, delayed = std::vector<double>(4, 0.0);
  model::Mode mode;
  experiments::EngineStepSystem sys{m};
  solvers::nested::NestedSolver ns;
  Step(std::vector<double> y0, std::vector<double> x0, double t) : y(std::move(y0)), x(std::move(x0)) {
    m.update_mode(y.data(), mode);
    sys.set_step(y.data(), t, &mode, delayed.data());
    ns.plan_for(sys);
  }
};

const experiments::History& nominal_startup(experiments::RunSummary* summary = nullptr) {
  static experiments::RunSummary s;
  static experiments::History h = [] {
    experiments::History hh;
    experiments::RunConfig cfg;
    s = experiments::run_euler(reference_model(), cfg, hh);
    return hh;
  }();
  if (summary) *summary = s;
  return h;
}

}  // namespace

TEST(NestedPlan, FollowsTheLiquidAtTheDesignPoint) {
  Step st(reference_model().design_states(), reference_model().design_unknowns(), reference_model().design_time());
  const auto& p = st.ns.plan();
  // Two tanks: one root loop each, nested loops for the two branches of each dividing node.
  ASSERT_EQ(p.loops.size(), 6u);
  int roots = 0, nested = 0;
  for (auto& L : p.loops) (L.depth == 0 ? roots : nested)++;
  EXPECT_EQ(roots, 2);
  EXPECT_EQ(nested, 4);
  EXPECT_NE(p.describe(st.sys).find("closed by the mass balance at n_ox"), std::string::npos) << p.describe(st.sys);
  EXPECT_NE(p.describe(st.sys).find("closed by the mass balance at n_fu"), std::string::npos);
}

TEST(NestedPlan, LoopEndsMoveWhileElementsFill) {
  const auto& m = reference_model();
  std::vector<double> y = m.initial_states();
  Step rest(y, m.initial_unknowns(), 0.0);
  EXPECT_EQ(rest.ns.plan().loops.size(), 0u);  // only the diaphragm valves hold liquid: direct solves
  y[m.find_state("dv10.fill")] = 1.0;          // DV10 filled: one loop, ending where the suction line fills
  Step one(y, m.initial_unknowns(), 0.2);
  ASSERT_EQ(one.ns.plan().loops.size(), 1u);
  EXPECT_NE(one.ns.plan().loops[0].description.find("ox_suction"), std::string::npos);
  EXPECT_NE(one.ns.plan().loops[0].description.find("being filled"), std::string::npos);
}

TEST(NestedSolve, SatisfiesFullResidualAndConservationFromAPerturbedGuess) {
  const auto& m = reference_model();
  std::vector<double> x = m.design_unknowns();
  for (size_t i = 0; i < x.size(); ++i) x[i] *= 1.0 + 0.05 * std::sin(1.0 + i);  // 5 % off everywhere
  std::vector<double> y = m.design_states();
  y[m.find_state("turbopump.omega_rad_s")] *= 0.93;  // and a state away from design
  Step st(y, x, m.design_time());
  auto rep = st.ns.solve(st.sys, st.x.data());
  ASSERT_TRUE(rep.converged) << rep.reason;
  std::vector<double> r(m.n_unknowns());
  st.sys.residual(st.x.data(), r.data());
  for (int i = 0; i < m.n_unknowns(); ++i) EXPECT_LE(std::abs(r[i]), 1e-8) << m.equation_names()[i];
  // Mass balance at every liquid node, from the flows themselves.
  const auto& net = m.network();
  for (auto& n : net.nodes) {
    if (n.boundary) continue;
    double in = st.x[net.elements[n.in_elem].m_out], out = 0;
    for (int o : n.out_elems) out += st.x[net.elements[o].m_in];
    EXPECT_NEAR(in, out, 1e-8 * std::max(1.0, in)) << n.name;
  }
}

TEST(NestedSolve, ReportsFailureWhenTheLoopsCannotConverge) {
  const auto& m = reference_model();
  Step st(m.design_states(), m.design_unknowns(), m.design_time());
  solvers::nested::NestedOptions o;
  o.max_iterations = 1;
  o.loop_tolerance = 1e-300;  // unreachable
  solvers::nested::NestedSolver strict(o);
  auto rep = strict.solve(st.sys, st.x.data());
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.termination, solvers::Termination::MaxIterations) << rep.brief();
  EXPECT_NE(rep.reason.find("loop on"), std::string::npos) << rep.reason;  // which loop: its own words
}

TEST(Filling, AnElementFillsWhenTheMassThatEnteredEqualsItsVolume) {
  // DV10 opens at 0.100-0.105 s; from then on Eq. 27 fills it. Integrate with the nested
  // solution and check that it is full exactly when the inflow integral reaches rho V, and
  // that nothing leaves it while it fills (assumption 18).
  const auto& m = reference_model();
  std::vector<double> y = m.initial_states(), x = m.initial_unknowns(), delayed(m.delay_sources().size(), 0.0);
  experiments::EngineStepSystem sys(m);
  solvers::nested::NestedSolver ns;
  model::Mode mode;
  const int m_in = m.find_unknown("dv10.mdot_in_kg_s");
  const int m_out = m.find_unknown("dv10.mdot_out_kg_s"), next_in = m.find_unknown("ox_suction.mdot_in_kg_s");
  const auto& dv10 = m.spec().elements[0];
  ASSERT_EQ(dv10.name, "dv10");
  const double rho = m.spec().density.at("ox"), dt = 1e-6;
  double mass = 0, t = 0.1;
  y[m.find_state("turbopump.omega_rad_s")] = 200.0;
  bool full = false;
  for (int k = 0; k < 200000 && !full; ++k, t += dt) {
    m.apply_limits(y.data());
    m.update_mode(y.data(), mode);
    sys.set_step(y.data(), t, &mode, delayed.data());
    auto rep = ns.solve(sys, x.data());
    ASSERT_TRUE(rep.converged) << rep.reason;
    if (mode.filled[0]) { full = true; break; }
    EXPECT_EQ(x[m_out], 0.0);
    EXPECT_EQ(x[next_in], 0.0);
    mass += dt * x[m_in];
    for (int j = 0; j < m.n_states(); ++j) y[j] += dt * x[m.state_rate_var()[j]];
  }
  ASSERT_TRUE(full);
  EXPECT_NEAR(mass, rho * dv10.volume_m3, 1e-3 * rho * dv10.volume_m3);
  EXPECT_GT(t, 0.1);
  EXPECT_LT(t, 0.2);
}

TEST(Startup, ReachesTheDesignPointWithinHalfAPercentBy5s) {
  experiments::RunSummary s;
  const auto& h = nominal_startup(&s);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_LE(s.max_scaled_residual, 1e-8);
  const int last = h.rows() - 1;
  EXPECT_NEAR(h.at(last, "t_s"), 5.0, 1e-9);
  lpesim::testing::expect_table1(h, last, 0.005);
}

TEST(Startup, LooksLikeARealStart) {
  const auto& h = nominal_startup();
  double t_light = -1, w_at_light = 0, t_burnout = 0;
  const auto& st = reference_model().spec().starter;
  t_burnout = st.ignition_s + st.rise_s + st.burn_s + st.tailoff_s;
  for (int i = 0; i < h.rows(); ++i)
    if (t_light < 0 && h.at(i, "p_cc_Pa") > 3 * 101325.0) { t_light = h.at(i, "t_s"); w_at_light = h.at(i, "omega_rad_s"); }
  ASSERT_GT(t_light, 0);
  EXPECT_GT(w_at_light, 300.0) << "the starter spins the turbopump up before ignition";
  EXPECT_LT(t_light, 2.0);
  // After the starter has burnt out, the gas generator alone holds the turbopump near design speed.
  for (int i = 0; i < h.rows(); ++i) {
    double t = h.at(i, "t_s");
    if (t > t_burnout + 0.1) {
      EXPECT_EQ(h.at(i, "starter_mdot_kg_s"), 0.0);
      EXPECT_GT(h.at(i, "omega_rad_s"), 0.8 * 1500.0) << "t = " << t;
    }
  }
  // Mass balance at the dividing nodes and the shaft's power balance at the end (steady state).
  const int last = h.rows() - 1;
  EXPECT_NEAR(h.at(last, "mdot_ox_pump_kg_s"), h.at(last, "mdot_ox_cc_kg_s") + h.at(last, "mdot_ox_gg_kg_s"), 1e-6);
  EXPECT_NEAR(h.at(last, "mdot_fu_pump_kg_s"), h.at(last, "mdot_fu_cc_kg_s") + h.at(last, "mdot_fu_gg_kg_s"), 1e-6);
  EXPECT_NEAR(h.at(last, "power_turbine_W"), h.at(last, "power_ox_pump_W") + h.at(last, "power_fu_pump_W"),
              1e-3 * h.at(last, "power_turbine_W"));
}

// summary.json's "backend" of a nested run: the work of every loop, summed over the plans the
// run went through, adding up to the run's nonlinear iterations; and, with each loop started
// from its predicted trajectory, the 5 s start-up takes fewer loop iterations than steps.
TEST(Startup, RecordsTheWorkOfEveryLoop) {
  experiments::RunSummary s;
  nominal_startup(&s);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  const nlohmann::json backend = nlohmann::json::parse(s.to_json()).at("backend");
  ASSERT_TRUE(backend.at("loops").is_array()) << backend.dump();
  long sum = 0;
  int loops = 0;
  for (const auto& loop : backend.at("loops")) {
    EXPECT_EQ(loop.at("loop").get<std::string>().rfind("loop on ", 0), 0u) << loop.dump();
    sum += loop.at("iterations").get<long>();
    ++loops;
  }
  EXPECT_GE(loops, 6);
  EXPECT_EQ(sum, s.nonlinear_iterations);
  // A plan per liquid network the run went through: the first, and one after each of the 18
  // fills at least; the stops' modes (hybrid.hpp) change no network, so no more than one per
  // mode change.
  const int plans = backend.at("plans").get<int>();
  EXPECT_GE(plans, 1 + 18);
  EXPECT_LE(plans, s.mode_changes + 1);
  EXPECT_LT(s.nonlinear_iterations, s.steps);
}

// The paper's plain loops (no trajectory prediction, a fresh forward-difference derivative in
// every iteration, the previous step's values as the guess) solve the same system: the same
// end state, many more iterations.
TEST(Startup, PlainNewtonRaphsonLoopsReachTheSameEndState) {
  experiments::RunConfig cfg;
  cfg.options.set("predict", "false");
  cfg.options.set("reuse_derivative", "false");
  cfg.guess = "previous";
  experiments::History h;
  auto s = experiments::run_euler(lpesim::testing::reference_model(), cfg, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_LE(s.max_scaled_residual, 1e-8);
  experiments::RunSummary d;
  const auto& ref = nominal_startup(&d);
  const int a = h.rows() - 1, b = ref.rows() - 1;
  for (const char* col : {"omega_rad_s", "p_cc_Pa", "p_gg_Pa", "p_ox_pump_out_Pa", "power_turbine_W"})
    EXPECT_NEAR(h.at(a, col), ref.at(b, col), 1e-6 * std::abs(ref.at(b, col))) << col;
  EXPECT_GT(s.nonlinear_iterations, 10 * d.nonlinear_iterations);
}

// The contract the final check's skipping rests on (AlgebraicSystem::defines): a row the model
// says its closed form for var defines is exactly zero right after that closed form has set
// var, at any point. Checked for every row and every unknown it reads, in the rest mode (every
// line dry) and at the design point (every line wet, where the balance of each series node,
// solved for its outflow, is such a row), at points scattered off the solution.
TEST(ExactRows, EveryRowTheModelDefinesIsExactlyZeroAfterItsClosedForm) {
  const auto& m = reference_model();
  for (bool design : {false, true}) {
    const std::vector<double> y = design ? m.design_states() : m.initial_states();
    std::vector<double> x0 = design ? m.design_unknowns_at(m.design_time()) : m.initial_unknowns();
    for (size_t i = 0; i < x0.size(); ++i) x0[i] *= 1.0 + 0.01 * std::sin(3.0 * i + 1.0);  // off the solution
    model::Mode mode;
    m.update_mode(y.data(), mode);
    const std::vector<double> delayed(m.delay_sources().size(), 0.0);
    experiments::EngineStepSystem sys(m);
    sys.set_step(y.data(), design ? m.design_time() : 0.0, &mode, delayed.data());
    const solvers::SparsityPattern& sp = sys.sparsity();
    int defined = 0, balances = 0;
    for (int eq = 0; eq < sys.size(); ++eq)
      for (int j = sp.row_ptr[eq]; j < sp.row_ptr[eq + 1]; ++j) {
        const int var = sp.col[j];
        if (!sys.defines(eq, var)) continue;
        std::vector<double> x = x0;
        ASSERT_TRUE(sys.solve_one(eq, var, x.data())) << sys.equation_name(eq);
        EXPECT_EQ(sys.residual_one(eq, x.data()), 0.0) << sys.equation_name(eq) << " for " << sys.variable_name(var);
        ++defined;
        balances += sys.equation_name(eq).find("mass balance") != std::string::npos;
      }
    EXPECT_GT(defined, 50) << design;
    if (design) EXPECT_GE(balances, 10);  // the series nodes of both feed lines
    else EXPECT_EQ(balances, 0);          // dry, a balance sets a pressure: no definition
  }
}

// The final check skips the definitions the plan proves exactly zero (skip_exact_rows, by
// default): the start-up is bit for bit the one that evaluates every row, with most rows
// skipped. (Every committed scenario verifies the skipped rows: scenario_test.cpp.)
TEST(Startup, SkippingTheProvedRowsChangesNoBit) {
  experiments::RunSummary d;
  const auto& ref = nominal_startup(&d);
  const nlohmann::json backend = nlohmann::json::parse(d.to_json()).at("backend");
  const long rows = backend.at("rows").get<long>(), checked = backend.at("checked_rows").get<long>();
  EXPECT_EQ(rows, reference_model().n_unknowns());
  EXPECT_LT(checked, rows / 2);  // 49 of 180 in the last plan: the laws and inverses (closing rows come from the loops)
  EXPECT_GT(checked, 0);
  experiments::RunConfig cfg;
  cfg.options.set("skip_exact_rows", "false");
  experiments::History h;
  auto s = experiments::run_euler(reference_model(), cfg, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_EQ(nlohmann::json::parse(s.to_json()).at("backend").at("checked_rows").get<long>(), rows);
  ASSERT_EQ(h.data.size(), ref.data.size());
  EXPECT_TRUE(h.data == ref.data);
  EXPECT_EQ(s.max_scaled_residual, d.max_scaled_residual);
}
