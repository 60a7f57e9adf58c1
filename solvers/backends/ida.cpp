// Placeholder until the IDA adapter lands (issue 3).
#include "solvers/backends/backends.hpp"
namespace lpesim::solvers {
BackendInfo ida_backend_info() { return {"ida", BackendKind::Dae, "SUNDIALS IDA on the whole DAE (not yet built)", {}, {}}; }
}  // namespace lpesim::solvers
