// The robustness baseline (results/robustness/baseline.csv, made by `lpesim nls-suite`): the
// suite run here, in this process (each case in a child process with a time limit), on a
// subset that takes well under a minute — every back end on all 69 test-problem cases, and
// every back end but nlopt-slsqp (about 8 ms per evaluation at n = 180, 4 s a case) on three
// of the engine's steps from both starts — must solve at least as many of these cases per
// back end as the baseline did, and every case counted as solved must be a root (||F||_2
// recomputed here from the returned point with a fresh problem). A crippled configuration
// must be reported as a regression by the same check.
// GCC 12 at -O2 and above reports a false -Wrestrict inside std::string (GCC bug 105651) for
// some string assignments and concatenations here, depending on what it inlines.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/engine_system.hpp"
#include "experiments/nls/mgh_problems.hpp"
#include "experiments/nls_suite.hpp"
#include "model/engine_loader.hpp"

namespace lpesim::experiments {
namespace {

std::string source(const std::string& rel) { return std::string(LPESIM_SOURCE_DIR) + "/" + rel; }

Baseline committed_baseline() {
  std::ifstream f(source("results/robustness/baseline.csv"));
  if (!f) throw std::runtime_error("no results/robustness/baseline.csv in the source tree");
  return read_baseline_csv(f);
}

double norm2(const std::vector<double>& r) {
  double s = 0;
  for (double v : r) s += v * v;
  return std::sqrt(s);
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (auto& e : v) s += "  " + e + "\n";
  return s;
}

// The engine steps the test runs (names as the suite makes them; in the baseline).
const std::vector<std::string> kEngineSubset = {"engine-t0.0010", "engine-t0.7217-lit-cc", "engine-t1.0000-steady"};

TEST(Robustness, NoBackEndSolvesFewerCasesThanItsBaseline) {
  const Baseline base = committed_baseline();
  ASSERT_FALSE(base.solved.empty());

  // 1. Every back end on the 69 test-problem cases. The time limit only stops the nested
  // back end's deep plans that do not return (the other cases take milliseconds).
  SuiteOptions mgh;
  mgh.problems = {"mgh"};
  mgh.case_time_limit_s = 1.5;
  const SuiteResult a = run_nls_suite(mgh);
  ASSERT_EQ(a.rows.size() % 69, 0u);

  // 2. Three engine steps, warm and cold.
  SuiteOptions eng;
  eng.engine_file = source("model/engines/re400.toml");
  eng.problems = kEngineSubset;
  for (auto& s : default_suite_solvers())
    if (s.solver != "nlopt-slsqp") eng.solvers.push_back(s);
  const SuiteResult b = run_nls_suite(eng);
  ASSERT_EQ(b.rows.size(), kEngineSubset.size() * 2 * eng.solvers.size());

  std::vector<SuiteRow> rows = a.rows;
  rows.insert(rows.end(), b.rows.begin(), b.rows.end());
  std::vector<std::string> notes;
  const auto reg = compare_to_baseline(rows, base, 1e-8, &notes);
  EXPECT_TRUE(reg.empty()) << "regressions against results/robustness/baseline.csv:\n" << join(reg);
  if (!notes.empty()) std::cout << "notes:\n" << join(notes);
  std::cout << "suite subset: " << rows.size() << " cases in " << a.wall_time_s + b.wall_time_s << " s\n";

  // Every case counted as solved is a root: ||F||_2 recomputed from the returned point.
  int solved = 0;
  for (auto& r : a.rows) {
    if (!r.converged) continue;
    ++solved;
    auto p = nls::make_mgh_problem(r.problem);
    ASSERT_EQ(static_cast<int>(r.x.size()), p->size());
    std::vector<double> f(p->size());
    p->eval(r.x.data(), f.data());
    EXPECT_LT(norm2(f), 1e-8) << r.solver << " " << r.config << " " << r.problem << " from " << r.start_scale;
  }
  auto m = model::load_engine(eng.engine_file);
  for (auto& r : b.rows) {
    if (!r.converged) continue;
    ++solved;
    const nls::EngineStep* st = nullptr;
    for (auto& s : b.engine_steps)
      if (s.name == r.problem) st = &s;
    ASSERT_NE(st, nullptr) << r.problem;
    EngineStepSystem sys(*m);
    nls::set_up(sys, *st);
    ASSERT_EQ(static_cast<int>(r.x.size()), sys.size());
    std::vector<double> f(sys.size());
    sys.residual(r.x.data(), f.data());
    EXPECT_LT(norm2(f), 1e-8) << r.solver << " " << r.config << " " << r.problem << " from " << r.start_scale;
  }
  EXPECT_GT(solved, 0);
}

TEST(Robustness, ACrippledBackEndIsReportedAsARegression) {
  const Baseline base = committed_baseline();
  // newton allowed 2 iterations, under the label of its suite configuration.
  SuiteSolver crippled;
  for (auto& s : default_suite_solvers())
    if (s.solver == "newton" && s.config == "default") crippled = s;
  ASSERT_EQ(crippled.solver, "newton");
  crippled.options["max_iterations"] = "2";
  SuiteOptions o;
  o.problems = {"mgh"};
  o.solvers = {crippled};
  o.case_time_limit_s = 0;  // in this process: newton returns
  const SuiteResult r = run_nls_suite(o);
  ASSERT_EQ(r.rows.size(), 69u);
  const auto reg = compare_to_baseline(r.rows, base);
  ASSERT_EQ(reg.size(), 1u) << join(reg);
  EXPECT_NE(reg[0].find("newton (default) solves"), std::string::npos) << reg[0];

  // And a row counted as solved that is not a root is a regression of its own.
  std::vector<SuiteRow> rows = r.rows;
  rows[0].converged = true;
  rows[0].residual_norm = 1.0;
  bool saw = false;
  for (auto& g : compare_to_baseline(rows, base)) saw = saw || g.find("is not below") != std::string::npos;
  EXPECT_TRUE(saw);
}

TEST(Robustness, BaselineFileRoundTrips) {
  // Totals and per-case flags agree (read_baseline_csv checks), and writing the same rows gives
  // the same baseline back.
  const Baseline base = committed_baseline();
  std::vector<SuiteRow> rows;
  for (auto& [k, s] : base.solved) {
    SuiteRow r;
    r.solver = k[0];
    r.config = k[1];
    r.problem = k[2];
    r.start_scale = k[3];
    r.converged = s;
    r.residual_norm = s ? 0.0 : 1.0;
    rows.push_back(r);
  }
  std::stringstream ss;
  write_baseline_csv(make_baseline(rows), {" round trip"}, ss);
  const Baseline back = read_baseline_csv(ss);
  EXPECT_EQ(back.solved, base.solved);
  EXPECT_EQ(back.totals, base.totals);
  EXPECT_TRUE(compare_to_baseline(rows, base).empty());
}

// Where the suite ends (its --out folder, its --baseline) is checked before it runs: both were
// found only after the whole suite (about a minute) had run.
TEST(Robustness, TheCommandChecksWhereItEndsBeforeItRuns) {
  const std::vector<std::string> small{"--solvers", "newton", "--problems", "rosenbrock", "--no-engine"};
  auto run = [&](std::vector<std::string> extra, std::string& text) {
    std::vector<std::string> a = small;
    a.insert(a.end(), extra.begin(), extra.end());
    std::ostringstream out, err;
    const int rc = nls_suite_command(a, out, err);
    text = out.str() + err.str();
    return rc;
  };
  std::string t;
  EXPECT_EQ(run({"--out", "/nonexistent-lpesim-dir/suite.csv"}, t), 2);
  EXPECT_NE(t.find("no folder /nonexistent-lpesim-dir to write"), std::string::npos) << t;
  EXPECT_EQ(t.find("solved"), std::string::npos) << t;  // no case ran
  EXPECT_EQ(run({"--out", ::testing::TempDir()}, t), 2);
  EXPECT_NE(t.find("is a folder; name the CSV file to write"), std::string::npos) << t;
  const std::string ok = ::testing::TempDir() + "lpesim_suite_checks.csv";
  EXPECT_EQ(run({"--out", ok, "--write-baseline", "/nonexistent-lpesim-dir/b.csv"}, t), 2);
  EXPECT_NE(t.find("no folder"), std::string::npos) << t;
  EXPECT_EQ(run({"--out", ok, "--baseline", "/nonexistent-lpesim-baseline.csv"}, t), 2);
  EXPECT_NE(t.find("cannot read the baseline /nonexistent-lpesim-baseline.csv"), std::string::npos) << t;
  EXPECT_EQ(t.find("solved"), std::string::npos) << t;
  EXPECT_EQ(run({"--out", ok}, t), 0) << t;  // and the same suite, written where it can be
}

}  // namespace
}  // namespace lpesim::experiments
