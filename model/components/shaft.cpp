// The turbopump shaft (Eq. 9): the stages' torques drive it, the pumps' load it; its speed is
// the state omega, declared first of all states (EngineModel::build).
#include "model/engine_input.hpp"
#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_shaft(double P_d) {
  const EngineSpec& s = spec_;
  const double w_d = s.shaft.design_speed_rad_s;
  TQ_net_ = add_var("shaft.torque_net_N_m", "N m", P_d / w_d);
  Eq q;
  q.kind = EqKind::ShaftNet;
  q.v[q.nv++] = TQ_net_;
  for (auto& st : st_) q.v[q.nv++] = st.torque;
  for (auto& e : el_)
    if (e.torque >= 0) {
      if (q.nv == kMaxEqVars) throw InputError(s.source_path + ": the shaft carries too many stages and pumps");
      q.v[q.nv++] = e.torque;
    }
  q.scale = P_d / w_d;
  eqs_.push_back(q);
  eq_names_.push_back("shaft: net torque, stages minus pumps (TQ2 + TQ3 - TQ5 - TQ6)");
  add_eq(EqKind::ShaftRate, -1, {w_rate_, TQ_net_}, {}, vars_[w_rate_].scale, "shaft: Eq. 9");
}

}  // namespace lpesim::model
