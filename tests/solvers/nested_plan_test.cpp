// The nested back end on a network it was not written for: a tank feeding a dividing node
// with three branches (one of them dividing again), built only from the graph. Each element is
// a quadratic resistance, dp = K m|m|; the exact flows follow from series/parallel rules.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "solvers/nested/nested_solver.hpp"

using namespace lpesim::solvers;
using nested::FlowGraph;

namespace {

// A label such as "e3" (snprintf: GCC 12 warns falsely on short std::string concatenation).
std::string label(char c, int i) {
  char b[16];
  std::snprintf(b, sizeof b, "%c%d", c, i);
  return b;
}

// Unknowns per element: m, dp; per internal node: p. Equations per element: the law
// (dp - K m|m|)/s and the drop definition (p_in - p_out - dp)/s; per internal node the balance.
class Network final : public AlgebraicSystem, public FlowNetwork {
 public:
  struct El { int from, to; double K; };
  Network(std::vector<double> node_p, std::vector<bool> boundary, std::vector<El> els)
      : p_(std::move(node_p)), boundary_(std::move(boundary)), els_(std::move(els)) {
    for (size_t e = 0; e < els_.size(); ++e) { m_.push_back(n_++); dp_.push_back(n_++); }
    pv_.assign(p_.size(), -1);
    for (size_t i = 0; i < p_.size(); ++i) if (!boundary_[i]) pv_[i] = n_++;
    for (size_t e = 0; e < els_.size(); ++e) {
      rows_.push_back({m_[e], dp_[e]});
      rows_.push_back({dp_[e], pv_[els_[e].from], pv_[els_[e].to]});
    }
    for (size_t i = 0; i < p_.size(); ++i) {
      if (boundary_[i]) continue;
      std::vector<int> r{pv_[i]};
      for (size_t e = 0; e < els_.size(); ++e) if (els_[e].from == static_cast<int>(i) || els_[e].to == static_cast<int>(i)) r.push_back(m_[e]);
      rows_.push_back(r);
      node_eq_.push_back(static_cast<int>(rows_.size()) - 1);
    }
    sp_.rows = sp_.cols = n_;
    sp_.row_ptr = {0};
    for (auto& r : rows_) {
      std::vector<int> c;
      for (int v : r) if (v >= 0) c.push_back(v);
      std::sort(c.begin(), c.end());
      sp_.col.insert(sp_.col.end(), c.begin(), c.end());
      sp_.row_ptr.push_back(static_cast<int>(sp_.col.size()));
    }
    scale_.assign(n_, 1.0);
    lo_.assign(n_, -1e3);
    hi_.assign(n_, 1e3);
  }
  FlowGraph graph() const {
    FlowGraph g;
    for (size_t i = 0; i < p_.size(); ++i) {
      FlowGraph::Node n;
      n.name = label('n', static_cast<int>(i));
      n.boundary = boundary_[i];
      n.source = i == 0;
      n.wet = true;
      n.p_var = pv_[i];
      for (size_t e = 0; e < els_.size(); ++e) {
        if (els_[e].to == static_cast<int>(i)) n.in_elem = static_cast<int>(e);
        if (els_[e].from == static_cast<int>(i)) n.out_elems.push_back(static_cast<int>(e));
      }
      g.nodes.push_back(n);
    }
    int k = 0;
    for (size_t i = 0; i < p_.size(); ++i) if (!boundary_[i]) g.nodes[i].eq = node_eq_[k++];
    for (size_t e = 0; e < els_.size(); ++e) {
      FlowGraph::Element el;
      el.name = label('e', static_cast<int>(e));
      el.from = els_[e].from;
      el.to = els_[e].to;
      el.m_in = el.m_out = m_[e];
      el.dp = dp_[e];
      el.flow_eq = static_cast<int>(2 * e);
      el.dp_eq = static_cast<int>(2 * e + 1);
      el.active = el.filled = true;
      g.elements.push_back(el);
    }
    return g;
  }
  const FlowGraph& flow_graph() override { return graph_ = graph(); }
  Capabilities capabilities() override { return {nullptr, this, structure_}; }
  double p_of(int node, const double* x) const { return boundary_[node] ? p_[node] : x[pv_[node]]; }
  double eval(int i, const double* x) const {
    if (i < static_cast<int>(2 * els_.size())) {
      const El& e = els_[i / 2];
      int k = i / 2;
      if (i % 2 == 0) return x[dp_[k]] - e.K * x[m_[k]] * std::abs(x[m_[k]]);
      return p_of(e.from, x) - p_of(e.to, x) - x[dp_[k]];
    }
    int node = -1, k = 0;
    for (size_t j = 0; j < p_.size(); ++j) if (!boundary_[j] && node_eq_[k++] == i) node = static_cast<int>(j);
    double r = 0;
    for (size_t e = 0; e < els_.size(); ++e) {
      if (els_[e].to == node) r += x[m_[e]];
      if (els_[e].from == node) r -= x[m_[e]];
    }
    return r;
  }
  int size() const override { return n_; }
  void residual(const double* x, double* r) override { for (int i = 0; i < n_; ++i) r[i] = eval(i, x); }
  const SparsityPattern& sparsity() const override { return sp_; }
  void jacobian(const double*, double*) override {}
  const std::vector<double>& variable_scales() const override { return scale_; }
  const std::vector<double>& lower_bounds() const override { return lo_; }
  const std::vector<double>& upper_bounds() const override { return hi_; }
  std::string variable_name(int i) const override { return label('x', i); }
  std::string equation_name(int i) const override { return label('r', i); }
  double residual_one(int eq, const double* x) override { return eval(eq, x); }
  double derivative_one(int eq, int var, const double* x) override {
    std::vector<double> xp(x, x + n_);
    double h = 1e-7 * std::max(1.0, std::abs(x[var]));
    xp[var] += h;
    return (eval(eq, xp.data()) - eval(eq, x)) / h;
  }
  int m(int e) const { return m_[e]; }

