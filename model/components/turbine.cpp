// The turbine: its blade speed u (Eq. 10's u = D/2 w) and one stage per gas source, each gas
// generator in the file's order and the starter last: adiabatic work (Eq. 11), spouting
// velocity, velocity ratio, efficiency (Eq. 12), power and torque (Eq. 10); and their total.
#include "model/engine_input.hpp"
#include "model/engine_model.hpp"

namespace lpesim::model {

void EngineModel::add_turbine_speed() {
  const double u_d = 0.5 * spec_.turbine.mean_diameter_m * spec_.shaft.design_speed_rad_s;
  u_ = add_var("turbine.u_m_s", "m/s", u_d);
  add_eq(EqKind::TurbU, -1, {u_}, {w_state_}, u_d, "turbine: u = (D4/2) w");
}

// P_d: the pumps' design power, the typical size of the stages' powers.
void EngineModel::add_turbine_stages(double P_d) {
  const EngineSpec& s = spec_;
  const double w_d = s.shaft.design_speed_rad_s;
  const double u_d = 0.5 * s.turbine.mean_diameter_m * w_d;
  std::vector<int> sources;
  for (const std::string& g : s.turbine.gas_generators)
    for (size_t ci = 0; ci < ch_.size(); ++ci) if (ch_[ci].spec->name == g) sources.push_back(static_cast<int>(ci));
  sources.push_back(-1);  // the starter
  for (int src : sources) {
    Stage st;
    st.chamber = src;
    std::string nm = src >= 0 ? "turbine." + ch_[src].spec->name : "turbine.starter";
    int si = static_cast<int>(st_.size());
    st.W = add_var(nm + ".work_J_kg", "J/kg", 1e6);
    st.C = add_var(nm + ".spouting_velocity_m_s", "m/s", 1400.0);
    st.ratio = add_var(nm + ".velocity_ratio", "1", 0.25);
    st.eta = add_var(nm + ".eta", "1", 0.5);
    st.power = add_var(nm + ".power_W", "W", P_d);
    st.torque = add_var(nm + ".torque_N_m", "N m", P_d / w_d);
    st_.push_back(st);
    if (src >= 0) {
      const Chamber& c = ch_[src];
      add_eq(EqKind::StWork, si, {st.W, c.k, c.R, c.T}, {c.p_state}, 1e6, nm + ": Eq. 11 adiabatic work");
      add_eq(EqKind::StPower, si, {st.power, c.m_out, st.W, st.eta}, {}, P_d, nm + ": power m W eta (Eq. 10)");
    } else {
      add_eq(EqKind::StWork, si, {st.W, p3_}, {}, 1e6, nm + ": Eq. 11 adiabatic work");
      add_eq(EqKind::StPower, si, {st.power, m3_, st.W, st.eta}, {}, P_d, nm + ": power m W eta (Eq. 10)");
    }
    add_eq(EqKind::StSpout, si, {st.C, st.W}, {}, 1400.0 * 1400.0, nm + ": C^2 = 2 W");
    add_eq(EqKind::StRatio, si, {st.ratio, u_, st.C}, {}, u_d, nm + ": velocity ratio u/C (times C)");
    add_eq(EqKind::StEta, si, {st.eta, st.ratio}, {}, 0.5, nm + ": Eq. 12 efficiency");
    add_eq(EqKind::StTorque, si, {st.torque, st.power}, {w_state_}, P_d / w_d, nm + ": Eq. 10 torque");
  }
  P_turb_ = add_var("turbine.power_W", "W", P_d);
  if (st_.size() + 1 > kMaxEqVars) throw InputError(s.source_path + ": the turbine has too many stages");
  Eq q;
  q.kind = EqKind::TurbPower;
  q.v[q.nv++] = P_turb_;
  for (auto& st : st_) q.v[q.nv++] = st.power;
  q.scale = P_d;
  eqs_.push_back(q);
  eq_names_.push_back("turbine: total power");
}

}  // namespace lpesim::model
