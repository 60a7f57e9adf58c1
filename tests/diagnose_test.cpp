// lpesim diagnose at the nominal start-up's hard step (t = 1 ms): what it reports is what an
// independent evaluation of the same system gives; the formulation options ([engine]
// smoothing_scale, scaling) keep the reference model bit for bit at their defaults, keep the
// prepared residuals bit for bit the templated ones at other values, are validated and echoed,
// and reach the model from a scenario's [engine] table.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "experiments/diagnose.hpp"
#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/scenario.hpp"
#include "model/engine_input.hpp"
#include "model/engine_loader.hpp"
#include "tests/engine_fixture.hpp"

using namespace lpesim;
using lpesim::testing::reference_model;
using lpesim::testing::source_path;

namespace {

std::string reference_text() {
  std::ifstream in(source_path("model/engines/re400.toml"));
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string test_dir() {
  const auto d = std::filesystem::temp_directory_path() / "lpesim-diagnose-test";
  std::filesystem::create_directories(d);
  return d.string();
}

// The reference engine with `engine_lines` added to its [engine] table (the table path made absolute).
std::string engine_variant(const std::string& name, const std::string& engine_lines) {
  std::string t = reference_text();
  const std::string key = "combustion_table = \"../data/rp1_irfna.csv\"";
  const auto pos = t.find(key);
  EXPECT_NE(pos, std::string::npos);
  t.replace(pos, key.size(),
            "combustion_table = \"" + source_path("model/data/rp1_irfna.csv") + "\"\n" + engine_lines);
  const std::string p = test_dir() + "/" + name + ".toml";
  std::ofstream(p) << t;
  return p;
}

int line_of(const std::string& path, const std::string& needle) {
  std::ifstream in(path);
  std::string l;
  for (int n = 1; std::getline(in, l); ++n)
    if (l.find(needle) != std::string::npos) return n;
  return -1;
}

std::string load_error(const std::string& path) {
  try {
    model::load_engine(path);
  } catch (const model::InputError& e) {
    return e.what();
  }
  return "";
}

const experiments::Diagnosis& nominal_diagnosis() {
  static const experiments::Diagnosis d = [] {
    experiments::DiagnoseOptions o;
    o.t_s = 1e-3;
    o.backends = {"newton", "newton line_search=none"};
    o.trace = false;
    return experiments::diagnose_step(reference_model(), o);
  }();
  return d;
}

double max_abs(const std::vector<double>& v) {
  double a = 0;
  for (double x : v) a = std::max(a, std::abs(x));
  return a;
}

}  // namespace

TEST(Diagnose, TheGuessIsTheEulerLoopsExtrapolation) {
  const auto& d = nominal_diagnosis();
  EXPECT_EQ(d.step, 10);
  ASSERT_EQ(d.x_prev1.size(), d.x_guess.size());
  ASSERT_EQ(d.x_prev2.size(), d.x_guess.size());
  for (size_t i = 0; i < d.x_guess.size(); ++i) {
    const double g = 2.0 * d.x_prev1[i] - d.x_prev2[i];
    EXPECT_EQ(std::memcmp(&g, &d.x_guess[i], sizeof g), 0) << reference_model().unknowns()[i].name;
  }
  EXPECT_LE(d.root_r_max, 1e-12);
  // newton's own previous solutions give the same guess (to its tolerance).
  EXPECT_GE(d.guess_check_dz, 0.0);
  EXPECT_LE(d.guess_check_dz, 1e-7);
}

// The first full step's growth of 0.5|r|^2, recomputed here from the system: J at the guess from
// its sparse pattern, the step in scaled unknowns by a dense LU, the residual at guess + step.
TEST(Diagnose, ReportsTheFirstFullStepsResidualGrowthItMeasured) {
  const auto& m = reference_model();
  const auto& d = nominal_diagnosis();
  ASSERT_GE(d.iterations.size(), 3u);
  experiments::EngineStepSystem sys(m);
  std::vector<double> y = d.y, delayed = d.delayed;
  model::Mode mode = d.mode;
  sys.set_step(y.data(), d.t_s, &mode, delayed.data());
  const int n = sys.size();
  const auto& s = sys.variable_scales();
  const auto& sp = sys.sparsity();
  std::vector<double> x = d.x_guess, r0(n), vals(sp.nnz());
  sys.residual(x.data(), r0.data());
  sys.jacobian(x.data(), vals.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int k = sp.row_ptr[i]; k < sp.row_ptr[i + 1]; ++k) J(i, sp.col[k]) += vals[k] * s[sp.col[k]];
  const Eigen::VectorXd dz = J.fullPivLu().solve(-Eigen::Map<Eigen::VectorXd>(r0.data(), n));
  std::vector<double> x1(n), r1(n);
  for (int j = 0; j < n; ++j) x1[j] = x[j] + dz[j] * s[j];
  sys.residual(x1.data(), r1.data());
  double f0 = 0, f1 = 0;
  for (int i = 0; i < n; ++i) f0 += 0.5 * r0[i] * r0[i], f1 += 0.5 * r1[i] * r1[i];
  EXPECT_NEAR(d.iterations[0].merit, f0, 1e-12 * f0);
  EXPECT_NEAR(d.iterations[0].r_max, max_abs(r0), 1e-12 * max_abs(r0));
  EXPECT_NEAR(d.first_step_growth, f1 / f0, 1e-6 * (f1 / f0));
  EXPECT_NEAR(d.iterations[1].r_max, max_abs(r1), 1e-6 * max_abs(r1));
  EXPECT_NEAR(d.iterations[0].dz_max, dz.cwiseAbs().maxCoeff(), 1e-6 * dz.cwiseAbs().maxCoeff());
  // The merit line's lambda = 1 point is the full step.
  ASSERT_FALSE(d.merit_line.empty());
  EXPECT_EQ(d.merit_line[0].it, 0);
  EXPECT_EQ(d.merit_line[0].lambda, 1.0);
  EXPECT_NEAR(d.merit_line[0].merit, f1, 1e-6 * f1);
}

TEST(Diagnose, ConditionNumbersAreFiniteAndAboveOne) {
  const auto& d = nominal_diagnosis();
  int with_step = 0;
  for (const auto& it : d.iterations) {
    if (!it.has_step) continue;
    ++with_step;
    EXPECT_TRUE(std::isfinite(it.cond)) << "iteration " << it.it;
    EXPECT_GT(it.cond, 1.0) << "iteration " << it.it;
    EXPECT_GE(it.sigma_max, it.sigma_min);
    ASSERT_EQ(it.smallest.size(), 3u);
    EXPECT_EQ(it.smallest[0].sigma, it.sigma_min);
  }
  EXPECT_GE(with_step, 2);
}

// What it found (results/study/mechanism.md): the guess lies on the flat side of the starter
// work's smooth_max, the first full step corrects the starter pressure only, the second jumps the
// work from 0 to 250 J/kg and the spouting velocity, velocity ratio and efficiency overshoot;
// full steps converge, the damped newton does not.
TEST(Diagnose, FindsTheStarterWorkJumpAtTheNominalHardStep) {
  const auto& m = reference_model();
  const auto& d = nominal_diagnosis();
  ASSERT_FALSE(d.stages.empty());
  const auto& st = d.stages[0];
  EXPECT_EQ(st.name, "turbine.starter");
  EXPECT_LT(st.arg[0], -st.width);     // the guess: flat side
  EXPECT_EQ(st.dwork_dp[0], 0.0);      // so the work does not see the pressure there
  EXPECT_NE(st.dwork_dp[2], 0.0);      // it does at the root
  const int W = m.find_unknown("turbine.starter.work_J_kg"), C = m.find_unknown("turbine.starter.spouting_velocity_m_s");
  EXPECT_NEAR(d.x_root[W], 250.0, 1e-6);
  EXPECT_GT(d.iterations[2].r_max / d.iterations[1].r_max, 1e4);  // the second full step
  size_t c = 0;
  while (c < d.watch_vars.size() && d.watch_vars[c] != C) ++c;
  ASSERT_LT(c, d.watch_vars.size());
  EXPECT_GT(d.iterations[2].watch[c], 4.0 * d.x_root[C]);
  EXPECT_TRUE(d.newton_converged);
  EXPECT_LE(d.newton_iterations, 12);
  EXPECT_LE(d.newton_dist_root, 1e-8);
  ASSERT_EQ(d.backends.size(), 2u);
  EXPECT_FALSE(d.backends[0].converged) << d.backends[0].reason;  // newton, natural damping
  EXPECT_TRUE(d.backends[1].converged) << d.backends[1].reason;   // newton, full steps
}

TEST(Diagnose, CommandWritesItsFilesAndRejectsBadArguments) {
  std::ostringstream out, err;
  const std::string engine = source_path("model/engines/re400.toml"), dir = test_dir() + "/cmd";
  EXPECT_EQ(experiments::diagnose_command({engine, "--t", "1e-3"}, out, err), 2);  // no --out
  EXPECT_NE(err.str().find("--out"), std::string::npos) << err.str();
  EXPECT_EQ(experiments::diagnose_command({engine, "--t", "-1", "--out", dir}, out, err), 2);
  EXPECT_EQ(experiments::diagnose_command({engine, "--t", "1e-3", "--guess", "cold", "--out", dir}, out, err), 2);
  EXPECT_EQ(experiments::diagnose_command({engine, "--t", "1.05e-4", "--out", dir}, out, err), 2);  // not a step
  std::ostringstream far;  // more steps than the loop counts: said so, not "not a multiple" (lround overflowed)
  EXPECT_EQ(experiments::diagnose_command({engine, "--t", "1e30", "--out", dir}, out, far), 2);
  EXPECT_NE(far.str().find("1e+34 steps of dt"), std::string::npos) << far.str();
  EXPECT_EQ(experiments::diagnose_command({engine, "--t", "1e-3", "--bogus", "--out", dir}, out, err), 2);
  EXPECT_EQ(experiments::diagnose_command({"/nonexistent.toml", "--t", "1e-3", "--out", dir}, out, err), 2);
  EXPECT_EQ(experiments::diagnose_command({engine, "--t", "2e-4", "--guess", "previous", "--out", dir}, out, err), 0)
      << err.str();
  for (const char* f : {"iterations.csv", "merit_line.csv", "backends.csv", "trace.csv", "diagnosis.md"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
}

// Explicit defaults are the reference model, bit for bit: every residual along the start-up and
// off the solution, and the first 0.1 s of the nested start-up.
TEST(FormulationResidual, DefaultOptionsReproduceTheReferenceBitForBit) {
  const auto& ref = reference_model();
  auto m = model::load_engine(engine_variant("defaults", "smoothing_scale = 1.0\nscaling = \"design\""));
  ASSERT_EQ(m->n_unknowns(), ref.n_unknowns());
  for (int j = 0; j < ref.n_unknowns(); ++j) EXPECT_EQ(m->unknowns()[j].scale, ref.unknowns()[j].scale);
  for (int i = 0; i < ref.n_unknowns(); ++i) EXPECT_EQ(m->equations()[i].scale, ref.equations()[i].scale);
  experiments::RunConfig cfg;
  cfg.t_end_s = 0.1;
  int bad = 0, checked = 0;
  cfg.observer = [&](long k, double t, const double* yp, const double* xp, const model::Mode& mode) {
    if (k % 50 != 0) return true;
    std::vector<double> y(yp, yp + ref.n_states()), x(xp, xp + ref.n_unknowns()), delayed(ref.delay_sources().size(), 0.0);
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1)
        for (int i = 0; i < ref.n_unknowns(); ++i) x[i] += 1.5 * ref.unknowns()[i].scale * std::sin(0.7 * i + k);
      model::Context c{&mode, t, delayed.data()};
      std::vector<double> a(ref.n_unknowns()), b(ref.n_unknowns());
      ref.residuals(x.data(), y.data(), c, a.data());
      m->residuals(x.data(), y.data(), c, b.data());
      for (int i = 0; i < ref.n_unknowns(); ++i) {
        const double r2 = m->reference_residual(i, x.data(), y.data(), c);
        bad += std::memcmp(&a[i], &b[i], sizeof(double)) != 0 || std::memcmp(&a[i], &r2, sizeof(double)) != 0;
      }
      ++checked;
    }
    return true;
  };
  experiments::History h1, h2;
  auto s1 = experiments::run_euler(ref, cfg, h1);
  cfg.observer = nullptr;
  auto s2 = experiments::run_euler(*m, cfg, h2);
  ASSERT_FALSE(s1.failed);
  ASSERT_FALSE(s2.failed);
  EXPECT_GT(checked, 20);
  EXPECT_EQ(bad, 0);
  ASSERT_EQ(h1.data.size(), h2.data.size());
  EXPECT_EQ(std::memcmp(h1.data.data(), h2.data.data(), h1.data.size() * sizeof(double)), 0);
}

// With the options set, the prepared residuals (and single residuals) still compute bit for bit
// what the templated residual computes.
TEST(FormulationResidual, PreparedOpsMatchTheTemplatedResidualWithTheOptionsSet) {
  for (const char* lines : {"smoothing_scale = 10.0", "smoothing_scale = 100.0", "scaling = \"startup\"",
                            "smoothing_scale = 0.3\nscaling = \"startup\""}) {
    auto m = model::load_engine(engine_variant("ops", lines));
    experiments::RunConfig cfg;
    cfg.t_end_s = 0.05;
    int bad = 0, checked = 0;
    std::string what;
    cfg.observer = [&](long k, double t, const double* yp, const double* xp, const model::Mode& mode) {
      if (k % 25 != 0) return true;
      std::vector<double> y(yp, yp + m->n_states()), x(xp, xp + m->n_unknowns()), delayed(m->delay_sources().size());
      for (size_t q = 0; q < delayed.size(); ++q) delayed[q] = x[m->delay_sources()[q].var];
      for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1)
          for (int i = 0; i < m->n_unknowns(); ++i) x[i] += 1.5 * m->unknowns()[i].scale * std::sin(0.3 * i + k);
        model::Context c{&mode, t, delayed.data()};
        std::vector<double> r(m->n_unknowns());
        m->residuals(x.data(), y.data(), c, r.data());
        for (int i = 0; i < m->n_unknowns(); ++i) {
          const double ref = m->reference_residual(i, x.data(), y.data(), c), one = m->residual(i, x.data(), y.data(), c);
          if (std::memcmp(&ref, &r[i], sizeof ref) != 0 || std::memcmp(&ref, &one, sizeof ref) != 0) {
            if (!bad) what = m->equation_names()[i];
            ++bad;
          }
        }
        ++checked;
      }
      return true;
    };
    experiments::History h;
    auto s = experiments::run_euler(*m, cfg, h);
    ASSERT_FALSE(s.failed) << lines << ": " << s.failure_reason;
    EXPECT_GT(checked, 10) << lines;
    EXPECT_EQ(bad, 0) << lines << ": first " << what;
  }
}

