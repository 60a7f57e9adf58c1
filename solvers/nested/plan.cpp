#include "solvers/nested/plan.hpp"

#include <algorithm>
#include <sstream>

namespace lpesim::solvers::nested {
namespace {

class Builder {
 public:
  Builder(const FlowGraph& g, const AlgebraicSystem& sys) : g_(g), sys_(sys) {}

  Plan build() {
    Plan p;
    plan_ = &p;
    // Inflows of every node that is no boundary: more than one is a merge (branches that divided
    // upstream and meet again, as inside a regulator with a pilot branch).
    inflows_.assign(g_.nodes.size(), {});
    for (size_t e = 0; e < g_.elements.size(); ++e)
      if (!g_.nodes[g_.elements[e].to].boundary) inflows_[g_.elements[e].to].push_back(static_cast<int>(e));
    std::vector<Step> network, dry;
    for (size_t n = 0; n < g_.nodes.size(); ++n) {
      const auto& node = g_.nodes[n];
      if (!node.source) continue;
      for (int e : node.out_elems) segment(e, network, dry, 0);
    }
    check_tree();
    // Definitions: those that need no network unknown go before it, the rest after.
    std::vector<char> known(sys_.size(), 0), network_var(sys_.size(), 0);
    for (auto& e : g_.elements) {
      for (int v : {e.m_in, e.m_out, e.dp}) if (v >= 0) network_var[v] = 1;
      for (auto& [q, v] : e.internal) network_var[v] = 1;
    }
    for (auto& n : g_.nodes) if (n.p_var >= 0) network_var[n.p_var] = 1;
    std::vector<char> done(g_.definitions.size(), 0);
    auto pass = [&](std::vector<Step>& out) {
      bool progress = true;
      while (progress) {
        progress = false;
        for (size_t k = 0; k < g_.definitions.size(); ++k) {
          if (done[k]) continue;
          auto [eq, var] = g_.definitions[k];
          if (!deps_known(eq, var, known)) continue;
          out.push_back({Step::Assign, eq, var, -1});
          known[var] = 1;
          done[k] = 1;
          progress = true;
        }
      }
    };
    std::vector<Step> pre, post;
    pass(pre);
    for (int v = 0; v < sys_.size(); ++v) if (network_var[v]) known[v] = 1;
    pass(post);
    for (size_t k = 0; k < g_.definitions.size(); ++k)
      if (!done[k])
        throw PlanError("nested plan: equation '" + sys_.equation_name(g_.definitions[k].first) +
                        "' cannot be ordered (it depends on an unknown nothing before it defines)");
    for (auto* part : {&pre, &dry, &network, &post}) p.steps.insert(p.steps.end(), part->begin(), part->end());
    p.n_assign = count_assign(p.steps, p);
    return p;
  }

 private:
  bool deps_known(int eq, int var, const std::vector<char>& known) const {
    const auto& sp = sys_.sparsity();
    for (int k = sp.row_ptr[eq]; k < sp.row_ptr[eq + 1]; ++k)
      if (sp.col[k] != var && !known[sp.col[k]]) return false;
    return true;
  }
  int count_assign(const std::vector<Step>& s, const Plan& p) const {
    int n = 0;
    for (auto& st : s) n += st.kind == Step::Assign ? 1 : count_assign(p.loops[st.loop].body, p);
    return n;
  }
  void visit(int e) {
    if (visited_.empty()) visited_.assign(g_.elements.size(), 0);
    if (visited_[e]++) throw PlanError("nested plan: element '" + g_.elements[e].name + "' is reached twice; the liquid network must be a tree from each tank");
  }
  void check_tree() const {
    for (size_t e = 0; e < g_.elements.size(); ++e)
      if (visited_.empty() || !visited_[e])
        throw PlanError("nested plan: element '" + g_.elements[e].name + "' is not reachable from a tank");
  }

  // Everything downstream of a dry node: no liquid, so no flow, and the downstream pressure.
  // A merge node is reached once per inflow: its pressure and what lies below it are assigned
  // on the first, after which every branch into it only has its own flow and drop.
  void dry_tree(int node, std::vector<Step>& dry) {
    const auto& n = g_.nodes[node];
    if (n.boundary) return;
    if (dry_done_.empty()) dry_done_.assign(g_.nodes.size(), 0);
    if (dry_done_[node]++) return;
    dry.push_back({Step::Assign, n.eq, n.p_var, -1});
    for (int e : n.out_elems) {
      if (!visited_.empty() && visited_[e]) continue;  // a branch into a merge already assigned
      visit(e);
      const auto& el = g_.elements[e];
      dry.push_back({Step::Assign, el.flow_eq, el.m_in, -1});
      for (auto& [q, v] : el.internal) dry.push_back({Step::Assign, q, v, -1});
      dry.push_back({Step::Assign, el.dp_eq, el.dp, -1});
      if (el.outflow_eq >= 0) dry.push_back({Step::Assign, el.outflow_eq, el.m_out, -1});
      dry_tree(el.to, dry);
    }
  }

  // At a merge node `node` whose pressure the body has just set: every other inflow whose
  // upstream pressure is known there (it leaves the dividing node `division` where this
  // branch began) lies between two known pressures, so it is solved directly, before the
  // balance at the merge is used. A merge of branches that divided elsewhere has no such order.
  void side_branches(int node, int through, int division, std::vector<Step>& body) {
    for (int s : inflows_[node]) {
      if (s == through) continue;
      const auto& el = g_.elements[s];
      if (el.from != division)
        throw PlanError("nested plan: element '" + el.name + "' merges at '" + g_.nodes[node].name +
                        "' with a branch that did not divide from its node '" + g_.nodes[el.from].name + "'");
      visit(s);
      body.push_back({Step::Assign, el.dp_eq, el.dp, -1});
      for (auto& [q, v] : el.internal) body.push_back({Step::Assign, q, v, -1});
      body.push_back({Step::Assign, el.flow_eq, el.m_in, -1});
      if (el.outflow_eq >= 0) body.push_back({Step::Assign, el.outflow_eq, el.m_out, -1});
    }
  }

