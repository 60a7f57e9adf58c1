#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "solvers/backends/backends.hpp"
#include "solvers/backends/ida.hpp"
#include "solvers/registry.hpp"

using namespace lpesim::solvers;

namespace {

// Common plumbing: a pattern given as rows of columns, unit scales, recorded outputs and events.
class SmallDae : public DaeSystem {
 public:
  SmallDae(int ns, int na, const std::vector<std::vector<int>>& rows) : ns_(ns), na_(na), scales_(ns + na, 1.0) {
    p_.rows = p_.cols = ns + na;
    p_.row_ptr.push_back(0);
    for (auto& r : rows) {
      for (int c : r) p_.col.push_back(c);
      p_.row_ptr.push_back(static_cast<int>(p_.col.size()));
    }
  }
  int n_states() const override { return ns_; }
  int n_algebraic() const override { return na_; }
  const SparsityPattern& jacobian_pattern() const override { return p_; }
  const std::vector<double>& scales() const override { return scales_; }
  int n_events() const override { return 0; }
  void events(double, const double*, double*) override {}
  void on_event(double t, double*) override { event_calls.push_back(t); }
  std::vector<double> breakpoints() const override { return {}; }
  void on_output(double t, const double* w) override {
    out_t.push_back(t);
    out_w.emplace_back(w, w + size());
  }

  std::vector<double> event_calls, out_t;
  std::vector<std::vector<double>> out_w;

 private:
  int ns_, na_;
  SparsityPattern p_;
  std::vector<double> scales_;
};

// y1' = x1, y2' = x2, 0 = x1 + y1, 0 = x2 - cos t:  y1 = y10 e^-t, y2 = y20 + sin t.
class LinearDae : public SmallDae {
 public:
  LinearDae() : SmallDae(2, 2, {{0, 2}, {1, 3}, {0, 2}, {3}}) {}
  void residual(double t, const double* w, const double* wp, double* F) override {
    F[0] = wp[0] - w[2];
    F[1] = wp[1] - w[3];
    F[2] = w[2] + w[0];
    F[3] = w[3] - std::cos(t);
  }
  void jacobian(double, const double*, double cj, double* v) override {
    const double vals[] = {cj, -1, cj, -1, 1, 1, 1};
    for (int k = 0; k < 7; ++k) v[k] = vals[k];
  }
};

// A tank filling at unit rate until y = 1 (root 1 - y), then full: y' = x, 0 = x - 1 | 0 = x.
class FillingDae : public SmallDae {
 public:
  FillingDae() : SmallDae(1, 1, {{0, 1}, {1}}) {}
  void residual(double, const double* w, const double* wp, double* F) override {
    F[0] = wp[0] - w[1];
    F[1] = filling ? w[1] - 1.0 : w[1];
  }
  void jacobian(double, const double*, double cj, double* v) override {
    v[0] = cj;
    v[1] = -1;
    v[2] = 1;
  }
  int n_events() const override { return 1; }
  void events(double, const double* w, double* g) override { g[0] = filling ? 1.0 - w[0] : 1.0; }
  void on_event(double t, double* w) override {
    SmallDae::on_event(t, w);
    if (filling && w[0] >= 1.0 - 1e-6) {
      filling = false;
      event_time = t;
      w[0] = 1.0;
    }
  }
  bool filling = true;
  double event_time = -1;
};

// y' = x, 0 = x - min(t, 1): a kink in the input at the breakpoint t = 1; y(2) = 1.5.
class KinkDae : public SmallDae {
 public:
  KinkDae() : SmallDae(1, 1, {{0, 1}, {1}}) {}
  void residual(double t, const double* w, const double* wp, double* F) override {
    F[0] = wp[0] - w[1];
    F[1] = w[1] - std::min(t, 1.0);
  }
  void jacobian(double, const double*, double cj, double* v) override {
    v[0] = cj;
    v[1] = -1;
    v[2] = 1;
  }
  std::vector<double> breakpoints() const override { return {1.0, 5.0}; }  // 5 lies beyond t_end
};

// y' = x, 0 = x - u(t) with u stepping from 1 to 1000 at each breakpoint b (u = 1 + 999 k after
// the k-th): the integrator must ask about a segment's times only up to the double just below
// its stop, so that every call before the restart at b sees u's left limit. Records the latest
// time asked about before each restart.
class StepDae : public SmallDae {
 public:
  explicit StepDae(std::vector<double> breaks) : SmallDae(1, 1, {{0, 1}, {1}}), breaks_(std::move(breaks)) {}
  double u(double t) const {
    int k = 0;
    for (double b : breaks_) k += t >= b;
    return 1.0 + 999.0 * k;
  }
  void note(double t) { latest = std::max(latest, t); }
  void residual(double t, const double* w, const double* wp, double* F) override {
    note(t);
    F[0] = wp[0] - w[1];
    F[1] = w[1] - u(t);
  }
  void jacobian(double t, const double*, double cj, double* v) override {
    note(t);
    v[0] = cj;
    v[1] = -1;
    v[2] = 1;
  }
  void on_event(double t, double* w) override {
    SmallDae::on_event(t, w);
    latest_before.push_back(latest);
  }
  std::vector<double> breakpoints() const override { return breaks_; }

