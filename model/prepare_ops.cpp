// Prepared ops, the compiling side: each plan step "solve equation e for unknown v" (and each
// definition's residual row) as a flat record, PreparedOp, holding the indices and constants
// its component's law reads; model/prepared_ops.cpp runs them. Each case mirrors the templated
// path (solve_closed_form, defined_value) case by case: the same test picks the same law on the
// same operands, so a prepared step computes bit for bit what solve_for computes
// (tests/residual_ops_test.cpp checks it through the start-up and off the solution).
#include "model/engine_model.hpp"

namespace lpesim::model {

PreparedOp EngineModel::prepare(int i, int var) const {
  // Mirrors solve_closed_form case by case: the same test picks the same law on the same
  // operands, so a prepared step computes bit for bit what solve_for computes. What depends on
  // the mode is not decided here (see PreparedOp): those steps check their flag when they run.
  const Eq& q = eqs_[i];
  PreparedOp op;
  op.eq = i;
  op.out = var;
  auto ref = [](const PRef& p, uint8_t& src, int& idx, double& k) {
    if (p.var >= 0) { src = 0; idx = p.var; }
    else if (p.state >= 0) { src = 1; idx = p.state; }
    else { src = 2; k = p.value; }
  };
  switch (q.kind) {
    case EqKind::DpDef: {
      const PRef *A = nullptr, *B = nullptr;
      if (!drop_form(el_[q.comp], var, A, op.sign, B)) return op;
      op.kind = OpKind::Linear;
      ref(*A, op.a_src, op.a, op.ka);
      ref(*B, op.b_src, op.b, op.kb);
      if (op.a_src == 0 && op.b_src == 0) op.kind = OpKind::LinearUU;
      return op;
    }
    case EqKind::Orifice: {
      const Elem& e = el_[q.comp];
      if (var != e.dp && var != e.m_in) return op;
      op.kind = var == e.dp ? OpKind::OrificeDp : OpKind::OrificeFlow;
      op.a = var == e.dp ? e.m_in : e.dp;
      op.b = e.area;
      op.comp = q.comp;
      op.k[0] = e.a_fixed;
      op.k[1] = e.rho;
      op.k[2] = e.m_t;
      return op;
    }
    case EqKind::PumpRise: {  // only while active; the inactive form is left to solve_for
      const Elem& e = el_[q.comp];
      op.comp = q.comp;
      op.k[0] = e.rho;
      if (var == e.dp) { op.kind = OpKind::PumpRiseDp; op.a = e.H; }
      else if (var == e.H) { op.kind = OpKind::PumpRiseHead; op.a = e.dp; }
      return op;
    }
    case EqKind::Outflow: {
      const Elem& e = el_[q.comp];
      if (var == e.m_out) { op.kind = OpKind::Outflow; op.a = e.m_in; op.comp = q.comp; }
      return op;
    }
    case EqKind::NodeBalance: {
      const Node& n = nd_[q.comp];
      if (n.in_elems.size() == 1 && n.out_elems.size() == 1 && var == el_[n.out_elems[0]].m_in) {
        op.kind = OpKind::SeriesNode;
        op.a = el_[n.in_elem].m_out;
        op.comp = q.comp;
      }
      return op;
    }
    case EqKind::PumpQ: {
      const Elem& e = el_[q.comp];
      op.k[0] = e.rho;
      if (var == e.Q) { op.kind = OpKind::PumpVolume; op.a = e.m_in; }
      else if (var == e.m_in) { op.kind = OpKind::PumpMass; op.a = e.Q; }
      return op;
    }
    case EqKind::StSpout: {
      const Stage& st = st_[q.comp];
      if (var == st.C) { op.kind = OpKind::Spout; op.a = st.W; op.k[0] = spec_.smoothing_scale * 1.0; }
      return op;
    }
    case EqKind::StRatio: {
      const Stage& st = st_[q.comp];
      if (var == st.ratio) { op.kind = OpKind::Ratio; op.a = u_; op.b = st.C; }
      return op;
    }
    case EqKind::ChMach:
      return op;
    default:
      if (var != q.v[0]) return op;
      op.kind = OpKind::Defined;
      prepare_definition(q, op);
      return op;
  }
}

void EngineModel::prepare_definition(const Eq& q, PreparedOp& op) const {
  // The operands and constants of each definition's law, as defined_value passes them (constants
  // that defined_value computes from the spec are computed here once, to the same double); the
  // rest stay Defined and run defined_value itself.
  using K = OpKind;
  switch (q.kind) {
    case EqKind::FillRate: {
      const Elem& e = el_[q.comp];
      op.kind = K::FillRate; op.a = e.m_in; op.comp = q.comp; op.k[0] = e.rho * e.spec->volume_m3;
      return;
    }
    case EqKind::ValveArea: {
      const Elem& e = el_[q.comp];
      op.kind = K::ValveArea; op.a = e.opening; op.k[0] = e.a_fixed;
      return;
    }
    case EqKind::PumpHead: {
      const Elem& e = el_[q.comp];
      op.kind = K::PumpHead; op.a = e.acoef; op.b = e.bcoef; op.c = e.Q; op.k[0] = e.spec->pump.C;
      return;
    }
    case EqKind::PumpA:
      op.kind = K::PumpA; op.a = w_state_; op.k[0] = el_[q.comp].spec->pump.A;
      return;
    case EqKind::PumpB:
      op.kind = K::PumpB; op.a = w_state_; op.k[0] = el_[q.comp].spec->pump.B;
      return;
    case EqKind::PumpPhyd: {
      const Elem& e = el_[q.comp];
      op.kind = K::PumpPhyd; op.a = e.m_in; op.b = e.H;
      return;
    }
    case EqKind::PumpTorque: case EqKind::StTorque:  // w_eff's bound and width
      op.kind = K::Torque; op.a = q.kind == EqKind::PumpTorque ? el_[q.comp].power : st_[q.comp].power;
      op.b = w_state_; op.k[0] = spec_.shaft.min_speed_in_torque_rad_s; op.k[1] = spec_.smoothing_scale * 1.0;
      return;
    case EqKind::Delayed: {
      const Chamber& ch = ch_[q.comp];
      if (ch.spec->delay_s > 0) { op.kind = K::DelayedPast; op.a = ch.delay_slot[q.aux]; }
      else { op.kind = K::Copy; op.a = el_[q.aux == 0 ? ch.ox_inj : ch.fu_inj].m_in; }
      return;
    }
    case EqKind::ChIn: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChIn; op.a = ch.m_ox_del; op.b = ch.m_fu_del;
      return;
    }
    case EqKind::ChProp: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChProp; op.a = ch.p_state; op.b = ch.of; op.c = q.aux; op.k[0] = ch.corr[q.aux];
      return;
    }
    case EqKind::ChOut: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChOut; op.comp = q.comp; op.a = ch.p_state; op.b = ch.cstar; op.c = ch.m_in;
      op.k[0] = ch.spec->throat_area_m2;
      return;
    }
    case EqKind::ChGasMass: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChGasMass; op.a = ch.p_state; op.b = ch.R; op.c = ch.T; op.k[0] = ch.Vc;
      return;
    }
    case EqKind::ChMassRate: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChMassRate; op.comp = q.comp; op.a = ch.m_in; op.b = ch.m_out;
      return;
    }
    case EqKind::ChPRate: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChPRate; op.a = ch.Gam; op.b = ch.cstar; op.c = ch.mrate;
      op.k[0] = ch.spec->Lstar_m * ch.spec->throat_area_m2;
      return;
    }
    case EqKind::TurbU:
      op.kind = K::TurbU; op.a = w_state_; op.k[0] = 0.5 * spec_.turbine.mean_diameter_m;
      return;
    case EqKind::StPower: {
      const Stage& s = st_[q.comp];
      op.kind = K::StPower; op.a = s.chamber >= 0 ? ch_[s.chamber].m_out : m3_; op.b = s.W; op.c = s.eta;
      return;
    }
    case EqKind::ShaftRate:
      op.kind = K::ShaftRate; op.a = TQ_net_; op.k[0] = spec_.shaft.inertia_kg_m2;
      return;
    case EqKind::PumpEta: {  // as pump_value, w_eff as EngineModel::w_eff
      const PumpSpec& p = el_[q.comp].spec->pump;
      op.kind = K::PumpEta; op.a = el_[q.comp].Q; op.b = w_state_;
      op.k[0] = spec_.shaft.min_speed_in_torque_rad_s; op.k[1] = spec_.smoothing_scale * 1.0;
      op.ka = p.efficiency; op.kb = p.Q_p / p.w_p; op.k[2] = p.efficiency_curvature;
      return;
    }
    case EqKind::PumpPower: {
      const Elem& e = el_[q.comp];
      op.kind = K::PumpPower; op.a = e.phyd; op.b = e.eta; op.k[0] = spec_.smoothing_scale * e.power_width;
      return;
    }
    case EqKind::ShaftNet: {  // v = {net, stage torques..., pump torques...}, as shaft_value
      const int n_st = static_cast<int>(st_.size()), n_pu = q.nv - 1 - n_st;
      if (n_st < 1 || n_st > 2 || n_pu < 1 || n_pu > 2) return;
      op.kind = K::ShaftNet; op.a = q.v[1]; op.b = n_st > 1 ? q.v[2] : -1;
      op.c = q.v[n_st + 1]; op.d = n_pu > 1 ? q.v[n_st + 2] : -1;
      return;
    }
    case EqKind::ChOF: {
      const Chamber& ch = ch_[q.comp];
      const double eps = 1e-6 * ch.spec->design_flow_kg_s;
      op.kind = K::ChOF; op.a = ch.m_ox_del; op.b = ch.m_fu_del;
      op.k[0] = eps; op.k[1] = spec_.smoothing_scale * eps; op.k[2] = spec_.smoothing_scale * 1.0;
      return;
    }
    case EqKind::ChGammaFn:
      op.kind = K::ChGamma; op.a = ch_[q.comp].k;
      return;
    case EqKind::ChPe: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChPe; op.a = ch.Me; op.b = ch.p_state; op.c = ch.k;
      return;
    }
    case EqKind::ChThrust: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::ChThrust; op.comp = q.comp; op.a = ch.Cf; op.b = ch.p_state;
      op.k[0] = ch.spec->throat_area_m2; op.k[1] = spec_.smoothing_scale * 100.0;
      return;
    }
    case EqKind::ChIsp: {
      const Chamber& ch = ch_[q.comp];
      const double eps = 1e-6 * ch.spec->design_flow_kg_s;
      op.kind = K::ChIsp; op.a = ch.F; op.b = ch.m_out; op.k[0] = eps; op.k[1] = spec_.smoothing_scale * eps;
      return;
    }
    case EqKind::StWork: {  // as turbine_value
      const Stage& s = st_[q.comp];
      const double p4 = spec_.turbine.exit_pressure_Pa, width = spec_.smoothing_scale * 1e3;
      if (s.chamber >= 0) {
        const Chamber& ch = ch_[s.chamber];
        op.kind = K::StWorkCh; op.a = ch.k; op.b = ch.R; op.c = ch.T; op.d = ch.p_state;
        op.k[0] = p4; op.k[1] = width;
      } else {
        const StarterSpec& st = spec_.starter;
        op.kind = K::StWorkSt; op.a = p3_; op.k[0] = st.gamma; op.k[1] = st.R_J_kgK; op.k[2] = st.T_K;
        op.ka = p4; op.kb = width;
      }
      return;
    }
    case EqKind::StEta:
      op.kind = K::StEta; op.a = st_[q.comp].ratio; op.ka = spec_.smoothing_scale * 1e-3;
      for (int i = 0; i < 3; ++i) op.k[i] = spec_.turbine.eta_c[i];
      return;
    case EqKind::TurbPower:
      if (st_.empty() || st_.size() > 3) return;
      op.kind = K::TurbPower; op.a = st_[0].power;
      op.b = st_.size() > 1 ? st_[1].power : -1; op.c = st_.size() > 2 ? st_[2].power : -1;
      return;
    case EqKind::StarterP:
      op.kind = K::StarterP; op.a = m3_; op.k[0] = cstar3_; op.k[1] = spec_.starter.throat_area_m2;
      op.k[2] = spec_.p_amb_Pa; op.ka = spec_.smoothing_scale * 1e3;
      return;
    case EqKind::EngOF: case EqKind::EngIsp: {  // as performance_value
      const size_t n_ox = tank_elems_ox_.size(), n_fu = tank_elems_fu_.size();
      if (n_ox < 1 || n_ox > 2 || n_fu < 1 || n_fu > 2) return;
      op.k[0] = spec_.smoothing_scale * 1e-3;
      if (q.kind == EqKind::EngOF) {
        op.kind = K::EngOF;
        op.a = el_[tank_elems_ox_[0]].m_in; op.b = n_ox > 1 ? el_[tank_elems_ox_[1]].m_in : -1;
        op.c = el_[tank_elems_fu_[0]].m_in; op.d = n_fu > 1 ? el_[tank_elems_fu_[1]].m_in : -1;
        return;
      }
      // The flow summed over every tank outlet in turn: at most two here, ox then fuel.
      if (n_ox + n_fu != 2) return;
      int thrusts = 0;
      for (auto& ch : ch_)
        if (ch.F >= 0) { op.c = ch.F; ++thrusts; }
      if (thrusts != 1) return;
      op.kind = K::EngIsp;
      op.a = el_[tank_elems_ox_[0]].m_in; op.b = el_[tank_elems_fu_[0]].m_in;
      return;
    }
    case EqKind::ValveOpening: {  // as valve_value: a diaphragm's or a piston's position
      const Elem& e = el_[q.comp];
      if (e.spec->type == ElementType::Stabilizer) {
        op.kind = K::StrokeOpening; op.a = e.x_state;
        op.k[0] = e.spec->stabilizer.stroke_m; op.k[1] = e.spec->stabilizer.min_opening;
      } else if (e.spec->type == ElementType::Regulator) {
        op.kind = K::StrokeOpening; op.a = e.x_state;
        op.k[0] = e.spec->regulator.stroke_m; op.k[1] = e.spec->regulator.min_opening;
      }
      else if (q.comp != ctrl_.elem) {  // not the [controller]'s actuator (defined_value reads its state)
        op.kind = K::ScheduleOpening; op.comp = q.comp;
      }
      return;
    }
    case EqKind::StarterFlow:
      op.kind = K::StarterFlow;
      return;
    case EqKind::StabFp: {  // as stabilizer_value
      const Elem& e = el_[q.comp];
      op.kind = K::StabFp; op.a = e.meter_dp; op.k[0] = e.spec->stabilizer.diaphragm_area_m2;
      return;
    }
    case EqKind::StabFs: {
      const Elem& e = el_[q.comp];
      op.kind = K::StabFs; op.a = e.x_state;
      op.k[0] = e.spec->stabilizer.spring_N_m; op.k[1] = e.spec->stabilizer.free_position_m;
      return;
    }
    case EqKind::StabFd: {
      const Elem& e = el_[q.comp];
      op.kind = K::StabFd; op.a = e.v_state; op.k[0] = e.spec->stabilizer.damping_N_s_m;
      return;
    }
    case EqKind::StabXRate:
      op.kind = K::StabXRate; op.comp = q.comp; op.a = el_[q.comp].v_state;
      return;
    case EqKind::StabVRate: {
      const Elem& e = el_[q.comp];
      op.kind = K::StabVRate; op.comp = q.comp; op.a = e.Fs; op.b = e.Fp; op.c = e.Fd;
      op.k[0] = e.spec->stabilizer.mass_kg;
      return;
    }
    default:
      return;
  }
}

}  // namespace lpesim::model