  // A segment starts at a wet node with element e0 and follows the liquid: through filled
  // elements and single-outlet nodes, to (A) the element being filled, (B) a boundary
  // (chamber), or (C) a dividing node, whose branches become loops nested in this one. Where
  // it passes a merge (a node with other inflows from the node it started at), those side
  // branches are solved directly inside it (side_branches).
  void segment(int e0, std::vector<Step>& out, std::vector<Step>& dry, int depth) {
    if (!visited_.empty() && visited_[e0]) return;  // a side branch of a sibling's merge
    std::vector<int> chain{e0};
    visit(e0);
    while (true) {
      const auto& e = g_.elements[chain.back()];
      const auto& to = g_.nodes[e.to];
      if (!e.filled || to.boundary || to.out_elems.size() != 1) break;
      chain.push_back(to.out_elems[0]);
      visit(chain.back());
    }
    const auto& last = g_.elements[chain.back()];
    const auto& end = g_.nodes[last.to];
    const bool junction = last.filled && !end.boundary;
    if (!last.filled) dry_tree(last.to, dry);

    const auto& first = g_.elements[e0];
    if (chain.size() == 1 && !junction && first.internal.empty()) {
      // A single element between known pressures: solved directly (the orifice inverts).
      out.push_back({Step::Assign, first.dp_eq, first.dp, -1});
      out.push_back({Step::Assign, first.flow_eq, first.m_in, -1});
      if (first.outflow_eq >= 0) out.push_back({Step::Assign, first.outflow_eq, first.m_out, -1});
      return;
    }
    Loop L;
    L.var = first.m_in;
    L.depth = depth;
    L.in_var = g_.nodes[first.from].p_var;
    // A loop ending at a known pressure closes on the mass balance before its last element,
    // whose flow follows from its drop (so a closed valve there simply passes nothing); a last
    // element with internal relations (a pump) instead closes on its own pressure drop.
    const bool invert_last = !junction && last.internal.empty();
    for (size_t i = 0; i < chain.size(); ++i) {
      const auto& e = g_.elements[chain[i]];
      if (invert_last && i + 1 == chain.size()) {
        L.body.push_back({Step::Assign, e.dp_eq, e.dp, -1});
        L.body.push_back({Step::Assign, e.flow_eq, e.m_in, -1});
        if (e.outflow_eq >= 0) L.body.push_back({Step::Assign, e.outflow_eq, e.m_out, -1});
        break;
      }
      if (i > 0) L.body.push_back({Step::Assign, g_.nodes[e.from].eq, e.m_in, -1});
      for (auto& [q, v] : e.internal) L.body.push_back({Step::Assign, q, v, -1});
      L.body.push_back({Step::Assign, e.flow_eq, e.dp, -1});
      const bool closes_here = i + 1 == chain.size() && !junction;
      if (!closes_here) L.body.push_back({Step::Assign, e.dp_eq, g_.nodes[e.to].p_var, -1});
      if (e.outflow_eq >= 0) L.body.push_back({Step::Assign, e.outflow_eq, e.m_out, -1});
      if (!closes_here && inflows_[e.to].size() > 1) side_branches(e.to, chain[i], first.from, L.body);
    }
    std::ostringstream d;
    d << "loop on " << sys_.variable_name(L.var) << " through";
    for (int c : chain) d << " " << g_.elements[c].name;
    if (junction) {
      for (int c : end.out_elems) segment(c, L.body, dry, depth + 1);
      L.closing_eq = end.eq;
      d << ", closed by the mass balance at " << end.name;
    } else if (invert_last) {
      L.closing_eq = g_.nodes[last.from].eq;
      d << ", closed by the mass balance before " << last.name << ", which ends at " << end.name
        << (last.filled ? "" : " (being filled)");
    } else {
      L.closing_eq = last.dp_eq;
      d << ", closed by the pressure at " << end.name << (last.filled ? "" : " (element being filled)");
    }
    L.description = d.str();
    plan_->loops.push_back(std::move(L));
    out.push_back({Step::Loop, -1, -1, static_cast<int>(plan_->loops.size()) - 1});
  }

  const FlowGraph& g_;
  const AlgebraicSystem& sys_;
  Plan* plan_ = nullptr;
  std::vector<int> visited_, dry_done_;
  std::vector<std::vector<int>> inflows_;
};

void describe_steps(const Plan& p, const std::vector<Step>& steps, const AlgebraicSystem& sys, int indent,
                    std::ostringstream& o) {
  for (auto& s : steps) {
    if (s.kind == Step::Assign) continue;
    const Loop& L = p.loops[s.loop];
    o << std::string(2 * indent, ' ') << "- " << L.description << "\n";
    describe_steps(p, L.body, sys, indent + 1, o);
  }
}

}  // namespace

std::string Plan::describe(const AlgebraicSystem& sys) const {
  std::ostringstream o;
  o << loops.size() << " Newton loops, " << n_assign << " single-equation solves\n";
  describe_steps(*this, steps, sys, 0, o);
  return o.str();
}

Plan build_plan(const FlowGraph& g, const AlgebraicSystem& sys) { return Builder(g, sys).build(); }

}  // namespace lpesim::solvers::nested