// Start-up scaling changes what is typical, not the equations: each residual times its scale is
// the design-scaled one times its scale, every new scale is at most the design one, and the
// widths of the model's smooth joins do not move with it.
TEST(FormulationResidual, StartupScalingRescalesOnly) {
  const auto& ref = reference_model();
  auto m = model::load_engine(engine_variant("startup", "scaling = \"startup\""));
  int smaller = 0;
  for (int j = 0; j < ref.n_unknowns(); ++j) {
    EXPECT_LE(m->unknowns()[j].scale, ref.unknowns()[j].scale) << ref.unknowns()[j].name;
    EXPECT_GE(m->unknowns()[j].scale, 0.01 * ref.unknowns()[j].scale * (1 - 1e-15)) << ref.unknowns()[j].name;
    smaller += m->unknowns()[j].scale < ref.unknowns()[j].scale;
  }
  EXPECT_GT(smaller, ref.n_unknowns() / 3);
  EXPECT_EQ(m->unknowns()[m->find_unknown("starter.p_Pa")].scale, ref.spec().p_amb_Pa);
  EXPECT_EQ(m->unknowns()[m->find_unknown("turbine.starter.work_J_kg")].scale, 1e4);
  for (auto [y, x, t] : {std::tuple{ref.design_states(), ref.design_unknowns(), ref.design_time()},
                         std::tuple{ref.initial_states(), ref.initial_unknowns(), 0.0}}) {
    for (int i = 0; i < ref.n_unknowns(); ++i) x[i] += 0.3 * ref.unknowns()[i].scale * std::cos(1.3 * i);
    model::Mode mode = ref.mode_from_states(y.data());
    std::vector<double> delayed(ref.delay_sources().size(), 0.0), a(ref.n_unknowns()), b(ref.n_unknowns());
    model::Context c{&mode, t, delayed.data()};
    ref.residuals(x.data(), y.data(), c, a.data());
    m->residuals(x.data(), y.data(), c, b.data());
    for (int i = 0; i < ref.n_unknowns(); ++i) {
      const double ua = a[i] * ref.equations()[i].scale, ub = b[i] * m->equations()[i].scale;
      if (std::isnan(ua)) {  // off the solution some laws are undefined (a negative pressure): in both
        EXPECT_TRUE(std::isnan(ub)) << ref.equation_names()[i];
        continue;
      }
      EXPECT_NEAR(ub, ua, 1e-12 * std::max(std::abs(ua), ref.equations()[i].scale)) << ref.equation_names()[i];
    }
  }
}

