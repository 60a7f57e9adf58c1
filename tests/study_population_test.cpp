// `lpesim study --engines N` (experiments/study_population.hpp) on a short Monte Carlo (0.8 s
// of the start-up, through both ignitions): in-process cases give the per-engine numbers and
// the aggregate of the `lpesim run` process path, byte for byte apart from the wall-time
// columns; engine i is the same whatever N; bad requests are refused with exit code 2; and
// under mpirun (when built with MPI) two ranks gather the local run's files.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <sys/wait.h>

#include "experiments/study.hpp"
#include "tests/csv_rows.hpp"

namespace fs = std::filesystem;
using namespace lpesim::experiments;

namespace {

const std::string kSource = LPESIM_SOURCE_DIR;

struct Mc {
  fs::path dir;
  StudyRequest req;
  explicit Mc(const std::string& name) {
    dir = fs::temp_directory_path() / ("lpesim_population_test_" + name);
    fs::remove_all(dir);
    fs::create_directories(dir / "scenarios");
    std::ofstream(dir / "scenarios" / "mc.toml")
        << "name = \"mc\"\nstart = \"rest\"\nduration_s = 0.8\n"
        << "[monte_carlo]\nengines = 2\nseed = 1\nscatter_percent = 3.0\n";
    std::ofstream(dir / "scenarios" / "nominal.toml") << "name = \"nominal\"\nstart = \"rest\"\nduration_s = 0.02\n";
    req.scenario_dir = (dir / "scenarios").string();
    req.engine_file = kSource + "/model/engines/re400.toml";
    req.lpesim_exe = std::string(LPESIM_BINARY_DIR) + "/lpesim";
    req.engines = 3;
    req.jobs = 2;
    req.progress = false;
    req.plots = false;
    req.solvers = {"nested", "nested+adaptive"};
  }
  int run(const std::string& out, std::string* err_text = nullptr) {
    req.out_dir = (dir / out).string();
    std::ostringstream o, e;
    const int rc = study_command(req, o, e);
    if (err_text) *err_text = e.str();
    return rc;
  }
};

// A CSV's lines without its wall-time columns (and without aggregate rows of wall time).
std::vector<std::string> without_wall(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  std::vector<bool> keep;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] == '#') {
      out.push_back(line);
      continue;
    }
    const std::vector<std::string> f = lpesim::testing::csv_fields(line, true);
    if (keep.empty())
      for (auto& c : f) keep.push_back(c.find("wall") == std::string::npos);
    if (line.find(",wall_time_s,") != std::string::npos) continue;  // aggregate.csv's row of it
    std::string s;
    for (size_t i = 0; i < f.size(); ++i)
      if (i >= keep.size() || keep[i]) s += f[i] + ",";
    out.push_back(s);
  }
  return out;
}

}  // namespace

TEST(Study, EnginesInProcessGiveTheNumbersOfTheProcessPath) {
  Mc mc("same");
  ASSERT_EQ(mc.run("threads"), 0);
  mc.req.cases = "processes";
  ASSERT_EQ(mc.run("processes"), 0);
  for (const char* f : {"runs.csv", "aggregate.csv"}) {
    const auto a = without_wall(mc.dir / "threads" / f), b = without_wall(mc.dir / "processes" / f);
    ASSERT_GT(a.size(), 3u) << f;
    EXPECT_EQ(a, b) << f;
  }
  const auto rows = lpesim::testing::csv_rows(mc.dir / "threads" / "runs.csv");
  ASSERT_EQ(rows.size(), 6u);  // 2 methods x 3 engines
  for (const auto& r : rows) {
    EXPECT_EQ(r.at("converged"), "true") << r.at("solver") << " engine " << r.at("engine_index") << ": " << r.at("failure_reason");
    // Both chambers ignite inside the 0.8 s (the main chamber at about 0.72 s).
    const double t = std::strtod(r.at("t_ignition_p_cc_Pa").c_str(), nullptr);
    EXPECT_GT(t, 0.6);
    EXPECT_LT(t, 0.8);
    EXPECT_FALSE(r.at("end_p_cc_Pa").empty());
  }
  // The scatter reaches the engines: no two engines of a method end at the same p_cc.
  EXPECT_NE(rows[0].at("end_p_cc_Pa"), rows[1].at("end_p_cc_Pa"));
  EXPECT_NE(rows[1].at("end_p_cc_Pa"), rows[2].at("end_p_cc_Pa"));
  // The in-process study writes nothing per engine.
  EXPECT_FALSE(fs::exists(mc.dir / "threads" / "runs"));

  // Engine i is the same in a smaller study, and beyond the scenario's own count (2) too.
  mc.req.cases = "threads";
  mc.req.engines = 2;
  mc.req.solvers = {"nested"};
  ASSERT_EQ(mc.run("two"), 0);
  const auto two = lpesim::testing::csv_rows(mc.dir / "two" / "runs.csv");
  ASSERT_EQ(two.size(), 2u);
  for (size_t i = 0; i < 2; ++i)
    for (const char* k : {"end_p_cc_Pa", "end_omega_rad_s", "t_ignition_p_gg_Pa", "residual_evaluations"})
      EXPECT_EQ(two[i].at(k), rows[i].at(k)) << k;
}

