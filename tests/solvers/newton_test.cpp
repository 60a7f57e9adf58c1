// The `newton` and `broyden` back ends on the small problems of test_problems.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "algebraic_backend_suite.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

INSTANTIATE_TEST_SUITE_P(
    Newton, AlgebraicBackend,
    ::testing::Values(Case{"newton", "newton", {}}, Case{"newton_armijo", "newton", {{"line_search", "armijo"}}},
                      Case{"newton_none", "newton", {{"line_search", "none"}}},
                      Case{"newton_full_steps", "newton", {{"line_search", "false"}}},
                      Case{"newton_natural_exact", "newton", {{"line_search", "natural"}, {"min_step", "1e-12"}}},
                      Case{"broyden", "broyden", {}},
                      Case{"broyden_armijo", "broyden", {{"line_search", "armijo"}}},
                      Case{"broyden_none", "broyden", {{"line_search", "none"}}},
                      Case{"broyden_reuse", "broyden", {{"reuse_jacobian_across_solves", "true"}}},
                      Case{"broyden_few_updates", "broyden", {{"max_updates", "2"}}},
                      Case{"newton_nonmonotone", "newton", {{"line_search", "nonmonotone"}}},
                      Case{"newton_nonmonotone_start", "newton",
                           {{"line_search", "nonmonotone"}, {"nonmonotone_start", "3"}}},
                      Case{"broyden_nonmonotone", "broyden", {{"line_search", "nonmonotone"}}},
                      Case{"broyden_nonmonotone_start", "broyden",
                           {{"line_search", "nonmonotone"}, {"nonmonotone_start", "3"}, {"nonmonotone_memory", "4"}}}),
    [](const ::testing::TestParamInfo<Case>& i) { return i.param.label; });

TEST(NewtonBackends, AreRegisteredWithDocumentedOptions) {
  for (const char* name : {"newton", "broyden"}) {
    const BackendInfo& b = info(name);
    EXPECT_EQ(b.kind, BackendKind::Algebraic);
    EXPECT_FALSE(b.summary.empty());
    EXPECT_TRUE(b.make);
    std::map<std::string, std::string> defaults;
    for (const auto& d : b.options) {
      EXPECT_FALSE(d.help.empty()) << name << " " << d.key;
      defaults[d.key] = d.default_value;
    }
    // Every documented option is accepted at its default.
    OptionMap all;
    for (const auto& d : b.options) all.set(d.key, d.default_value);
    EXPECT_NO_THROW(b.make(all)) << name;
  }
}

TEST(NewtonBackends, RejectUnknownAndMalformedOptions) {
  for (const char* name : {"newton", "broyden"}) {
    const BackendInfo& b = info(name);
    EXPECT_THROW(b.make(opts({{"tolerence", "1e-8"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"max_iterations", "0"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"tolerance", "-1"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"armijo", "1.5"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"line_search", "maybe"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"line_search", "Natural"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"min_step", "0"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"min_step", "1"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"line_search", "Nonmonotone"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"nonmonotone_memory", "-1"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"nonmonotone_memory", "2.5"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"nonmonotone_start", "-1"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"nonmonotone_start", "many"}})), OptionError) << name;
    EXPECT_NO_THROW(b.make(opts({{"line_search", "nonmonotone"}, {"nonmonotone_memory", "0"}, {"nonmonotone_start", "0"}})))
        << name;
    for (const char* v : {"natural", "armijo", "nonmonotone", "none", "true", "false", "1", "0", "yes", "off"})
      EXPECT_NO_THROW(b.make(opts({{"line_search", v}}))) << name << " line_search=" << v;
    try {
      b.make(opts({{"line_search", "maybe"}}));
    } catch (const OptionError& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("one of natural, armijo, nonmonotone, none"), std::string::npos) << w;
    }
  }
  EXPECT_THROW(info("newton").make(opts({{"jacobian_on_failure", "true"}})), OptionError);
  EXPECT_THROW(info("broyden").make(opts({{"max_updates", "0"}})), OptionError);
}

TEST(NewtonBackends, NewtonSolvesOnceAndFactorisesOncePerIteration) {
  for (const char* ls : {"armijo", "none"}) {
    auto s = info("newton").make(opts({{"line_search", ls}}));
    BroydenTridiagonal p;
    Outcome o = run(*s, p);
    ASSERT_TRUE(o.report.converged) << ls << ": " << o.report.reason;
    EXPECT_EQ(o.report.jacobian_evaluations, o.report.iterations) << ls;
    EXPECT_EQ(o.report.linear_solves, o.report.iterations) << ls;
    EXPECT_LE(o.report.iterations, 8) << ls;
  }
}

