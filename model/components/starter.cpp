// The starter: a solid-propellant gas source with a flow profile of time and a chamber
// pressure from its throat; its gas drives a turbine stage of its own (turbine.cpp).
#include <algorithm>
#include <cmath>

#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_starter() {
  const StarterSpec& st = spec_.starter;
  m3_ = add_var("starter.mdot_kg_s", "kg/s", std::max(st.flow_kg_s, 0.1));
  p3_ = add_var("starter.p_Pa", "Pa", st.pressure_Pa);
  cstar3_ = std::sqrt(st.R_J_kgK * st.T_K) / gas::Gamma(st.gamma);  // Eq. 20
  add_eq(EqKind::StarterFlow, -1, {m3_}, {}, vars_[m3_].scale, "starter: flow profile");
  add_eq(EqKind::StarterP, -1, {p3_, m3_}, {}, st.pressure_Pa, "starter: chamber pressure");
}

}  // namespace lpesim::model
