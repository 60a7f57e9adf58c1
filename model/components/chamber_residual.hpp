#pragma once
// A chamber, thrust chamber or gas generator (components/chamber.cpp): Eqs. 14-23 and the nozzle.
// f of each equation that defines its first unknown, U(v[0]) = f: written once, templated on
// the scalar (EngineModel::defined_value dispatches here; engine_residual.hpp).

namespace lpesim::model {

template <class T, class X>
T EngineModel::chamber_value(const Eq& q, const X& x, const Context& c) const {
  const Mode& md = *c.mode;
  auto U = [&](int i) -> T { return x.u(i); };
  const double sw = spec_.smoothing_scale;  // every smooth width times it (1: as written)
  switch (q.kind) {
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
    default:
      return T(0.0);
  }
}

}  // namespace lpesim::model
