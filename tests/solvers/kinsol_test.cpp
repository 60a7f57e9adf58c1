// The `kinsol`, `kinsol-picard` and `kinsol-anderson` back ends on the problems of test_problems.hpp.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "algebraic_backend_suite.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::testing;

namespace {

INSTANTIATE_TEST_SUITE_P(
    Kinsol, AlgebraicBackend,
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

TEST(KinsolBackends, AreRegisteredWithDocumentedOptions) {
  const std::map<std::string, std::vector<std::string>> expected = {
      {"kinsol", {"tolerance", "max_iterations", "linear_solver", "max_setup_calls", "strategy", "f_scale", "constraints"}},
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
    OptionMap all;
    for (const auto& d : b.options) all.set(d.key, d.default_value);
    EXPECT_NO_THROW(b.make(all)) << name;
  }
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
  for (const auto& [k, v] : std::vector<std::pair<std::string, std::string>>{
           {"f_scale", "rows"}, {"f_scale", "Jacobian"}, {"constraints", "box"}, {"constraints", "true"}}) {
    try {
      info("kinsol").make(opts({{k, v}}));
      ADD_FAILURE() << k << "=" << v << " accepted";
    } catch (const OptionError& e) {
      EXPECT_NE(std::string(e.what()).find("'" + k + "'"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(info("kinsol").make(opts({{"f_scale", "jacobian"}, {"constraints", "bounds"}})));
  // KIN_PICARD and KIN_FP take no constraints, and the adapter's f_scale is for the Newton strategies.
  for (const char* name : {"kinsol-picard", "kinsol-anderson"}) {
    EXPECT_THROW(info(name).make(opts({{"constraints", "bounds"}})), OptionError) << name;
    EXPECT_THROW(info(name).make(opts({{"f_scale", "jacobian"}})), OptionError) << name;
  }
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
  EXPECT_EQ(o.report.termination, Termination::MaxIterations) << o.report.brief();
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
    EXPECT_EQ(ls.report.termination, Termination::MaxIterations) << ls.report.brief();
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

// r = A x - b with the full 2 x 2 pattern declared, and A switched by the test between solves
// like a model changing mode: the declared pattern stays, the entries that are nonzero change.
// Diagonal mode A = [[2, 0], [0, 1]], anti-diagonal mode A = [[0, 1], [3, 0]]: the second has
// exact zeros where the first had its pivots.
class SwitchedLinear : public TestSystem {
 public:
  SwitchedLinear() {
    set_structure({{0, 1}, {0, 1}});
    // Not 0: KINSOL caps a Newton step at 1000 |u0| (and at least 1), which would make even this
    // linear system take several steps from u0 = 0.
    start = {1.0, 1.0};
    diagonal();
  }
  void diagonal() {
    a_ = {2.0, 0.0, 0.0, 1.0};
    root = {b_[0] / 2.0, b_[1]};
  }
  void anti_diagonal() {
    a_ = {0.0, 1.0, 3.0, 0.0};
    root = {b_[1] / 3.0, b_[0]};
  }

 protected:
  void eval_residual(const double* x, double* r) override {
    r[0] = a_[0] * x[0] + a_[1] * x[1] - b_[0];
    r[1] = a_[2] * x[0] + a_[3] * x[1] - b_[1];
  }
  void eval_jacobian(const double*, double* v) override {
    for (int k = 0; k < 4; ++k) v[k] = a_[k];
  }

 private:
  std::array<double, 4> a_{};
  std::array<double, 2> b_ = {1.0, 2.0};
};

// One solver instance across a change of mode: with KLU the factorisation of the new matrix
// must not reuse the pivot order of the old one (klu_refactor would divide by the new zeros and
// report KLU_SINGULAR); the analysis is still reused while the mode stays.
TEST(KinsolBackends, KluRefactorsAfreshWhenTheNonzerosChange) {
  const std::vector<Case> cases = {
      {"none_exact", "kinsol", {{"strategy", "none"}, {"max_setup_calls", "1"}}},
      {"linesearch_exact", "kinsol", {{"strategy", "linesearch"}, {"max_setup_calls", "1"}}},
      {"modified", "kinsol", {}},
      {"picard", "kinsol-picard", {}},
      {"anderson", "kinsol-anderson", {}},
  };
  for (const Case& c : cases) {
    auto solver = info(c.backend).make(OptionMap(c.options));
    SwitchedLinear p;
    auto solve = [&](const char* what) {
      Outcome o = run(*solver, p);
      EXPECT_TRUE(o.report.converged) << c.label << ", " << what << ": " << o.report.reason;
      EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-10) << c.label << ", " << what;
      EXPECT_EQ(report_problems(o, p), "") << c.label << ", " << what;
      return o.report.reason;
    };
    std::string r = solve("first solve, diagonal");
    EXPECT_NE(r.find("[KLU: 1 fresh"), std::string::npos) << c.label << ": " << r;
    p.anti_diagonal();
    r = solve("after the switch to anti-diagonal");
    EXPECT_NE(r.find("[KLU: 1 fresh"), std::string::npos) << c.label << ": " << r;
    r = solve("same mode again");
    EXPECT_NE(r.find("[KLU: 0 fresh, 1 refactor]"), std::string::npos) << c.label << ": " << r;
    p.diagonal();
    r = solve("back to diagonal");
    EXPECT_NE(r.find("[KLU: 1 fresh"), std::string::npos) << c.label << ": " << r;
  }
}

// r = A x - A root with the full 3 x 3 pattern and every entry nonzero in both modes, so that the
// nonzeros do not change: first A = [[4, 1, 1], [1, 4, 1], [1, 1, 4]] (diagonal pivots), then
// A = [[1, 1, 1], [1, 1, 2], [1, 0.5, 1]], nonsingular (det 0.5) but with every 2 x 2 principal
// minor exactly zero: on any diagonal pivot order the second pivot is an exact 0.
class CancellingPivots : public TestSystem {
 public:
  CancellingPivots() {
    set_structure({{0, 1, 2}, {0, 1, 2}, {0, 1, 2}});
    start = {1.0, 1.0, 1.0};
    root = {1.0, 2.0, 3.0};
    a_ = {4.0, 1.0, 1.0, 1.0, 4.0, 1.0, 1.0, 1.0, 4.0};
  }
  void cancel() { a_ = {1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 0.5, 1.0}; }

 protected:
  void eval_residual(const double* x, double* r) override {
    for (int i = 0; i < 3; ++i) {
      r[i] = 0.0;
      for (int j = 0; j < 3; ++j) r[i] += a_[3 * i + j] * (x[j] - root[j]);
    }
  }
  void eval_jacobian(const double*, double* v) override {
    for (int k = 0; k < 9; ++k) v[k] = a_[k];
  }

 private:
  std::array<double, 9> a_{};
};

// With the same nonzeros, klu_refactor on the old pivot order hits an exact zero pivot; the
// adapter redoes that setup fresh (new pivoting) instead of reporting the matrix singular.
TEST(KinsolBackends, KluRedoesAFailedRefactorisationFresh) {
  for (const char* backend : {"kinsol", "kinsol-picard", "kinsol-anderson"}) {
    auto solver = info(backend).make(OptionMap{});
    CancellingPivots p;
    Outcome o = run(*solver, p);
    ASSERT_TRUE(o.report.converged) << backend << ": " << o.report.reason;
    p.cancel();
    o = run(*solver, p);
    EXPECT_TRUE(o.report.converged) << backend << ": " << o.report.reason;
    EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-10) << backend;
    EXPECT_EQ(report_problems(o, p), "") << backend;
    EXPECT_NE(o.report.reason.find("1 refactor failed, redone fresh"), std::string::npos) << backend << ": " << o.report.reason;
  }
}

}  // namespace
namespace {

// f_scale = jacobian equilibrates the rows at the guess. The Newton step is the same, but
// KIN_LINESEARCH's merit function 0.5 |f_scale F|^2 no longer lets the lightly weighted r0 of
// the start-up hide the progress the step makes: the line search gets through where with unit
// f_scale it creeps to max_iterations (FullStepsSolveTheStartUpOvershoot... above). J(z0),
// evaluated for the scaling, serves KINSOL's first iteration: exact Newton still costs one
// Jacobian per iteration.
TEST(KinsolBackends, JacobianRowScalingLetsTheLineSearchThroughTheStartUp) {
  StartUp pu;
  Outcome unit = run(*info("kinsol").make(opts({{"max_setup_calls", "1"}})), pu);
  EXPECT_FALSE(unit.report.converged) << unit.report.reason;
  EXPECT_EQ(unit.report.termination, Termination::MaxIterations) << unit.report.brief();
  for (const char* msc : {"1", "10"}) {
    StartUp p;
    Outcome o = run(*info("kinsol").make(opts({{"f_scale", "jacobian"}, {"max_setup_calls", msc}})), p);
    ASSERT_TRUE(o.report.converged) << msc << ": " << o.report.reason;
    EXPECT_NE(o.report.reason.find("KIN_SUCCESS"), std::string::npos) << o.report.reason;
    EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-6) << msc;
    EXPECT_EQ(report_problems(o, p), "") << msc;
    if (std::string(msc) == "1") {
      EXPECT_LE(o.report.iterations, 10) << o.report.reason;
      EXPECT_EQ(o.report.jacobian_evaluations, o.report.iterations) << o.report.reason;
    }
  }
  // Rosenbrock's r0 = 10 (x1 - x0^2) is weighted 10 against r1 = 1 - x0: the same effect.
  Rosenbrock ru, rj;
  Outcome a = run(*info("kinsol").make(opts({{"max_setup_calls", "1"}})), ru);
  Outcome b = run(*info("kinsol").make(opts({{"max_setup_calls", "1"}, {"f_scale", "jacobian"}})), rj);
  ASSERT_TRUE(a.report.converged && b.report.converged) << a.report.reason << " / " << b.report.reason;
  EXPECT_LT(b.report.iterations, a.report.iterations) << a.report.reason << " / " << b.report.reason;
  EXPECT_EQ(report_problems(b, rj), "");
}

// With f_scale = jacobian KINSOL's own stopping test is on f_scale F; the adapter's max-norm test
// on F still decides. r0 = 1e6 (x0 - 1)^2 has a double root, where Newton converges linearly
// (the error halves) and f_scale_0 = 1 / (2e6 |x0 - 1|) at the guess is 1e-6: with fnormtol =
// tolerance KINSOL would stop at |r0| ~ 1e-2; with tolerance * min f_scale it goes on to
// |r|max <= tolerance.
TEST(KinsolBackends, JacobianRowScalingKeepsTheAdaptersTolerance) {
  class DoubleRoot : public TestSystem {
   public:
    DoubleRoot() {
      set_structure({{0}, {1}});
      start = {1.5, 0.0};
      root = {1.0, 2.0};
    }

   protected:
    void eval_residual(const double* x, double* r) override {
      r[0] = 1e6 * (x[0] - 1.0) * (x[0] - 1.0);
      r[1] = x[1] - 2.0;
    }
    void eval_jacobian(const double* x, double* v) override {
      v[0] = 2e6 * (x[0] - 1.0);
      v[1] = 1.0;
    }
  };
  for (const char* st : {"linesearch", "none"}) {
    DoubleRoot p;
    Outcome o = run(*info("kinsol").make(opts({{"f_scale", "jacobian"}, {"strategy", st}, {"max_setup_calls", "1"}})), p);
    EXPECT_TRUE(o.report.converged) << st << ": " << o.report.reason;
    EXPECT_NE(o.report.reason.find("KIN_SUCCESS"), std::string::npos) << st << ": " << o.report.reason;
    EXPECT_EQ(report_problems(o, p), "") << st;
    EXPECT_LE(p.residual_norm(o.x.data()), 1e-8) << st;
  }
}

// Four independent choked-flow-like residuals r = 1 - 2 / sqrt(+-x) (root |x| = 4), NaN on the
// wrong side of 0, one for each kind of KINSOL constraint: lower bound 0 (u >= 0), lower bound
// 1e-3 (u > 0), upper bound 0 (u <= 0), upper bound -1e-3 (u < 0); the other sides carry the
// model's +-1e300 "no bound" markers. From |x| = 1e4 the Newton step is -98 x: KINSOL's five
// halvings of a step to a non-finite residual do not bring it back.
class SignConstrained : public TestSystem {
 public:
  SignConstrained() {
    set_structure({{0}, {1}, {2}, {3}});
    lower_ = {0.0, 1e-3, -1e300, -1e300};
    upper_ = {1e300, 1e300, 0.0, -1e-3};
    start = {1e4, 1e4, -1e4, -1e4};
    root = {4.0, 4.0, -4.0, -4.0};
  }
  void residual(const double* x, double* r) override {
    TestSystem::residual(x, r);
    for (int i = 0; i < 4; ++i)
      if (!std::isfinite(r[i])) ++nonfinite;
  }
  int nonfinite = 0;

 protected:
  static double side(int i) { return i < 2 ? 1.0 : -1.0; }
  void eval_residual(const double* x, double* r) override {
    for (int i = 0; i < 4; ++i) r[i] = 1.0 - 2.0 / std::sqrt(side(i) * x[i]);
  }
  void eval_jacobian(const double* x, double* v) override {
    for (int i = 0; i < 4; ++i) v[i] = side(i) * std::pow(side(i) * x[i], -1.5);
  }
};

TEST(KinsolBackends, ConstraintsFromTheBoundsKeepTheResidualEvaluable) {
  for (const char* st : {"linesearch", "none"}) {
    SignConstrained free_p;
    Outcome f = run(*info("kinsol").make(opts({{"strategy", st}, {"max_setup_calls", "1"}})), free_p);
    EXPECT_FALSE(f.report.converged) << st << ": " << f.report.reason;
    EXPECT_NE(f.report.reason.find("not finite"), std::string::npos) << st << ": " << f.report.reason;
    EXPECT_GT(free_p.nonfinite, 0) << st;

    SignConstrained p;
    Outcome o =
        run(*info("kinsol").make(opts({{"strategy", st}, {"max_setup_calls", "1"}, {"constraints", "bounds"}})), p);
    EXPECT_TRUE(o.report.converged) << st << ": " << o.report.reason;
    EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-6) << st;
    EXPECT_EQ(report_problems(o, p), "") << st;
    EXPECT_EQ(p.nonfinite, 0) << st << ": KINSOL stepped across a constraint";
  }
}

// KINSOL refuses a guess outside its constraints; the adapter puts it on the bound and says so.
TEST(KinsolBackends, AGuessOutsideTheConstraintsIsPutOnItsBound) {
  SignConstrained p;
  p.start = {4.0, -1.0, -4.0, -4.0};  // x1 must be > 0 (lower bound 1e-3)
  // Exact Newton: from x1 = 1e-3, where dr/dx is 3e4, modified Newton creeps.
  Outcome o = run(*info("kinsol").make(opts({{"constraints", "bounds"}, {"max_setup_calls", "1"}})), p);
  EXPECT_TRUE(o.report.converged) << o.report.reason;
  EXPECT_NE(o.report.reason.find("moved into the constraints for 1 unknown"), std::string::npos) << o.report.reason;
  EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-6);
  EXPECT_EQ(report_problems(o, p), "");
  EXPECT_EQ(p.nonfinite, 0);
}

}  // namespace
