#pragma once
// What the tests of the algebraic back ends share (newton_test.cpp, kinsol_test.cpp): the
// start-up overshoot problem, option and registry helpers, and the parameterised suite
// AlgebraicBackend (its tests in algebraic_backend_suite_test.cpp; each back end's file
// instantiates it with its own cases).
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <map>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <utility>

#include "solvers/registry.hpp"
// GCC 12 at -O2 and above reports a false -Wrestrict inside std::string's operator+ (GCC bug
// 105651) for test_problems.hpp's "x" + std::to_string(i), depending on what else a file
// inlines.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
#include "test_problems.hpp"

namespace lpesim::solvers::testing {

// OptionMap's constructor is ambiguous for a single brace-enclosed pair.
inline OptionMap opts(std::initializer_list<std::pair<const std::string, std::string>> kv) {
  return OptionMap(std::map<std::string, std::string>(kv));
}

inline const BackendInfo& info(const std::string& name) {
  const BackendInfo* b = find_backend(name);
  if (!b) throw std::runtime_error("no back end " + name);
  return *b;
}

// The start-up's difficulty in three unknowns x = (W [J/kg], C [m/s], P [W/kg]):
//   r0 = (W - a) / 1e8               the expansion work jumps to a = 250 J/kg (weighted lightly,
//                                    like a balance scaled by a large design energy)
//   r1 = (C^2 - 2 W - 1) / s^2       spouting velocity, s = 1400 m/s
//   r2 = (P - 10 C) / 1e4            a power proportional to C, coupled to the others through C
// from W = 0, C = 1, P = 10 (the previous step's solution before the gas expands). The root is
// W = a, C = sqrt(2 a + 1) ~ 22.4. The Newton step from below overshoots C to 251, where r1 is
// 1e4 times the starting |r|: a merit function 0.5|r|^2 (Armijo, KIN_LINESEARCH) accepts only
// small steps, while the simplified Newton corrections (the natural level) still contract.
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
inline void PrintTo(const Case& c, std::ostream* os) { *os << c.label; }

inline std::unique_ptr<AlgebraicSolver> make(const Case& c) {
  const BackendInfo* b = find_backend(c.backend);
  if (!b || !b->make) return nullptr;
  return b->make(OptionMap(c.options));
}

class AlgebraicBackend : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    solver = make(GetParam());
    ASSERT_NE(solver, nullptr) << "no algebraic back end named " << GetParam().backend;
  }
  std::unique_ptr<AlgebraicSolver> solver;
};

}  // namespace lpesim::solvers::testing
