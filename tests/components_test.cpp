// Component laws against their analytic values, and the paper's variable limits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "model/components/gas.hpp"
#include "model/components/orifice.hpp"
#include "model/components/pump.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim::model;

TEST(Pump, HeadAtNominalPointIs0999OfNominal) {
  for (double q_p : {0.2, 0.35, 0.5}) {
    const double H_p = 5400.0, Q_p = 0.088, w_p = 1500.0;
    auto c = pump::coefficients(H_p, Q_p, w_p, q_p);
    double H = pump::head(c.A * w_p * w_p, c.B * w_p, c.C, Q_p);
    EXPECT_NEAR(H, 0.999 * H_p, 1e-9 * H_p) << "q_p = " << q_p;
  }
}

TEST(Pump, HeadScalesWithSpeedSquaredAtSimilarFlow) {
  // Affinity: H(Q w/w_p, w) = (w/w_p)^2 H(Q, w_p) for the form of Eqs. 1-8.
  auto c = pump::coefficients(5400.0, 0.088, 1500.0, 0.35);
  auto H = [&](double Q, double w) { return pump::head(c.A * w * w, c.B * w, c.C, Q); };
  EXPECT_NEAR(H(0.05 * 0.6, 900.0), 0.36 * H(0.05, 1500.0), 1e-9 * H(0.05, 1500.0));
}

TEST(Pump, ReferenceEnginePumpsDeliverTheirDesignRise) {
  const auto& m = lpesim::testing::reference_model();
  for (auto& e : m.spec().elements) {
    if (e.type != ElementType::Pump) continue;
    double rho = m.spec().density.at(e.propellant);
    double H = pump::head(e.pump.A * 1500.0 * 1500.0, e.pump.B * 1500.0, e.pump.C, e.design_flow_kg_s / rho);
    EXPECT_NEAR(rho * H, -e.design_dp_Pa, 1e-6 * std::abs(e.design_dp_Pa)) << e.name;
    EXPECT_NEAR(H, 0.999 * e.pump.H_p, 1e-9 * e.pump.H_p) << e.name;
  }
}

TEST(Orifice, InvertsExactlyBothWaysIncludingReverseAndLaminarFlow) {
  const double a = 3.2e-3, rho = 1550.0, m_t = 1.37;
  for (double m : {-200.0, -1.0, -1e-4, 0.0, 1e-6, 0.5, 1.37, 40.0, 136.8, 900.0}) {
    double dp = orifice::dp_from_flow(m, a, rho, m_t);
    EXPECT_NEAR(orifice::flow_from_dp(dp, a, rho, m_t), m, 1e-12 * (std::abs(m) + 1e-3)) << m;
    // and the pair satisfies the law of the residual: 2 rho a^2 dp = m (|m| + m_t)
    EXPECT_NEAR(2 * rho * a * a * dp, orifice::flow_term(m, m_t), 1e-12 * (m * m + 1.0));
  }
}

TEST(Orifice, IsTurbulentFarFromZeroFlow) {
  // For |m| >> m_t the law is Eq. 26, m = a sqrt(2 rho dp), to within m_t/m.
  const double a = 3.2e-3, rho = 1550.0, m_t = 0.1, dp = 1.0e6;
  EXPECT_NEAR(orifice::flow_from_dp(dp, a, rho, m_t), a * std::sqrt(2 * rho * dp), 0.002 * a * std::sqrt(2 * rho * dp));
}

TEST(Gas, GammaAndNozzleRelations) {
  // Gamma(1.4) = 0.6847 (textbook); A/A* at M = 2, k = 1.4 is 1.6875.
  EXPECT_NEAR(gas::Gamma(1.4), 0.684731, 1e-6);
  EXPECT_NEAR(gas::area_ratio(2.0, 1.4), 1.687500, 1e-6);
  EXPECT_NEAR(gas::supersonic_mach(1.6875, 1.4), 2.0, 1e-9);
  // Reference engine: u/C2 = 0.251 gives eta2 = 0.491 (Eq. 12).
  const double c[3] = {0.004, 2.676, -2.928};
  EXPECT_NEAR(gas::turbine_efficiency(0.251, c), 0.491, 0.001);
}

// The paper's variable limits (EngineModel::apply_limits, two states at a time): each state
// exactly std::clamp(y, lower, upper), NaN left as it is and counted, -0 kept, and the count of
// moved states per state and in all, at every position of the state vector.
TEST(ApplyLimits, ClampsEveryStateAsStdClampAndCountsWhatMoved) {
  const auto& m = lpesim::testing::reference_model();
  const int n = m.n_states();
  ASSERT_GE(n, 5);
  const double nan = std::nan("");
  for (int at = 0; at < n; ++at) {
    std::vector<double> y(n), ref;
    for (int k = 0; k < n; ++k) {
      const auto& v = m.states()[k];
      // below, inside, above, at the bound, -0 in turn; NaN at `at`
      const double span = std::min(v.upper - v.lower, 1e6);
      switch ((k + at) % 5) {
        case 0: y[k] = v.lower - 0.5 * span - 1.0; break;
        case 1: y[k] = v.lower + 0.25 * span; break;
        case 2: y[k] = v.upper + 1.0 + 0.5 * span; break;
        case 3: y[k] = v.upper; break;
        default: y[k] = -0.0; break;
      }
    }
    y[at] = nan;
    ref = y;
    std::vector<long> counts(n, 0), ref_counts(n, 0);
    int ref_moved = 0;
    for (int k = 0; k < n; ++k) {
      const double c = std::clamp(ref[k], m.states()[k].lower, m.states()[k].upper);
      if (c != ref[k]) { ref[k] = c; ++ref_moved; ++ref_counts[k]; }
    }
    const int moved = m.apply_limits(y.data(), counts.data());
    EXPECT_EQ(moved, ref_moved) << "NaN at " << at;
    EXPECT_EQ(counts, ref_counts) << "NaN at " << at;
    EXPECT_EQ(std::memcmp(y.data(), ref.data(), n * sizeof(double)), 0) << "NaN at " << at;
    EXPECT_TRUE(std::isnan(y[at]));
  }
}