  std::vector<double> breaks_, latest_before;
  double latest = -1.0;  // the latest time asked about so far
};

// 0 = x^2 + 1 has no real solution: IDACalcIC must fail.
class ImpossibleDae : public SmallDae {
 public:
  ImpossibleDae() : SmallDae(1, 1, {{0, 1}, {1}}) {}
  void residual(double, const double* w, const double* wp, double* F) override {
    F[0] = wp[0] - w[1];
    F[1] = w[1] * w[1] + 1.0;
  }
  void jacobian(double, const double* w, double cj, double* v) override {
    v[0] = cj;
    v[1] = -1;
    v[2] = 2 * w[1];
  }
};

// y' = 1 whose model leaves its domain at t = 1 (NaN residuals, or infinite ones), or throws there.
class BreakingDae : public SmallDae {
 public:
  explicit BreakingDae(bool throws, double broken = std::numeric_limits<double>::quiet_NaN())
      : SmallDae(1, 1, {{0, 1}, {1}}), throws_(throws), broken_(broken) {}
  void residual(double t, const double* w, const double* wp, double* F) override {
    if (t > 1.0 && throws_) throw std::runtime_error("model broke");
    F[0] = wp[0] - w[1];
    F[1] = t > 1.0 ? broken_ : w[1] - 1.0;
  }
  void jacobian(double, const double*, double cj, double* v) override {
    v[0] = cj;
    v[1] = -1;
    v[2] = 1;
  }

 private:
  bool throws_;
  double broken_;
};

OptionMap opt(const std::string& key, const std::string& value) {
  OptionMap m;
  m.set(key, value);
  return m;
}
OptionMap with_solver(const std::string& ls) { return opt("linear_solver", ls); }

}  // namespace

class IdaLinearSolver : public ::testing::TestWithParam<std::string> {};

