// Placeholder until the adapter lands (issue 3).
#include "solvers/backends/backends.hpp"
namespace lpesim::solvers {
std::vector<BackendInfo> minpack_backends() { return {}; }
}  // namespace lpesim::solvers
