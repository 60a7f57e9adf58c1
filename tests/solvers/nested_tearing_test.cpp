// The nested back end on systems without a flow graph: its plan from the incidence structure
// (block triangular form, then tearing inside each block), and nested through the registry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <set>

#include "solvers/nested/nested_solver.hpp"
#include "solvers/nested/tearing.hpp"
#include "solvers/registry.hpp"
#include "tests/solvers/test_problems.hpp"

using namespace lpesim::solvers;
using namespace lpesim::solvers::nested;
namespace tp = lpesim::solvers::testing;
using tp::TestSystem;

namespace {

// A system given by its rows and a residual function; the Jacobian by central differences.
class Custom final : public TestSystem {
 public:
  using F = std::function<void(const double*, double*)>;
  Custom(const std::vector<std::vector<int>>& rows, F f, std::vector<double> x0, std::vector<double> root = {})
      : rows_(rows), f_(std::move(f)) {
    set_structure(rows);
    start = std::move(x0);
    this->root = std::move(root);
  }

 protected:
  void eval_residual(const double* x, double* r) override { f_(x, r); }
  void eval_jacobian(const double* x, double* v) override {
    std::vector<double> xp(x, x + n_), rp(n_), rm(n_);
    int k = 0;
    for (int i = 0; i < n_; ++i)
      for (int j : rows_[i]) {
        const double h = 1e-6 * std::max(1.0, std::abs(x[j]));
        xp[j] = x[j] + h;
        f_(xp.data(), rp.data());
        xp[j] = x[j] - h;
        f_(xp.data(), rm.data());
        xp[j] = x[j];
        v[k++] = (rp[i] - rm[i]) / (2 * h);
      }
  }

 private:
  std::vector<std::vector<int>> rows_;
  F f_;
};

// Three equations in a ring (each couples two unknowns): one algebraic loop, one tear.
// Root (1, 1, 1).
Custom ring() {
  return Custom({{0, 2}, {0, 1}, {1, 2}},
                [](const double* x, double* r) {
                  r[0] = x[0] + x[2] * x[2] * x[2] - 2.0;
                  r[1] = x[1] - x[0] * x[0];
                  r[2] = x[2] + 0.5 * x[1] - 1.5;
                },
                {0.7, 0.6, 0.8}, {1.0, 1.0, 1.0});
}

// Three equations each in all three unknowns: once one is torn the other two are still
// coupled, so the block needs two tears. Diagonally dominant and monotone: the one root is
// (1, 1, 1).
Custom dense() {
  return Custom({{0, 1, 2}, {0, 1, 2}, {0, 1, 2}},
                [](const double* x, double* r) {
                  for (int i = 0; i < 3; ++i)
                    r[i] = 3 * x[i] + x[(i + 1) % 3] + x[(i + 2) % 3] - 5 + 0.1 * (x[i] * x[i] * x[i] - 1);
                },
                {0.7, 0.6, 0.8}, {1.0, 1.0, 1.0});
}

// Lower triangular once reordered (equations and unknowns deliberately out of order).
// Root (2, 3, 5, 7).
Custom triangular() {
  return Custom({{1, 3}, {3}, {0, 1, 3}, {2, 0}},
                [](const double* x, double* r) {
                  r[0] = x[1] * x[1] - x[3] - 2.0;          // x1 = 3 from x3
                  r[1] = x[3] - 7.0;                        // x3 = 7
                  r[2] = x[0] * x[1] + x[3] - 13.0;         // x0 = 2 from x1, x3
                  r[3] = x[2] - x[0] * x[0] - 1.0;          // x2 = 5 from x0
                },
                {1.0, 1.0, 1.0, 1.0}, {2.0, 3.0, 5.0, 7.0});
}

SparsityPattern pattern(const std::vector<std::vector<int>>& rows) {
  SparsityPattern p;
  p.rows = p.cols = static_cast<int>(rows.size());
  p.row_ptr = {0};
  for (auto& r : rows) {
    p.col.insert(p.col.end(), r.begin(), r.end());
    p.row_ptr.push_back(static_cast<int>(p.col.size()));
  }
  return p;
}

NestedSolver make(std::map<std::string, std::string> kv = {}) { return NestedSolver(NestedOptions::from(OptionMap(kv))); }

// Converged to root, and the report tells the truth about the returned point.
std::string solves(AlgebraicSolver& s, TestSystem& p, SolveReport* out = nullptr) {
  std::vector<double> x = p.start;
  SolveReport rep = s.solve(p, x.data());
  if (out) *out = rep;
  std::string e;
  if (!rep.converged) e += "not converged: " + rep.reason + "; ";
  if (rep.residual_norm != p.residual_norm(x.data())) e += "residual_norm is not the residual at x; ";
  if (!p.root.empty() && !(tp::scaled_distance(p, x, p.root) <= 1e-6))
    e += "scaled distance to the root " + std::to_string(tp::scaled_distance(p, x, p.root)) + "; ";
  return e;
}

}  // namespace

