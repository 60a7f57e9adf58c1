#include "experiments/engine_system.hpp"

#include <algorithm>
#include <cmath>
#include <ceres/jet.h>

#include "model/compiled_sequences.hpp"

namespace lpesim::experiments {
namespace {

constexpr int kN = model::kMaxEqVars + model::kMaxEqStates;
using Jet = ceres::Jet<double, kN>;

// Seeds the unknowns (and optionally the states) of one equation as Jet directions: the
// reference (width kMaxEqVars + kMaxEqStates, a linear search per read), kept for
// jacobian_reference, against which the tests compare the narrow Jets below.
struct JetX {
  const double* x;
  const double* yv;
  const model::Eq* q;
  bool seed_states;
  Jet u(int i) const {
    for (int k = 0; k < q->nv; ++k) if (q->v[k] == i) return Jet(x[i], k);
    return Jet(x[i]);
  }
  Jet y(int s) const {
    if (seed_states)
      for (int k = 0; k < q->ns; ++k) if (q->s[k] == s) return Jet(yv[s], model::kMaxEqVars + k);
    return Jet(yv[s]);
  }
};

// The narrow seeding: N directions, the k-th unknown (or state) of the equation is direction
// k. dir_x / dir_y map a global index to its direction (-1: not seeded), set for one
// equation before its evaluation, so a read is one load instead of a search over q->v.
// Jet arithmetic is per direction, so each derivative is the same floating-point computation
// as in the width-14 Jet (checked bit for bit by tests/jacobian_width_test.cpp).
template <int N>
struct JetNX {
  using J = ceres::Jet<double, N>;
  const double* x;
  const double* yv;
  const int* dir_x;  // nullptr: no unknown seeded
  const int* dir_y;  // nullptr: no state seeded
  J u(int i) const {
    const int k = dir_x ? dir_x[i] : -1;
    return k >= 0 ? J(x[i], k) : J(x[i]);
  }
  J y(int s) const {
    const int k = dir_y ? dir_y[s] : -1;
    return k >= 0 ? J(yv[s], k) : J(yv[s]);
  }
};

// The Jet width an equation with cnt seeded directions is evaluated with.
int width_class(int cnt) { return cnt <= 2 ? 0 : cnt <= 4 ? 1 : cnt <= 8 ? 2 : 3; }

using Jet1 = ceres::Jet<double, 1>;
struct Jet1X {
  const double* x;
  const double* yv;
  int var;
  Jet1 u(int i) const { return i == var ? Jet1(x[i], 0) : Jet1(x[i]); }
  Jet1 y(int s) const { return Jet1(yv[s]); }
};

// CSR of the rows' index lists (sorted, unique), with the CSR slot of each list entry.
void pattern(const std::vector<model::Eq>& eqs, bool states, int cols, solvers::SparsityPattern& sp,
             std::vector<int>& slot) {
  const int n = static_cast<int>(eqs.size());
  const int w = states ? model::kMaxEqStates : model::kMaxEqVars;
  sp.rows = n;
  sp.cols = cols;
  sp.row_ptr.assign(1, 0);
  sp.col.clear();
  slot.assign(static_cast<size_t>(n) * w, -1);
  for (int i = 0; i < n; ++i) {
    const auto& q = eqs[i];
    const int cnt = states ? q.ns : q.nv;
    std::vector<int> c(cnt);
    for (int k = 0; k < cnt; ++k) c[k] = states ? q.s[k] : q.v[k];
    std::vector<int> u = c;
    std::sort(u.begin(), u.end());
    u.erase(std::unique(u.begin(), u.end()), u.end());
    for (int k = 0; k < cnt; ++k)
      slot[i * w + k] = sp.row_ptr.back() + static_cast<int>(std::lower_bound(u.begin(), u.end(), c[k]) - u.begin());
    sp.col.insert(sp.col.end(), u.begin(), u.end());
    sp.row_ptr.push_back(static_cast<int>(sp.col.size()));
  }
}

}  // namespace

EngineStepSystem::EngineStepSystem(const model::EngineModel& m) : m_(m), n_(m.n_unknowns()) {
  pattern(m.equations(), false, n_, sp_, slot_);
  pattern(m.equations(), true, m.n_states(), sp_y_, slot_y_);
  for (auto& v : m.unknowns()) {
    scale_.push_back(v.scale);
    lo_.push_back(v.lower);
    hi_.push_back(v.upper);
  }
  // The equations grouped by Jet width (one loop per width), and the direction maps.
  const auto& eqs = m.equations();
  for (int i = 0; i < n_; ++i) {
    by_width_[width_class(eqs[i].nv)].push_back(i);
    if (eqs[i].ns > 0) by_width_y_[eqs[i].ns <= 2 ? 0 : 1].push_back(i);
  }
  dir_x_.assign(n_, -1);
  dir_y_.assign(m.n_states(), -1);
}

void EngineStepSystem::set_step(const double* y, double t, const model::Mode* mode, const double* delayed) {
  y_ = y;
  ctx_.t = t;
  ctx_.mode = mode;
  ctx_.delayed = delayed;
}

// Not [[gnu::flatten]]: it bought about 10 % of BM_JacobianEvaluation (ratios 0.88-1.07 in 4
// runs) but made this file take over 6 minutes and 2 GB to compile under ASan in CI.
template <int N>
void EngineStepSystem::jacobian_group(const std::vector<int>& eqs_w, const double* x, double* values) {
  const auto& eqs = m_.equations();
  for (int i : eqs_w) {
    const auto& q = eqs[i];
    // Reverse order: with an unknown listed twice, its first place wins, as in JetX::u.
    for (int k = q.nv - 1; k >= 0; --k) dir_x_[q.v[k]] = k;
    const auto r = m_.residual<ceres::Jet<double, N>>(q, JetNX<N>{x, y_, dir_x_.data(), nullptr}, ctx_);
    for (int k = 0; k < q.nv; ++k) dir_x_[q.v[k]] = -1;
    for (int k = 0; k < q.nv; ++k) values[slot_[i * model::kMaxEqVars + k]] += r.v[k];
  }
}

template <int N>
void EngineStepSystem::state_jacobian_group(const std::vector<int>& eqs_w, const double* x, double* values) {
  const auto& eqs = m_.equations();
  for (int i : eqs_w) {
    const auto& q = eqs[i];
    for (int k = q.ns - 1; k >= 0; --k) dir_y_[q.s[k]] = k;
    const auto r = m_.residual<ceres::Jet<double, N>>(q, JetNX<N>{x, y_, nullptr, dir_y_.data()}, ctx_);
    for (int k = 0; k < q.ns; ++k) dir_y_[q.s[k]] = -1;
    for (int k = 0; k < q.ns; ++k) values[slot_y_[i * model::kMaxEqStates + k]] += r.v[k];
  }
}

void EngineStepSystem::jacobian_groups(const std::vector<int>* by_width, bool states, const double* x, double* values) {
  if (states) {
    state_jacobian_group<2>(by_width[0], x, values);
    state_jacobian_group<model::kMaxEqStates>(by_width[1], x, values);
  } else {
    jacobian_group<2>(by_width[0], x, values);
    jacobian_group<4>(by_width[1], x, values);
    jacobian_group<8>(by_width[2], x, values);
    jacobian_group<model::kMaxEqVars>(by_width[3], x, values);
  }
}

void EngineStepSystem::keep_partials(const double* x, bool states) {
  KeptPartials& k = states ? kept_y_ : kept_x_;
  const solvers::SparsityPattern& sp = states ? sp_y_ : sp_;
  const std::vector<int>* all = states ? by_width_y_ : by_width_;
  k.mode = *ctx_.mode;
  k.values.assign(sp.nnz(), 0.0);
  double* v = k.values.data();
  jacobian_groups(all, states, x, v);
  const std::vector<uint8_t> constant = m_.constant_partials(x, y_, ctx_, states);
  for (int w = 0; w < (states ? 2 : 4); ++w) {
    k.by_width[w].clear();
    for (int i : all[w]) {
      // A row kept with a non-finite entry would carry it through the whole mode.
      bool keep = constant[i] != 0;
      for (int s = sp.row_ptr[i]; s < sp.row_ptr[i + 1]; ++s) keep = keep && std::isfinite(v[s]);
      if (keep) continue;
      k.by_width[w].push_back(i);
      std::fill(v + sp.row_ptr[i], v + sp.row_ptr[i + 1], 0.0);
    }
  }
  k.valid = true;
}

void EngineStepSystem::kept_jacobian(bool states, const double* x, double* values) {
  KeptPartials& k = states ? kept_y_ : kept_x_;
  if (!k.valid || !(k.mode == *ctx_.mode)) keep_partials(x, states);
  std::copy(k.values.begin(), k.values.end(), values);
  jacobian_groups(k.by_width, states, x, values);
}

void EngineStepSystem::jacobian(const double* x, double* values) { kept_jacobian(false, x, values); }

void EngineStepSystem::state_jacobian(const double* x, double* values) { kept_jacobian(true, x, values); }

void EngineStepSystem::jacobian_reference(const double* x, double* values) {
  std::fill(values, values + sp_.nnz(), 0.0);
  const auto& eqs = m_.equations();
  for (int i = 0; i < n_; ++i) {
    const auto& q = eqs[i];
    Jet r = m_.residual<Jet>(q, JetX{x, y_, &q, false}, ctx_);
    for (int k = 0; k < q.nv; ++k) values[slot_[i * model::kMaxEqVars + k]] += r.v[k];
  }
}

void EngineStepSystem::state_jacobian_reference(const double* x, double* values) {
  std::fill(values, values + sp_y_.nnz(), 0.0);
  const auto& eqs = m_.equations();
  for (int i = 0; i < n_; ++i) {
    const auto& q = eqs[i];
    if (q.ns == 0) continue;
    Jet r = m_.residual<Jet>(q, JetX{x, y_, &q, true}, ctx_);
    for (int k = 0; k < q.ns; ++k) values[slot_y_[i * model::kMaxEqStates + k]] += r.v[model::kMaxEqVars + k];
  }
}

double EngineStepSystem::derivative_one(int eq, int var, const double* x) {
  return m_.residual<Jet1>(m_.equations()[eq], Jet1X{x, y_, var}, ctx_).v[0];
}

namespace {

// A run of steps as the model's PreparedOps, solved at the system's current step.
class PreparedSteps final : public solvers::ClosedFormSequence {
 public:
  // ops ends in the model's end_op (the model's solve runs to it).
  // compiled: the sequence's generated code if the program holds one for its shape.
  PreparedSteps(const EngineStepSystem& s, std::vector<model::PreparedOp> ops, model::CompiledSequence compiled)
      : s_(s), ops_(std::move(ops)), compiled_(compiled) {}
  int solve(int first, double* x) override {
    if (compiled_) return compiled_(s_.model(), ops_.data(), first, x, s_.states(), s_.context());
    return s_.model().solve_prepared_to_end(ops_.data() + first, x, s_.states(), s_.context());
  }

