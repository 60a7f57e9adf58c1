// Prepared ops: the plan's steps "solve equation e for unknown v" and every equation's
// residual, compiled once into flat records (PreparedOp) that run without looking up the
// equation, its element or its spec. A record holds the indices and constants its law reads;
// the law itself is the component's (model/components/<kind>_residual.hpp), the one function
// the templated residual and solve_for call too, so an op computes bit for bit what they
// compute (the tests check it). This file runs them; model/prepare_ops.cpp compiles them.
#include <algorithm>
#include <cmath>

#include "model/compiled_sequences.hpp"
#include "model/engine_model.hpp"
#include "model/plain_x.hpp"
#include "model/prepared_op_value.hpp"

namespace lpesim::model {

// Direct-threaded (GCC's labels as values): each op ends in the jump to the next op's kind. The
// switch in a loop spent a range check, a table lookup and the loop's test per op, about a
// sixth of a nested start-up's instructions. to_end: the sequence ends in an End op, so there is
// no count to test either (three instructions of the seven that took one op to the next).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
template <bool to_end>
[[gnu::flatten]] int EngineModel::run_prepared(const PreparedOp* ops, const PreparedOp* end, double* x, const double* y,
                                               const Context& c) const {
#define LPESIM_LABEL(K) &&op_##K,
  static const void* const at_kind[] = {LPESIM_ASSIGN_KINDS(LPESIM_LABEL) &&general, &&general, &&general, &&general,
                                        &&general, &&general, &&done};
#undef LPESIM_LABEL
  static_assert(sizeof at_kind / sizeof at_kind[0] == static_cast<size_t>(OpKind::KindCount),
                "one label per OpKind: the assigning kinds in their order, then General, the R kinds and End");
  if (!to_end && ops == end) return 0;
  OpScratch s(*c.mode);
  const PreparedOp* o = ops;
  double v;
  goto *at_kind[static_cast<int>(o->kind)];
#define LPESIM_NEXT                                                     \
  if constexpr (to_end) ++o;                                            \
  else if (++o == end) return static_cast<int>(end - ops);              \
  goto *at_kind[static_cast<int>(o->kind)];
#define LPESIM_CASE(K)                                       \
  op_##K:                                                    \
  if (!op_value<OpKind::K>(*o, x, y, c, s, v)) goto general; \
  x[o->out] = v;                                             \
  LPESIM_NEXT
  LPESIM_ASSIGN_KINDS(LPESIM_CASE)
#undef LPESIM_CASE
general:
  // The mode asks for a form the op does not hold (or it holds none): the unprepared path.
  if (!solve_for(o->eq, o->out, x, y, c)) return static_cast<int>(o - ops);
  LPESIM_NEXT
#undef LPESIM_NEXT
done:
  return static_cast<int>(o - ops);
}
#pragma GCC diagnostic pop

int EngineModel::solve_prepared(const PreparedOp* ops, int n, double* x, const double* y, const Context& c) const {
  return run_prepared<false>(ops, ops + std::max(n, 0), x, y, c);
}

int EngineModel::solve_prepared_to_end(const PreparedOp* ops, double* x, const double* y, const Context& c) const {
  return run_prepared<true>(ops, nullptr, x, y, c);
}

// The set of every row (prepare_residuals sorts the ops by kind). Flattened, and writing through
// each op's own eq: BM_ResidualEvaluation 384 ns against 398 ns before the two loops were one;
// through pos[j], or as a call, 410 ns.
[[gnu::flatten]] void EngineModel::residuals(const double* x, const double* y, const Context& c, double* r) const {
  if (res_compiled_) return res_compiled_(*this, res_.ops.data(), x, y, c, r);
  residual_groups<true>(res_, x, y, c, r);
}

// A row's generated code where the program holds it: then no registers are saved for the
// dispatch below (the loops' closing rows call this some eight times a time step).
double EngineModel::residual(int i, const double* x, const double* y, const Context& c) const {
  const PreparedOp& o = res_.ops[res_pos_[i]];
  if (row_compiled_) return row_compiled_[i](*this, o, x, y, c);
  return residual_dispatched(i, o, x, y, c);
}

[[gnu::flatten]] double EngineModel::residual_dispatched(int i, const PreparedOp& o, const double* x, const double* y,
                                                         const Context& c) const {
  OpScratch s(*c.mode);
  switch (o.kind) {
#define LPESIM_CASE(K) case OpKind::K: return residual_of<OpKind::K>(o, x, y, c, s);
    LPESIM_RESIDUAL_KINDS(LPESIM_CASE)
#undef LPESIM_CASE
    case OpKind::End: case OpKind::KindCount: break;
  }
  return reference_residual(i, x, y, c);
}

// One dispatch per row; each row's ops start without a lookup carried from another row (a
// linked lookup then locates its own cell).
[[gnu::flatten]] void EngineModel::residual_rows(const int* rows, int n, const double* x, const double* y,
                                                 const Context& c, double* r) const {
  OpScratch s(*c.mode);
  for (int k = 0; k < n; ++k) {
    const PreparedOp& o = res_.ops[res_pos_[rows[k]]];
    s.have_props = false;
    switch (o.kind) {
#define LPESIM_CASE(K) case OpKind::K: r[k] = residual_of<OpKind::K>(o, x, y, c, s); break;
      LPESIM_RESIDUAL_KINDS(LPESIM_CASE)
#undef LPESIM_CASE
      case OpKind::End: case OpKind::KindCount: r[k] = reference_residual(rows[k], x, y, c); break;
    }
  }
}

EngineModel::RowSet EngineModel::prepare_rows(const int* rows, int n) const {
  auto op = [&](int k) -> const PreparedOp& { return res_.ops[res_pos_[rows[k]]]; };
  std::vector<int> order(n);
  for (int k = 0; k < n; ++k) order[k] = k;
  // By kind, in the rows' order within a kind (a chamber's table lookups stay a run).
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return op(a).kind < op(b).kind; });
  RowSet s;
  for (int k : order) s.push(op(k), k);
  link_lookups(s.ops.data(), n);  // which lookups share a cell search, among these rows
  return s;
}

