#pragma once
// The templated residual of every equation kind (included by engine_model.hpp).
// X provides u(i) (unknown i) and y(k) (state k) as scalars of type T.
// Most equations define their first unknown: U(v[0]) = f(...). Their f is defined_value, their
// residual is (U(v[0]) - f) / scale, and solve_for sets x[v[0]] = f without the residual. The
// laws of the liquid network, the nozzle's Mach relation and the turbine's two polynomial forms
// are written out in residual.
// Every residual is multiplied by the equation's 1/scale. Equation numbers refer to the seed paper.

namespace lpesim::model {

template <class T, class X>
T EngineModel::pressure(const PRef& p, const X& x) const {
  if (p.var >= 0) return x.u(p.var);
  if (p.state >= 0) return x.y(p.state);
  return T(p.value);
}

template <class T, class X>
T EngineModel::residual(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  T r;
  switch (q.kind) {
    // ---------------- liquid network ----------------
    case EqKind::DpDef: {
      const Elem& e = el_[q.comp];
      T pin = pressure<T>(e.p_in, x), pout = pressure<T>(e.p_out, x);
      r = (e.pump_rise ? pout - pin : pin - pout) - U(e.dp);
      break;
    }
    case EqKind::Orifice: {  // Eqs. 24-26 with the laminar floor (components/orifice.hpp)
      // v = {m_in, dp[, area]}, k = {rho, m_t, fixed area, m_s}: all inline in q.
      const double rho = q.k[0], m_t = q.k[1];
      if (!md.active[q.comp]) { r = U(q.v[0]) * (q.k[3] + m_t); break; }
      T a = q.nv > 2 ? U(q.v[2]) : T(q.k[2]);
      r = 2.0 * rho * a * a * U(q.v[1]) - orifice::flow_term(U(q.v[0]), m_t);
      break;
    }
    case EqKind::PumpRise: {
      const Elem& e = el_[q.comp];
      if (!md.active[q.comp]) { r = U(e.m_in) * (e.dp_s / e.m_s); break; }
      r = U(e.dp) - e.rho * U(e.H);
      break;
    }
    case EqKind::NodeBalance: {
      const Node& n = nd_[q.comp];
      if (md.wet[q.comp]) {  // v = {p, inflow, outflows...}
        r = U(q.v[1]);
        for (int k = 2; k < q.nv; ++k) r = r - U(q.v[k]);
      } else {
        // Dry node: it sits at the pressure of what lies downstream (1 atm before ignition).
        T pt = x.y(n.term_states[0]);
        for (size_t k = 1; k < n.term_states.size(); ++k) {
          T o = x.y(n.term_states[k]);
          if (value_of(o) < value_of(pt)) pt = o;
        }
        r = (U(n.p_var) - pt) * (el_[n.in_elem].m_s / n.p_s);
      }
      break;
    }
    case EqKind::ChMach: {  // isentropic area-Mach relation, supersonic root
      const Chamber& ch = ch_[q.comp];
      r = gas::area_ratio(U(ch.Me), U(ch.k)) - ch.spec->area_ratio;
      break;
    }
    case EqKind::StSpout: {  // C^2 = 2 W (+1 m^2/s^2 floor): polynomial, no infinite slope at W = 0
      const Stage& s = st_[q.comp];
      r = U(s.C) * U(s.C) - (2.0 * smooth_max(U(s.W), 0.0, spec_.smoothing_scale * 1.0) + 1.0);
      break;
    }
    case EqKind::StRatio: {  // u/C multiplied out: no pole while the starter's gas barely expands
      const Stage& s = st_[q.comp];
      r = U(s.ratio) * U(s.C) - U(u_);
      break;
    }
    default:
      r = U(q.v[0]) - defined_value<T>(q, x, c);
      break;
  }
  return r * q.inv_scale;
}

template <class T, class X>
T EngineModel::defined_value(const Eq& q, const X& x, const Context& c) const {
  using std::pow; using std::sqrt;
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  // Every smooth_max / smooth_min width is multiplied by spec_.smoothing_scale (1: as written).
  const double sw = spec_.smoothing_scale;
  auto w_eff = [&]() -> T { return smooth_max(x.y(w_state_), spec_.shaft.min_speed_in_torque_rad_s, sw * 1.0); };
  switch (q.kind) {
    // ---------------- liquid network ----------------
    case EqKind::Outflow:  // assumption 18: nothing leaves an element while it fills
      return md.filled[q.comp] ? U(el_[q.comp].m_in) : T(0.0);
    case EqKind::FillRate: {  // Eq. 27
      const Elem& e = el_[q.comp];
      bool filling = md.active[q.comp] && !md.filled[q.comp];
      return filling ? T(U(e.m_in) / (e.rho * e.spec->volume_m3)) : T(0.0);
    }
    case EqKind::ValveOpening: {
      const Elem& e = el_[q.comp];
      if (e.spec->type == ElementType::Stabilizer) {
        T open = x.y(e.x_state) / e.spec->stabilizer.stroke_m;
        return min_of(max_of(open, e.spec->stabilizer.min_opening), 1.0);
      }
      return T(e.spec->opening.at(c.t));
    }
    case EqKind::ValveArea: { const Elem& e = el_[q.comp]; return e.a_fixed * U(e.opening); }
    // ---------------- pumps: Eqs. 1-8, 13 ----------------
    case EqKind::PumpQ: { const Elem& e = el_[q.comp]; return U(e.m_in) / e.rho; }
    case EqKind::PumpA: { T w = x.y(w_state_); return el_[q.comp].spec->pump.A * w * w; }
    case EqKind::PumpB: return el_[q.comp].spec->pump.B * x.y(w_state_);
    case EqKind::PumpHead: {
      const Elem& e = el_[q.comp];
      return pump::head(U(e.acoef), U(e.bcoef), e.spec->pump.C, U(e.Q));
    }
    case EqKind::PumpEta: {
      const Elem& e = el_[q.comp]; const PumpSpec& p = e.spec->pump;
      return pump::efficiency(U(e.Q), w_eff(), p.efficiency, p.Q_p / p.w_p, p.efficiency_curvature);
    }
    case EqKind::PumpPhyd: { const Elem& e = el_[q.comp]; return U(e.m_in) * U(e.H); }
    case EqKind::PumpPower: {
      // Shaft power: P_hyd / eta while the pump works the liquid; a pump driven by the liquid
      // (negative head at low speed) returns only eta of it. The two branches are joined C1
      // (smooth_max + smooth_min of the same argument add up to it exactly).
      const Elem& e = el_[q.comp]; T ph = U(e.phyd);
      const double w = sw * e.power_width;  // 1e-3 of the design hydraulic power
      return smooth_max(ph, 0.0, w) / U(e.eta) + smooth_min(ph, 0.0, w) * U(e.eta);
    }
    case EqKind::PumpTorque: return U(el_[q.comp].power) / w_eff();
    // ---------------- stabilizer SV8: sensing diaphragm ----------------
    case EqKind::StabFp: { const Elem& e = el_[q.comp]; return e.spec->stabilizer.diaphragm_area_m2 * U(e.meter_dp); }
    case EqKind::StabFs: {
      const Elem& e = el_[q.comp]; const StabilizerSpec& s = e.spec->stabilizer;
      return s.spring_N_m * (s.free_position_m - x.y(e.x_state));
    }
    case EqKind::StabFd: { const Elem& e = el_[q.comp]; return e.spec->stabilizer.damping_N_s_m * x.y(e.v_state); }
    case EqKind::StabXRate:  // at a stop the diaphragm rests
      return md.stop[q.comp] ? T(0.0) : x.y(el_[q.comp].v_state);
    case EqKind::StabVRate: {
      const Elem& e = el_[q.comp];
      return md.stop[q.comp] ? T(0.0) : T((U(e.Fs) - U(e.Fp) - U(e.Fd)) / e.spec->stabilizer.mass_kg);
    }
    // ---------------- chambers: Eqs. 14-23 ----------------
    case EqKind::Delayed: {  // the paper's table of delayed values; tau = 0 reads the present
      const Chamber& ch = ch_[q.comp];
      int src = el_[q.aux == 0 ? ch.ox_inj : ch.fu_inj].m_in;
      return ch.spec->delay_s > 0 ? T(c.delayed[ch.delay_slot[q.aux]]) : U(src);
    }
    case EqKind::ChIn: { const Chamber& ch = ch_[q.comp]; return U(ch.m_ox_del) + U(ch.m_fu_del); }
    case EqKind::ChOF: {
      const Chamber& ch = ch_[q.comp];
      const double eps = 1e-6 * ch.spec->design_flow_kg_s;
      T mf = smooth_max(U(ch.m_fu_del), eps, sw * eps);
      return smooth_min(T(U(ch.m_ox_del) / mf), 100.0, sw * 1.0);
    }
    case EqKind::ChProp: {  // table lookup at (p, O/F) times the input's correction factors
      const Chamber& ch = ch_[q.comp];
      return ch.corr[q.aux] * table_.lookup(q.aux, x.y(ch.p_state), U(ch.of));
    }
    case EqKind::ChGammaFn: return gas::Gamma(U(ch_[q.comp].k));
    case EqKind::ChOut: {  // Eq. 16; an unlit chamber passes what enters it
      const Chamber& ch = ch_[q.comp];
      return md.lit[q.comp] ? T(x.y(ch.p_state) * ch.spec->throat_area_m2 / U(ch.cstar)) : U(ch.m_in);
    }
    case EqKind::ChGasMass: {  // Eq. 17 with V = L* A_t (Eq. 19)
      const Chamber& ch = ch_[q.comp];
      return x.y(ch.p_state) * ch.Vc / (U(ch.R) * U(ch.T));
    }
    case EqKind::ChMassRate: {  // Eq. 15
      const Chamber& ch = ch_[q.comp];
      return md.lit[q.comp] ? T(U(ch.m_in) - U(ch.m_out)) : T(0.0);
    }
    case EqKind::ChPRate: {  // Eq. 22 solved for dP/dt (with Eq. 15 this is Eq. 23)
      const Chamber& ch = ch_[q.comp];
      T g = U(ch.Gam) * U(ch.cstar);
      return g * g / (ch.spec->Lstar_m * ch.spec->throat_area_m2) * U(ch.mrate);
    }
    case EqKind::ChPe: {
      const Chamber& ch = ch_[q.comp];
      return x.y(ch.p_state) * gas::exit_pressure_ratio(U(ch.Me), U(ch.k));
    }
    case EqKind::ChCf: {
      const Chamber& ch = ch_[q.comp];
      T p = x.y(ch.p_state);
      return gas::thrust_coefficient(U(ch.k), U(ch.Gam), U(ch.Me), T(U(ch.pe) / p), ch.spec->area_ratio,
                                     T(spec_.p_amb_Pa / p));
    }
    case EqKind::ChThrust: {  // F = Cf p1 A_t; no separated-flow model, so no negative thrust
      const Chamber& ch = ch_[q.comp];
      return md.lit[q.comp] ? smooth_max(T(U(ch.Cf) * x.y(ch.p_state) * ch.spec->throat_area_m2), 0.0, sw * 100.0) : T(0.0);
    }
    case EqKind::ChIsp: {
      const Chamber& ch = ch_[q.comp];
      const double eps = 1e-6 * ch.spec->design_flow_kg_s;
      return U(ch.F) / smooth_max(U(ch.m_out), eps, sw * eps);
    }
    // ---------------- turbine: Eqs. 10-12; shaft: Eq. 9 ----------------
    case EqKind::TurbU: return 0.5 * spec_.turbine.mean_diameter_m * x.y(w_state_);
    case EqKind::StWork: {
      const Stage& s = st_[q.comp];
      const double p4 = spec_.turbine.exit_pressure_Pa;
      if (s.chamber >= 0) {
        const Chamber& ch = ch_[s.chamber];
        return gas::adiabatic_work(U(ch.k), U(ch.R), U(ch.T), x.y(ch.p_state), p4, sw * 1e3);
      }
      const StarterSpec& st = spec_.starter;
      return gas::adiabatic_work(T(st.gamma), T(st.R_J_kgK), T(st.T_K), U(p3_), p4, sw * 1e3);
    }
    case EqKind::StEta: return gas::turbine_efficiency(U(st_[q.comp].ratio), spec_.turbine.eta_c, sw * 1e-3);
    case EqKind::StPower: {
      const Stage& s = st_[q.comp];
      T m = s.chamber >= 0 ? U(ch_[s.chamber].m_out) : U(m3_);
      return m * U(s.W) * U(s.eta);
    }
    case EqKind::StTorque: return U(st_[q.comp].power) / w_eff();
    case EqKind::StarterFlow: return T(spec_.starter.flow_at(c.t));
    case EqKind::StarterP: return smooth_max(T(U(m3_) * cstar3_ / spec_.starter.throat_area_m2), spec_.p_amb_Pa, sw * 1e3);
    case EqKind::TurbPower: {
      T p(0.0);
      for (auto& s : st_) p = p + U(s.power);
      return p;
    }
    case EqKind::ShaftNet: {  // the stages drive, the pumps load
      // v = {net, stage torques..., pump torques...}
      T tq(0.0);
      const int n_st = static_cast<int>(st_.size());
      for (int k = 1; k <= n_st; ++k) tq = tq + U(q.v[k]);
      for (int k = n_st + 1; k < q.nv; ++k) tq = tq - U(q.v[k]);
      return tq;
    }
    case EqKind::ShaftRate: return U(TQ_net_) / spec_.shaft.inertia_kg_m2;
    case EqKind::EngOF: {
      T mo(0.0), mf(0.0);
      for (int i : tank_elems_ox_) mo = mo + U(el_[i].m_in);
      for (int i : tank_elems_fu_) mf = mf + U(el_[i].m_in);
      return mo / smooth_max(mf, 1e-3, sw * 1e-3);
    }
    case EqKind::EngIsp: {
      T m(0.0), F(0.0);
      for (int i : tank_elems_ox_) m = m + U(el_[i].m_in);
      for (int i : tank_elems_fu_) m = m + U(el_[i].m_in);
      for (auto& ch : ch_) if (ch.F >= 0) F = F + U(ch.F);
      return F / smooth_max(m, 1e-3, sw * 1e-3);
    }
    default:  // the kinds written out in residual define nothing
      return T(0.0);
  }
}

}  // namespace lpesim::model
