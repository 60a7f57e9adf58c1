// The `ptc` back end (pseudo-transient continuation with SER) and the shifted factorisation of
// SparseJacobianLU it uses, on small problems with known roots.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "algebraic_backend_suite.hpp"
#include "solvers/backends/backends.hpp"
#include "solvers/backends/sparse_lu.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

// The generic suite needs convergence on Rosenbrock and PhysicalChain, whose pseudo-time flows
// dz/dtau = -r(z) are unstable at the root (see UnstableFlowIsReportedHonestly): run it with a
// dtau0 so large that the iteration is Newton's from the start, which checks the plumbing
// (binding, reuse across systems, warm starts, honest reports, failures).
INSTANTIATE_TEST_SUITE_P(Ptc, AlgebraicBackend,
                         ::testing::Values(Case{"ptc_newton_limit", "ptc", {{"dtau0", "1e12"}}}),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.label; });

// r0 = 2 z0 - z1 - 1, r1 = z0 - 1: linear, root (1, 1), J = [[2, -1], [1, 0]] with eigenvalues
// 1, 1 (a stable flow), and no (1, 1) entry in the pattern.
class MissingDiagonal : public TestSystem {
 public:
  MissingDiagonal() {
    set_structure({{0, 1}, {0}});
    start = {0.0, 0.0};
    root = {1.0, 1.0};
  }

 protected:
  void eval_residual(const double* x, double* r) override {
    r[0] = 2.0 * x[0] - x[1] - 1.0;
    r[1] = x[0] - 1.0;
  }
  void eval_jacobian(const double*, double* v) override {
    v[0] = 2.0;
    v[1] = -1.0;
    v[2] = 1.0;
  }
};

// r = log x - 1, root e, NaN for x < 0. From x = 10 the Newton step lands at x = -3.0.
class Log : public TestSystem {
 public:
  Log() {
    set_structure({{0}});
    start = {10.0};
    root = {std::exp(1.0)};
  }

 protected:
  void eval_residual(const double* x, double* r) override { r[0] = std::log(x[0]) - 1.0; }
  void eval_jacobian(const double* x, double* v) override { v[0] = 1.0 / x[0]; }
};

std::map<std::string, std::string> defaults_of(const std::string& name) {
  std::map<std::string, std::string> d;
  for (const auto& o : info(name).options) d[o.key] = o.default_value;
  return d;
}

TEST(PtcBackend, IsRegisteredWithDocumentedOptions) {
  const BackendInfo& b = info("ptc");
  EXPECT_EQ(b.kind, BackendKind::Algebraic);
  EXPECT_FALSE(b.summary.empty());
  EXPECT_TRUE(b.make);
  for (const auto& o : b.options) EXPECT_FALSE(o.help.empty()) << o.key;
  const auto d = defaults_of("ptc");
  EXPECT_EQ(d.size(), 6u);
  EXPECT_EQ(d.at("linear_solver"), "eigen");
  EXPECT_EQ(d.at("tolerance"), "1e-8");
  EXPECT_EQ(d.at("max_iterations"), "100");
  EXPECT_EQ(d.at("dtau0"), "auto");
  EXPECT_EQ(d.at("dtau_max"), "inf");
  EXPECT_EQ(d.at("dtau_increment"), "1");
  OptionMap all;
  for (const auto& o : b.options) all.set(o.key, o.default_value);
  EXPECT_NO_THROW(b.make(all));
  bool listed = false;
  for (const BackendInfo& a : algebraic_backends()) listed = listed || a.name == "ptc";
  EXPECT_TRUE(listed);
}

TEST(PtcBackend, RejectsUnknownAndMalformedOptions) {
  const BackendInfo& b = info("ptc");
  EXPECT_THROW(b.make(opts({{"dtau", "1"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"line_search", "armijo"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"max_iterations", "0"}})), OptionError);
  EXPECT_THROW(b.make(opts({{"tolerance", "0"}})), OptionError);
  for (const char* v : {"0", "-1", "inf", "nan", "Auto", "x"}) EXPECT_THROW(b.make(opts({{"dtau0", v}})), OptionError) << v;
  for (const char* v : {"0", "-1", "nan", "big"}) EXPECT_THROW(b.make(opts({{"dtau_max", v}})), OptionError) << v;
  for (const char* v : {"0.5", "0", "inf", "nan"})
    EXPECT_THROW(b.make(opts({{"dtau_increment", v}})), OptionError) << v;
  EXPECT_THROW(b.make(opts({{"dtau0", "10"}, {"dtau_max", "1"}})), OptionError);
  EXPECT_NO_THROW(b.make(opts({{"dtau0", "1e-3"}, {"dtau_max", "1e3"}, {"dtau_increment", "1.1"}})));
  EXPECT_NO_THROW(b.make(opts({{"dtau_max", "infinity"}})));
}