 private:
  const EngineStepSystem& s_;
  std::vector<model::PreparedOp> ops_;
  model::CompiledSequence compiled_;
};

// A set of rows as the model's RowSet, evaluated at the system's current step.
class PreparedRowSet final : public solvers::PreparedRows {
 public:
  PreparedRowSet(const EngineStepSystem& s, model::EngineModel::RowSet set) : s_(s), set_(std::move(set)) {
    const int n = static_cast<int>(set_.ops.size());
    model::record_rows(set_.ops.data(), set_.pos.data(), n);
    compiled_ = model::find_compiled_rows(model::rows_shape(set_.ops.data(), set_.pos.data(), n));
  }
  void evaluate(const double* x, double* r) override {
    if (compiled_) return compiled_(s_.model(), set_.ops.data(), x, s_.states(), s_.context(), r);
    s_.model().residual_set(set_, x, s_.states(), s_.context(), r);
  }

 private:
  const EngineStepSystem& s_;
  model::EngineModel::RowSet set_;
  model::CompiledRows compiled_ = nullptr;  // the set's generated code, if the program holds its shape
};

}  // namespace

std::unique_ptr<solvers::PreparedRows> EngineStepSystem::prepare_rows(const int* rows, int n) const {
  return std::make_unique<PreparedRowSet>(*this, m_.prepare_rows(rows, n));
}

std::unique_ptr<solvers::ClosedFormSequence> EngineStepSystem::prepare(const int* eq, const int* var, int n) {
  std::vector<model::PreparedOp> ops;
  ops.reserve(n + 1);
  for (int k = 0; k < n; ++k) ops.push_back(m_.prepare(eq[k], var[k]));
  model::EngineModel::link_lookups(ops.data(), n);
  model::record_sequence(ops.data(), n);
  const model::CompiledSequence compiled = model::find_compiled_sequence(model::sequence_shape(ops.data(), n));
  ops.push_back(model::EngineModel::end_op());
  return std::make_unique<PreparedSteps>(*this, std::move(ops), compiled);
}

solvers::Capabilities EngineStepSystem::capabilities() {
  if (!ctx_.mode) return {};  // no step set: nothing to solve for
  if (structure_ == 0 || !(*ctx_.mode == structure_mode_)) {
    structure_mode_ = *ctx_.mode;
    structure_ = solvers::new_structure_number();
    have_graph_ = false;
  }
  return {this, this, structure_};
}

const solvers::FlowGraph& EngineStepSystem::flow_graph() {
  if (!have_graph_) {
    graph_ = flow_graph(structure_mode_);
    have_graph_ = true;
  }
  return graph_;
}

solvers::FlowGraph EngineStepSystem::flow_graph(const model::Mode& mode) const {
  solvers::FlowGraph g;
  const auto& net = m_.network();
  for (size_t i = 0; i < net.elements.size(); ++i) {
    const auto& e = net.elements[i];
    // The element's mode flags by its own index into Mode (NetworkElement::mode_elem), not by
    // its place in the network.
    const size_t k = e.mode_elem >= 0 ? static_cast<size_t>(e.mode_elem) : i;
    g.elements.push_back({e.name, e.from, e.to, e.m_in, e.m_out, e.dp, e.flow_eq, e.dp_eq, e.outflow_eq,
                          e.internal, mode.active[k] != 0, mode.filled[k] != 0});
  }
  for (size_t i = 0; i < net.nodes.size(); ++i) {
    const auto& n = net.nodes[i];
    g.nodes.push_back({n.name, n.boundary, n.source, mode.wet[i] != 0, n.p_var, n.eq, n.in_elem, n.out_elems});
  }
  g.definitions = m_.definitions();
  return g;
}

}  // namespace lpesim::experiments
