// The exact Jacobians evaluated with the narrowest Jet per equation (EngineStepSystem::jacobian,
// state_jacobian) equal the original width-14 evaluation (jacobian_reference,
// state_jacobian_reference) bit for bit: Jet arithmetic is per direction, so a narrower Jet
// must do the same floating-point operations on each derivative. Checked on the reference
// engine at several start-up states and on the regulator and chamber-pressure-control engines.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "experiments/engine_system.hpp"
#include "model/engine_loader.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;

namespace {

// Returns how many entries differ in their bits (and reports each), for both Jacobians.
int compare_widths(const model::EngineModel& m, const std::vector<double>& y, const std::vector<double>& x,
                   double t, const std::string& where) {
  experiments::EngineStepSystem sys(m);
  std::vector<double> delayed(m.delay_sources().size(), 0.0);
  model::Mode mode = m.mode_from_states(y.data());
  sys.set_step(y.data(), t, &mode, delayed.data());
  int bad = 0;
  auto cmp = [&](const std::vector<double>& a, const std::vector<double>& b, const solvers::SparsityPattern& sp,
                 const char* what) {
    for (int i = 0; i < sp.rows; ++i)
      for (int k = sp.row_ptr[i]; k < sp.row_ptr[i + 1]; ++k)
        if (std::memcmp(&a[k], &b[k], sizeof(double)) != 0) {
          ++bad;
          ADD_FAILURE() << where << " " << what << ": " << m.equation_names()[i] << " col " << sp.col[k] << ": "
                        << a[k] << " vs reference " << b[k];
        }
  };
  std::vector<double> J(sys.sparsity().nnz(), -1.0), Jr(sys.sparsity().nnz(), -2.0);
  sys.jacobian(x.data(), J.data());
  sys.jacobian_reference(x.data(), Jr.data());
  cmp(J, Jr, sys.sparsity(), "dr/dx");
  std::vector<double> S(sys.state_sparsity().nnz(), -1.0), Sr(sys.state_sparsity().nnz(), -2.0);
  sys.state_jacobian(x.data(), S.data());
  sys.state_jacobian_reference(x.data(), Sr.data());
  cmp(S, Sr, sys.state_sparsity(), "dr/dy");
  // A second call on the same system: the direction maps must have been reset.
  std::vector<double> J2(J.size(), -3.0);
  sys.jacobian(x.data(), J2.data());
  cmp(J2, Jr, sys.sparsity(), "dr/dx (second call)");
  return bad;
}

// The design point, and start-up states: the initial one with lines partly filled and the
// starter burning, and states between start and design (a blend, off the table's grid lines).
void check_engine(const model::EngineModel& m, const std::string& name) {
  const std::vector<double> yd = m.design_states(), xd = m.design_unknowns();
  EXPECT_EQ(compare_widths(m, yd, xd, m.design_time(), name + " design"), 0);
  const std::vector<double> y0 = m.initial_states(), x0 = m.initial_unknowns();
  std::vector<double> x0p = x0;
  for (size_t i = 0; i < x0p.size(); ++i) x0p[i] += 1e-3 * m.unknowns()[i].scale * std::sin(1.0 + i);
  EXPECT_EQ(compare_widths(m, y0, x0p, 0.0, name + " initial"), 0);
  for (double a : {0.2, 0.5, 0.8}) {
    std::vector<double> y(yd.size()), x(xd.size());
    for (size_t i = 0; i < y.size(); ++i) y[i] = (1 - a) * y0[i] + a * yd[i];
    for (size_t i = 0; i < x.size(); ++i) x[i] = ((1 - a) * x0[i] + a * xd[i]) * (1.0 + 1e-2 * std::cos(3.0 * i));
    EXPECT_EQ(compare_widths(m, y, x, a * m.design_time(), name + " blend " + std::to_string(a)), 0);
  }
}

}  // namespace

TEST(JacobianWidth, EqualsTheWidth14JetOnTheReferenceEngine) {
  const auto& m = lpesim::testing::reference_model();
  check_engine(m, "re400");
  // While filling: DV10 filled, the oxidiser suction line half full, the starter burning.
  std::vector<double> y0 = m.initial_states();
  y0[m.find_state("dv10.fill")] = 1.0;
  y0[m.find_state("ox_suction.fill")] = 0.5;
  y0[0] = 300.0;
  std::vector<double> x0 = m.initial_unknowns();
  for (size_t i = 0; i < x0.size(); ++i) x0[i] += 1e-3 * m.unknowns()[i].scale * std::sin(1.0 + i);
  EXPECT_EQ(compare_widths(m, y0, x0, 0.2, "re400 filling"), 0);
}

TEST(JacobianWidth, EqualsTheWidth14JetOnTheRegulatorEngine) {
  auto m = model::load_engine(lpesim::testing::source_path("model/engines/re400_regulator.toml"));
  check_engine(*m, "re400_regulator");
}

TEST(JacobianWidth, EqualsTheWidth14JetOnThePcControlEngine) {
  auto m = model::load_engine(lpesim::testing::source_path("model/engines/re400_pc_control.toml"));
  check_engine(*m, "re400_pc_control");
}