TEST_P(IdaLinearSolver, AnalyticSolutionFromInconsistentAlgebraicGuess) {
  LinearDae dae;
  std::vector<double> w = {2.0, 0.5, 7.0, -3.0};  // x deliberately wrong
  SolveReport r = integrate_ida(dae, 0.0, 2.0, 0.5, w, with_solver(GetParam()));
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_DOUBLE_EQ(r.t_reached, 2.0);
  EXPECT_NEAR(w[0], 2.0 * std::exp(-2.0), 1e-5 * 2.0 * std::exp(-2.0));
  EXPECT_NEAR(w[1], 0.5 + std::sin(2.0), 1e-5 * (0.5 + std::sin(2.0)));
  EXPECT_NEAR(w[2], -w[0], 1e-9);
  EXPECT_NEAR(w[3], std::cos(2.0), 1e-9);

  ASSERT_EQ(dae.out_t.size(), 5u);
  for (size_t i = 0; i < dae.out_t.size(); ++i) {
    const double t = 0.5 * static_cast<double>(i);
    EXPECT_NEAR(dae.out_t[i], t, 1e-12);
    EXPECT_NEAR(dae.out_w[i][0], 2.0 * std::exp(-t), 1e-5 * 2.0 * std::exp(-t));
    EXPECT_NEAR(dae.out_w[i][1], 0.5 + std::sin(t), 1e-5);
  }
  // IDACalcIC fixed the algebraic guess at t0 and left the states alone.
  EXPECT_DOUBLE_EQ(dae.out_w[0][0], 2.0);
  EXPECT_DOUBLE_EQ(dae.out_w[0][1], 0.5);
  EXPECT_NEAR(dae.out_w[0][2], -2.0, 1e-9);
  EXPECT_NEAR(dae.out_w[0][3], 1.0, 1e-9);

  EXPECT_GT(r.steps, 10);
  EXPECT_GE(r.residual_evaluations, r.steps);
  EXPECT_GT(r.jacobian_evaluations, 0);
  EXPECT_GT(r.iterations, 0);
  EXPECT_EQ(r.events, 0);
  EXPECT_EQ(r.reinitialisations, 0);
  EXPECT_GE(r.wall_time_s, 0.0);
}

TEST_P(IdaLinearSolver, FillingEventReinitialisesAndClamps) {
  FillingDae dae;
  std::vector<double> w = {0.0, 0.0};
  SolveReport r = integrate_ida(dae, 0.0, 2.0, 0.25, w, with_solver(GetParam()));
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_NEAR(dae.event_time, 1.0, 1e-6);
  EXPECT_FALSE(dae.filling);
  EXPECT_EQ(r.events, 1);
  EXPECT_EQ(r.reinitialisations, 1);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  EXPECT_NEAR(w[1], 0.0, 1e-12);

  ASSERT_EQ(dae.out_t.size(), 9u);
  for (size_t i = 0; i < dae.out_t.size(); ++i) {
    const double t = 0.25 * static_cast<double>(i);
    EXPECT_NEAR(dae.out_t[i], t, 1e-9);
    EXPECT_NEAR(dae.out_w[i][0], std::min(t, 1.0), 1e-6) << "at t = " << t;
  }
}

INSTANTIATE_TEST_SUITE_P(Ida, IdaLinearSolver, ::testing::Values("klu", "dense"));

// The output interval only says where to interpolate: IDA takes the same steps, finds the same
// roots and ends in the same state at every interval (it used to aim at each output time, and
// its first step after every (re-)initialisation was 0.001 of the distance to the next one).
TEST(Ida, StepsAndSolutionDoNotDependOnTheOutputInterval) {
  struct Result {
    SolveReport r;
    std::vector<double> w;
    double event_time;
    std::vector<double> out_t;
    std::vector<std::vector<double>> out_w;
  };
  auto run = [](double interval) {
    FillingDae dae;
    Result res;
    res.w = {0.0, 0.0};
    res.r = integrate_ida(dae, 0.0, 2.0, interval, res.w, OptionMap());
    res.event_time = dae.event_time;
    res.out_t = dae.out_t;
    res.out_w = dae.out_w;
    return res;
  };
  const Result coarse = run(0.5);
  ASSERT_TRUE(coarse.r.converged) << coarse.r.reason;
  ASSERT_EQ(coarse.out_t.size(), 5u);
  for (double interval : {0.0, 0.25, 1e-2, 1e-3}) {
    const Result fine = run(interval);
    ASSERT_TRUE(fine.r.converged) << fine.r.reason;
    EXPECT_EQ(fine.r.steps, coarse.r.steps) << "interval " << interval;
    EXPECT_EQ(fine.r.residual_evaluations, coarse.r.residual_evaluations) << "interval " << interval;
    EXPECT_EQ(fine.r.jacobian_evaluations, coarse.r.jacobian_evaluations) << "interval " << interval;
    EXPECT_EQ(fine.event_time, coarse.event_time) << "interval " << interval;
    EXPECT_EQ(fine.w, coarse.w) << "interval " << interval;
    if (interval <= 0) continue;
    // Outputs at the same times are the same interpolation.
    const size_t stride = static_cast<size_t>(std::lround(0.5 / interval));
    ASSERT_EQ(fine.out_t.size(), 4 * stride + 1) << "interval " << interval;
    for (size_t i = 0; i < coarse.out_t.size(); ++i) {
      EXPECT_NEAR(fine.out_t[i * stride], coarse.out_t[i], 1e-12);
      EXPECT_NEAR(fine.out_w[i * stride][0], coarse.out_w[i][0], 1e-12) << "at t = " << coarse.out_t[i];
    }
  }
}