 private:
  std::vector<double> p_;
  std::vector<bool> boundary_;
  std::vector<El> els_;
  int n_ = 0;
  std::vector<int> m_, dp_, pv_, node_eq_;
  std::vector<std::vector<int>> rows_;
  SparsityPattern sp_;
  std::vector<double> scale_, lo_, hi_;
  FlowGraph graph_;
  long structure_ = new_structure_number();
};

}  // namespace

TEST(NestedPlan, SolvesANetworkItWasNotWrittenFor) {
  // n0 (tank, 10) -e0-> n1 -e1-> n2 (sink 1);  n1 -e2-> n3 -e3-> n4 (sink 2);
  //                                             n3 -e4-> n5 -e5-> n6 (sink 2); n1 -e6-> n7 (sink 0)
  Network net({10, 0, 1, 0, 2, 0, 2, 0}, {true, false, true, false, true, false, true, true},
              {{0, 1, 1.0}, {1, 2, 2.0}, {1, 3, 0.5}, {3, 4, 1.0}, {3, 5, 1.5}, {5, 6, 0.5}, {1, 7, 4.0}});
  nested::NestedSolver ns;
  ns.plan_for(net);
  // A root loop closed at n1; the branch through e2 divides again at n3, so it is a loop nested
  // in the root, and e4-e5 a loop nested in that; single elements between known pressures
  // (e1, e6, e3) are solved directly.
  ASSERT_EQ(ns.plan().loops.size(), 3u) << ns.plan().describe(net);
  int depth[3] = {0, 0, 0};
  for (auto& L : ns.plan().loops) ++depth[L.depth];
  EXPECT_EQ(depth[0], 1);
  EXPECT_EQ(depth[1], 1);
  EXPECT_EQ(depth[2], 1);
  std::vector<double> x(net.size(), 0.1);
  auto rep = ns.solve(net, x.data());
  ASSERT_TRUE(rep.converged) << rep.reason;
  // Independent check: from the pressure p1 at the dividing node, each branch's flow follows
  // from its resistances; e0 must carry their sum, and p0 - p1 = K0 m0^2.
  auto flow = [](double dp, double K) { return std::copysign(std::sqrt(std::abs(dp) / K), dp); };
  const double p1 = 10.0 - 1.0 * x[net.m(0)] * x[net.m(0)];
  EXPECT_NEAR(x[net.m(1)], flow(p1 - 1.0, 2.0), 1e-8);
  EXPECT_NEAR(x[net.m(6)], flow(p1 - 0.0, 4.0), 1e-8);
  EXPECT_NEAR(x[net.m(0)], x[net.m(1)] + x[net.m(2)] + x[net.m(6)], 1e-8);
  EXPECT_NEAR(x[net.m(2)], x[net.m(3)] + x[net.m(4)], 1e-8);
  EXPECT_GT(x[net.m(0)], 0.0);
}

