#include "solvers/registry.hpp"

#include "solvers/backends/backends.hpp"
#include "solvers/nested/nested_solver.hpp"

namespace lpesim::solvers {

const std::vector<BackendInfo>& backends() {
  static const std::vector<BackendInfo> all = [] {
    std::vector<BackendInfo> v;
    v.push_back(nested::NestedSolver::info());
    for (auto& b : algebraic_backends()) v.push_back(b);
    v.push_back(ida_backend_info());
    return v;
  }();
  return all;
}

const BackendInfo* find_backend(const std::string& name) {
  for (auto& b : backends())
    if (b.name == name) return &b;
  return nullptr;
}

}  // namespace lpesim::solvers