TEST(FormulationInput, BadValuesNameFileLineAndKey) {
  struct Case {
    const char *lines, *needle, *key, *words;
  };
  for (const Case& k : {Case{"smoothing_scale = 0.0", "smoothing_scale", "engine.smoothing_scale", "outside"},
                        Case{"smoothing_scale = 1e4", "smoothing_scale", "engine.smoothing_scale", "outside"},
                        Case{"smoothing_scale = \"wide\"", "smoothing_scale", "engine.smoothing_scale", "expected a number"},
                        Case{"scaling = \"typical\"", "scaling", "engine.scaling", "'design' or 'startup'"},
                        Case{"scaling = 3", "scaling", "engine.scaling", "expected a string"},
                        Case{"smoothing_scal = 2.0", "smoothing_scal", "engine.smoothing_scal", "did you mean 'smoothing_scale'"}}) {
    const std::string p = engine_variant("bad", k.lines);
    const std::string e = load_error(p);
    EXPECT_NE(e.find(p + ":" + std::to_string(line_of(p, k.needle)) + ": key '" + k.key + "'"), std::string::npos)
        << k.lines << " -> " << e;
    EXPECT_NE(e.find(k.words), std::string::npos) << k.lines << " -> " << e;
  }
}

TEST(FormulationInput, TheOptionsAreEchoedAndReadBack) {
  auto m = model::load_engine(engine_variant("echo_src", "smoothing_scale = 12.5\nscaling = \"startup\""));
  EXPECT_EQ(m->spec().smoothing_scale, 12.5);
  EXPECT_EQ(m->spec().scaling, "startup");
  const std::string echo = model::echo_engine(m->spec());
  EXPECT_NE(echo.find("smoothing_scale = 12.5"), std::string::npos) << echo.substr(0, 600);
  EXPECT_NE(echo.find("scaling = 'startup'"), std::string::npos) << echo.substr(0, 600);
  const std::string p = test_dir() + "/echo.toml";
  std::ofstream(p) << echo;
  auto back = model::load_engine(p);
  EXPECT_EQ(back->spec().smoothing_scale, 12.5);
  EXPECT_EQ(back->spec().scaling, "startup");
  for (int j = 0; j < m->n_unknowns(); ++j)
    EXPECT_EQ(back->unknowns()[j].scale, m->unknowns()[j].scale) << m->unknowns()[j].name;
  for (int i = 0; i < m->n_unknowns(); ++i)
    EXPECT_EQ(back->equations()[i].scale, m->equations()[i].scale) << m->equation_names()[i];
  // The reference's echo carries the defaults, and reads back to the same scales.
  const auto& ref = reference_model();
  const std::string ref_echo = model::echo_engine(ref.spec());
  EXPECT_NE(ref_echo.find("smoothing_scale = 1.0"), std::string::npos);
  EXPECT_NE(ref_echo.find("scaling = 'design'"), std::string::npos);
  std::ofstream(p) << ref_echo;
  auto ref_back = model::load_engine(p);
  for (int j = 0; j < ref.n_unknowns(); ++j)
    EXPECT_EQ(ref_back->unknowns()[j].scale, ref.unknowns()[j].scale) << ref.unknowns()[j].name;
}