TEST(NestedPlan, AMergeInsideABranchMakesAThirdLevelFromTheTopology) {
  // The shape of a regulator with a pilot branch (issue 11): n0 (tank, 10) -e0-> n1, which
  // divides: -e1-> n2 (sink 1), and -e2-> n3, which divides again inside the "regulator" into a
  // main port -e3-> n4 and a pilot -e4-> n4 that meet again at n4; -e5-> n5 (sink 0).
  Network net({10, 0, 1, 0, 0, 0}, {true, false, true, false, false, true},
              {{0, 1, 1.0}, {1, 2, 2.0}, {1, 3, 0.5}, {3, 4, 1.5}, {3, 4, 6.0}, {4, 5, 1.0}});
  nested::NestedSolver ns;
  ns.plan_for(net);
  // Root loop (m0) closed at n1; the branch e2 is a loop (m2) closed by the balance at the inner
  // division n3; the main port's loop (m3) runs on through the merge to the sink, with the pilot
  // e4 solved directly between the known p3 and p4: three levels, from the graph alone.
  ASSERT_EQ(ns.plan().loops.size(), 3u) << ns.plan().describe(net);
  int depth[3] = {0, 0, 0};
  for (auto& L : ns.plan().loops) ++depth[L.depth];
  EXPECT_EQ(depth[0], 1);
  EXPECT_EQ(depth[1], 1);
  EXPECT_EQ(depth[2], 1) << ns.plan().describe(net);
  std::vector<double> x(net.size(), 0.1);
  auto rep = ns.solve(net, x.data());
  ASSERT_TRUE(rep.converged) << rep.reason;
  // Independent check by the resistance laws: the main and pilot ports see the same drop
  // p3 - p4, so their flows split as 1/sqrt(K): m4 / m3 = sqrt(1.5 / 6) = 0.5; they sum to the
  // flows of e2 and e5; p4 = K5 m5^2 (sink at 0); e0 carries both branches of n1.
  EXPECT_NEAR(x[net.m(4)] / x[net.m(3)], 0.5, 1e-8);
  EXPECT_NEAR(x[net.m(2)], x[net.m(3)] + x[net.m(4)], 1e-8);
  EXPECT_NEAR(x[net.m(5)], x[net.m(3)] + x[net.m(4)], 1e-8);
  EXPECT_NEAR(x[net.m(0)], x[net.m(1)] + x[net.m(2)], 1e-8);
  // Series-parallel: main || pilot is K_par = 1 / (1/sqrt(1.5) + 1/sqrt(6))^2; then e2 and e5 in
  // series with it (K = 0.5 + K_par + 1) between p1 and 0, and e1 from p1 to 1.
  const double Kpar = 1.0 / std::pow(1.0 / std::sqrt(1.5) + 1.0 / std::sqrt(6.0), 2);
  const double p1 = 10.0 - 1.0 * x[net.m(0)] * x[net.m(0)];
  EXPECT_NEAR(x[net.m(2)], std::sqrt(p1 / (0.5 + Kpar + 1.0)), 1e-8);
  EXPECT_NEAR(x[net.m(1)], std::sqrt((p1 - 1.0) / 2.0), 1e-8);
}

TEST(NestedPlan, AMergeOfBranchesFromDifferentNodesIsAPlanError) {
  // n0 (tank) -e0-> n1 -e1-> n3;  n0 -e2-> n2 -e3-> n3 -e4-> n4 (sink): n3 merges branches that
  // did not divide at one node inside a loop, so there is no order in which to solve them.
  Network net({10, 0, 0, 0, 0}, {true, false, false, false, true},
              {{0, 1, 1.0}, {1, 3, 1.0}, {0, 2, 1.0}, {2, 3, 1.0}, {3, 4, 1.0}});
  nested::NestedSolver ns;
  EXPECT_THROW(ns.plan_for(net), nested::PlanError);
}
