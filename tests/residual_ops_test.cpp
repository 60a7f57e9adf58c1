// The full residual runs through prepared ops (EngineModel::residuals, after every step), and so
// does a single one (EngineModel::residual, the loops' closing equations); the templated
// residual<double> is the reference. They must agree bit for bit, in every mode the
// start-up passes through and off the solution (negative flows, closed valves, dry nodes, and
// states off their trajectory in the same mode).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "experiments/euler_run.hpp"
#include "tests/engine_fixture.hpp"
#include "tests/residual_match.hpp"

using namespace lpesim;
using lpesim::testing::mismatches;

TEST(ResidualOps, MatchTheTemplatedResidualAtTheDesignPoint) {
  const auto& m = lpesim::testing::reference_model();
  auto y = m.design_states(), x = m.design_unknowns();
  std::string what;
  EXPECT_EQ(mismatches(m, y, x, m.mode_from_states(y.data()), m.design_time(), &what), 0) << what;
}

TEST(ResidualOps, MatchTheTemplatedResidualThroughTheStartUpAndOffTheSolution) {
  const auto& m = lpesim::testing::reference_model();
  experiments::RunConfig cfg;
  cfg.t_end_s = 1.5;
  cfg.dt_s = 1e-4;
  int states = 0, bad = 0;
  std::string what;
  std::vector<model::Mode> modes_seen;
  cfg.observer = [&](long k, double t, const double* yp, const double* xp, const model::Mode& mode) {
    if (k % 250 != 0) return true;
    std::vector<double> y(yp, yp + m.n_states()), x(xp, xp + m.n_unknowns());
    bad += mismatches(m, y, x, mode, t, &what);
    // Off the solution: every unknown moved by up to 150 % of its scale, so flows reverse.
    for (int i = 0; i < m.n_unknowns(); ++i) x[i] += 1.5 * m.unknowns()[i].scale * std::sin(0.7 * i + k);
    bad += mismatches(m, y, x, mode, t, &what);
    // And the states too, in the same mode: a diaphragm on its stop that moves, for instance.
    for (int j = 0; j < m.n_states(); ++j) y[j] += 0.5 * m.states()[j].scale * std::cos(0.3 * j + k);
    bad += mismatches(m, y, x, mode, t, &what);
    ++states;
    bool seen = false;
    for (auto& s : modes_seen) seen = seen || s == mode;
    if (!seen) modes_seen.push_back(mode);
    return true;
  };
  experiments::History h;
  auto s = experiments::run_euler(m, cfg, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_GT(states, 50);
  EXPECT_GE(modes_seen.size(), 8u);  // filling, ignitions, stops: the mode-dependent forms
  EXPECT_EQ(bad, 0) << what;
}

namespace {
// Every closed form the model has, prepared, against solve_for (single steps: every equation
// for every unknown it holds) and against solve_sequence (every definition in turn, with the
// chambers' runs of table lookups linked): the same count solved and the same x, bit for bit.
int prepared_mismatches(const model::EngineModel& m, const std::vector<double>& y, const std::vector<double>& x,
                        const model::Mode& mode, double t, std::string* first, int* solved) {
  std::vector<double> delayed(m.delay_sources().size(), 0.0);
  for (size_t k = 0; k < delayed.size(); ++k) delayed[k] = x[m.delay_sources()[k].var];
  model::Context c{&mode, t, delayed.data()};
  int bad = 0;
  auto differ = [](const std::vector<double>& a, const std::vector<double>& b) {
    return std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) != 0;
  };
  for (int i = 0; i < m.n_unknowns(); ++i) {
    const model::Eq& q = m.equations()[i];
    for (int k = 0; k < q.nv; ++k) {
      std::vector<double> xp = x, xs = x;
      model::PreparedOp op = m.prepare(i, q.v[k]);
      const int np = m.solve_prepared(&op, 1, xp.data(), y.data(), c);
      const bool ns = m.solve_for(i, q.v[k], xs.data(), y.data(), c);
      *solved += ns;
      if (np != (ns ? 1 : 0) || differ(xp, xs)) {
        if (!bad && first) *first = m.equation_names()[i] + " for " + m.unknowns()[q.v[k]].name;
        ++bad;
      }
    }
  }
  std::vector<int> eq, var;
  for (auto [e, v] : m.definitions()) { eq.push_back(e); var.push_back(v); }
  std::vector<model::PreparedOp> ops;
  for (size_t k = 0; k < eq.size(); ++k) ops.push_back(m.prepare(eq[k], var[k]));
  model::EngineModel::link_lookups(ops.data(), static_cast<int>(ops.size()));
  std::vector<double> xp = x, xs = x;
  const int n = static_cast<int>(eq.size());
  const int np = m.solve_prepared(ops.data(), n, xp.data(), y.data(), c);
  const int ns = m.solve_sequence(eq.data(), var.data(), n, xs.data(), y.data(), c);
  if (np != ns || differ(xp, xs)) {
    if (!bad && first) *first = "the definitions in sequence: " + std::to_string(np) + " vs " + std::to_string(ns) + " solved";
    ++bad;
  }
  // The steps it solved, ended by end_op (how a nested plan's sequences run), from their start
  // (which reaches the end) and from midway.
  std::vector<model::PreparedOp> ended(ops.begin(), ops.begin() + np);
  ended.push_back(model::EngineModel::end_op());
  for (int from : {0, np / 2}) {
    std::vector<double> xe = x, xb = x;
    const int ne = m.solve_prepared_to_end(ended.data() + from, xe.data(), y.data(), c);
    const int nb = m.solve_prepared(ended.data() + from, np - from, xb.data(), y.data(), c);
    if (ne != nb || (from == 0 && ne != np) || differ(xe, xb)) {
      if (!bad && first) *first = "the definitions to end_op from " + std::to_string(from) + ": " + std::to_string(ne) +
                                  " vs " + std::to_string(nb) + " solved";
      ++bad;
    }
  }
  return bad;
}
}  // namespace

TEST(PreparedSteps, SolveBitForBitWhatSolveForSolvesThroughTheStartUpAndOffTheSolution) {
  const auto& m = lpesim::testing::reference_model();
  experiments::RunConfig cfg;
  cfg.t_end_s = 1.5;
  cfg.dt_s = 1e-4;
  int states = 0, bad = 0, solved = 0;
  std::string what;
  cfg.observer = [&](long k, double t, const double* yp, const double* xp, const model::Mode& mode) {
    if (k % 500 != 0) return true;
    std::vector<double> y(yp, yp + m.n_states()), x(xp, xp + m.n_unknowns());
    bad += prepared_mismatches(m, y, x, mode, t, &what, &solved);
    for (int i = 0; i < m.n_unknowns(); ++i) x[i] += 1.5 * m.unknowns()[i].scale * std::sin(0.7 * i + k);
    bad += prepared_mismatches(m, y, x, mode, t, &what, &solved);
    for (int j = 0; j < m.n_states(); ++j) y[j] += 0.5 * m.states()[j].scale * std::cos(0.3 * j + k);
    bad += prepared_mismatches(m, y, x, mode, t, &what, &solved);
    ++states;
    return true;
  };
  experiments::History h;
  auto s = experiments::run_euler(m, cfg, h);
  ASSERT_FALSE(s.failed) << s.failure_reason;
  EXPECT_GT(states, 20);
  EXPECT_GT(solved, states * m.n_unknowns());  // closed forms for more than one unknown each
  EXPECT_EQ(bad, 0) << what;
}
