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
#include "test_problems.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

// OptionMap's constructor is ambiguous for a single brace-enclosed pair.
OptionMap opts(std::initializer_list<std::pair<const std::string, std::string>> kv) {
  return OptionMap(std::map<std::string, std::string>(kv));
}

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
    ::testing::Values(Case{"newton", "newton", {}}, Case{"newton_full_steps", "newton", {{"line_search", "false"}}},
                      Case{"broyden", "broyden", {}},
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
    EXPECT_EQ(defaults["line_search"], "true");
    EXPECT_EQ(defaults["armijo"], "1e-4");
    EXPECT_EQ(defaults["min_step"], "1e-10");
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
  }
  EXPECT_THROW(info("newton").make(opts({{"jacobian_on_failure", "true"}})), OptionError);
  EXPECT_THROW(info("broyden").make(opts({{"max_updates", "0"}})), OptionError);
}

TEST(NewtonBackends, NewtonSolvesOnceAndFactorisesOncePerIteration) {
  auto s = info("newton").make(OptionMap{});
  BroydenTridiagonal p;
  Outcome o = run(*s, p);
  ASSERT_TRUE(o.report.converged) << o.report.reason;
  EXPECT_EQ(o.report.jacobian_evaluations, o.report.iterations);
  EXPECT_EQ(o.report.linear_solves, o.report.iterations);
  EXPECT_LE(o.report.iterations, 8);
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
