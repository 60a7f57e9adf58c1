// The exact Jacobian (ceres::Jet on the templated residuals) matches central finite
// differences of the residual on the engine model at several states and modes.
#include <gtest/gtest.h>

#include <cmath>

#include "experiments/engine_system.hpp"
#include "solvers/nested/nested_solver.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;

namespace {
void check_jacobian(const model::EngineModel& m, std::vector<double> y, std::vector<double> x, double t) {
  experiments::EngineStepSystem sys(m);
  std::vector<double> delayed(m.delay_sources().size(), 0.0);
  model::Mode mode = m.mode_from_states(y.data());
  sys.set_step(y.data(), t, &mode, delayed.data());
  const auto& sp = sys.sparsity();
  std::vector<double> J(sp.nnz()), rp(m.n_unknowns()), rm(m.n_unknowns());
  sys.jacobian(x.data(), J.data());
  for (int j = 0; j < m.n_unknowns(); ++j) {
    const double h = 1e-6 * std::max(std::abs(x[j]), sys.variable_scales()[j]);
    std::vector<double> xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    sys.residual(xp.data(), rp.data());
    sys.residual(xm.data(), rm.data());
    for (int i = 0; i < m.n_unknowns(); ++i) {
      double fd = (rp[i] - rm[i]) / (2 * h), exact = 0.0;
      for (int k = sp.row_ptr[i]; k < sp.row_ptr[i + 1]; ++k) if (sp.col[k] == j) exact = J[k];
      EXPECT_NEAR(exact, fd, 1e-4 * (1.0 + std::abs(fd)))
          << m.equation_names()[i] << " / " << m.unknowns()[j].name;
    }
  }
}
}  // namespace

TEST(Jacobian, MatchesFiniteDifferencesNearTheDesignPoint) {
  // Slightly off the design point, whose O/F values sit on grid lines of the table (kinks of
  // the bilinear interpolation, where a central difference averages two slopes).
  const auto& m = lpesim::testing::reference_model();
  std::vector<double> y = m.design_states(), x = m.design_unknowns();
  for (size_t i = 0; i < x.size(); ++i) x[i] *= 1.0 + 1e-3 * std::sin(7.0 * i);
  check_jacobian(m, y, x, m.design_time());
}

TEST(Jacobian, MatchesFiniteDifferencesOffDesignAndWhileFilling) {
  const auto& m = lpesim::testing::reference_model();
  std::vector<double> y = m.design_states(), x = m.design_unknowns();
  y[0] *= 0.8;
  for (size_t i = 0; i < x.size(); ++i) x[i] *= 1.0 + 0.03 * std::cos(3.0 * i);
  check_jacobian(m, y, x, 0.3);
  // Start-up: DV10 filled, suction line half full, starter burning.
  std::vector<double> y0 = m.initial_states();
  y0[m.find_state("dv10.fill")] = 1.0;
  y0[m.find_state("ox_suction.fill")] = 0.5;
  y0[0] = 300.0;
  std::vector<double> x0 = m.initial_unknowns();
  for (size_t i = 0; i < x0.size(); ++i) x0[i] += 1e-3 * m.unknowns()[i].scale * std::sin(1.0 + i);
  check_jacobian(m, y0, x0, 0.2);
}