TEST(NestedBtf, FindsTheBlocksOfAKnownPattern) {
  // x4 alone (r3); then x0 and x2 coupled (r0, r4); then x1 from r1; then x3 from r2.
  const auto bt = block_triangular(pattern({{0, 2, 4}, {1, 0}, {3, 1, 2}, {4}, {2, 0}}));
  ASSERT_EQ(bt.blocks(), 4);
  std::vector<std::set<int>> eqs, vars;
  for (int b = 0; b < bt.blocks(); ++b) {
    eqs.emplace_back(bt.eq.begin() + bt.start[b], bt.eq.begin() + bt.start[b + 1]);
    vars.emplace_back(bt.var.begin() + bt.start[b], bt.var.begin() + bt.start[b + 1]);
  }
  EXPECT_EQ(eqs[0], (std::set<int>{3}));
  EXPECT_EQ(vars[0], (std::set<int>{4}));
  EXPECT_EQ(eqs[1], (std::set<int>{0, 4}));
  EXPECT_EQ(vars[1], (std::set<int>{0, 2}));
  EXPECT_EQ(eqs[2], (std::set<int>{1}));
  EXPECT_EQ(vars[2], (std::set<int>{1}));
  EXPECT_EQ(eqs[3], (std::set<int>{2}));
  EXPECT_EQ(vars[3], (std::set<int>{3}));
  // Every matched pair is an entry of the pattern.
  const std::vector<std::vector<int>> rows{{0, 2, 4}, {1, 0}, {3, 1, 2}, {4}, {2, 0}};
  for (size_t k = 0; k < bt.eq.size(); ++k)
    EXPECT_NE(std::find(rows[bt.eq[k]].begin(), rows[bt.eq[k]].end(), bt.var[k]), rows[bt.eq[k]].end());
}

TEST(NestedBtf, AStructurallySingularPatternIsAPlanError) {
  // x1 appears nowhere: no matching can cover it.
  EXPECT_THROW(block_triangular(pattern({{0}, {0}, {2}})), PlanError);
  tp::NoRealRoot nr;  // structurally fine (it is numerically without a root)
  EXPECT_NO_THROW(build_plan_from_incidence(nr));
}

TEST(NestedTearing, ARingOfThreeEquationsIsOneLoop) {
  Custom p = ring();
  IncidenceSummary s;
  const Plan plan = build_plan_from_incidence(p, {}, &s);
  ASSERT_EQ(plan.loops.size(), 1u) << plan.describe(p);
  EXPECT_EQ(plan_depth(plan), 1);
  EXPECT_EQ(plan.n_assign, 2);
  EXPECT_EQ(s.blocks, 1);
  EXPECT_EQ(s.largest_block, 3);
  EXPECT_EQ(s.tears, 1);
  // The loop closes on the one equation left once the tear's chain has computed the others.
  const Loop& L = plan.loops[0];
  EXPECT_EQ(L.body.size(), 2u);
  std::set<int> computed;
  for (const Step& st : L.body) {
    ASSERT_EQ(st.kind, Step::Assign);
    computed.insert(st.var);
  }
  EXPECT_EQ(computed.count(L.var), 0u);
  EXPECT_EQ(computed.size(), 2u);
  NestedSolver ns = make();
  SolveReport rep;
  EXPECT_EQ(solves(ns, p, &rep), "");
  EXPECT_NE(rep.reason.find("plan depth 1, 1 loop,"), std::string::npos) << rep.reason;
}

TEST(NestedTearing, ATriangularSystemNeedsNoLoop) {
  Custom p = triangular();
  const Plan plan = build_plan_from_incidence(p);
  EXPECT_EQ(plan.loops.size(), 0u) << plan.describe(p);
  ASSERT_EQ(plan.steps.size(), 4u);
  // In causal order: x3, x1, x0, x2.
  const int order[] = {3, 1, 0, 2};
  for (int k = 0; k < 4; ++k) EXPECT_EQ(plan.steps[k].var, order[k]);
  NestedSolver ns = make();
  SolveReport rep;
  EXPECT_EQ(solves(ns, p, &rep), "");
  EXPECT_EQ(ns.depth(), 0);
  EXPECT_NE(rep.reason.find("plan depth 0, 0 loops,"), std::string::npos) << rep.reason;
}