TEST(Ida, BreakpointStopsExactlyAndRestarts) {
  KinkDae dae;
  std::vector<double> w = {0.0, 0.0};
  SolveReport r = integrate_ida(dae, 0.0, 2.0, 0.5, w, OptionMap());
  ASSERT_TRUE(r.converged) << r.reason;
  ASSERT_EQ(dae.event_calls.size(), 1u);
  EXPECT_DOUBLE_EQ(dae.event_calls[0], 1.0);
  EXPECT_EQ(r.events, 0);
  EXPECT_EQ(r.reinitialisations, 1);
  EXPECT_NEAR(w[0], 1.5, 1e-6);
  EXPECT_NEAR(w[1], 1.0, 1e-9);
}

// IDA steps to a stop time with h = (tstop - tn)(1 - 4 u), and tn + h can round to tstop; the
// back end asks the system about the segment's last double instead. Before it did not, the
// engine's regulator start-up failed at its 3 s setpoint step with h at hmin (IDA's attempts
// to land on the stop saw the next segment's input and failed one after the other).
TEST(Ida, ASegmentSeesItsInputsUpToTheLeftLimitAtItsStop) {
  const std::vector<double> breaks = {0.1, 0.3, 1.0 / 3.0, 0.7, 0.9, 1.1, 1.3, 1.7};
  StepDae dae(breaks);
  std::vector<double> w = {0.0, 1.0};
  SolveReport r = integrate_ida(dae, 0.0, 2.0, 0.05, w, opt("rtol", "1e-8"));
  ASSERT_TRUE(r.converged) << r.reason;
  ASSERT_EQ(dae.latest_before.size(), breaks.size());
  for (size_t k = 0; k < breaks.size(); ++k) {
    EXPECT_DOUBLE_EQ(dae.event_calls[k], breaks[k]);
    EXPECT_LT(dae.latest_before[k], breaks[k]) << "the segment before the restart at " << breaks[k];
  }
  // y(2) = sum over the segments of u times their length.
  double y = 0.0, t0 = 0.0;
  std::vector<double> ends = breaks;
  ends.push_back(2.0);
  for (size_t k = 0; k < ends.size(); ++k) {
    y += (1.0 + 999.0 * static_cast<double>(k)) * (ends[k] - t0);
    t0 = ends[k];
  }
  EXPECT_NEAR(w[0], y, 1e-6 * y);
  EXPECT_DOUBLE_EQ(w[1], 1.0 + 999.0 * static_cast<double>(breaks.size()));
}

TEST(Ida, OnlyEndPointsWithoutOutputInterval) {
  LinearDae dae;
  std::vector<double> w = {1.0, 0.0, 0.0, 0.0};
  SolveReport r = integrate_ida(dae, 0.0, 1.0, 0.0, w, OptionMap());
  ASSERT_TRUE(r.converged) << r.reason;
  ASSERT_EQ(dae.out_t.size(), 2u);
  EXPECT_EQ(dae.out_t[0], 0.0);
  EXPECT_EQ(dae.out_t[1], 1.0);
}

