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
                      Case{"broyden_few_updates", "broyden", {{"max_updates", "2"}}}),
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
    EXPECT_EQ(defaults["tolerance"], "1e-8");
    EXPECT_EQ(defaults["max_iterations"], "50");
    EXPECT_EQ(defaults["line_search"], "natural");
    EXPECT_EQ(defaults["armijo"], "1e-4");
    EXPECT_EQ(defaults["min_step"], "1e-8");
    // Every documented option is accepted at its default.
    OptionMap all;
    for (const auto& d : b.options) all.set(d.key, d.default_value);
    EXPECT_NO_THROW(b.make(all)) << name;
  }
  std::map<std::string, std::string> broyden;
  for (const auto& d : info("broyden").options) broyden[d.key] = d.default_value;
  EXPECT_EQ(broyden["jacobian_on_failure"], "true");
  EXPECT_EQ(broyden["reuse_jacobian_across_solves"], "false");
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
    for (const char* v : {"natural", "armijo", "none", "true", "false", "1", "0", "yes", "off"})
      EXPECT_NO_THROW(b.make(opts({{"line_search", v}}))) << name << " line_search=" << v;
    try {
      b.make(opts({{"line_search", "maybe"}}));
    } catch (const OptionError& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("natural, armijo or none"), std::string::npos) << w;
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
    EXPECT_NE(armijo.report.reason.find("max_iterations (50)"), std::string::npos) << name << ": " << armijo.report.reason;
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
    EXPECT_NE(o.report.reason.find("natural monotonicity test failed at lambda = "), std::string::npos)
        << name << ": " << o.report.reason;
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
  EXPECT_NE(o.report.reason.find("max_iterations"), std::string::npos) << o.report.reason;
  EXPECT_EQ(report_problems(o, p), "");
}

}  // namespace