// natural: one factorisation per iteration, and one more solve (the simplified correction) per
// trial point, except the last trial, whose residual met the tolerance and needed no test.
TEST(NewtonBackends, NaturalCountsOneSimplifiedCorrectionPerTrialPoint) {
  auto s = info("newton").make(OptionMap{});
  for (int which = 0; which < 2; ++which) {
    BroydenTridiagonal bt;
    StartUp su;
    TestSystem& p = which == 0 ? static_cast<TestSystem&>(bt) : su;
    Outcome o = run(*s, p);
    ASSERT_TRUE(o.report.converged) << o.report.reason;
    EXPECT_EQ(report_problems(o, p), "");
    EXPECT_EQ(o.report.jacobian_evaluations, o.report.iterations);
    const int trials = o.report.residual_evaluations - 1;
    EXPECT_EQ(o.report.linear_solves, o.report.iterations + trials - 1) << o.report.reason;
  }
}

// The old boolean values of line_search are the Armijo search (true) and full steps (false).
TEST(NewtonBackends, OldBooleanLineSearchValuesKeepTheirMeaning) {
  for (const char* name : {"newton", "broyden"}) {
    for (auto [old_value, new_value] : {std::pair{"true", "armijo"}, std::pair{"false", "none"}}) {
      StartUp p1, p2;
      Outcome a = run(*info(name).make(opts({{"line_search", old_value}})), p1);
      Outcome b = run(*info(name).make(opts({{"line_search", new_value}})), p2);
      EXPECT_EQ(a.report.iterations, b.report.iterations) << name << " " << old_value;
      EXPECT_EQ(a.report.residual_evaluations, b.report.residual_evaluations) << name << " " << old_value;
      EXPECT_EQ(a.report.reason, b.report.reason) << name << " " << old_value;
      EXPECT_EQ(a.x, b.x) << name << " " << old_value;
    }
  }
}

// The start-up's overshoot: natural damping converges in few iterations, Armijo creeps.
TEST(NewtonBackends, NaturalDampingBeatsArmijoOnTheStartUpOvershoot) {
  for (const char* name : {"newton", "broyden"}) {
    StartUp pn, pa, pf;
    Outcome natural = run(*info(name).make(OptionMap{}), pn);
    Outcome armijo = run(*info(name).make(opts({{"line_search", "armijo"}})), pa);
    Outcome full = run(*info(name).make(opts({{"line_search", "none"}})), pf);
    ASSERT_TRUE(natural.report.converged) << name << ": " << natural.report.reason;
    EXPECT_LE(natural.report.iterations, 15) << name << ": " << natural.report.reason;
    EXPECT_LE(scaled_distance(pn, natural.x, pn.root), 1e-6) << name;
    EXPECT_EQ(report_problems(natural, pn), "") << name;
    // Armijo: no convergence within the default 50 iterations.
    EXPECT_FALSE(armijo.report.converged) << name << ": " << armijo.report.reason;
    EXPECT_EQ(armijo.report.termination, Termination::MaxIterations) << armijo.report.brief();
    EXPECT_EQ(report_problems(armijo, pa), "") << name;
    // Full steps overshoot and come back: they converge here too (as on the engine).
    EXPECT_TRUE(full.report.converged) << name << ": " << full.report.reason;
    EXPECT_EQ(report_problems(full, pf), "") << name;
  }
}

// The test is on corrections, not residuals: reweighting an equation changes nothing but the
// last digits (and the tolerance test), while Armijo's merit function changes with the weight.
TEST(NewtonBackends, NaturalDampingIsInvariantUnderEquationScaling) {
  StartUp light, heavy;
  heavy.w_weight = 1e2;
  auto s = info("newton").make(OptionMap{});
  Outcome l = run(*s, light), h = run(*s, heavy);
  ASSERT_TRUE(l.report.converged && h.report.converged) << l.report.reason << " / " << h.report.reason;
  EXPECT_EQ(l.report.iterations, h.report.iterations);
  EXPECT_EQ(l.report.residual_evaluations, h.report.residual_evaluations);
  StartUp light_a, heavy_a;
  heavy_a.w_weight = 1e2;
  auto a = info("newton").make(opts({{"line_search", "armijo"}}));
  Outcome la = run(*a, light_a), ha = run(*a, heavy_a);
  EXPECT_TRUE(ha.report.converged) << ha.report.reason;
  EXPECT_LE(ha.report.iterations, 15) << ha.report.reason;
  EXPECT_FALSE(la.report.converged) << la.report.reason;
}

