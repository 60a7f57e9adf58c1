// summary.json as README documents it, read back by an independent JSON parser: its keys in
// their documented order, "failure": null for a run that did not fail, a failure object with
// its five fields for one that did, the back end's own counters under "backend", every number
// reading back to the same double, text with quotes and newlines intact. And the study's reader
// (read_summary_fields) reads what the writer wrote.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "experiments/history.hpp"
#include "experiments/run.hpp"
#include "tests/engine_fixture.hpp"

namespace lpesim {
namespace {

using nlohmann::ordered_json;

// README's list, in its order ("backend" only when the back end counts something itself).
const std::vector<std::string> kDocumentedKeys = {
    "solver",        "integrator",          "converged",           "t_end_s",       "steps",          "nonlinear_iterations",
    "residual_evaluations", "jacobian_evaluations", "linear_solves", "failed_steps", "max_scaled_residual",
    "wall_time_s",   "n_unknowns",          "n_states",      "mode_changes",   "limited_states",
    "max_step_iterations", "max_step_iterations_t_s", "backend", "failure"};

std::vector<std::string> keys_of(const ordered_json& j) {
  std::vector<std::string> k;
  for (auto it = j.begin(); it != j.end(); ++it) k.push_back(it.key());
  return k;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A short run of the reference engine into a scratch folder.
experiments::RunRequest short_run(const std::string& dir, double t_end_s) {
  experiments::RunRequest r;
  r.engine_file = testing::source_path("model/engines/re400.toml");
  r.out_dir = testing::scratch_path(dir);
  r.t_end_s = t_end_s;
  r.progress = false;
  return r;
}

TEST(SummaryJson, AShortRunWritesTheDocumentedKeysAndANullFailure) {
  std::ostringstream out, err;
  experiments::RunRequest r = short_run("summary-json/run", 0.02);
  ASSERT_EQ(experiments::run_command(r, out, err), 0) << err.str();
  const ordered_json j = ordered_json::parse(read_text(r.out_dir + "/summary.json"));
  EXPECT_EQ(keys_of(j), kDocumentedKeys);
  EXPECT_TRUE(j.at("failure").is_null());
  EXPECT_EQ(j.at("solver"), "nested");
  EXPECT_EQ(j.at("converged"), true);
  EXPECT_EQ(j.at("n_unknowns"), 180);
  EXPECT_DOUBLE_EQ(j.at("t_end_s").get<double>(), 0.02);
  EXPECT_GT(j.at("steps").get<int>(), 0);
  EXPECT_LE(j.at("max_scaled_residual").get<double>(), 1e-8);
  EXPECT_TRUE(j.at("limited_states").is_object());
  // nested's own counters: one record per loop whose iterations add up to the run's.
  long sum = 0;
  for (const auto& loop : j.at("backend").at("loops")) sum += loop.at("iterations").get<long>();
  EXPECT_EQ(sum, j.at("nonlinear_iterations").get<long>());

  const auto f = experiments::read_summary_fields(r.out_dir + "/summary.json");
  EXPECT_EQ(f.at("converged"), "true");
  EXPECT_EQ(f.at("solver"), "nested");
  EXPECT_EQ(std::stol(f.at("steps")), j.at("steps").get<long>());
  EXPECT_EQ(f.count("failure.t_s"), 0u);  // null: no failure fields
  EXPECT_EQ(f.at("failure"), "");
}

// ida's step_limits: the ten components that limited the most steps under "backend", and every
// step in ida_steps.csv beside summary.json, as many rows as the summary counts steps; a rerun
// without the option leaves no ida_steps.csv of the earlier run behind.
TEST(SummaryJson, IdaStepLimitsAreListedAndLoggedStepByStep) {
  std::ostringstream out, err;
  experiments::RunRequest r = short_run("summary-json/ida-steps", 0.05);
  r.solver = "ida";
  r.cli_options = {{"rtol", "1e-4"}, {"step_limits", "true"}};
  ASSERT_EQ(experiments::run_command(r, out, err), 0) << err.str();
  const ordered_json j = ordered_json::parse(read_text(r.out_dir + "/summary.json"));
  const auto& limits = j.at("backend").at("step_limits");
  ASSERT_FALSE(limits.empty());
  EXPECT_LE(limits.size(), 10u);
  long listed = 0;
  for (size_t i = 0; i < limits.size(); ++i) {
    EXPECT_FALSE(limits[i].at("component").get<std::string>().empty());
    listed += limits[i].at("steps").get<long>();
    if (i > 0) {
      EXPECT_LE(limits[i].at("steps").get<long>(), limits[i - 1].at("steps").get<long>());
    }
  }
  const long steps = j.at("steps").get<long>();
  EXPECT_LE(listed, steps);
  std::istringstream csv(read_text(r.out_dir + "/ida_steps.csv"));
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "t_s,h_s,order,limiting_component,weighted_error");
  long rows = 0;
  double t_last = 0;
  while (std::getline(csv, line)) {
    ++rows;
    const double t = std::stod(line.substr(0, line.find(',')));
    EXPECT_GT(t, t_last) << line;
    t_last = t;
  }
  EXPECT_EQ(rows, steps);
  EXPECT_NEAR(t_last, 0.05, 1e-12);

  r.cli_options = {{"rtol", "1e-4"}};
  ASSERT_EQ(experiments::run_command(r, out, err), 0) << err.str();
  EXPECT_FALSE(std::ifstream(r.out_dir + "/ida_steps.csv").good()) << "an earlier run's step log left behind";
  EXPECT_FALSE(ordered_json::parse(read_text(r.out_dir + "/summary.json")).at("backend").contains("step_limits"));
}

TEST(SummaryJson, AFailureNumbersAndTextRoundTrip) {
  experiments::RunSummary s;
  s.solver = "newton";
  s.steps = 7;
  s.t_end_s = 0.1 + 0.2;                 // 0.30000000000000004: needs 17 digits
  s.max_scaled_residual = 1.0 / 3.0;
  s.wall_time_s = std::numeric_limits<double>::quiet_NaN();  // JSON has no NaN: null
  s.max_step_iterations_t_s = 4.9406564584124654e-324;       // the smallest subnormal
  s.limited_states = {{"dv10.fill", 1}, {"sv8.x", 12}};
  s.backend = {{"plans", 3L}, {"ok", true}, {"loops", std::vector<solvers::Details>{{{"loop", std::string("a \"b\"")}}}}};
  s.failed = true;
  s.failure_t_s = 6.02214076e-5;
  s.failure_step = 42;
  s.failure_reason = "line search failed: \"lambda\" < min_step\n\tat iteration 3";
  s.failure_termination = solvers::termination_name(solvers::Termination::Stagnation);
  s.failure_residual = 123.456789012345678;

  const ordered_json j = ordered_json::parse(s.to_json());
  EXPECT_EQ(keys_of(j), kDocumentedKeys);
  EXPECT_EQ(j.at("t_end_s").get<double>(), s.t_end_s);  // bit for bit, not to 9 digits
  EXPECT_EQ(j.at("max_scaled_residual").get<double>(), s.max_scaled_residual);
  EXPECT_EQ(j.at("max_step_iterations_t_s").get<double>(), s.max_step_iterations_t_s);
  EXPECT_TRUE(j.at("wall_time_s").is_null());
  EXPECT_EQ(j.at("limited_states").at("sv8.x"), 12);
  EXPECT_EQ(j.at("backend").at("plans"), 3);
  EXPECT_EQ(j.at("backend").at("ok"), true);
  EXPECT_EQ(j.at("backend").at("loops").at(0).at("loop"), "a \"b\"");
  const ordered_json& fl = j.at("failure");
  EXPECT_EQ(keys_of(fl), (std::vector<std::string>{"t_s", "step", "reason", "termination", "max_scaled_residual"}));
  EXPECT_EQ(fl.at("t_s").get<double>(), s.failure_t_s);
  EXPECT_EQ(fl.at("step"), 42);
  EXPECT_EQ(fl.at("reason").get<std::string>(), s.failure_reason);
  EXPECT_EQ(fl.at("termination"), "stagnation");
  EXPECT_EQ(fl.at("max_scaled_residual").get<double>(), s.failure_residual);

  const std::string path = testing::scratch_path("summary-json/synthetic") + "/summary.json";
  experiments::write_file_atomically(path, s.to_json());
  const auto f = experiments::read_summary_fields(path);
  EXPECT_EQ(std::strtod(f.at("t_end_s").c_str(), nullptr), s.t_end_s);
  EXPECT_EQ(std::strtod(f.at("failure.max_scaled_residual").c_str(), nullptr), s.failure_residual);
  EXPECT_EQ(f.at("failure.reason"), s.failure_reason);
  EXPECT_EQ(f.at("failure.step"), "42");
  EXPECT_EQ(f.at("wall_time_s"), "");  // null
  EXPECT_EQ(f.count("limited_states"), 0u);  // objects are not scalar fields
}

TEST(SummaryJson, AnUnreadableSummaryIsAnErrorNamingTheFile) {
  const std::string path = testing::scratch_path("summary-json/torn") + "/summary.json";
  experiments::write_file_atomically(path, "{\n  \"solver\": \"nested\",\n  \"converged\": tr");
  try {
    (void)experiments::read_summary_fields(path);
    FAIL() << "a torn summary was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)experiments::read_summary_fields(path + ".missing"), std::runtime_error);
}

}  // namespace
}  // namespace lpesim