TEST(Ida, ImpossibleDaeFailsWithReasonInsteadOfThrowing) {
  ImpossibleDae dae;
  std::vector<double> w = {0.0, 0.5};
  SolveReport r;
  ASSERT_NO_THROW(r = integrate_ida(dae, 0.0, 1.0, 0.1, w, OptionMap()));
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.reason.find("IDACalcIC"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("IDA_"), std::string::npos) << r.reason;
  EXPECT_EQ(r.t_reached, 0.0);
  EXPECT_TRUE(dae.out_t.empty());
}

TEST(Ida, NanResidualsStopTheRunWhereTheModelBreaks) {
  BreakingDae dae(false);
  std::vector<double> w = {0.0, 1.0};
  SolveReport r = integrate_ida(dae, 0.0, 2.0, 0.5, w, OptionMap());
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.reason.find("IDASolve"), std::string::npos) << r.reason;
  EXPECT_GT(r.t_reached, 0.9);
  EXPECT_LE(r.t_reached, 1.0 + 1e-9);
  EXPECT_NEAR(w[0], r.t_reached, 1e-6);
  EXPECT_GT(r.steps, 0);
  // The automatic minimum step ends the run promptly instead of creeping until max_steps.
  EXPECT_EQ(r.termination, Termination::InvalidValue) << r.brief();
  EXPECT_LT(r.steps, 1000);
}

TEST(Ida, InfiniteResidualsStopTheRunLikeNans) {
  for (double broken : {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()}) {
    BreakingDae dae(false, broken);
    std::vector<double> w = {0.0, 1.0};
    SolveReport r = integrate_ida(dae, 0.0, 2.0, 0.5, w, OptionMap());
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.termination, Termination::InvalidValue) << r.brief();
    EXPECT_GT(r.t_reached, 0.9);
    EXPECT_LE(r.t_reached, 1.0 + 1e-9);
  }
}

TEST(Ida, ModelExceptionIsReportedNotPropagated) {
  BreakingDae dae(true);
  std::vector<double> w = {0.0, 1.0};
  SolveReport r;
  ASSERT_NO_THROW(r = integrate_ida(dae, 0.0, 2.0, 0.5, w, OptionMap()));
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.reason.find("model broke"), std::string::npos) << r.reason;
  EXPECT_LE(r.t_reached, 1.0 + 1e-9);
}

TEST(Ida, BadArgumentsFailCleanly) {
  LinearDae dae;
  std::vector<double> short_w = {1.0, 0.0};
  EXPECT_EQ(integrate_ida(dae, 0.0, 1.0, 0.1, short_w, OptionMap()).termination, Termination::InvalidInput);
  std::vector<double> w = {1.0, 0.0, 0.0, 0.0};
  EXPECT_EQ(integrate_ida(dae, 1.0, 1.0, 0.1, w, OptionMap()).termination, Termination::InvalidInput);
}