// Group by group: one dispatch per kind. Row j's residual goes to r[ops[j].eq] (the set of every
// row, by_eq: the op's own line holds it) or to r[pos[j]] (a set of some rows).
template <bool by_eq>
[[gnu::flatten]] void EngineModel::residual_groups(const RowSet& set, const double* x, const double* y,
                                                   const Context& c, double* r) const {
  OpScratch s(*c.mode);
  const PreparedOp* ops = set.ops.data();
  const int* pos = set.pos.data();
  auto at = [&](int j) -> double& { return r[by_eq ? ops[j].eq : pos[j]]; };
  int j = 0;
  for (const RowSet::Group& g : set.groups) {
    switch (g.kind) {
#define LPESIM_CASE(K) \
  case OpKind::K:  \
    for (; j < g.end; ++j) at(j) = residual_of<OpKind::K>(ops[j], x, y, c, s); \
    break;
      LPESIM_RESIDUAL_KINDS(LPESIM_CASE)
#undef LPESIM_CASE
      case OpKind::End: case OpKind::KindCount:
        for (; j < g.end; ++j) at(j) = reference_residual(ops[j].eq, x, y, c);
        break;
    }
  }
}

void EngineModel::residual_set(const RowSet& set, const double* x, const double* y, const Context& c,
                               double* r) const {
  residual_groups<false>(set, x, y, c, r);
}

void EngineModel::link_lookups(PreparedOp* ops, int n) {
  for (int k = 0; k < n; ++k) {
    PreparedOp& o = ops[k];
    if (o.kind != OpKind::ChProp) continue;
    const PreparedOp* prev = k > 0 ? &ops[k - 1] : nullptr;
    const bool follows = prev && prev->kind == OpKind::ChProp && prev->a == o.a && prev->b == o.b;
    const bool followed = k + 1 < n && ops[k + 1].kind == OpKind::ChProp && ops[k + 1].a == o.a && ops[k + 1].b == o.b;
    o.a_src = follows ? 2 : followed ? 1 : 0;
  }
}

void EngineModel::prepare_residuals() {
  std::vector<PreparedOp> ops;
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
        op.kind = OpKind::ROrifice;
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
        if (q.nv <= 4 && q.aux == 1) {  // one inflow (a merge's balance: the templated residual)
          op.kind = OpKind::RNodeWet;
          op.comp = q.comp;
          op.a = q.v[1];
          op.b = q.nv > 2 ? q.v[2] : -1;
          op.c = q.nv > 3 ? q.v[3] : -1;
          op.rs = q.inv_scale;
        }
        break;
      case EqKind::StSpout:
        op.kind = OpKind::RSpout;
        op.a = st_[q.comp].C;
        op.b = st_[q.comp].W;
        op.k[0] = spec_.smoothing_scale * 1.0;  // the floor's width, as residual() has it
        op.rs = q.inv_scale;
        break;
      case EqKind::StRatio:
        op.kind = OpKind::RRatio;
        op.a = st_[q.comp].ratio;
        op.b = st_[q.comp].C;
        op.c = u_;
        op.rs = q.inv_scale;
        break;
      case EqKind::ChMach: {
        const Chamber& ch = ch_[q.comp];
        op.kind = OpKind::RMach;
        op.a = ch.Me;
        op.b = ch.k;
        op.k[0] = ch.spec->area_ratio;
        op.rs = q.inv_scale;
        break;
      }
      default:  // a definition: (U(v0) - f) / s
        op = prepare(i, q.v[0]);
        op.rs = q.inv_scale;
        break;
    }
    op.eq = i;
    ops.push_back(op);
  }
  // Grouped by kind (each writes its own r[eq], so the order is free): the dispatch then jumps
  // to the same place many times running, which the branch predictor follows.
  // Within Defined, by the equation's kind, for the same reason (defined_value switches on it).
  std::stable_sort(ops.begin(), ops.end(), [&](const PreparedOp& a, const PreparedOp& b) {
    return a.kind != b.kind ? a.kind < b.kind : eqs_[a.eq].kind < eqs_[b.eq].kind;
  });
  link_lookups(ops.data(), static_cast<int>(ops.size()));
  res_ = RowSet{};
  res_pos_.assign(ops.size(), 0);
  for (int j = 0; j < static_cast<int>(ops.size()); ++j) {
    res_.push(ops[j], ops[j].eq);
    res_pos_[ops[j].eq] = j;
  }
  // res_.pos holds each op's eq: the row each writes.
  const int n = static_cast<int>(res_.ops.size());
  record_rows(res_.ops.data(), res_.pos.data(), n);
  const std::vector<int> shape = rows_shape(res_.ops.data(), res_.pos.data(), n);
  res_compiled_ = find_compiled_rows(shape);
  row_compiled_ = find_compiled_row_table(shape);
}

}  // namespace lpesim::model
