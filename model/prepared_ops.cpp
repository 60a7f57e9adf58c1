// Prepared ops: the plan's steps "solve equation e for unknown v" and every equation's
// residual, compiled once into flat records (PreparedOp) that run without looking up the
// equation, its element or its spec. Each computes bit for bit what the templated residual and
// solve_for compute; the tests compare them.
#include <algorithm>
#include <cmath>

#include "model/engine_model.hpp"
#include "model/plain_x.hpp"

namespace lpesim::model {

// The kinds that assign an unknown, for dispatch by kind (op_value, residual_of below).
#define LPESIM_ASSIGN_KINDS(X)                                                                             \
  X(Linear) X(LinearUU) X(OrificeDp) X(OrificeFlow) X(Divide) X(Multiply) X(PumpHead) X(SeriesNode) X(OutflowOut)     \
  X(Product) X(Product3) X(Sum) X(KState) X(KStateSq) X(Copy) X(DelayedPast) X(DivWeff) X(FillRate)       \
  X(ChProp) X(ChOut) X(ChGasMass) X(ChMassRate) X(ChPRate) X(Spout) X(Ratio) X(Defined)
#define LPESIM_COUNT_KIND(K) +1
static_assert(0 LPESIM_ASSIGN_KINDS(LPESIM_COUNT_KIND) + 5 == PreparedOp::KindCount,
              "LPESIM_ASSIGN_KINDS must list every assigning kind of PreparedOp (all but General and the R kinds)");
#undef LPESIM_COUNT_KIND

PreparedOp EngineModel::prepare(int i, int var) const {
  // Mirrors solve_closed_form case by case: the same test picks the same formula, so a prepared
  // step computes bit for bit what solve_for computes. What depends on the mode is not decided
  // here (see PreparedOp): those steps check their flag when they run.
  const Eq& q = eqs_[i];
  PreparedOp op;
  op.eq = i;
  op.out = var;
  auto ref = [](const PRef& p, uint8_t& src, int& idx, double& k) {
    if (p.var >= 0) { src = 0; idx = p.var; }
    else if (p.state >= 0) { src = 1; idx = p.state; }
    else { src = 2; k = p.value; }
  };
  auto linear = [&](const PRef& A, const PRef& B, double sign) {
    op.kind = PreparedOp::Linear;
    ref(A, op.a_src, op.a, op.ka);
    ref(B, op.b_src, op.b, op.kb);
    op.sign = sign;
    if (op.a_src == 0 && op.b_src == 0) op.kind = PreparedOp::LinearUU;
  };
  switch (q.kind) {
    case EqKind::DpDef: {
      const Elem& e = el_[q.comp];
      const bool pump = e.pump_rise;
      PRef dp;
      dp.var = e.dp;
      if (var == e.p_out.var) linear(e.p_in, dp, pump ? 1.0 : -1.0);
      else if (var == e.dp) pump ? linear(e.p_out, e.p_in, -1.0) : linear(e.p_in, e.p_out, -1.0);
      else if (var == e.p_in.var) linear(e.p_out, dp, pump ? -1.0 : 1.0);
      return op;
    }
    case EqKind::Orifice: {
      const Elem& e = el_[q.comp];
      if (var != e.dp && var != e.m_in) return op;
      op.kind = var == e.dp ? PreparedOp::OrificeDp : PreparedOp::OrificeFlow;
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
      if (var == e.dp) { op.kind = PreparedOp::Multiply; op.a = e.H; }
      else if (var == e.H) { op.kind = PreparedOp::Divide; op.a = e.dp; }
      return op;
    }
    case EqKind::Outflow: {
      const Elem& e = el_[q.comp];
      if (var == e.m_out) { op.kind = PreparedOp::OutflowOut; op.a = e.m_in; op.comp = q.comp; }
      return op;
    }
    case EqKind::NodeBalance: {
      const Node& n = nd_[q.comp];
      if (n.out_elems.size() == 1 && var == el_[n.out_elems[0]].m_in) {
        op.kind = PreparedOp::SeriesNode;
        op.a = el_[n.in_elem].m_out;
        op.comp = q.comp;
      }
      return op;
    }
    case EqKind::PumpQ: {
      const Elem& e = el_[q.comp];
      op.k[0] = e.rho;
      if (var == e.Q) { op.kind = PreparedOp::Divide; op.a = e.m_in; }
      else if (var == e.m_in) { op.kind = PreparedOp::Multiply; op.a = e.Q; }
      return op;
    }
    case EqKind::StSpout: {
      const Stage& st = st_[q.comp];
      if (var == st.C) { op.kind = PreparedOp::Spout; op.a = st.W; op.k[0] = spec_.smoothing_scale * 1.0; }
      return op;
    }
    case EqKind::StRatio: {
      const Stage& st = st_[q.comp];
      if (var == st.ratio) { op.kind = PreparedOp::Ratio; op.a = u_; op.b = st.C; }
      return op;
    }
    case EqKind::ChMach:
      return op;
    case EqKind::PumpHead:
      if (var == q.v[0]) {
        const Elem& e = el_[q.comp];
        op.kind = PreparedOp::PumpHead;
        op.a = e.acoef;
        op.b = e.bcoef;
        op.c = e.Q;
        op.k[0] = e.spec->pump.C;
      }
      return op;
    default:
      if (var != q.v[0]) return op;
      op.kind = PreparedOp::Defined;
      prepare_definition(q, op);
      return op;
  }
}

void EngineModel::prepare_definition(const Eq& q, PreparedOp& op) const {
  // Each form below is written as defined_value writes it (same operands, same order), so the
  // op computes bit for bit what defined_value<double> computes; the rest stay Defined.
  using K = PreparedOp;
  switch (q.kind) {
    case EqKind::FillRate: {
      const Elem& e = el_[q.comp];
      op.kind = K::FillRate; op.a = e.m_in; op.comp = q.comp; op.k[0] = e.rho * e.spec->volume_m3;
      return;
    }
    case EqKind::ValveArea: {  // a_fixed * U(opening): the product commutes exactly
      const Elem& e = el_[q.comp];
      op.kind = K::Multiply; op.a = e.opening; op.comp = -1; op.k[0] = e.a_fixed;
      return;
    }
    case EqKind::PumpA:
      op.kind = K::KStateSq; op.a = w_state_; op.k[0] = el_[q.comp].spec->pump.A;
      return;
    case EqKind::PumpB:
      op.kind = K::KState; op.a = w_state_; op.k[0] = el_[q.comp].spec->pump.B;
      return;
    case EqKind::PumpPhyd: {
      const Elem& e = el_[q.comp];
      op.kind = K::Product; op.a = e.m_in; op.b = e.H;
      return;
    }
    case EqKind::PumpTorque:
      op.kind = K::DivWeff; op.a = el_[q.comp].power; op.b = w_state_; op.k[0] = spec_.shaft.min_speed_in_torque_rad_s;
      op.k[1] = spec_.smoothing_scale * 1.0;
      return;
    case EqKind::StTorque:
      op.kind = K::DivWeff; op.a = st_[q.comp].power; op.b = w_state_; op.k[0] = spec_.shaft.min_speed_in_torque_rad_s;
      op.k[1] = spec_.smoothing_scale * 1.0;
      return;
    case EqKind::Delayed: {
      const Chamber& ch = ch_[q.comp];
      if (ch.spec->delay_s > 0) { op.kind = K::DelayedPast; op.a = ch.delay_slot[q.aux]; }
      else { op.kind = K::Copy; op.a = el_[q.aux == 0 ? ch.ox_inj : ch.fu_inj].m_in; }
      return;
    }
    case EqKind::ChIn: {
      const Chamber& ch = ch_[q.comp];
      op.kind = K::Sum; op.a = ch.m_ox_del; op.b = ch.m_fu_del;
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
    case EqKind::TurbU:  // (0.5 * D) * w, as written
      op.kind = K::KState; op.a = w_state_; op.k[0] = 0.5 * spec_.turbine.mean_diameter_m;
      return;
    case EqKind::StPower: {
      const Stage& s = st_[q.comp];
      op.kind = K::Product3; op.a = s.chamber >= 0 ? ch_[s.chamber].m_out : m3_; op.b = s.W; op.c = s.eta;
      return;
    }
    case EqKind::ShaftRate:
      op.kind = K::Divide; op.a = TQ_net_; op.comp = -1; op.k[0] = spec_.shaft.inertia_kg_m2;
      return;
    default:
      return;
  }
}

// The value each kind of op assigns to x[o.out]; false where the op holds no closed form for
// the mode (the caller then takes the general path). One function per kind, so that a loop over
// ops of one kind (residuals) runs without dispatch.
template <PreparedOp::Kind K>
[[gnu::always_inline]] inline bool EngineModel::op_value(const PreparedOp& o, const double* x, const double* y,
                                                         const Context& c, OpScratch& s, double& v) const {
  using P = PreparedOp;
  if constexpr (K == P::LinearUU) {
    v = x[o.a] + o.sign * x[o.b];
  } else if constexpr (K == P::Linear) {
    auto src = [&](uint8_t from, int i, double k) { return from == 0 ? x[i] : from == 1 ? y[i] : k; };
    v = src(o.a_src, o.a, o.ka) + o.sign * src(o.b_src, o.b, o.kb);
  } else if constexpr (K == P::OrificeDp || K == P::OrificeFlow) {
    if (!s.active[o.comp]) return false;
    const double a = o.b >= 0 ? x[o.b] : o.k[0];
    if constexpr (K == P::OrificeFlow) {
      v = orifice::flow_from_dp(x[o.a], a, o.k[1], o.k[2]);
    } else {
      if (a <= 0) return false;
      v = orifice::dp_from_flow(x[o.a], a, o.k[1], o.k[2]);
    }
  } else if constexpr (K == P::Divide) {
    if (o.comp >= 0 && !s.active[o.comp]) return false;
    v = x[o.a] / o.k[0];
  } else if constexpr (K == P::Multiply) {
    if (o.comp >= 0 && !s.active[o.comp]) return false;
    v = x[o.a] * o.k[0];
  } else if constexpr (K == P::PumpHead) {
    v = pump::head(x[o.a], x[o.b], o.k[0], x[o.c]);
  } else if constexpr (K == P::SeriesNode) {
    if (!s.wet[o.comp]) return false;
    v = x[o.a];
  } else if constexpr (K == P::OutflowOut) {
    v = s.filled[o.comp] ? x[o.a] : 0.0;
  } else if constexpr (K == P::Product) {
    v = x[o.a] * x[o.b];
  } else if constexpr (K == P::Product3) {
    v = x[o.a] * x[o.b] * x[o.c];
  } else if constexpr (K == P::Sum) {
    v = x[o.a] + x[o.b];
  } else if constexpr (K == P::KState) {
    v = o.k[0] * y[o.a];
  } else if constexpr (K == P::KStateSq) {
    const double w = y[o.a];
    v = o.k[0] * w * w;
  } else if constexpr (K == P::Copy) {
    v = x[o.a];
  } else if constexpr (K == P::DelayedPast) {
    v = c.delayed[o.a];
  } else if constexpr (K == P::DivWeff) {
    v = x[o.a] / smooth_max(y[o.b], o.k[0], o.k[1]);
  } else if constexpr (K == P::FillRate) {
    v = s.active[o.comp] && !s.filled[o.comp] ? x[o.a] / o.k[0] : 0.0;
  } else if constexpr (K == P::ChProp) {
    if (o.a_src == 0) {
      v = o.k[0] * table_.lookup(o.c, y[o.a], x[o.b]);
    } else {
      if (o.a_src == 1 || !s.have_props) {  // a run's first lookup (or a run entered midway)
        table_.lookup_all(y[o.a], x[o.b], s.props);
        s.have_props = true;
      }
      v = o.k[0] * s.props[o.c];
    }
  } else if constexpr (K == P::ChOut) {
    v = s.lit[o.comp] ? y[o.a] * o.k[0] / x[o.b] : x[o.c];
  } else if constexpr (K == P::ChGasMass) {
    v = y[o.a] * o.k[0] / (x[o.b] * x[o.c]);
  } else if constexpr (K == P::ChMassRate) {
    v = s.lit[o.comp] ? x[o.a] - x[o.b] : 0.0;
  } else if constexpr (K == P::ChPRate) {
    const double g = x[o.a] * x[o.b];
    v = g * g / o.k[0] * x[o.c];
  } else if constexpr (K == P::Spout) {
    v = gas::spouting_velocity(x[o.a], o.k[0]);
  } else if constexpr (K == P::Ratio) {
    if (x[o.b] == 0.0) return false;
    v = x[o.a] / x[o.b];
  } else if constexpr (K == P::Defined) {
    v = defined_value<double>(eqs_[o.eq], PlainX{x, y}, c);
  } else {
    return false;  // General, and the residual-only kinds
  }
  return true;
}

[[gnu::flatten]] int EngineModel::solve_prepared(const PreparedOp* ops, int n, double* x, const double* y, const Context& c) const {
  OpScratch s(*c.mode);
  int k = 0;
  for (; k < n; ++k) {
    const PreparedOp& o = ops[k];
    double v;
    bool done = false;
    switch (o.kind) {
#define LPESIM_CASE(K) case PreparedOp::K: done = op_value<PreparedOp::K>(o, x, y, c, s, v); break;
      LPESIM_ASSIGN_KINDS(LPESIM_CASE)
#undef LPESIM_CASE
      default: break;
    }
    if (done) { x[o.out] = v; continue; }
    // The mode asks for a form the op does not hold (or it holds none): the unprepared path.
    if (!solve_for(o.eq, o.out, x, y, c)) return k;
  }
  return k;
}

// The residual of an op of kind K, (x[out] - value) / scale as its rs says; an op without a
// form for the mode falls back to the templated residual.
template <PreparedOp::Kind K>
[[gnu::always_inline]] inline double EngineModel::residual_of(const PreparedOp& o, const double* x, const double* y,
                                                              const Context& c, OpScratch& s) const {
  using P = PreparedOp;
  if constexpr (K == P::ROrifice) {  // as residual(): Eqs. 24-26 with the laminar floor
    if (!s.active[o.comp]) return x[o.a] * (o.ka + o.k[1]) * o.rs;
    const double a = o.c >= 0 ? x[o.c] : o.k[2];
    return (2.0 * o.k[0] * a * a * x[o.b] - orifice::flow_term(x[o.a], o.k[1])) * o.rs;
  } else if constexpr (K == P::RSpout) {  // as residual(): C^2 = 2 W + 1
    return (x[o.a] * x[o.a] - (2.0 * smooth_max(x[o.b], 0.0, o.k[0]) + 1.0)) * o.rs;
  } else if constexpr (K == P::RRatio) {
    return (x[o.a] * x[o.b] - x[o.c]) * o.rs;
  } else if constexpr (K == P::RNodeWet) {
    if (s.wet[o.comp]) {
      double v = x[o.a];
      if (o.b >= 0) v = v - x[o.b];
      if (o.c >= 0) v = v - x[o.c];
      return v * o.rs;
    }
  } else {
    double v;
    if (op_value<K>(o, x, y, c, s, v)) return o.rs > 0 ? (x[o.out] - v) * o.rs : (v - x[o.out]) * -o.rs;
  }
  return reference_residual(o.eq, x, y, c);
}

#define LPESIM_RESIDUAL_KINDS(X) LPESIM_ASSIGN_KINDS(X) X(General) X(ROrifice) X(RNodeWet) X(RSpout) X(RRatio)

// Group by group (prepare_residuals sorts the ops by kind): one dispatch per kind.
[[gnu::flatten]] void EngineModel::residuals(const double* x, const double* y, const Context& c, double* r) const {
  OpScratch s(*c.mode);
  const PreparedOp* ops = res_ops_.data();
  for (const OpGroup& g : res_groups_) {
    const PreparedOp *o = ops + g.begin, *end = ops + g.end;
    switch (g.kind) {
#define LPESIM_CASE(K) \
  case PreparedOp::K:  \
    for (; o != end; ++o) r[o->eq] = residual_of<PreparedOp::K>(*o, x, y, c, s); \
    break;
      LPESIM_RESIDUAL_KINDS(LPESIM_CASE)
#undef LPESIM_CASE
      case PreparedOp::KindCount: break;
    }
  }
}

[[gnu::flatten]] double EngineModel::residual(int i, const double* x, const double* y, const Context& c) const {
  OpScratch s(*c.mode);
  const PreparedOp& o = res_ops_[res_pos_[i]];
  switch (o.kind) {
#define LPESIM_CASE(K) case PreparedOp::K: return residual_of<PreparedOp::K>(o, x, y, c, s);
    LPESIM_RESIDUAL_KINDS(LPESIM_CASE)
#undef LPESIM_CASE
    case PreparedOp::KindCount: break;
  }
  return reference_residual(i, x, y, c);
}

void EngineModel::link_lookups(PreparedOp* ops, int n) {
  for (int k = 0; k < n; ++k) {
    PreparedOp& o = ops[k];
    if (o.kind != PreparedOp::ChProp) continue;
    const PreparedOp* prev = k > 0 ? &ops[k - 1] : nullptr;
    const bool follows = prev && prev->kind == PreparedOp::ChProp && prev->a == o.a && prev->b == o.b;
    const bool followed = k + 1 < n && ops[k + 1].kind == PreparedOp::ChProp && ops[k + 1].a == o.a && ops[k + 1].b == o.b;
    o.a_src = follows ? 2 : followed ? 1 : 0;
  }
}

void EngineModel::prepare_residuals() {
  res_ops_.clear();
  for (int i = 0; i < static_cast<int>(eqs_.size()); ++i) {
    const Eq& q = eqs_[i];
    PreparedOp op;
    op.eq = i;
    switch (q.kind) {
      case EqKind::DpDef:  // ((p_in - p_out) - dp) / s: the drop as the op computes it, negated
        op = prepare(i, el_[q.comp].dp);
        op.rs = -q.inv_scale;
        break;
      case EqKind::PumpRise:  // (dp - rho H) / s
        op = prepare(i, el_[q.comp].dp);
        op.rs = q.inv_scale;
        break;
      case EqKind::Orifice:
        op.kind = PreparedOp::ROrifice;
        op.comp = q.comp;
        op.a = q.v[0];
        op.b = q.v[1];
        op.c = q.nv > 2 ? q.v[2] : -1;
        op.k[0] = q.k[0];  // rho
        op.k[1] = q.k[1];  // m_t
        op.k[2] = q.k[2];  // fixed area
        op.ka = q.k[3];    // m_s
        op.rs = q.inv_scale;
        break;
      case EqKind::NodeBalance:
        if (q.nv <= 4) {
          op.kind = PreparedOp::RNodeWet;
          op.comp = q.comp;
          op.a = q.v[1];
          op.b = q.nv > 2 ? q.v[2] : -1;
          op.c = q.nv > 3 ? q.v[3] : -1;
          op.rs = q.inv_scale;
        }
        break;
      case EqKind::StSpout:
        op.kind = PreparedOp::RSpout;
        op.a = st_[q.comp].C;
        op.b = st_[q.comp].W;
        op.k[0] = spec_.smoothing_scale * 1.0;  // the floor's width, as residual() has it
        op.rs = q.inv_scale;
        break;
      case EqKind::StRatio:
        op.kind = PreparedOp::RRatio;
        op.a = st_[q.comp].ratio;
        op.b = st_[q.comp].C;
        op.c = u_;
        op.rs = q.inv_scale;
        break;
      case EqKind::ChMach:
        break;  // written out in residual: the general form
      default:  // a definition: (U(v0) - f) / s
        op = prepare(i, q.v[0]);
        op.rs = q.inv_scale;
        break;
    }
    op.eq = i;
    res_ops_.push_back(op);
  }
  // Grouped by kind (each writes its own r[eq], so the order is free): the dispatch then jumps
  // to the same place many times running, which the branch predictor follows.
  // Within Defined, by the equation's kind, for the same reason (defined_value switches on it).
  std::stable_sort(res_ops_.begin(), res_ops_.end(), [&](const PreparedOp& a, const PreparedOp& b) {
    return a.kind != b.kind ? a.kind < b.kind : eqs_[a.eq].kind < eqs_[b.eq].kind;
  });
  link_lookups(res_ops_.data(), static_cast<int>(res_ops_.size()));
  res_pos_.assign(res_ops_.size(), 0);
  for (int j = 0; j < static_cast<int>(res_ops_.size()); ++j) res_pos_[res_ops_[j].eq] = j;
  res_groups_.clear();
  for (int j = 0; j < static_cast<int>(res_ops_.size()); ++j) {
    if (res_groups_.empty() || res_groups_.back().kind != res_ops_[j].kind) res_groups_.push_back({res_ops_[j].kind, j, j});
    ++res_groups_.back().end;
  }
}

}  // namespace lpesim::model
