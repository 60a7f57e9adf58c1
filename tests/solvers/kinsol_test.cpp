// The `kinsol`, `kinsol-picard` and `kinsol-anderson` back ends on the problems of test_problems.hpp.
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

// The start-up's difficulty in three unknowns x = (W [J/kg], C [m/s], P [W/kg]):
//   r0 = (W - a) / 1e8               the expansion work jumps to a = 250 J/kg (weighted lightly,
//                                    like a balance scaled by a large design energy)
//   r1 = (C^2 - 2 W - 1) / s^2       spouting velocity, s = 1400 m/s
//   r2 = (P - 10 C) / 1e4            a power proportional to C, coupled to the others through C
// from W = 0, C = 1, P = 10 (the previous step's solution before the gas expands). The root is
// W = a, C = sqrt(2 a + 1) ~ 22.4. The Newton step from below overshoots C to 251, where r1 is
// 1e4 times the starting |r|: KIN_LINESEARCH's merit function 0.5|F|^2 accepts only
// small steps (as in newton_test.cpp, which has the same system).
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

class KinsolType : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    solver = make(GetParam());
    ASSERT_NE(solver, nullptr) << "no algebraic back end named " << GetParam().backend;
  }
  std::unique_ptr<AlgebraicSolver> solver;
};

TEST_P(KinsolType, SolvesRosenbrock) {
  Rosenbrock p;
  EXPECT_EQ(solves_to(*solver, p, p.root), "");
}

TEST_P(KinsolType, SolvesPhysicalChainInScaledUnknowns) {
  PhysicalChain p;
  EXPECT_EQ(solves_to(*solver, p, p.root), "");
}

TEST_P(KinsolType, SolvesBroydenTridiagonalToReferenceRoot) {
  BroydenTridiagonal ref_problem;
  std::vector<double> ref = reference_root(ref_problem);
  ASSERT_FALSE(ref.empty());
  ASSERT_LE(ref_problem.residual_norm(ref.data()), 1e-12);
  BroydenTridiagonal p;
  EXPECT_EQ(solves_to(*solver, p, ref), "");
}

TEST_P(KinsolType, ReportsNoRealRootAsFailure) {
  NoRealRoot p;
  EXPECT_EQ(fails_honestly(*solver, p), "");
}

// At x0 = 0 the Jacobian of NoRealRoot is singular: a failure to report, not to crash on.
TEST_P(KinsolType, ReportsSingularJacobianAsFailure) {
  NoRealRoot p;
  Outcome o = run(*solver, p, {0.0, 0.0});
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(report_problems(o, p), "");
}

TEST_P(KinsolType, ReportsNonFiniteStartPoint) {
  PhysicalChain p;
  std::vector<double> x0 = p.start;
  x0[3] = -1.0;  // sqrt of a negative temperature
  Outcome o = run(*solver, p, x0);
  EXPECT_FALSE(o.report.converged);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_NE(o.report.reason.find("not finite"), std::string::npos) << o.report.reason;
}

// One instance across systems of different sizes, and warm starts as in a time loop.
TEST_P(KinsolType, ReusesOneInstanceAcrossSystemsAndWarmStarts) {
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
    Backends, KinsolType,
    ::testing::Values(Case{"kinsol_klu", "kinsol", {}}, Case{"kinsol_dense", "kinsol", {{"linear_solver", "dense"}}},
                      Case{"kinsol_exact_newton", "kinsol", {{"max_setup_calls", "1"}}},
                      Case{"kinsol_linesearch", "kinsol", {{"strategy", "linesearch"}}},
                      Case{"kinsol_full_steps", "kinsol", {{"strategy", "none"}}},
                      Case{"kinsol_full_steps_dense", "kinsol", {{"strategy", "none"}, {"linear_solver", "dense"}}},
                      Case{"kinsol_full_steps_exact", "kinsol", {{"strategy", "none"}, {"max_setup_calls", "1"}}},
                      Case{"picard_klu", "kinsol-picard", {}},
                      Case{"picard_dense", "kinsol-picard", {{"linear_solver", "dense"}}},
                      Case{"anderson_klu", "kinsol-anderson", {}},
                      Case{"anderson_dense", "kinsol-anderson", {{"linear_solver", "dense"}}},
                      Case{"anderson_depth0", "kinsol-anderson", {{"anderson_depth", "0"}}},
                      Case{"anderson_damped", "kinsol-anderson", {{"damping", "0.8"}}, 10}),
    [](const ::testing::TestParamInfo<Case>& i) { return i.param.label; });