// Failure is reported by the test, with the damping factor, not as a vague stall.
TEST(NewtonBackends, NaturalReportsTheFailedMonotonicityTest) {
  for (const char* name : {"newton", "broyden"}) {
    StartUp p;
    Outcome o = run(*info(name).make(opts({{"min_step", "0.5"}})), p);
    EXPECT_FALSE(o.report.converged) << name;
    EXPECT_EQ(o.report.termination, Termination::Stagnation) << o.report.brief();
    EXPECT_EQ(report_problems(o, p), "") << name;
  }
}

TEST(NewtonBackends, BroydenUsesOneJacobianOnAnEasyProblem) {
  auto s = info("broyden").make(OptionMap{});
  BroydenTridiagonal p;
  Outcome o = run(*s, p);
  ASSERT_TRUE(o.report.converged) << o.report.reason;
  EXPECT_EQ(o.report.jacobian_evaluations, 1) << o.report.reason;
  EXPECT_EQ(report_problems(o, p), "");
}

TEST(NewtonBackends, BroydenReusesItsMatrixAcrossSolvesWhenAsked) {
  auto s = info("broyden").make(opts({{"reuse_jacobian_across_solves", "true"}}));
  PhysicalChain p;
  Outcome first = run(*s, p);
  ASSERT_TRUE(first.report.converged) << first.report.reason;
  p.p_in = 5.01e6;
  Outcome second = run(*s, p, first.x);
  ASSERT_TRUE(second.report.converged) << second.report.reason;
  EXPECT_EQ(second.report.jacobian_evaluations, 0) << second.report.reason;
}

TEST(NewtonBackends, ToleranceOptionIsTheConvergenceTest) {
  auto loose = info("newton").make(opts({{"tolerance", "1e-3"}}));
  auto tight = info("newton").make(opts({{"tolerance", "1e-13"}}));
  BroydenTridiagonal p;
  Outcome a = run(*loose, p), b = run(*tight, p);
  ASSERT_TRUE(a.report.converged && b.report.converged);
  EXPECT_LE(a.report.residual_norm, 1e-3);
  EXPECT_LE(b.report.residual_norm, 1e-13);
  EXPECT_LT(a.report.iterations, b.report.iterations);
  EXPECT_EQ(report_problems(a, p, 1e-3), "");
}

TEST(NewtonBackends, IterationCapIsReported) {
  auto s = info("newton").make(opts({{"max_iterations", "1"}}));
  BroydenTridiagonal p;
  Outcome o = run(*s, p);
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(o.report.iterations, 1);
  EXPECT_EQ(o.report.termination, Termination::MaxIterations) << o.report.brief();
  EXPECT_EQ(report_problems(o, p), "");
}

// ---- line_search = nonmonotone (Grippo-Lampariello-Lucidi, with an optional nonmonotone start)

// With no memory and no free steps the nonmonotone test is Armijo's, to the bit.
TEST(NewtonBackends, NonmonotoneWithoutMemoryIsArmijo) {
  for (const char* name : {"newton", "broyden"}) {
    for (int which = 0; which < 3; ++which) {
      Rosenbrock ra, rn;
      StartUp sa, sn;
      BroydenTridiagonal ba, bn;
      TestSystem& pa = which == 0 ? static_cast<TestSystem&>(ra) : which == 1 ? static_cast<TestSystem&>(sa) : ba;
      TestSystem& pn = which == 0 ? static_cast<TestSystem&>(rn) : which == 1 ? static_cast<TestSystem&>(sn) : bn;
      Outcome a = run(*info(name).make(opts({{"line_search", "armijo"}})), pa);
      Outcome m = run(*info(name).make(opts({{"line_search", "nonmonotone"}, {"nonmonotone_memory", "0"}})), pn);
      EXPECT_EQ(a.x, m.x) << name << " problem " << which;
      EXPECT_EQ(a.report.iterations, m.report.iterations) << name << " problem " << which;
      EXPECT_EQ(a.report.residual_evaluations, m.report.residual_evaluations) << name << " problem " << which;
      EXPECT_EQ(a.report.converged, m.report.converged) << name << " problem " << which;
    }
  }
}

