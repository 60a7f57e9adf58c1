#pragma once
// The paper's back end: nested single-variable Newton-Raphson loops (see plan.hpp).
#include "solvers/algebraic_solver.hpp"
#include "solvers/registry.hpp"

namespace lpesim::solvers::nested {

class NestedSolver {
 public:
  static BackendInfo info();
};

}  // namespace lpesim::solvers::nested
