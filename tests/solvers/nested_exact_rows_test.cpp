// The nested back end's final check skips the rows its plan proves exactly zero (a definition
// assigned by its own closed form after every unknown it reads), evaluates the others, and with
// verify_exact_rows finds a system whose ClosedForms::defines claims too much.
#include <gtest/gtest.h>

#include <memory>

#include "solvers/nested/nested_solver.hpp"
#include "solvers/options.hpp"
#include "tests/solvers/test_problems.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::nested;

namespace {

// A test system with closed forms (solve_one, defines: the derived system's), which runs its
// steps one by one and counts the rows the final check evaluates.
class ClosedFormSystem : public lpesim::solvers::testing::TestSystem, public ClosedForms {
 public:
  ClosedFormSystem() : structure_(new_structure_number()) {}
  Capabilities capabilities() override { return {this, nullptr, structure_}; }
  std::unique_ptr<ClosedFormSequence> prepare(const int* eq, const int* var, int n) override {
    struct Seq final : ClosedFormSequence {
      ClosedForms* c;
      std::vector<int> eq, var;
      int solve(int first, double* x) override {
        int k = first;
        while (k < static_cast<int>(eq.size()) && c->solve_one(eq[k], var[k], x)) ++k;
        return k - first;
      }
    };
    auto s = std::make_unique<Seq>();
    s->c = this;
    s->eq.assign(eq, eq + n);
    s->var.assign(var, var + n);
    return s;
  }
  void residual_rows(const int* rows, int n, const double* x, double* r) override {
    rows_evaluated += n;
    TestSystem::residual_rows(rows, n, x, r);
  }
  long rows_evaluated = 0;

 private:
  long structure_;
};

// r0 = x0 - 2 and r1 = x1 - x0^2 - bias define x0 and x1; r2 = x2 + x1 - 5 is a law, solved
// for x2 by its inverse. The closed forms are x0 = 2, x1 = x0^2, x2 = 5 - x1: with bias = 0
// the first two are each row's own definition, as defines() says; with bias != 0 defines()
// says so wrongly (row 1 is then 'bias' after its assignment).
class Chain final : public ClosedFormSystem {
 public:
  explicit Chain(double bias) : bias_(bias) {
    set_structure({{0}, {0, 1}, {1, 2}});
    start = {0.0, 0.0, 0.0};
    root = {2.0, 4.0, 1.0};
  }
  bool solve_one(int eq, int var, double* x) override {
    if (eq != var) return false;
    x[var] = eq == 0 ? 2.0 : eq == 1 ? x[0] * x[0] : 5.0 - x[1];
    return true;
  }
  bool defines(int eq, int var) const override { return eq == var && eq < 2; }

 protected:
  void eval_residual(const double* x, double* r) override {
    r[0] = x[0] - 2.0;
    r[1] = x[1] - x[0] * x[0] - bias_;
    r[2] = x[2] + x[1] - 5.0;
  }
  void eval_jacobian(const double* x, double* v) override {
    v[0] = 1;
    v[1] = -2 * x[0];
    v[2] = 1;
    v[3] = 1;
    v[4] = 1;
  }

 private:
  double bias_;
};

long checked_rows(const NestedSolver& s) {
  for (const auto& [key, value] : s.run_details())
    if (key == "checked_rows") return std::get<long>(value);
  return -1;
}

}  // namespace

TEST(NestedExactRows, OnlyTheLawIsEvaluatedAndTheSolveIsExact) {
  Chain sys(0.0);
  NestedSolver s{NestedOptions{}};
  std::vector<double> x = sys.start;
  SolveReport r = s.solve(sys, x.data());
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(x, sys.root);
  EXPECT_EQ(checked_rows(s), 1);
  EXPECT_EQ(sys.rows_evaluated, 1);    // r2 only
  EXPECT_EQ(sys.residual_calls, 0);    // no full residual
}

TEST(NestedExactRows, WithoutSkippingEveryRowIsEvaluated) {
  Chain sys(0.0);
  NestedOptions o;
  o.skip_exact_rows = false;
  NestedSolver s{o};
  std::vector<double> x = sys.start;
  ASSERT_TRUE(s.solve(sys, x.data()).converged);
  EXPECT_EQ(checked_rows(s), 3);
  EXPECT_EQ(sys.rows_evaluated, 0);
  EXPECT_EQ(sys.residual_calls, 1);
}

