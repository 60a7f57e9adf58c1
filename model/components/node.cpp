// A junction of the liquid network (neither tank nor chamber): its pressure, and its mass
// balance, which holds the pressure at the downstream chambers' while the node is dry.
#include <algorithm>

#include "model/engine_input.hpp"
#include "model/engine_model.hpp"
#include "model/plain_x.hpp"

namespace lpesim::model {

void EngineModel::add_node_unknown(int ni) {
  Node& n = nd_[ni];
  if (n.tank >= 0 || n.chamber >= 0) return;
  const double p_amb = spec_.p_amb_Pa;
  n.p_s = std::max(spec_.design_node_pressure.count(n.name) ? spec_.design_node_pressure.at(n.name) : p_amb, p_amb);
  n.p_var = add_var(n.name + ".p_Pa", "Pa", n.p_s, -10.0 * n.p_s, 20.0 * n.p_s);
}

// Every node enters the flow graph; the internal ones add their balance.
void EngineModel::add_node_equation(int ni) {
  Node& n = nd_[ni];
  NetworkNode& nn = net_.nodes[ni];
  nn.name = n.name;
  nn.boundary = n.tank >= 0 || n.chamber >= 0;
  nn.source = n.tank >= 0;
  nn.in_elem = n.in_elem;
  nn.out_elems = n.out_elems;
  nn.p_var = n.p_var;
  if (nn.boundary) return;
  if (n.out_elems.size() + n.in_elems.size() + 1 > kMaxEqVars) throw InputError(spec_.source_path + ": node '" + n.name + "' divides into too many branches");
  Eq q;
  q.kind = EqKind::NodeBalance;
  q.comp = ni;
  q.v[q.nv++] = n.p_var;
  for (int in : n.in_elems) q.v[q.nv++] = el_[in].m_out;  // a merge has more than one
  q.aux = static_cast<int>(n.in_elems.size());
  for (int o : n.out_elems) q.v[q.nv++] = el_[o].m_in;
  for (int st : n.term_states) if (q.ns < kMaxEqStates) q.s[q.ns++] = st;
  q.scale = el_[n.in_elem].m_s;
  eqs_.push_back(q);
  eq_names_.push_back(n.name + ": mass balance (dry: downstream pressure)");
  n.eq = nn.eq = static_cast<int>(eqs_.size()) - 1;
}

}  // namespace lpesim::model

namespace lpesim::model {

// The balance is linear in each flow (and, dry, in the pressure): one Newton step on it is exact.
bool EngineModel::solve_node_balance(int i, int var, double* x, const double* y, const Context& c) const {
  const Eq& q = eqs_[i];
  const Node& n = nd_[q.comp];
  auto linear = [&](double coef) {  // r = (... + coef * x_var) / scale
    x[var] -= residual<double>(q, PlainX{x, y}, c) * q.scale / coef;
    return true;
  };
  if (!(*c.mode).wet[q.comp]) return var == n.p_var ? linear(el_[n.in_elem].m_s / n.p_s) : false;
  if (var == el_[n.in_elem].m_out) return linear(1.0);
  for (int o : n.out_elems) if (var == el_[o].m_in) return linear(-1.0);
  return false;
}

}  // namespace lpesim::model
