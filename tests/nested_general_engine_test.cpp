// The general nested back end (a plan from the incidence structure: block triangular form and
// tearing, no flow graph) on the engine's step system at the design point: how it fares, for
// the record (issue 8). Only the honesty of its report is asserted; whether it converges is
// printed, as are its plan and cost next to the follow-the-liquid plan's from the same guess.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "experiments/engine_system.hpp"
#include "solvers/nested/nested_solver.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;

TEST(NestedGeneral, OnTheEngineStepSystemAtTheDesignPoint) {
  const auto& m = lpesim::testing::reference_model();
  std::vector<double> y = m.design_states(), exact = m.design_unknowns(), delayed(m.delay_sources().size(), 0.0);
  model::Mode mode = m.mode_from_states(y.data());
  experiments::EngineStepSystem sys(m);
  sys.set_step(y.data(), m.design_time(), &mode, delayed.data());
  std::vector<double> guess = exact;
  for (size_t i = 0; i < guess.size(); ++i) guess[i] *= 1.0 + 0.01 * std::sin(2.0 + i);  // up to 1 % off

  solvers::nested::NestedOptions go;
  go.follow_graph = false;  // the engine's system offers its flow graph: not followed here
  solvers::nested::NestedSolver general(go);  // order = auto
  general.plan_from_incidence(sys);
  const auto& s = general.incidence_summary();
  EXPECT_EQ(s.depth, general.depth());
  std::vector<double> x = guess;
  const auto rep = general.solve(sys, x.data());
  std::vector<double> r(m.n_unknowns());
  sys.residual(x.data(), r.data());
  double norm = 0;
  for (double v : r) norm = std::max(norm, std::abs(v));
  EXPECT_EQ(rep.residual_norm, norm) << "the report must state the residual at the returned x";
  EXPECT_EQ(rep.converged, norm <= 1e-8);
  double dist = 0;
  for (int i = 0; i < m.n_unknowns(); ++i) dist = std::max(dist, std::abs(x[i] - exact[i]) / m.unknowns()[i].scale);

  // The pattern is the union over the model's modes: a matched (equation, unknown) pair may be
  // structurally there but numerically absent in this mode. Count the plan's assignments whose
  // equation does not move with their unknown at the design point.
  int assigns = 0, flat = 0;
  std::string first_flat;
  std::function<void(const std::vector<solvers::nested::Step>&)> visit = [&](const auto& steps) {
    for (const auto& st : steps) {
      if (st.kind == solvers::nested::Step::Loop) {
        visit(general.plan().loops[st.loop].body);
        continue;
      }
      ++assigns;
      std::vector<double> xe = exact;
      if (sys.derivative_one(st.eq, st.var, xe.data()) == 0.0) {
        if (!flat++) first_flat = sys.equation_name(st.eq) + " / " + sys.variable_name(st.var);
      }
    }
  };
  visit(general.plan().steps);

  solvers::nested::NestedSolver liquid;
  std::vector<double> xl = guess;
  const auto repl = liquid.solve(sys, xl.data());

  std::printf("general nested (order=auto) on the engine step, %d unknowns: %d blocks (largest %d), %d torn "
              "blocks, %d tears, %zu loops, depth %d\n"
              "  from design_unknowns perturbed by up to 1 %%: %s; |r|max %.3g, scaled distance to design %.3g, "
              "%ld equation evaluations, %d loop iterations\n  %s\n"
              "  %d of its %d assignments solve an equation that does not depend on its unknown at the design point "
              "(first, equation / unknown: %s)\n"
              "follow-the-liquid nested from the same guess: %s; %ld equation evaluations, %d loop iterations, depth %d\n",
              m.n_unknowns(), s.blocks, s.largest_block, s.torn_blocks, s.tears, general.plan().loops.size(),
              general.depth(), rep.converged ? "converged" : "did not converge", rep.residual_norm, dist,
              general.equation_evaluations(), rep.iterations, rep.reason.c_str(), flat, assigns, first_flat.c_str(),
              repl.converged ? "converged" : "did not converge", liquid.equation_evaluations(), repl.iterations,
              liquid.depth());
  std::printf("the general plan: %s", general.plan().describe(sys).c_str());
  RecordProperty("general_converged", rep.converged ? "true" : "false");
  RecordProperty("general_depth", general.depth());
  RecordProperty("general_tears", s.tears);
}
