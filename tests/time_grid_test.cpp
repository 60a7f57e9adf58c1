// A time grid no run can take (too many steps or history rows, a time that is not finite) is a
// bad input, found before anything is written, with the value named; before, the Euler loop
// reported an overflowing step count as "the run ends before it starts", the adaptive loop
// aborted on a vector it could not reserve, and an output interval beyond the range of a long
// wrote a row at every step.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "experiments/euler_run.hpp"
#include "experiments/history.hpp"
#include "experiments/run.hpp"
#include "experiments/time_grid.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;

namespace {

// run_command's exit code and message for a request on the reference engine.
int run(experiments::RunRequest r, std::string& message) {
  r.engine_file = lpesim::testing::source_path("model/engines/re400.toml");
  r.progress = false;
  std::ostringstream out, err;
  const int rc = experiments::run_command(r, out, err);
  message = err.str();
  return rc;
}

std::string grid_error(const experiments::RunConfig& cfg, bool fixed_step) {
  try {
    experiments::check_time_grid(cfg, fixed_step);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(TimeGrid, TooManyStepsOrRowsIsABadInputBeforeAnythingIsWritten) {
  const std::string dir = lpesim::testing::scratch_path("test-out/time-grid");
  struct Case {
    const char* solver;
    const char* integrator;
    double dt, t_end, interval;
    const char* says;
  };
  for (const Case& c : {Case{"nested", "euler", 1e-20, 1.0, 0, "1e+20 steps"},
                        Case{"nested", "euler", 1e-4, 1e30, 1e30, "steps; the Euler loop takes at most 2147483647"},
                        Case{"nested", "euler", 0, 2e5, 0, "200000001 history rows"},
                        Case{"nested", "adaptive", 0, 1e30, 0, "1e+33 history rows"},
                        Case{"nested", "adaptive", 0, 0.01, 1e-30, "history rows; at most 100000000"},
                        Case{"ida", "euler", 0, 1e30, 0, "history rows"}}) {
    std::filesystem::remove_all(dir);
    experiments::RunRequest r;
    r.solver = c.solver;
    r.integrator = c.integrator;
    r.dt_s = c.dt;
    r.t_end_s = c.t_end;
    r.output_interval_s = c.interval;
    r.out_dir = dir;
    std::string msg;
    EXPECT_EQ(run(r, msg), 2) << c.solver << " " << c.integrator << " " << c.t_end;
    EXPECT_NE(msg.find("bad input"), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.says), std::string::npos) << msg;
    EXPECT_FALSE(std::filesystem::exists(dir + "/input_echo.toml")) << msg;
  }
}

TEST(TimeGrid, EachLimitAndEachNonFiniteTimeIsRefused) {
  experiments::RunConfig cfg;  // 5 s, dt 1e-4, 1 ms outputs: a grid every loop takes
  EXPECT_EQ(grid_error(cfg, true), "");
  EXPECT_EQ(grid_error(cfg, false), "");
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  for (double t : {inf, -inf, nan}) {
    experiments::RunConfig c = cfg;
    c.t_end_s = t;
    EXPECT_NE(grid_error(c, false).find("finite"), std::string::npos) << t;
    c = cfg;
    c.t_start_s = t;
    EXPECT_NE(grid_error(c, true).find("finite"), std::string::npos) << t;
    c = cfg;
    c.dt_s = t;
    EXPECT_NE(grid_error(c, true).find("time step"), std::string::npos) << t;
    EXPECT_EQ(grid_error(c, false), "") << t;  // dt is the fixed-step loop's alone
    c = cfg;
    c.output_interval_s = t;
    EXPECT_NE(grid_error(c, true).find("output interval"), std::string::npos) << t;
  }
  experiments::RunConfig c = cfg;
  c.t_end_s = -1;
  EXPECT_NE(grid_error(c, false).find("ends before it starts"), std::string::npos);
  // The limits themselves: 2^31 - 1 steps pass, one more does not; the Euler loop writes at
  // most a row a step, so a short interval over few steps is no error there.
  c = cfg;
  c.dt_s = 1.0;
  c.output_interval_s = 1e9;
  c.t_end_s = experiments::kMaxGridSteps;
  EXPECT_EQ(grid_error(c, true), "");
  c.t_end_s = experiments::kMaxGridSteps + 1;
  EXPECT_NE(grid_error(c, true).find("2147483648 steps"), std::string::npos) << grid_error(c, true);
  c = cfg;
  c.t_end_s = 0.01;
  c.output_interval_s = 1e-30;
  EXPECT_EQ(grid_error(c, true), "");
  EXPECT_NE(grid_error(c, false).find("history rows"), std::string::npos);
}

// An output interval whose ratio to dt exceeds what a long holds wrote a row at every step
// (std::lround out of range); it is the first row alone, as any interval past the run's end.
TEST(TimeGrid, AnIntervalBeyondTheRunWritesTheFirstRowAlone) {
  experiments::RunConfig cfg;
  cfg.t_end_s = 0.002;
  for (double interval : {1.0, 1e30}) {
    cfg.output_interval_s = interval;
    experiments::History h;
    const auto s = experiments::run_euler(lpesim::testing::reference_model(), cfg, h);
    ASSERT_FALSE(s.failed) << s.failure_reason;
    EXPECT_EQ(h.data.size(), h.columns.size()) << interval;  // one row, at t = 0
  }
}