const BackendInfo& info(const std::string& name) {
  const BackendInfo* b = find_backend(name);
  if (!b) throw std::runtime_error("no back end " + name);
  return *b;
}

TEST(KinsolBackends, AreRegisteredWithDocumentedOptions) {
  const std::map<std::string, std::vector<std::string>> expected = {
      {"kinsol", {"tolerance", "max_iterations", "linear_solver", "max_setup_calls", "strategy"}},
      {"kinsol-picard", {"tolerance", "max_iterations", "linear_solver"}},
      {"kinsol-anderson", {"tolerance", "max_iterations", "linear_solver", "anderson_depth", "damping"}},
  };
  for (const auto& [name, keys] : expected) {
    const BackendInfo& b = info(name);
    EXPECT_EQ(b.kind, BackendKind::Algebraic);
    EXPECT_FALSE(b.summary.empty());
    std::map<std::string, std::string> defaults;
    for (const auto& d : b.options) {
      EXPECT_FALSE(d.help.empty()) << name << " " << d.key;
      defaults[d.key] = d.default_value;
    }
    EXPECT_EQ(defaults.size(), keys.size()) << name;
    for (const auto& k : keys) EXPECT_TRUE(defaults.count(k)) << name << " lacks " << k;
    EXPECT_EQ(defaults["tolerance"], "1e-8");
    EXPECT_EQ(defaults["max_iterations"], "50");
    EXPECT_EQ(defaults["linear_solver"], "klu");
    OptionMap all;
    for (const auto& d : b.options) all.set(d.key, d.default_value);
    EXPECT_NO_THROW(b.make(all)) << name;
  }
  std::map<std::string, std::string> aa;
  for (const auto& d : info("kinsol-anderson").options) aa[d.key] = d.default_value;
  EXPECT_EQ(aa["anderson_depth"], "5");
  EXPECT_EQ(aa["damping"], "1.0");
  std::map<std::string, std::string> k;
  for (const auto& d : info("kinsol").options) k[d.key] = d.default_value;
  EXPECT_EQ(k["max_setup_calls"], "10");
  EXPECT_EQ(k["strategy"], "linesearch");
}

TEST(KinsolBackends, RejectUnknownAndMalformedOptions) {
  for (const char* name : {"kinsol", "kinsol-picard", "kinsol-anderson"}) {
    const BackendInfo& b = info(name);
    EXPECT_THROW(b.make(opts({{"bogus", "1"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"linear_solver", "gmres"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"max_iterations", "many"}})), OptionError) << name;
    EXPECT_THROW(b.make(opts({{"tolerance", "0"}})), OptionError) << name;
  }
  EXPECT_THROW(info("kinsol").make(opts({{"max_setup_calls", "0"}})), OptionError);
  EXPECT_THROW(info("kinsol").make(opts({{"strategy", "natural"}})), OptionError);
  EXPECT_THROW(info("kinsol").make(opts({{"strategy", "None"}})), OptionError);
  EXPECT_NO_THROW(info("kinsol").make(opts({{"strategy", "none"}})));
  EXPECT_NO_THROW(info("kinsol").make(opts({{"strategy", "linesearch"}})));
  // The strategy is what distinguishes the other two back ends: not an option of theirs.
  EXPECT_THROW(info("kinsol-picard").make(opts({{"strategy", "none"}})), OptionError);
  EXPECT_THROW(info("kinsol-anderson").make(opts({{"strategy", "none"}})), OptionError);
  EXPECT_THROW(info("kinsol-picard").make(opts({{"max_setup_calls", "1"}})), OptionError);
  EXPECT_THROW(info("kinsol-anderson").make(opts({{"damping", "1.5"}})), OptionError);
  EXPECT_THROW(info("kinsol-anderson").make(opts({{"anderson_depth", "-1"}})), OptionError);
}

