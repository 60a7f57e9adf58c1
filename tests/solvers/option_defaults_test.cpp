// Every back end's documented defaults are its defaults: a solver made with no options and one
// made with every documented option set to its documented default do exactly the same work on
// the same problems (same iterations, evaluations, termination and result, bit for bit). This
// replaces tests that compared the documentation with strings pasted from it, which could not
// tell a wrong default in the code from a right one.
#include <gtest/gtest.h>

#include "solvers/registry.hpp"
#include "test_problems.hpp"

namespace lpesim::solvers::testing {

TEST(OptionDefaults, DocumentedDefaultsAreTheDefaultsTheCodeUses) {
  int checked = 0;
  for (const BackendInfo& b : backends()) {
    if (!b.make) continue;  // the DAE back end has no algebraic solver to compare
    OptionMap documented;
    for (const OptionDoc& d : b.options) documented.set(d.key, d.default_value);
    auto plain = b.make(OptionMap{}), doc = b.make(documented);
    for (int problem = 0; problem < 2; ++problem) {
      Rosenbrock r1, r2;
      PhysicalChain c1, c2;
      TestSystem& p1 = problem ? static_cast<TestSystem&>(c1) : r1;
      TestSystem& p2 = problem ? static_cast<TestSystem&>(c2) : r2;
      const Outcome a = run(*plain, p1), o = run(*doc, p2);
      EXPECT_EQ(a.report.termination, o.report.termination) << b.name << " problem " << problem;
      EXPECT_EQ(a.report.iterations, o.report.iterations) << b.name << " problem " << problem;
      EXPECT_EQ(a.report.residual_evaluations, o.report.residual_evaluations) << b.name << " problem " << problem;
      EXPECT_EQ(a.report.jacobian_evaluations, o.report.jacobian_evaluations) << b.name << " problem " << problem;
      EXPECT_EQ(a.x, o.x) << b.name << " problem " << problem;
    }
    ++checked;
  }
  EXPECT_GE(checked, 14);
}

}  // namespace lpesim::solvers::testing