// A system that claims a definition it does not have: skipping trusts it (the solve
// converges with row 1 at 1e-3, above the tolerance), verify_exact_rows names the row.
TEST(NestedExactRows, VerificationFindsAWrongDefinition) {
  {
    Chain sys(1e-3);
    NestedSolver s{NestedOptions{}};
    std::vector<double> x = sys.start;
    EXPECT_TRUE(s.solve(sys, x.data()).converged);
    EXPECT_GT(sys.residual_norm(x.data()), 1e-4);
  }
  Chain sys(1e-3);
  NestedOptions o;
  o.verify_exact_rows = true;
  NestedSolver s{o};
  std::vector<double> x = sys.start;
  SolveReport r = s.solve(sys, x.data());
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.termination, Termination::InvalidInput);
  EXPECT_NE(r.reason.find("row 'r1' was proved exactly zero"), std::string::npos) << r.reason;
  EXPECT_NEAR(r.residual_norm, 1e-3, 1e-12);
}

// A loop's closing row: r0 = x0 - (3 - x1) and r1 = x1^3 + x1 - x0 form one block, torn on x0
// into one loop whose body solves r0 for x1 (by Newton: the system has a closed form for x0
// only) and which r1 closes. The check evaluates r0, a row solved within a tolerance, and takes
// r1's residual from the loop's last evaluation, at its root, after every write of what r1
// reads: the check's norm is the full residual's at the solution, bit for bit.
class Cubic final : public ClosedFormSystem {
 public:
  Cubic() {
    set_structure({{0, 1}, {0, 1}});
    start = {0.0, 0.0};
  }
  bool solve_one(int eq, int var, double* x) override {
    if (eq != 0 || var != 0) return false;
    x[0] = 3.0 - x[1];
    return true;
  }
  bool defines(int eq, int var) const override { return eq == 0 && var == 0; }

 protected:
  void eval_residual(const double* x, double* r) override {
    r[0] = x[0] - (3.0 - x[1]);
    r[1] = x[1] * x[1] * x[1] + x[1] - x[0];
  }
  void eval_jacobian(const double* x, double* v) override {
    v[0] = 1;
    v[1] = 1;
    v[2] = -1;
    v[3] = 3 * x[1] * x[1] + 1;
  }
};

TEST(NestedExactRows, TheClosingRowIsTakenFromItsLoop) {
  for (bool verify : {false, true}) {
    Cubic sys;
    NestedOptions o;
    o.verify_exact_rows = verify;  // evaluates every row and compares the taken one, bit for bit
    o.loop_tolerance = 1e-9;       // above roundoff: the root's residual is seldom exactly zero
    NestedSolver s{o};
    std::vector<double> x = sys.start;
    SolveReport r = s.solve(sys, x.data());
    ASSERT_TRUE(r.converged) << r.reason;
    ASSERT_EQ(s.plan().loops.size(), 1u);
    EXPECT_EQ(s.plan().loops[0].closing_eq, 1);
    EXPECT_EQ(checked_rows(s), 1);  // r0; r1 is taken from the loop
    EXPECT_NEAR(x[0], 2.0, 1e-9);
    EXPECT_NEAR(x[1], 1.0, 1e-9);
    EXPECT_EQ(r.residual_norm, sys.residual_norm(x.data()));
    EXPECT_GT(r.residual_norm, 0.0);  // not trivially equal
    if (!verify) {
      EXPECT_EQ(sys.rows_evaluated, 1);
      EXPECT_EQ(sys.residual_calls, 0);
    }
  }
}

TEST(NestedExactRows, OptionsParse) {
  NestedOptions o = NestedOptions::from(OptionMap({{"skip_exact_rows", "false"}, {"verify_exact_rows", "true"}}));
  EXPECT_FALSE(o.skip_exact_rows);
  EXPECT_TRUE(o.verify_exact_rows);
  EXPECT_TRUE(NestedOptions::from(OptionMap{}).skip_exact_rows);
}

// solve_into writes the report solve returns, field for field, into the caller's report, whose
// reason keeps its storage from one solve to the next (a time loop's 50 000 reasons allocate
// once); a report used before is reset first.
TEST(NestedExactRows, SolveIntoWritesSolvesReportIntoTheSameStorage) {
  Chain sys(0.0);
  NestedSolver a{NestedOptions{}}, b{NestedOptions{}};
  a.set_timing(false);
  b.set_timing(false);
  std::vector<double> xa = sys.start, xb = sys.start;
  const SolveReport ra = a.solve(sys, xa.data());
  SolveReport rb;
  rb.iterations = 99;
  rb.steps = 7;
  rb.reason = "a long reason from before, so that the string is on the heap";
  b.solve_into(sys, xb.data(), rb);
  EXPECT_EQ(xa, xb);
  EXPECT_EQ(rb.full(), ra.full());
  EXPECT_TRUE(rb.converged);
  EXPECT_EQ(rb.residual_norm, ra.residual_norm);
  const char* storage = rb.reason.data();
  std::vector<double> xc = sys.start;
  b.solve_into(sys, xc.data(), rb);
  EXPECT_EQ(rb.reason.data(), storage);
  EXPECT_EQ(rb.full(), ra.full());
}
