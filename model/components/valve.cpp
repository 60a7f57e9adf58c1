// A valve: an orifice (line.cpp) whose effective area Cd*A is the full area times an opening,
// set by a schedule of time or, for a stabilizer, by its diaphragm (stabilizer.cpp).
#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_valve_unknowns(int i) {
  Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  e.opening = add_var(nm + ".opening", "1", 1.0, 0.0, 1.0);
  e.area = add_var(nm + ".area_eff_m2", "m^2", e.spec->a_m2, 0.0, 1.0);
}

void EngineModel::add_valve_equations(int i) {
  const Elem& e = el_[i];
  const std::string& nm = e.spec->name;
  add_eq(EqKind::ValveOpening, i, {e.opening}, {e.x_state, i == ctrl_.elem ? ctrl_.pos : -1}, 1.0,
         nm + ": opening (schedule, diaphragm or [controller] actuator)");
  add_eq(EqKind::ValveArea, i, {e.area, e.opening}, {}, e.spec->a_m2, nm + ": effective area Cd*A");
}

}  // namespace lpesim::model