TEST(NestedTearing, TwoTearsNestTwoDeepAndCostMore) {
  Custom d = dense();
  const Plan plan = build_plan_from_incidence(d);
  ASSERT_EQ(plan.loops.size(), 2u) << plan.describe(d);
  EXPECT_EQ(plan_depth(plan), 2);
  // Loop 1 around loop 2 around the one assignment.
  const Loop& outer = plan.loops[0];
  ASSERT_EQ(outer.body.size(), 1u);
  ASSERT_EQ(outer.body[0].kind, Step::Loop);
  const Loop& inner = plan.loops[outer.body[0].loop];
  EXPECT_EQ(inner.depth, 1);
  EXPECT_EQ(inner.in_var, outer.var);
  ASSERT_EQ(inner.body.size(), 1u);
  EXPECT_EQ(inner.body[0].kind, Step::Assign);
  EXPECT_NE(outer.closing_eq, inner.closing_eq);
  NestedSolver two = make();
  SolveReport rep2;
  EXPECT_EQ(solves(two, d, &rep2), "");
  EXPECT_NE(rep2.reason.find("plan depth 2, 2 loops,"), std::string::npos) << rep2.reason;

  // Against a one-deep plan of the same size from the same start: the nesting costs.
  Custom r = ring();
  NestedSolver one = make();
  SolveReport rep1;
  EXPECT_EQ(solves(one, r, &rep1), "");
  EXPECT_EQ(one.depth(), 1);
  EXPECT_GT(two.equation_evaluations(), one.equation_evaluations());
  EXPECT_GT(rep2.residual_evaluations, rep1.residual_evaluations);

  // The ring torn twice (given tears) nests two deep. (Not necessarily dearer than its one-tear
  // plan: there the inner loop is linear, one Newton step.)
  Custom r2 = ring();
  NestedSolver given = make({{"order", "given"}, {"tears", "x0, x1"}});
  SolveReport repg;
  EXPECT_EQ(solves(given, r2, &repg), "");
  EXPECT_EQ(given.depth(), 2) << given.plan().describe(r2);
  EXPECT_EQ(given.incidence_summary().given_tears, 2);
  EXPECT_EQ(given.plan().loops[0].var, 0);
  std::printf("equation evaluations: ring 1 deep %ld, ring 2 deep (given) %ld, dense 2 deep %ld\n",
              one.equation_evaluations(), given.equation_evaluations(), two.equation_evaluations());
}

TEST(NestedTearing, GivenTearsByIndexAndTheRestAutomatic) {
  Custom p = ring();
  NestedOptions o;
  o.incidence.order = IncidenceOptions::Order::Given;
  o.incidence.tears = {"2"};  // an index
  NestedSolver ns(o);
  ns.plan_from_incidence(p);
  ASSERT_EQ(ns.plan().loops.size(), 1u);
  EXPECT_EQ(ns.plan().loops[0].var, 2);
  EXPECT_NE(ns.plan().loops[0].description.find("(given)"), std::string::npos);
  EXPECT_EQ(solves(ns, p), "");
  // Fewer tears given than the block needs: the other one is chosen automatically, inside.
  Custom d = dense();
  NestedOptions g;
  g.incidence.order = IncidenceOptions::Order::Given;
  g.incidence.tears = {"x2"};
  NestedSolver gs(g);
  EXPECT_EQ(solves(gs, d), "");
  EXPECT_EQ(gs.depth(), 2);
  EXPECT_EQ(gs.plan().loops[0].var, 2);
  EXPECT_EQ(gs.incidence_summary().tears, 2);
}

