// The `newton` and `broyden` back ends on the small problems of test_problems.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <map>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "solvers/registry.hpp"
// GCC 12 at -O2 and above reports a false -Wrestrict inside std::string's operator+ (GCC bug
// 105651) for test_problems.hpp's "x" + std::to_string(i), depending on what else this file
// inlines.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
#include "test_problems.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

// OptionMap's constructor is ambiguous for a single brace-enclosed pair.
OptionMap opts(std::initializer_list<std::pair<const std::string, std::string>> kv) {
  return OptionMap(std::map<std::string, std::string>(kv));
}

// The start-up's difficulty in three unknowns x = (W [J/kg], C [m/s], P [W/kg]):
//   r0 = (W - a) / 1e8               the expansion work jumps to a = 250 J/kg (weighted lightly,
//                                    like a balance scaled by a large design energy)
//   r1 = (C^2 - 2 W - 1) / s^2       spouting velocity, s = 1400 m/s
//   r2 = (P - 10 C) / 1e4            a power proportional to C, coupled to the others through C
// from W = 0, C = 1, P = 10 (the previous step's solution before the gas expands). The root is
// W = a, C = sqrt(2 a + 1) ~ 22.4. The Newton step from below overshoots C to 251, where r1 is
// 1e4 times the starting |r|: Armijo on 0.5|r|^2 accepts only small steps, while the
// simplified Newton corrections (the natural level) still contract.
class StartUp : public TestSystem {
 public:
  static constexpr double a = 250.0, s = 1400.0;
  double w_weight = 1e8;  // r0's divisor
  StartUp() {
    set_structure({{0}, {0, 1}, {1, 2}}, {1e6, 1400.0, 1.4e4});
    start = {0.0, 1.0, 10.0};
    const double c = std::sqrt(2.0 * a + 1.0);
    root = {a, c, 10.0 * c};
  }

 protected:
  void eval_residual(const double* x, double* r) override {
    r[0] = (x[0] - a) / w_weight;
    r[1] = (x[1] * x[1] - 2.0 * x[0] - 1.0) / (s * s);
    r[2] = (x[2] - 10.0 * x[1]) / 1e4;
  }
  void eval_jacobian(const double* x, double* v) override {
    v[0] = 1.0 / w_weight;
    v[1] = -2.0 / (s * s);
    v[2] = 2.0 * x[1] / (s * s);
    v[3] = -10.0 / 1e4;
    v[4] = 1.0 / 1e4;
  }
};

struct Case {
  std::string label, backend;
  std::map<std::string, std::string> options;
  int warm_iterations = 6;  // cap per warm-started step of a slowly moving root
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.label; }

std::unique_ptr<AlgebraicSolver> make(const Case& c) {
  const BackendInfo* b = find_backend(c.backend);
  if (!b || !b->make) return nullptr;
  return b->make(OptionMap(c.options));
}

class NewtonType : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    solver = make(GetParam());
    ASSERT_NE(solver, nullptr) << "no algebraic back end named " << GetParam().backend;
  }
  std::unique_ptr<AlgebraicSolver> solver;
};

TEST_P(NewtonType, SolvesRosenbrock) {
  Rosenbrock p;
  EXPECT_EQ(solves_to(*solver, p, p.root), "");
}

TEST_P(NewtonType, SolvesPhysicalChainInScaledUnknowns) {
  PhysicalChain p;
  EXPECT_EQ(solves_to(*solver, p, p.root), "");
}

TEST_P(NewtonType, SolvesBroydenTridiagonalToReferenceRoot) {
  BroydenTridiagonal ref_problem;
  std::vector<double> ref = reference_root(ref_problem);
  ASSERT_FALSE(ref.empty());
  ASSERT_LE(ref_problem.residual_norm(ref.data()), 1e-12);
  BroydenTridiagonal p;
  EXPECT_EQ(solves_to(*solver, p, ref), "");
}

TEST_P(NewtonType, ReportsNoRealRootAsFailure) {
  NoRealRoot p;
  EXPECT_EQ(fails_honestly(*solver, p), "");
}

// At x0 = 0 the Jacobian of NoRealRoot is singular: a failure to report, not to crash on.
TEST_P(NewtonType, ReportsSingularJacobianAsFailure) {
  NoRealRoot p;
  Outcome o = run(*solver, p, {0.0, 0.0});
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(report_problems(o, p), "");
}

TEST_P(NewtonType, ReportsNonFiniteStartPoint) {
  PhysicalChain p;
  std::vector<double> x0 = p.start;
  x0[3] = -1.0;  // sqrt of a negative temperature
  Outcome o = run(*solver, p, x0);
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_NE(o.report.reason.find("not finite"), std::string::npos) << o.report.reason;
}

// One instance across systems of different sizes, and warm starts as in a time loop.
TEST_P(NewtonType, ReusesOneInstanceAcrossSystemsAndWarmStarts) {
  Rosenbrock a;
  BroydenTridiagonal b;
  EXPECT_EQ(solves_to(*solver, a, a.root), "");
  Outcome ob = run(*solver, b);
  EXPECT_TRUE(ob.report.converged) << ob.report.reason;
  EXPECT_EQ(solves_to(*solver, a, a.root), "");

  Outcome again = run(*solver, b, ob.x);
  EXPECT_TRUE(again.report.converged);
  EXPECT_EQ(again.report.iterations, 0);
  EXPECT_EQ(again.report.jacobian_evaluations, 0);
  EXPECT_EQ(report_problems(again, b), "");

  PhysicalChain c;
  std::vector<double> x = c.start;
  for (int step = 0; step <= 200; ++step) {
    c.p_in = 5.0e6 + 5.0e3 * step;
    Outcome o = run(*solver, c, x);
    ASSERT_TRUE(o.report.converged) << "step " << step << ": " << o.report.reason;
    ASSERT_EQ(report_problems(o, c), "") << "step " << step;
    if (step > 0) {
      EXPECT_LE(o.report.iterations, GetParam().warm_iterations) << "step " << step;
    }
    x = o.x;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Backends, NewtonType,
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

const BackendInfo& info(const std::string& name) {
  const BackendInfo* b = find_backend(name);
  if (!b) throw std::runtime_error("no back end " + name);
  return *b;
}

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