TEST(FormulationInput, ScenarioEngineTablePatchesTheSpecAndIsValidated) {
  const std::string engine = source_path("model/engines/re400.toml");
  for (const char* f : {"nominal_smooth10", "nominal_startup_scaling"}) {
    auto sc = experiments::read_scenario(source_path(std::string("experiments/scenarios/") + f + ".toml"));
    EXPECT_FALSE(sc.quick) << f;
    auto run = experiments::prepare_scenario_run(engine, sc, 0);
    if (std::string(f) == "nominal_smooth10") {
      EXPECT_EQ(run.model->spec().smoothing_scale, 10.0);
      EXPECT_EQ(run.model->spec().scaling, "design");
    } else {
      EXPECT_EQ(run.model->spec().smoothing_scale, 1.0);
      EXPECT_EQ(run.model->spec().scaling, "startup");
    }
  }
  // A scenario without [engine] leaves the engine's options alone.
  auto nominal = experiments::prepare_scenario_run(engine, experiments::read_scenario(source_path("experiments/scenarios/nominal.toml")), 0);
  EXPECT_EQ(nominal.model->spec().smoothing_scale, 1.0);
  EXPECT_EQ(nominal.model->spec().scaling, "design");
  for (const char* body : {"[engine]\nsmoothing_scale = -2.0\n", "[engine]\nscaling = \"cold\"\n", "[engine]\nwidth = 2.0\n",
                           "engine = 3\n"}) {
    const std::string p = test_dir() + "/scenario_bad.toml";
    std::ofstream(p) << "name = \"bad\"\n" << body;
    std::string e;
    try {
      experiments::read_scenario(p);
    } catch (const model::InputError& x) {
      e = x.what();
    }
    EXPECT_NE(e.find(p + ":"), std::string::npos) << body << " -> " << e;
    EXPECT_NE(e.find("key 'engine"), std::string::npos) << body << " -> " << e;
  }
}
