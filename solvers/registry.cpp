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

void check_options(const BackendInfo& b, const OptionMap& o) {
  // What the declarations say (keys, types, ranges, allowed values), then what only the back end
  // can judge: values against each other and the library's own check (Ceres' Options::IsValid).
  validate_options(b.name, b.options, o);
  try {
    if (b.make) (void)b.make(o);  // builds nothing a library keeps: the adapters set up at the first solve
    else if (b.read_options) b.read_options(o);
  } catch (const OptionError& e) {
    const std::string what = e.what();
    if (what.rfind("solver '", 0) == 0) throw;
    throw OptionError("solver '" + b.name + "': " + what);
  }
}

const BackendInfo* find_backend(const std::string& name) {
  for (auto& b : backends())
    if (b.name == name) return &b;
  return nullptr;
}

}  // namespace lpesim::solvers
