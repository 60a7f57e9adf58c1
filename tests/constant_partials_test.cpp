// The rows whose partials a Jacobian keeps while the mode holds (EngineModel::constant_partials,
// EngineStepSystem's KeptPartials): the abstract interpretation's rules (model/tracked_scalar.hpp),
// which rows of RE-400 they prove, and the kept Jacobian against the reference evaluation at
// points of one mode and across a mode change. tests/scenario_test.cpp checks it along every
// committed scenario.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "experiments/engine_system.hpp"
#include "model/components/parts.hpp"
#include "model/tracked_scalar.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;
using model::Dep;
using model::Tracked;

TEST(TrackedScalar, OnlyConstantCoefficientsKeepAValueAffine) {
  const Tracked c(2.0), p(3.0, Dep::Parameter), a(4.0, Dep::Affine);
  EXPECT_EQ((c * a).d, Dep::Affine);
  EXPECT_EQ((a * 5.0 - p + c).d, Dep::Affine);  // a parameter as a term does not move the slope
  EXPECT_EQ((a / c).d, Dep::Affine);
  EXPECT_EQ((p * a).d, Dep::Other);  // its coefficient moves with the parameter
  EXPECT_EQ((a / p).d, Dep::Other);
  EXPECT_EQ((a * a).d, Dep::Other);
  EXPECT_EQ((1.0 / a).d, Dep::Other);
  EXPECT_EQ(sqrt(a).d, Dep::Other);
  EXPECT_EQ(pow(p, 2.0).d, Dep::Parameter);
  EXPECT_EQ((p * p / c).d, Dep::Parameter);
  EXPECT_EQ((a * 2.0 * (3.0 - a)).a, -8.0);  // the value is carried along
}

TEST(TrackedScalar, ABranchOnAnythingButAConstantTaints) {
  const Tracked c(2.0), p(3.0, Dep::Parameter), a(4.0, Dep::Affine);
  model::tracked_branch = false;
  EXPECT_TRUE(c < 3.0);
  EXPECT_EQ(model::value_of(c), 2.0);
  EXPECT_FALSE(model::tracked_branch);
  EXPECT_TRUE(p > 0.0);
  EXPECT_TRUE(model::tracked_branch);
  model::tracked_branch = false;
  EXPECT_EQ(model::value_of(a), 4.0);
  EXPECT_TRUE(model::tracked_branch);
  model::tracked_branch = false;
  EXPECT_EQ(model::abs_of(a).a, 4.0);  // abs_of branches through value_of
  EXPECT_TRUE(model::tracked_branch);
}

namespace {
struct DesignStep {
  const model::EngineModel& m = lpesim::testing::reference_model();
  std::vector<double> y = m.design_states(), x = m.design_unknowns(), delayed;
  model::Mode mode = m.mode_from_states(y.data());
  model::Context c{&mode, m.design_time(), nullptr};
  DesignStep() : delayed(m.delay_sources().size(), 0.0) { c.delayed = delayed.data(); }
};

// Entries of the kept Jacobian that differ (as doubles) from the width-14 reference at x.
int differences(experiments::EngineStepSystem& sys, const std::vector<double>& x, const char* where) {
  const auto& sp = sys.sparsity();
  std::vector<double> J(sp.nnz()), Jr(sp.nnz());
  sys.jacobian(x.data(), J.data());
  sys.jacobian_reference(x.data(), Jr.data());
  int bad = 0;
  for (int i = 0; i < sp.rows; ++i)
    for (int k = sp.row_ptr[i]; k < sp.row_ptr[i + 1]; ++k)
      if (!(J[k] == Jr[k]) && bad++ < 5)
        ADD_FAILURE() << where << ": " << sys.equation_name(i) << " col " << sp.col[k] << ": " << J[k]
                      << " vs reference " << Jr[k];
  const auto& spy = sys.state_sparsity();
  std::vector<double> Jy(spy.nnz()), Jyr(spy.nnz());
  sys.state_jacobian(x.data(), Jy.data());
  sys.state_jacobian_reference(x.data(), Jyr.data());
  for (int k = 0; k < spy.nnz(); ++k)
    if (!(Jy[k] == Jyr[k]) && bad++ < 5) ADD_FAILURE() << where << ": state entry " << k;
  return bad;
}
}  // namespace

TEST(ConstantPartials, TheDropsAndBalancesAreKeptAndNoOrificeLawIs) {
  DesignStep d;
  const auto kept = d.m.constant_partials(d.x.data(), d.y.data(), d.c, false);
  const auto& eqs = d.m.equations();
  int n = 0, drops = 0, orifices = 0;
  for (size_t i = 0; i < eqs.size(); ++i) {
    n += kept[i];
    if (eqs[i].kind == model::EqKind::DpDef) { ++drops; EXPECT_TRUE(kept[i]) << d.m.equation_names()[i]; }
    if (eqs[i].kind == model::EqKind::Orifice) { ++orifices; EXPECT_FALSE(kept[i]) << d.m.equation_names()[i]; }
    if (eqs[i].kind == model::EqKind::NodeBalance) {
      EXPECT_TRUE(kept[i]) << d.m.equation_names()[i];
    }
  }
  EXPECT_GT(drops, 10);
  EXPECT_GT(orifices, 10);
  EXPECT_GE(n, 100);  // of 180
  EXPECT_LT(n, static_cast<int>(eqs.size()));
  // With respect to the states too (the rates' definitions, the drops from tank pressures).
  const auto kept_y = d.m.constant_partials(d.x.data(), d.y.data(), d.c, true);
  int ny = 0;
  for (auto k : kept_y) ny += k;
  EXPECT_GE(ny, 100);
}

TEST(ConstantPartials, TheKeptJacobianEqualsTheReferenceAtPointsOfOneModeAndAfterAModeChange) {
  DesignStep d;
  experiments::EngineStepSystem sys(d.m);
  sys.set_step(d.y.data(), d.m.design_time(), &d.mode, d.delayed.data());
  EXPECT_EQ(differences(sys, d.x, "design point"), 0);
  // Other points of the same mode: unknowns, the states that set no mode flag, and time moved.
  std::vector<double> y2 = d.y;
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<double> x2 = d.x;
    for (size_t i = 0; i < x2.size(); ++i) x2[i] *= 1.0 + 0.05 * std::sin(3.0 * i + trial);
    for (int k = 0; k < d.m.n_states(); ++k)
      if (d.m.states()[k].name.find("fill") == std::string::npos) y2[k] = d.y[k] * (1.0 + 0.03 * std::cos(k + trial));
    ASSERT_TRUE(d.m.mode_from_states(y2.data()) == d.mode);
    sys.set_step(y2.data(), d.m.design_time() + 0.1 * trial, &d.mode, d.delayed.data());
    EXPECT_EQ(differences(sys, x2, "perturbed design point"), 0) << "trial " << trial;
  }
  // The same Mode object changed in place (as the integrators do): the kept rows are found again.
  d.mode.lit[0] = 0;
  EXPECT_EQ(differences(sys, d.x, "main chamber unlit"), 0);
  d.mode.active[0] = 0;
  EXPECT_EQ(differences(sys, d.x, "first element inactive"), 0);
}
