// A residual and a Jacobian that are NaN in part of the space a solver may step into: every
// back end either steps back and converges to the root, or stops and reports the failure
// honestly (not converged, its counts true), in bounded time. The full Newton step from the
// start lands at x0 = -2, where sqrt is NaN.
#include <gtest/gtest.h>

#include <cmath>

#include "solvers/registry.hpp"
#include "test_problems.hpp"

namespace lpesim::solvers::testing {
namespace {

// r0 = sqrt(x0) - 0.5 (NaN for x0 < 0), r1 = x1 - x0; the root is (0.25, 0.25).
class SqrtWall : public TestSystem {
 public:
  SqrtWall() {
    set_structure({{0}, {0, 1}});
    start = {4.0, 4.0};
    root = {0.25, 0.25};
  }

 protected:
  void eval_residual(const double* x, double* r) override {
    r[0] = std::sqrt(x[0]) - 0.5;
    r[1] = x[1] - x[0];
  }
  void eval_jacobian(const double* x, double* v) override {
    v[0] = 0.5 / std::sqrt(x[0]);
    v[1] = -1.0;
    v[2] = 1.0;
  }
};

}  // namespace

TEST(NanRegion, EveryBackEndStepsBackOrFailsHonestly) {
  int converged = 0, checked = 0;
  for (const BackendInfo& b : backends()) {
    if (!b.make) continue;
    auto solver = b.make(OptionMap{});
    SqrtWall p;
    const Outcome o = run(*solver, p);
    std::string problems = report_problems(o, p);
    if (b.kind == BackendKind::Nested) {  // its residual_evaluations count single equations
      const auto at = problems.find("residual_evaluations ");
      if (at != std::string::npos) problems.erase(at, problems.find("; ", at) + 2 - at);
    }
    EXPECT_EQ(problems, "") << b.name;
    if (o.report.converged) {
      ++converged;
      EXPECT_LE(scaled_distance(p, o.x, p.root), 1e-6) << b.name << " converged elsewhere";
    } else {
      EXPECT_NE(o.report.termination, Termination::Converged) << b.name;
      EXPECT_FALSE(o.report.reason.empty()) << b.name;
    }
    ++checked;
  }
  EXPECT_GE(checked, 14);
  EXPECT_GE(converged, 1);  // the globalised Newton methods backtrack out of the NaN region
}

}  // namespace lpesim::solvers::testing