TEST(Study, EnginesRefusesWhatItCannotRun) {
  Mc mc("bad");
  std::string e;
  mc.req.scenarios = {"nominal"};
  EXPECT_EQ(mc.run("o1", &e), 2);
  EXPECT_NE(e.find("not a Monte Carlo scenario"), std::string::npos) << e;
  mc.req.scenarios = {};
  mc.req.solvers = {"nested+adaptive"};
  mc.req.dt_s = 2e-4;
  EXPECT_EQ(mc.run("o2", &e), 2);
  EXPECT_NE(e.find("--dt is the Euler step"), std::string::npos) << e;
  mc.req.dt_s = 0;
  mc.req.solvers = {"nested"};
  mc.req.rtol = "1e-3";
  EXPECT_EQ(mc.run("o3", &e), 2);
  EXPECT_NE(e.find("--rtol"), std::string::npos) << e;
  mc.req.rtol = "";
  mc.req.cases = "fork";
  EXPECT_EQ(mc.run("o4", &e), 2);
  EXPECT_NE(e.find("--cases must be"), std::string::npos) << e;
  mc.req.cases = "threads";
  mc.req.solvers = {"no_such_method"};
  EXPECT_EQ(mc.run("o5", &e), 2);
  EXPECT_NE(e.find("no [[solver]] entry"), std::string::npos) << e;
  // A time grid no engine of the scenario can run on is the study's bad input (it was a
  // failure of every run, exit 1), and nothing is written.
  mc.req.solvers = {"nested"};
  mc.req.dt_s = 1e-20;
  EXPECT_EQ(mc.run("o6", &e), 2);
  EXPECT_NE(e.find("scenario 'mc', nested: dt_s = 1e-20 s"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(mc.dir / "o6"));
  mc.req.dt_s = 0;
  mc.req.solvers = {"nested+adaptive"};
  mc.req.output_interval_s = 1e-30;
  EXPECT_EQ(mc.run("o7", &e), 2);
  EXPECT_NE(e.find("history rows"), std::string::npos) << e;
}

// The program loads its MPI transport (liblpesim_mpi.so, beside it) only for a study under MPI:
// a copy of the program without the module runs everything else, and --mpi then says what is
// missing (exit 2) instead of starting.
TEST(Study, TheMpiModuleIsLoadedOnlyWhenAsked) {
#ifndef LPESIM_MPIEXEC
  GTEST_SKIP() << "built without MPI (LPESIM_MPI=OFF)";
#else
  Mc mc("mpi_module");
  const fs::path lone = mc.dir / "bin";
  fs::create_directories(lone);
  fs::copy_file(std::string(LPESIM_BINARY_DIR) + "/lpesim", lone / "lpesim");
  const std::string exe = (lone / "lpesim").string(), log = (mc.dir / "log.txt").string();
  auto text = [&] {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  ASSERT_EQ(std::system((exe + " solvers > " + log + " 2>&1").c_str()), 0) << text();
  const std::string cmd = exe + " study --engines 1 --solvers nested --mpi --scenario-dir " + mc.req.scenario_dir +
                          " --engine " + mc.req.engine_file + " --quiet --out " + (mc.dir / "out").string() + " > " +
                          log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc)) << cmd;
  EXPECT_EQ(WEXITSTATUS(rc), 2) << text();
  EXPECT_NE(text().find("its MPI transport cannot be loaded"), std::string::npos) << text();
  EXPECT_NE(text().find("liblpesim_mpi.so"), std::string::npos) << text();
#endif
}

TEST(Study, MpirunGathersTheResultsOfTheLocalRun) {
#ifndef LPESIM_MPIEXEC
  GTEST_SKIP() << "built without MPI (LPESIM_MPI=OFF)";
#else
  Mc mc("mpi");
  mc.req.engines = 3;
  mc.req.solvers = {"nested+adaptive"};
  ASSERT_EQ(mc.run("local"), 0);
  const fs::path out = mc.dir / "mpi";
  // Two ranks of one worker each on this machine; as root (CI's container) OpenMPI needs its
  // consent variables.
  const std::string cmd = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " + std::string(LPESIM_MPIEXEC) +
                          " --oversubscribe -n 2 " + LPESIM_BINARY_DIR + "/lpesim study --engines 3 --solvers nested+adaptive" +
                          " --scenario-dir " + mc.req.scenario_dir + " --engine " + mc.req.engine_file +
                          " --jobs 1 --quiet --out " + out.string() + " > " + (mc.dir / "mpi.log").string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream log(mc.dir / "mpi.log");
  std::stringstream ls;
  ls << log.rdbuf();
  ASSERT_EQ(rc, 0) << cmd << "\n" << ls.str();
  EXPECT_NE(ls.str().find("3 engine runs, 3 converged"), std::string::npos) << ls.str();
  EXPECT_NE(std::ifstream(out / "tables.md").good(), false);
  for (const char* f : {"runs.csv", "aggregate.csv"}) {
    const auto a = without_wall(mc.dir / "local" / f), b = without_wall(out / f);
    ASSERT_GT(a.size(), 3u) << f;
    EXPECT_EQ(a, b) << f;
  }
  std::ifstream t(out / "tables.md");
  std::stringstream ts;
  ts << t.rdbuf();
  EXPECT_NE(ts.str().find("2 MPI ranks"), std::string::npos) << ts.str();
#endif
}