TEST(Ida, OptionValidation) {
  LinearDae dae;
  std::vector<double> w = {1.0, 0.0, 0.0, 0.0};
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("bogus", "1")), OptionError);
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("linear_solver", "lapack")), OptionError);
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("max_order", "6")), OptionError);
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("rtol", "-1")), OptionError);
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("suppress_alg", "maybe")), OptionError);
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("atol", "abc")), OptionError);
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("delta_cj", "1")), OptionError);  // IDA: [0, 1)
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("max_nonlin_iters", "0")), OptionError);
  EXPECT_THROW(integrate_ida(dae, 0, 1, 0.1, w, opt("nonlin_conv_coef", "0")), OptionError);

  // Every documented default, given explicitly, is accepted and works.
  BackendInfo info = ida_backend_info();
  EXPECT_EQ(info.name, "ida");
  EXPECT_EQ(info.kind, BackendKind::Dae);
  EXPECT_FALSE(info.make);
  EXPECT_FALSE(info.summary.empty());
  OptionMap defaults;
  for (auto& d : info.options) {
    EXPECT_FALSE(d.default_value.empty()) << d.key;
    defaults.set(d.key, d.default_value);
  }
  for (const char* key : {"rtol", "atol", "linear_solver", "max_order", "max_steps", "initial_step", "max_step",
                          "min_step", "suppress_alg", "max_events", "delta_cj", "max_nonlin_iters", "nonlin_conv_coef"})
    EXPECT_TRUE(defaults.values().count(key)) << key;
  SolveReport r = integrate_ida(dae, 0, 1, 0.1, w, defaults);
  EXPECT_TRUE(r.converged) << r.reason;

  // Non-default values reach IDA: a tiny step cap makes it take many more steps.
  LinearDae dae2;
  std::vector<double> w2 = {1.0, 0.0, 0.0, 0.0};
  SolveReport capped = integrate_ida(dae2, 0, 1, 0.1, w2,
                                   OptionMap({{"max_step", "1e-3"}, {"max_order", "2"}, {"suppress_alg", "true"}}));
  ASSERT_TRUE(capped.converged) << capped.reason;
  EXPECT_GE(capped.steps, 1000);
  SolveReport starved = integrate_ida(dae2, 0, 1, 0.1, w2, OptionMap({{"max_step", "1e-3"}, {"max_steps", "10"}}));
  EXPECT_FALSE(starved.converged);
  EXPECT_EQ(starved.termination, Termination::MaxIterations) << starved.brief();
  EXPECT_NE(starved.reason.find("max_steps = 10 steps"), std::string::npos) << starved.reason;
  EXPECT_LT(starved.t_reached, 0.1) << "stopped before the first output";

  // IDA's nonlinear-solver knobs reach it: with delta_cj = 0 every change of cj = alpha/h (every
  // change of step size or order) calls for a new Jacobian, with the default only a change of
  // more than a quarter does.
  auto jacobians = [](const char* dcj) {
    LinearDae d;
    std::vector<double> wd = {1.0, 0.0, 0.0, 0.0};
    SolveReport rd = integrate_ida(d, 0, 1, 0.1, wd, OptionMap({{"delta_cj", dcj}, {"rtol", "1e-8"}}));
    EXPECT_TRUE(rd.converged) << dcj << ": " << rd.reason;
    return rd.jacobian_evaluations;
  };
  EXPECT_GT(jacobians("0"), jacobians("0.25"));
  EXPECT_GE(jacobians("0.25"), jacobians("0.9"));

  // step_limits: every step counted once, on the component whose weighted local error was largest.
  {
    LinearDae d;
    std::vector<double> wd = {1.0, 0.0, 0.0, 0.0};
    IdaWork none;
    ASSERT_TRUE(integrate_ida(d, 0, 1, 0.1, wd, OptionMap(), &none).converged);
    EXPECT_FALSE(none.steps_logged);
    EXPECT_TRUE(none.step_log.empty()) << "logged without the option";
    LinearDae d2;
    std::vector<double> wd2 = {1.0, 0.0, 0.0, 0.0};
    IdaWork counted;
    SolveReport rc = integrate_ida(d2, 0, 1, 0.1, wd2, opt("step_limits", "true"), &counted);
    ASSERT_TRUE(rc.converged) << rc.reason;
    EXPECT_TRUE(counted.steps_logged);
    for (const auto& st : counted.step_log) {
      ASSERT_GE(st.limiting, 0);
      ASSERT_LT(st.limiting, 4);
    }
    const std::vector<long> limits = counted.limit_counts(4);
    long total = 0;
    for (long c : limits) total += c;
    EXPECT_EQ(total, rc.steps);
    // The states carry the integration's error, and they limit most steps (43 of 51 when this
    // was written; x = -y and x = cos t the other 8).
    EXPECT_GT(limits[0] + limits[1], limits[2] + limits[3]);
  }

  const BackendInfo* reg = find_backend("ida");
  ASSERT_NE(reg, nullptr);
  EXPECT_EQ(reg->kind, BackendKind::Dae);
}
