// `lpesim study` end to end on a tiny study (20 ms of the start-up, three back ends): the CSVs
// have their columns, the sweep picks the configuration that gets through, counts are
// deterministic, and a study that is stopped (a case's row missing, or the process killed)
// resumes with every finished case kept and none run twice.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "experiments/study.hpp"
#include "experiments/study_rows.hpp"
#include "tests/csv_rows.hpp"

namespace fs = std::filesystem;
using namespace lpesim::experiments;

namespace {

const std::string kSource = LPESIM_SOURCE_DIR;

struct Tiny {
  fs::path dir;
  StudyRequest req;
  Tiny(const std::string& name) {
    dir = fs::temp_directory_path() / ("lpesim_study_test_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir / "scenarios");
    std::ofstream(dir / "scenarios" / "nominal.toml") << "name = \"nominal\"\nstart = \"rest\"\nduration_s = 0.02\nquick = true\n";
    std::ofstream(dir / "scenarios" / "steady.toml")
        << "name = \"steady\"\nstart = \"steady\"\nduration_s = 0.02\nquick = true\n"
        << "[[area_step]]\nelement = \"rv\"\nt_s = 0.005\nfactor = 1.1\n";
    std::ofstream(dir / "sweep.toml")
        << "max_wall_s = 30.0\nrepeats = 2\n[reference]\nsolver = \"ida\"\noptions = { rtol = \"1e-8\" }\n"
        << "[[solver]]\nname = \"nested\"\nquick = true\n"
        << "[[solver]]\nname = \"newton\"\nquick = true\noptions = [{}, { line_search = \"none\" }]\n"
        << "guesses = [\"extrapolate\"]\nquick_options = 2\n";
    req.out_dir = (dir / "out").string();
    req.scenario_dir = (dir / "scenarios").string();
    req.sweep_file = (dir / "sweep.toml").string();
    req.engine_file = kSource + "/model/engines/re400.toml";
    req.lpesim_exe = std::string(LPESIM_BINARY_DIR) + "/lpesim";
    req.jobs = 2;
    req.progress = false;
    req.plots = false;
  }
  int run() {
    std::ostringstream out, err;
    int rc = study_command(req, out, err);
    EXPECT_TRUE(err.str().empty()) << err.str();
    return rc;
  }
};

// What must not change between two runs of the same study: everything but the clock.
std::string counts(const fs::path& runs_csv) {
  std::string s;
  for (auto& r : lpesim::testing::csv_rows(runs_csv)) {
    for (const char* k : {"solver", "config", "scenario", "converged", "t_reached_s", "steps", "nonlinear_iterations",
                          "residual_evaluations", "jacobian_evaluations", "failure_reason", "err_pcc_max"})
      s += r[k] + "|";
    s += "\n";
  }
  return s;
}

}  // namespace

// The study's CSV cells: quoted (a quote doubled) only where a comma, a quote or a line break
// would break the row, and a file of a header, the names and the rows, as a CSV reader takes it.
TEST(StudyRows, CellsAreQuotedOnlyWhereTheyMustBe) {
  namespace sr = lpesim::experiments::study_rows;
  EXPECT_EQ(sr::csv("nested"), "nested");
  EXPECT_EQ(sr::csv(""), "");
  EXPECT_EQ(sr::csv("a,b"), "\"a,b\"");
  EXPECT_EQ(sr::csv("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(sr::csv("two\nlines"), "\"two\nlines\"");
  const std::string path = ::testing::TempDir() + "lpesim_study_rows.csv";
  sr::write_csv(path, {"solver", "command"}, {{{"solver", "ida"}, {"command", "run --solver-option rtol=1e-4,x"}}, {{"solver", "nested"}}},
                "# made by a test\n");
  std::ifstream f(path);
  std::stringstream text;
  text << f.rdbuf();
  EXPECT_EQ(text.str(), "# made by a test\nsolver,command\nida,\"run --solver-option rtol=1e-4,x\"\nnested,\n");
}

TEST(Study, TinyStudyWritesItsTablesAndPicksTheConfigurationThatGetsThrough) {
  Tiny t("tables");
  ASSERT_EQ(t.run(), 0);
  auto conv = lpesim::testing::csv_rows(fs::path(t.req.out_dir) / "convergence.csv");
  ASSERT_FALSE(conv.empty());
  for (const char* col : {"solver", "config", "scenario", "runs", "converged_runs", "t_reached_s", "steps", "failed_steps",
                          "nonlinear_iterations", "residual_evaluations", "jacobian_evaluations", "wall_time_s"})
    EXPECT_TRUE(conv[0].count(col)) << col;
  auto wp = lpesim::testing::csv_rows(fs::path(t.req.out_dir) / "work_precision.csv");
  ASSERT_FALSE(wp.empty());
  for (const char* col : {"solver", "config", "scenario", "setting", "err_pcc_max", "err_omega_max",
                          "err_pcc_max_outside_events", "err_omega_max_outside_events", "err_pcc_l2", "err_omega_l2",
                          "residual_evaluations", "wall_time_s"})
    EXPECT_TRUE(wp[0].count(col)) << col;
  // Newton's default globalisation stops at the starter's turbine switch-on (1 ms); full steps
  // get through, so the sweep must name them best, and they run on the other scenario.
  std::map<std::string, std::string> best;
  for (auto& r : lpesim::testing::csv_rows(fs::path(t.req.out_dir) / "best.csv")) best[r["solver"]] = r["best"];
  EXPECT_NE(best["newton"].find("line_search=none"), std::string::npos) << best["newton"];
  bool steady_best = false;
  for (auto& r : conv)
    if (r["solver"] == "newton" && r["scenario"] == "steady" && r["config"].find("line_search=none") != std::string::npos)
      steady_best = r["converged_runs"] == "1";
  EXPECT_TRUE(steady_best);
  // Each converged run was timed twice (repeats = 2).
  for (auto& r : lpesim::testing::csv_rows(fs::path(t.req.out_dir) / "runs.csv")) {
    if (r["converged"] == "true" && r["stage"] != "reference") {
      EXPECT_NE(r["wall_time_runs"].find(' '), std::string::npos) << r["solver"] << " " << r["config"];
    }
  }
}

TEST(Study, AStoppedStudyResumesWithNoCaseLostOrRepeated) {
  Tiny t("resume");
  ASSERT_EQ(t.run(), 0);
  const fs::path runs = fs::path(t.req.out_dir) / "runs";
  const std::string before = counts(fs::path(t.req.out_dir) / "runs.csv");
  // Stop "midway": one case never finished, the tables never written.
  std::map<std::string, fs::file_time_type> stamp;
  std::string lost;
  for (auto& d : fs::directory_iterator(runs)) {
    if (lost.empty() && d.path().filename().string().find("newton") != std::string::npos) {
      lost = d.path().filename().string();
      fs::remove(d.path() / "row.tsv");
      continue;
    }
    stamp[d.path().filename().string()] = fs::last_write_time(d.path() / "row.tsv");
  }
  ASSERT_FALSE(lost.empty());
  fs::remove(fs::path(t.req.out_dir) / "runs.csv");
  ASSERT_EQ(t.run(), 0);
  EXPECT_TRUE(fs::exists(runs / lost / "row.tsv"));
  for (auto& [id, when] : stamp)  // the finished ones were not run again
    EXPECT_EQ(fs::last_write_time(runs / id / "row.tsv"), when) << id;
  EXPECT_EQ(counts(fs::path(t.req.out_dir) / "runs.csv"), before);
}

TEST(Study, AKilledStudyLeavesNoCompleteLookingCaseAndResumes) {
  Tiny clean("clean");
  ASSERT_EQ(clean.run(), 0);
  Tiny t("killed");
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    setpgid(0, 0);  // its own group, so that its runs die with it
    std::ostringstream o, e;
    _exit(study_command(t.req, o, e));
  }
  setpgid(pid, pid);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  int status = 0;
  const bool finished = waitpid(pid, &status, WNOHANG) == pid;
  if (!finished) {
    kill(-pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    // Stopped midway: no tables that could pass for the study's.
    EXPECT_FALSE(fs::exists(fs::path(t.req.out_dir) / "runs.csv"));
    EXPECT_FALSE(fs::exists(fs::path(t.req.out_dir) / "convergence.csv"));
  }
  ASSERT_EQ(t.run(), 0);
  EXPECT_EQ(counts(fs::path(t.req.out_dir) / "runs.csv"), counts(fs::path(clean.req.out_dir) / "runs.csv"));
}

// A study resumes only with the program and inputs its rows were made with (fingerprint.txt):
// rows of another build or of other inputs would pass for this one's. Changed inputs, or a
// folder of an older lpesim (no fingerprint), are refused with exit code 2 and nothing run.
TEST(Study, AStudyDoesNotResumeOnRowsOfOtherInputsOrOfAnOlderLpesim) {
  Tiny t("fingerprint");
  ASSERT_EQ(t.run(), 0);
  const fs::path out(t.req.out_dir);
  const std::string fp = [&] { std::ifstream in(out / "fingerprint.txt"); std::stringstream s; s << in.rdbuf(); return s.str(); }();
  for (const char* label : {"program lpesim ", "engine re400.toml ", "combustion_table ", "sweep sweep.toml ",
                            "scenario nominal.toml ", "scenario steady.toml ", "quick false"})
    EXPECT_NE(fp.find(label), std::string::npos) << label << " in\n" << fp;
  const std::string before = counts(out / "runs.csv");
  auto refused = [&](const std::string& expect) {
    std::ostringstream o, e;
    EXPECT_EQ(study_command(t.req, o, e), 2) << e.str();
    EXPECT_NE(e.str().find(expect), std::string::npos) << e.str();
    EXPECT_EQ(counts(out / "runs.csv"), before) << "a refused study wrote its tables";
  };
  // Another scenario file: any change of its bytes (here a comment) is another input.
  const fs::path steady = t.dir / "scenarios" / "steady.toml";
  std::ofstream(steady, std::ios::app) << "# changed\n";
  refused("made by another build of lpesim or from other inputs (");
  refused("'scenario steady.toml ");
  // The same inputs again: it resumes (every case is finished, so nothing runs).
  {
    std::ifstream in(steady);
    std::stringstream s;
    s << in.rdbuf();
    std::string text = s.str();
    text.erase(text.find("# changed\n"));
    std::ofstream(steady) << text;
  }
  ASSERT_EQ(t.run(), 0);
  EXPECT_EQ(counts(out / "runs.csv"), before);
  // --quick sets every case's wall-time limit: not the same study either.
  t.req.quick = true;
  refused("'quick false' against this study's 'quick true'");
  t.req.quick = false;
  // A folder of an older lpesim.
  fs::remove(out / "fingerprint.txt");
  refused("without a fingerprint.txt");
}