// max_setup_calls is KINSOL's Jacobian reuse: 1 re-evaluates every iteration.
TEST(KinsolBackends, MaxSetupCallsControlsJacobianReuse) {
  auto exact = info("kinsol").make(opts({{"max_setup_calls", "1"}}));
  auto modified = info("kinsol").make(OptionMap{});
  BroydenTridiagonal p;
  Outcome e = run(*exact, p), m = run(*modified, p);
  ASSERT_TRUE(e.report.converged) << e.report.reason;
  ASSERT_TRUE(m.report.converged) << m.report.reason;
  EXPECT_EQ(e.report.jacobian_evaluations, e.report.iterations);
  EXPECT_LT(m.report.jacobian_evaluations, m.report.iterations);
  EXPECT_GE(m.report.linear_solves, m.report.iterations);
}

TEST(KinsolBackends, PicardAndAndersonUseOneJacobianPerSolve) {
  for (const char* name : {"kinsol-picard", "kinsol-anderson"}) {
    auto s = info(name).make(OptionMap{});
    BroydenTridiagonal p;
    Outcome o = run(*s, p);
    ASSERT_TRUE(o.report.converged) << name << ": " << o.report.reason;
    EXPECT_EQ(o.report.jacobian_evaluations, 1) << name;
    EXPECT_GE(o.report.linear_solves, o.report.iterations - 1) << name;
  }
}

TEST(KinsolBackends, ReasonUsesKinsolFlagNames) {
  auto s = info("kinsol").make(OptionMap{});
  BroydenTridiagonal p;
  Outcome ok = run(*s, p);
  EXPECT_NE(ok.report.reason.find("KIN_SUCCESS"), std::string::npos) << ok.report.reason;
  auto capped = info("kinsol").make(opts({{"max_iterations", "1"}}));
  Outcome o = run(*capped, p);
  EXPECT_FALSE(o.report.converged);
  EXPECT_NE(o.report.reason.find("KIN_MAXITER_REACHED"), std::string::npos) << o.report.reason;
  EXPECT_EQ(report_problems(o, p), "");
}

// The start-up's overshoot: KIN_LINESEARCH stalls; KIN_NONE's full steps converge with exact
// Newton, while with the default Jacobian reuse the chord iteration on J(C = 1) diverges (so
// strategy=none wants max_setup_calls=1 on such a step).
TEST(KinsolBackends, FullStepsSolveTheStartUpOvershootWhereTheLineSearchStalls) {
  for (const char* msc : {"10", "1"}) {
    StartUp p;
    Outcome ls = run(*info("kinsol").make(opts({{"max_setup_calls", msc}})), p);
    EXPECT_FALSE(ls.report.converged) << msc << ": " << ls.report.reason;
    EXPECT_NE(ls.report.reason.find("KIN_MAXITER_REACHED"), std::string::npos) << ls.report.reason;
    EXPECT_EQ(report_problems(ls, p), "") << msc;
  }
  StartUp pe, pm;
  Outcome exact = run(*info("kinsol").make(opts({{"strategy", "none"}, {"max_setup_calls", "1"}})), pe);
  ASSERT_TRUE(exact.report.converged) << exact.report.reason;
  EXPECT_NE(exact.report.reason.find("KIN_SUCCESS"), std::string::npos) << exact.report.reason;
  EXPECT_LE(exact.report.iterations, 15) << exact.report.reason;
  EXPECT_LE(scaled_distance(pe, exact.x, pe.root), 1e-6);
  EXPECT_EQ(report_problems(exact, pe), "");
  Outcome chord = run(*info("kinsol").make(opts({{"strategy", "none"}})), pm);
  EXPECT_FALSE(chord.report.converged) << chord.report.reason;
  EXPECT_EQ(report_problems(chord, pm), "");
}

// Under KIN_NONE, max_setup_calls still sets the Jacobian reuse.
TEST(KinsolBackends, FullStepsKeepTheJacobianReuseOption) {
  auto exact = info("kinsol").make(opts({{"strategy", "none"}, {"max_setup_calls", "1"}}));
  auto modified = info("kinsol").make(opts({{"strategy", "none"}}));
  BroydenTridiagonal p;
  Outcome e = run(*exact, p), m = run(*modified, p);
  ASSERT_TRUE(e.report.converged) << e.report.reason;
  ASSERT_TRUE(m.report.converged) << m.report.reason;
  EXPECT_EQ(e.report.jacobian_evaluations, e.report.iterations);
  EXPECT_LT(m.report.jacobian_evaluations, m.report.iterations);
}

}  // namespace