// On the Broyden tridiagonal system the flow is stable (J is diagonally dominant near the
// root): from a cautious dtau0 = 1e-2 the SER steps grow by orders of magnitude and PTC ends
// as Newton does; the default dtau0 takes fewer iterations.
TEST(PtcBackend, SolvesAStableFlowFromASmallTimeStep) {
  BroydenTridiagonal ref_problem;
  const std::vector<double> ref = reference_root(ref_problem);
  ASSERT_FALSE(ref.empty());
  BroydenTridiagonal small, dflt;
  Outcome s = run(*info("ptc").make(opts({{"dtau0", "1e-2"}})), small);
  ASSERT_TRUE(s.report.converged) << s.report.reason;
  EXPECT_EQ(report_problems(s, small), "");
  EXPECT_LE(scaled_distance(small, s.x, ref), 1e-7);
  EXPECT_NE(s.report.reason.find("dtau0 1.000e-02"), std::string::npos) << s.report.reason;
  EXPECT_GT(s.report.iterations, 10) << s.report.reason;
  // One Jacobian, one factorisation and one solve per step.
  EXPECT_EQ(s.report.jacobian_evaluations, s.report.iterations);
  EXPECT_EQ(s.report.linear_solves, s.report.iterations);
  EXPECT_EQ(s.report.residual_evaluations, s.report.iterations + 1);

  Outcome d = run(*info("ptc").make(OptionMap{}), dflt);
  ASSERT_TRUE(d.report.converged) << d.report.reason;
  EXPECT_EQ(report_problems(d, dflt), "");
  EXPECT_LT(d.report.iterations, s.report.iterations);
}

// dtau_max caps the time step: PTC then never becomes Newton and converges only linearly.
TEST(PtcBackend, CappedTimeStepConvergesMoreSlowly) {
  BroydenTridiagonal capped, free;
  Outcome c = run(*info("ptc").make(opts({{"dtau_max", "0.5"}, {"max_iterations", "1000"}})), capped);
  Outcome f = run(*info("ptc").make(OptionMap{}), free);
  ASSERT_TRUE(c.report.converged) << c.report.reason;
  ASSERT_TRUE(f.report.converged) << f.report.reason;
  EXPECT_GT(c.report.iterations, f.report.iterations + 5) << c.report.reason << " / " << f.report.reason;
  EXPECT_NE(c.report.reason.find("last dtau 5.000e-01"), std::string::npos) << c.report.reason;
  EXPECT_EQ(report_problems(c, capped), "");
}

// With dtau0 huge the shift is negligible and PTC takes Newton's full steps.
TEST(PtcBackend, HugeTimeStepIsNewton) {
  BroydenTridiagonal p, q;
  Outcome ptc = run(*info("ptc").make(opts({{"dtau0", "1e300"}})), p);
  Outcome newton = run(*info("newton").make(opts({{"line_search", "none"}})), q);
  ASSERT_TRUE(ptc.report.converged && newton.report.converged) << ptc.report.reason;
  EXPECT_EQ(ptc.report.iterations, newton.report.iterations);
  EXPECT_LE(scaled_distance(p, ptc.x, newton.x), 1e-9);
}

// The start-up overshoot: with the default dtau0 (1 / |r(z0)|, large here, since the residuals
// are small numbers) PTC behaves like full-step Newton and converges; with a small dtau0 the
// overshoot's growth of |r| keeps dtau small and the iteration creeps, as Armijo does.
TEST(PtcBackend, StartUpOvershoot) {
  StartUp p, q;
  Outcome d = run(*info("ptc").make(OptionMap{}), p);
  ASSERT_TRUE(d.report.converged) << d.report.reason;
  EXPECT_LE(scaled_distance(p, d.x, p.root), 1e-6);
  EXPECT_EQ(report_problems(d, p), "");
  Outcome s = run(*info("ptc").make(opts({{"dtau0", "1e-2"}})), q);
  EXPECT_FALSE(s.report.converged) << s.report.reason;
  EXPECT_EQ(s.report.termination, Termination::MaxIterations) << s.report.brief();
  EXPECT_EQ(report_problems(s, q), "");
}

// FalseValleys: full Newton steps diverge, PTC's SER damping reaches the root.
TEST(PtcBackend, ConvergesWhereFullNewtonStepsDiverge) {
  FalseValleys p, q;
  Outcome ptc = run(*info("ptc").make(OptionMap{}), p);
  ASSERT_TRUE(ptc.report.converged) << ptc.report.reason;
  EXPECT_LE(scaled_distance(p, ptc.x, p.root), 1e-6);
  EXPECT_EQ(report_problems(ptc, p), "");
  Outcome full = run(*info("newton").make(opts({{"line_search", "none"}})), q);
  EXPECT_FALSE(full.report.converged) << full.report.reason;
}

