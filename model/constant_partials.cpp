// Which rows keep their partials while a mode holds (EngineModel::constant_partials): the
// templated residual run once per row on Tracked scalars (model/tracked_scalar.hpp).
//
// The seeded quantities enter as Affine, the other step-to-step quantities (states or
// unknowns) as Parameter. The residual's time and delayed values reach the laws as plain
// doubles, so as Constants; that is sound because each enters only as the value a definition
// assigns (x[v] = opening(t), setpoint(t), starter flow(t), delayed value), a term of the sum
// and never a factor. tests/constant_partials_test.cpp checks the claim against Jacobians at
// many points of every committed scenario's modes.
#include <cmath>
#include <vector>

#include "model/engine_model.hpp"
#include "model/tracked_scalar.hpp"

namespace lpesim::model {

Tracked sqrt(const Tracked& x) { return Tracked(std::sqrt(x.a), tracked::nonlinear(x.d)); }
Tracked pow(const Tracked& x, double e) { return Tracked(std::pow(x.a, e), tracked::nonlinear(x.d)); }
Tracked pow(const Tracked& x, const Tracked& e) {
  return Tracked(std::pow(x.a, e.a), tracked::nonlinear(tracked::sum(x.d, e.d)));
}
Tracked pow(double b, const Tracked& e) { return Tracked(std::pow(b, e.a), tracked::nonlinear(e.d)); }
Tracked abs(const Tracked& x) {
  tracked::branch(x.d);
  return Tracked(std::abs(x.a), tracked::nonlinear(x.d));
}
Tracked log(const Tracked& x) { return Tracked(std::log(x.a), tracked::nonlinear(x.d)); }
Tracked exp(const Tracked& x) { return Tracked(std::exp(x.a), tracked::nonlinear(x.d)); }

namespace {
struct TrackedX {
  const double* x;
  const double* yv;
  Dep unknowns, states;
  Tracked u(int i) const { return Tracked(x[i], unknowns); }
  Tracked y(int s) const { return Tracked(yv[s], states); }
};
}  // namespace

std::vector<uint8_t> EngineModel::constant_partials(const double* x, const double* y, const Context& c,
                                                    bool states) const {
  // The point only steers the branches on constants: a branch on any other value taints the
  // row whatever the value.
  const TrackedX tx{x, y, states ? Dep::Parameter : Dep::Affine, states ? Dep::Affine : Dep::Parameter};
  std::vector<uint8_t> out(eqs_.size(), 0);
  for (size_t i = 0; i < eqs_.size(); ++i) {
    tracked_branch = false;
    const Tracked r = residual<Tracked>(eqs_[i], tx, c);
    out[i] = !tracked_branch && r.d <= Dep::Affine;
  }
  return out;
}

}  // namespace lpesim::model