TEST(NestedRegistry, MakeBuildsANestedSolverThatSolvesTestProblems) {
  const BackendInfo* info = find_backend("nested");
  ASSERT_NE(info, nullptr);
  ASSERT_TRUE(info->make);
  std::set<std::string> keys;
  for (auto& d : info->options) keys.insert(d.key);
  for (const char* k : {"order", "tears", "print_plan"}) EXPECT_EQ(keys.count(k), 1u) << k;
  {
    tp::Rosenbrock p;
    auto s = info->make(OptionMap());
    EXPECT_EQ(solves(*s, p), "");
  }
  {
    tp::PhysicalChain p;
    auto s = info->make(OptionMap());
    SolveReport rep;
    EXPECT_EQ(solves(*s, p, &rep), "");
    EXPECT_NE(rep.reason.find("plan depth 1"), std::string::npos) << rep.reason;  // T, mdot, p_c coupled
  }
  {
    tp::BroydenTridiagonal p(6);
    const auto ref = tp::reference_root(p);
    ASSERT_FALSE(ref.empty());
    p.root = ref;
    auto s = info->make(OptionMap());
    EXPECT_EQ(solves(*s, p), "");
  }
  {
    tp::NoRealRoot p;
    auto s = info->make(OptionMap());
    std::vector<double> x = p.start;
    SolveReport rep = s->solve(p, x.data());
    EXPECT_FALSE(rep.converged);
    EXPECT_FALSE(rep.reason.empty());
    EXPECT_EQ(rep.residual_norm, p.residual_norm(x.data()));
  }
}

TEST(NestedRegistry, ReplansForASystemOfAnotherPattern) {
  Custom r = ring(), d = dense();
  NestedSolver ns = make();
  EXPECT_EQ(solves(ns, r), "");
  EXPECT_EQ(ns.depth(), 1);
  EXPECT_EQ(solves(ns, d), "");
  EXPECT_EQ(ns.depth(), 2);
  EXPECT_EQ(solves(ns, r), "");
  EXPECT_EQ(ns.depth(), 1);
  // The same through the common interface, as the registry makes it: three plans, told by its
  // run details (no down-cast).
  auto s = find_backend("nested")->make(OptionMap());
  for (Custom* p : {&r, &d, &r, &r}) EXPECT_EQ(solves(*s, *p), "");
  const Details det = s->run_details();
  ASSERT_FALSE(det.empty());
  EXPECT_EQ(det[0].key, "plans");
  EXPECT_EQ(std::get<long>(det[0].value), 3);
}

TEST(NestedRegistry, AStructurallySingularSystemIsReportedNotThrown) {
  Custom p({{0}, {0}}, [](const double* x, double* r) { r[0] = x[0]; r[1] = x[0] - 1.0; }, {0.0, 0.0});
  NestedSolver ns = make();
  std::vector<double> x = p.start;
  SolveReport rep;
  ASSERT_NO_THROW(rep = ns.solve(p, x.data()));
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.termination, Termination::InvalidInput) << rep.brief();
  EXPECT_EQ(rep.residual_norm, 1.0);
}

TEST(NestedRegistry, PrintPlanDescribesThePlanOnce) {
  Custom p = ring();
  NestedSolver ns = make({{"print_plan", "true"}});
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(solves(ns, p), "");
  EXPECT_EQ(solves(ns, p), "");
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("from the incidence of 3 equations"), std::string::npos) << err;
  EXPECT_NE(err.find("loop on x0"), std::string::npos) << err;
  EXPECT_EQ(err.find("nested plan"), err.rfind("nested plan")) << "printed twice: " << err;
}

TEST(NestedOptions, BadOrderAndUnknownTearsNameTheirKey) {
  const BackendInfo* info = find_backend("nested");
  auto message = [&](std::map<std::string, std::string> kv) -> std::string {
    try {
      info->make(OptionMap(kv));
    } catch (const OptionError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message({{"order", "sideways"}}).find("'order'"), std::string::npos);
  EXPECT_NE(message({{"order", "given"}}).find("'tears'"), std::string::npos);        // nothing to tear
  EXPECT_NE(message({{"tears", "x0"}}).find("'tears'"), std::string::npos);            // order is auto
  EXPECT_NE(message({{"print_plan", "maybe"}}).find("'print_plan'"), std::string::npos);
  EXPECT_NE(message({{"bogus", "1"}}).find("'bogus'"), std::string::npos);
  EXPECT_EQ(message({{"order", "given"}, {"tears", "x0,x1"}}), "");
  // A name the system does not have is known only at the first solve: an OptionError there.
  auto s = info->make(OptionMap({{"order", "given"}, {"tears", "x0,pump_speed"}}));
  Custom p = ring();
  std::vector<double> x = p.start;
  try {
    s->solve(p, x.data());
    ADD_FAILURE() << "no OptionError";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find("'tears'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("pump_speed"), std::string::npos) << e.what();
  }
  auto twice = info->make(OptionMap({{"order", "given"}, {"tears", "x1,1"}}));
  EXPECT_THROW(twice->solve(p, x.data()), OptionError);
  auto index = info->make(OptionMap({{"order", "given"}, {"tears", "3"}}));  // out of range
  EXPECT_THROW(index->solve(p, x.data()), OptionError);
}