// The identity pairs equation i with unknown i. For Rosenbrock (r0 = 10 (x1 - x0^2),
// r1 = 1 - x0) the flow dz/dtau = -r is a saddle at the root: PTC from the standard start moves
// away and does not converge. The failure is reported, not hidden.
TEST(PtcBackend, UnstableFlowIsReportedHonestly) {
  Rosenbrock p;
  Outcome o = run(*info("ptc").make(OptionMap{}), p);
  EXPECT_FALSE(o.report.converged) << o.report.reason;
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_EQ(o.report.termination, Termination::MaxIterations) << o.report.brief();
}

// A pattern without the (1, 1) entry: the shift is added there all the same.
TEST(PtcBackend, AddsTheShiftWhereThePatternHasNoDiagonal) {
  MissingDiagonal p;
  Outcome o = run(*info("ptc").make(opts({{"dtau0", "0.1"}})), p);
  ASSERT_TRUE(o.report.converged) << o.report.reason;
  EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-8);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_GT(o.report.iterations, 3) << o.report.reason;  // not one Newton step: the shift was there
}

// A trial with a non-finite residual is rejected and retried with dtau / 10, same Jacobian.
TEST(PtcBackend, RejectsNonFiniteTrialsAndShrinksTheTimeStep) {
  Log p;
  Outcome o = run(*info("ptc").make(opts({{"dtau0", "1e6"}})), p);
  ASSERT_TRUE(o.report.converged) << o.report.reason;
  EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-8);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_NE(o.report.reason.find("rejected trials"), std::string::npos) << o.report.reason;
  EXPECT_GT(o.report.linear_solves, o.report.iterations);
  EXPECT_EQ(o.report.jacobian_evaluations, o.report.iterations);
}

TEST(PtcBackend, ToleranceAndIterationCap) {
  BroydenTridiagonal a, b;
  Outcome loose = run(*info("ptc").make(opts({{"tolerance", "1e-3"}})), a);
  ASSERT_TRUE(loose.report.converged) << loose.report.reason;
  EXPECT_LE(loose.report.residual_norm, 1e-3);
  EXPECT_EQ(report_problems(loose, a, 1e-3), "");
  Outcome capped = run(*info("ptc").make(opts({{"max_iterations", "1"}})), b);
  EXPECT_FALSE(capped.report.converged);
  EXPECT_EQ(capped.report.iterations, 1);
  EXPECT_EQ(capped.report.termination, Termination::MaxIterations) << capped.report.brief();
  EXPECT_EQ(report_problems(capped, b), "");
}

// SparseJacobianLU: J + s I for a pattern lacking diagonal entries, against a dense solve.
TEST(SparseJacobianLU, ShiftedFactorisationAddsMissingDiagonalEntries) {
  MissingDiagonal p;
  const SparsityPattern& sp = p.sparsity();
  std::vector<double> v(sp.nnz());
  p.jacobian(p.start.data(), v.data());
  const double b[2] = {1.0, 2.0};
  double x[2];
  std::string why;

  SparseJacobianLU plain;
  plain.build(sp);
  EXPECT_FALSE(plain.has_diagonal());
  EXPECT_FALSE(plain.factorize(v.data(), 0.5, why));
  EXPECT_NE(why.find("without the diagonal"), std::string::npos) << why;
  ASSERT_TRUE(plain.factorize(v.data(), why)) << why;
  plain.solve(b, x);  // [[2, -1], [1, 0]] x = (1, 2): x = (2, 3)
  EXPECT_NEAR(x[0], 2.0, 1e-14);
  EXPECT_NEAR(x[1], 3.0, 1e-14);

  SparseJacobianLU shifted;
  shifted.build(sp, /*with_diagonal=*/true);
  EXPECT_TRUE(shifted.has_diagonal());
  EXPECT_EQ(shifted.size(), 2);
  ASSERT_TRUE(shifted.factorize(v.data(), 0.5, why)) << why;
  shifted.solve(b, x);  // [[2.5, -1], [1, 0.5]] x = (1, 2): det 2.25, x = (2.5, 4) / 2.25
  EXPECT_NEAR(x[0], 2.5 / 2.25, 1e-14);
  EXPECT_NEAR(x[1], 4.0 / 2.25, 1e-14);
  // Shift 0 on the same matrix: J again, the explicit zero diagonal entry changes nothing.
  ASSERT_TRUE(shifted.factorize(v.data(), why)) << why;
  shifted.solve(b, x);
  EXPECT_NEAR(x[0], 2.0, 1e-14);
  EXPECT_NEAR(x[1], 3.0, 1e-14);

  // A singular J + s I is reported, not solved.
  std::vector<double> z = {0.0, 0.0, 0.0};
  EXPECT_FALSE(shifted.factorize(z.data(), why));
  EXPECT_FALSE(why.empty());
}

}  // namespace