// The start-up overshoot: the GLL reference is the max over the memory, but the memory starts at
// f(z0), so the first step is cut as by Armijo and plain GLL creeps as Armijo does. A
// nonmonotone start (one free full step) lets the overshoot into the memory, and Newton then
// converges as with full steps.
TEST(NewtonBackends, NonmonotoneStartConvergesOnTheStartUpOvershoot) {
  for (const char* name : {"newton", "broyden"}) {
    StartUp pg, p1, pf;
    Outcome gll = run(*info(name).make(opts({{"line_search", "nonmonotone"}})), pg);
    EXPECT_FALSE(gll.report.converged) << name << ": " << gll.report.reason;
    EXPECT_EQ(gll.report.termination, Termination::MaxIterations) << gll.report.brief();
    EXPECT_EQ(report_problems(gll, pg), "") << name;

    Outcome start = run(*info(name).make(opts({{"line_search", "nonmonotone"}, {"nonmonotone_start", "1"}})), p1);
    ASSERT_TRUE(start.report.converged) << name << ": " << start.report.reason;
    EXPECT_LE(start.report.iterations, 12) << name << ": " << start.report.reason;
    EXPECT_LE(scaled_distance(p1, start.x, p1.root), 1e-6) << name;
    EXPECT_EQ(report_problems(start, p1), "") << name;
    EXPECT_EQ(start.report.reason.find("watchdog"), std::string::npos) << name << ": " << start.report.reason;
    // Here every Newton step after the first is accepted at lambda = 1: the same iterates as
    // full steps.
    Outcome full = run(*info(name).make(opts({{"line_search", "none"}})), pf);
    EXPECT_EQ(start.report.iterations, full.report.iterations) << name;
    EXPECT_EQ(start.x, full.x) << name;
  }
}

// Newton: one Jacobian, one factorisation and one solve per iteration, also with free steps.
TEST(NewtonBackends, NonmonotoneNewtonCountsOneSolvePerIteration) {
  for (const char* k : {"0", "2"}) {
    auto s = info("newton").make(opts({{"line_search", "nonmonotone"}, {"nonmonotone_start", k}}));
    Rosenbrock p;
    Outcome o = run(*s, p);
    ASSERT_TRUE(o.report.converged) << k << ": " << o.report.reason;
    EXPECT_EQ(o.report.jacobian_evaluations, o.report.iterations) << k;
    EXPECT_EQ(o.report.linear_solves, o.report.iterations) << k;
    EXPECT_EQ(report_problems(o, p), "") << k;
  }
}

// FalseValleys from x = 2: the free full step jumps to x = -20.7, and the nonmonotone search from
// there fails in a false valley of |r| whose f is above f(start); the watchdog goes back to the
// start (the best point) and the search without free steps reaches the root. Full steps diverge.
TEST(NewtonBackends, NonmonotoneWatchdogReturnsToTheBestPoint) {
  FalseValleys pw, pf, pa;
  Outcome w = run(*info("newton").make(opts({{"line_search", "nonmonotone"}, {"nonmonotone_start", "1"}})), pw);
  ASSERT_TRUE(w.report.converged) << w.report.reason;
  EXPECT_NE(w.report.reason.find("1 watchdog return to the best point"), std::string::npos) << w.report.reason;
  EXPECT_LE(scaled_distance(pw, w.x, pw.root), 1e-6);
  EXPECT_EQ(report_problems(w, pw), "");
  EXPECT_EQ(w.report.jacobian_evaluations, w.report.iterations);  // the failed iteration counts

  Outcome full = run(*info("newton").make(opts({{"line_search", "none"}})), pf);
  EXPECT_FALSE(full.report.converged) << full.report.reason;
  Outcome armijo = run(*info("newton").make(opts({{"line_search", "armijo"}})), pa);
  EXPECT_TRUE(armijo.report.converged) << armijo.report.reason;
  EXPECT_LT(armijo.report.iterations, w.report.iterations);
}

// With memory 0 the same free step ends in the first false valley, x = -4 pi/3, whose f is below
// f(start): the best point is where the search failed, so there is no return, and the failure is
// reported as the nonmonotone search's.
TEST(NewtonBackends, NonmonotoneWatchdogKeepsABetterPointAndReportsTheFailure) {
  FalseValleys p;
  Outcome o = run(*info("newton").make(opts({{"line_search", "nonmonotone"},
                                                {"nonmonotone_start", "1"},
                                                {"nonmonotone_memory", "0"}})),
                  p);
  EXPECT_FALSE(o.report.converged) << o.report.reason;
  EXPECT_EQ(o.report.termination, Termination::Stagnation) << o.report.brief();
  EXPECT_EQ(o.report.reason.find("watchdog"), std::string::npos) << o.report.reason;
  EXPECT_NEAR(o.x[0], -4.0 * std::acos(-1.0) / 3.0, 1e-3);
  EXPECT_EQ(report_problems(o, p), "");
}

}  // namespace
