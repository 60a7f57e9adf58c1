#include "solvers/nested/nested_solver.hpp"

namespace lpesim::solvers::nested {
BackendInfo NestedSolver::info() { return {"nested", BackendKind::Nested, "nested single-variable Newton loops following the liquid (the paper's method)", {}, {}}; }
}  // namespace lpesim::solvers::nested
