#pragma once
// A junction of the liquid network (components/node.cpp): its mass balance while wet, and the
// downstream chambers' pressure while dry. Written once, templated on the scalar, for the
// templated residual, the closed-form solves and the prepared ops (prepared_ops.cpp).

namespace lpesim::model {

namespace node {
// Mass balance, inflow minus outflows: r = inflow, then drain(r, outflow) for each outflow in
// turn (net_inflow: all of them, out(0), out(1), ...).
[[gnu::always_inline]] inline double drain(double r, double out) { return r - out; }
template <class T>
[[gnu::always_inline]] inline T drain(const T& r, const T& out) { return r - out; }
template <class T, class Out>
[[gnu::always_inline]] inline T net_inflow(const T& in, int n_out, const Out& out) {
  T r = in;
  for (int k = 0; k < n_out; ++k) r = drain(r, out(k));
  return r;
}
// A dry node sits at the pressure of what lies downstream, p_t (1 atm before ignition); the
// balance's scale over the pressure's, m_s / p_s, makes it a flow-sized residual.
template <class T>
[[gnu::always_inline]] inline T dry_residual(const T& p, const T& p_t, double m_s_over_p_s) {
  return (p - p_t) * m_s_over_p_s;
}
}  // namespace node

template <class T, class X>
T EngineModel::node_law(const Eq& q, const X& x, const Context& c) const {
  auto U = [&](int i) -> T { return x.u(i); };
  const Node& n = nd_[q.comp];
  if ((*c.mode).wet[q.comp]) {  // v = {p, inflows (q.aux of them: more than one at a merge), outflows...}
    T in = U(q.v[1]);
    for (int k = 1; k < q.aux; ++k) in = in + U(q.v[1 + k]);
    return node::net_inflow(in, q.nv - 1 - q.aux, [&](int k) { return U(q.v[1 + q.aux + k]); });
  }
  T pt = x.y(n.term_states[0]);  // the lowest of the chambers downstream
  for (size_t k = 1; k < n.term_states.size(); ++k) {
    T o = x.y(n.term_states[k]);
    if (value_of(o) < value_of(pt)) pt = o;
  }
  return node::dry_residual(U(n.p_var), pt, el_[n.in_elem].m_s / n.p_s);
}

// A series node (wet, one outflow) passes its inflow on; otherwise the balance is linear in
// every flow, and dry in the pressure: solve_node_balance (node.cpp).
inline bool EngineModel::passes_on(const Eq& q, int var, const Mode& mode) const {
  const Node& n = nd_[q.comp];
  return mode.wet[q.comp] && n.in_elems.size() == 1 && n.out_elems.size() == 1 && var == el_[n.out_elems[0]].m_in;
}

inline bool EngineModel::node_solve(int i, const Eq& q, int var, double* x, const double* y, const Context& c) const {
  if (passes_on(q, var, *c.mode)) {
    x[var] = x[el_[nd_[q.comp].in_elem].m_out];
    return true;
  }
  return solve_node_balance(i, var, x, y, c);
}

}  // namespace lpesim::model
