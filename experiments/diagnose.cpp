#include "experiments/diagnose.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>

#include "experiments/delay_table.hpp"
#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/history.hpp"
#include "experiments/study_rows.hpp"
#include "experiments/time_grid.hpp"
#include "model/engine_input.hpp"
#include "model/engine_loader.hpp"
#include "solvers/registry.hpp"

namespace lpesim::experiments {

using model::InputError;

namespace {

constexpr double kArmijo = 1e-4;  // the newton back end's default sufficient-decrease constant

struct Captured {
  bool reached = false;
  std::vector<double> xm1, xm2, y, x, delayed;
  model::Mode mode;
  long last_change = 0;
};

// Runs `solver` in the Euler loop up to step k and keeps what the step's guess is made of.
// Returns false if the run ended before step k.
bool capture(const model::EngineModel& m, const std::string& solver, double dt, long k, Captured& c) {
  RunConfig cfg;
  cfg.solver = solver;
  cfg.dt_s = dt;
  cfg.t_end_s = k * dt;
  cfg.output_interval_s = std::max(dt, cfg.t_end_s);
  cfg.progress = false;
  const int n = m.n_unknowns(), ns = m.n_states();
  DelayTable delays(m.delay_sources());
  model::Mode prev;
  cfg.observer = [&](long j, double t, const double* y, const double* x, const model::Mode& mode) {
    if (j == 0 || !(mode == prev)) c.last_change = j;  // as the Euler loop's update_mode
    prev = mode;
    if (j == k) {
      c.reached = true;
      c.y.assign(y, y + ns);
      c.x.assign(x, x + n);
      c.mode = mode;
      const double* dv = delays.values_at(t);
      c.delayed.assign(dv, dv + m.delay_sources().size());
      return false;
    }
    c.xm2 = c.xm1;
    c.xm1.assign(x, x + n);
    delays.record(t, x);  // as the Euler loop does after the observer
    return true;
  };
  History h;
  run_euler(m, cfg, h);
  return c.reached;
}

// The Euler loop's guess at step k (euler_run.cpp), from the previous solutions.
std::vector<double> form_guess(const model::EngineModel& m, const Captured& c, long k, bool extrapolate,
                               std::string* rule) {
  if (k == 0) {
    if (rule) *rule = "the model's rest guess (step 0)";
    return m.initial_unknowns();
  }
  if (extrapolate && k >= c.last_change + 2) {
    std::vector<double> g(c.xm1.size());
    for (size_t i = 0; i < g.size(); ++i) g[i] = 2.0 * c.xm1[i] - c.xm2[i];  // as euler_run.cpp writes it
    if (rule) *rule = "extrapolate: 2 x_{k-1} - x_{k-2} (last mode change at step " + std::to_string(c.last_change) + ")";
    return g;
  }
  if (rule)
    *rule = extrapolate ? "previous x_{k-1}: within two steps of the mode change at step " + std::to_string(c.last_change) +
                              " the Euler loop does not extrapolate"
                        : "previous x_{k-1} (requested)";
  return c.xm1;
}

double max_abs(const Eigen::VectorXd& v, int* where) {
  Eigen::Index i = 0;
  const double a = v.size() ? v.cwiseAbs().maxCoeff(&i) : 0.0;
  if (where) *where = static_cast<int>(i);
  return a;
}

// The argument of a stage's adiabatic-work smooth_max, as gas::adiabatic_work writes it.
double work_argument(double k, double R, double T, double p, double p_exit) {
  return k / (k - 1.0) * R * T * (1.0 - std::pow(p_exit / p, (k - 1.0) / k));
}

std::string g(double v, int prec = 6) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", prec, v);
  return buf;
}

}  // namespace

Diagnosis diagnose_step(const model::EngineModel& m, const DiagnoseOptions& o) {
  if (o.guess != "extrapolate" && o.guess != "previous")
    throw InputError("--guess must be 'extrapolate' or 'previous', got '" + o.guess + "'");
  const double dt = o.dt_s > 0 ? o.dt_s : m.spec().simulation.dt_s;
  if (!(o.t_s >= 0) || !std::isfinite(o.t_s)) throw InputError("--t must be a time >= 0 s");
  if (!(o.t_s / dt <= kMaxGridSteps))
    throw InputError("--t " + g(o.t_s, 10) + " s is " + g(o.t_s / dt, 3) + " steps of dt = " + g(dt, 10) +
                     " s; the Euler loop takes at most " + g(kMaxGridSteps, 10));
  const long k = std::lround(o.t_s / dt);
  if (std::abs(k * dt - o.t_s) > 1e-6 * dt)
    throw InputError("--t " + g(o.t_s, 10) + " s is not a multiple of the step dt = " + g(dt, 10) + " s");
  const int n = m.n_unknowns();
  Diagnosis d;
  d.step = k;
  d.t_s = k * dt;
  d.dt_s = dt;

  Captured c;
  if (!capture(m, "nested", dt, k, c))
    throw InputError("nested did not reach step " + std::to_string(k) + " (t = " + g(d.t_s) + " s): nothing to diagnose");
  d.y = c.y;
  d.delayed = c.delayed;
  d.mode = c.mode;
  d.x_prev1 = c.xm1;
  d.x_prev2 = c.xm2;
  d.x_root = c.x;
  d.last_mode_change = static_cast<int>(c.last_change);
  d.x_guess = form_guess(m, c, k, o.guess == "extrapolate", &d.guess_rule);

  EngineStepSystem sys(m);
  sys.set_step(d.y.data(), d.t_s, &d.mode, d.delayed.data());
  const std::vector<double>& s = sys.variable_scales();
  const auto& sp = sys.sparsity();
  std::vector<double> xb(n), vals(sp.nnz());
  auto to_z = [&](const std::vector<double>& x) {
    Eigen::VectorXd z(n);
    for (int j = 0; j < n; ++j) z[j] = x[j] / s[j];
    return z;
  };
  auto residual = [&](const Eigen::VectorXd& z) {
    for (int j = 0; j < n; ++j) xb[j] = z[j] * s[j];
    Eigen::VectorXd r(n);
    sys.residual(xb.data(), r.data());
    return r;
  };
  auto jacobian = [&](const Eigen::VectorXd& z) {
    for (int j = 0; j < n; ++j) xb[j] = z[j] * s[j];
    sys.jacobian(xb.data(), vals.data());
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i)
      for (int p = sp.row_ptr[i]; p < sp.row_ptr[i + 1]; ++p) J(i, sp.col[p]) += vals[p] * s[sp.col[p]];
    return J;
  };
  const Eigen::VectorXd zroot = to_z(d.x_root), z0 = to_z(d.x_guess);
  d.root_r_max = max_abs(residual(zroot), nullptr);

  // Check: the guess formed from newton's own solutions (its run fails at the diagnosed step
  // at the earliest, so it reaches k - 1 if the step is where it fails).
  if (k >= 1) {
    Captured cn;
    if (capture(m, "newton", dt, k - 1, cn)) {
      // cn holds newton's x_{k-1} as its "x" and x_{k-2} as its xm1.
      Captured as;
      as.xm1 = cn.x;
      as.xm2 = cn.xm1;
      as.last_change = c.last_change;
      const std::vector<double> gn = form_guess(m, as, k, o.guess == "extrapolate", nullptr);
      double w = 0;
      for (int j = 0; j < n; ++j) w = std::max(w, std::abs(gn[j] - d.x_guess[j]) / s[j]);
      d.guess_check_dz = w;
    }
  }

  // Watched unknowns: the turbine stages and what drives them.
  std::vector<std::string> stage_names{"turbine.starter"};
  for (const std::string& g : m.spec().turbine.gas_generators) stage_names.push_back("turbine." + g);
  for (const std::string& st : stage_names)
    for (const char* q : {"work_J_kg", "spouting_velocity_m_s", "velocity_ratio", "eta", "power_W", "torque_N_m"})
      d.watch_names.push_back(st + "." + q);
  for (const char* q : {"starter.p_Pa", "starter.mdot_kg_s", "turbine.u_m_s", "turbine.power_W", "shaft.torque_net_N_m"})
    d.watch_names.push_back(q);
  {
    std::vector<std::string> kept;
    for (auto& nm : d.watch_names)
      if (int v = m.find_unknown(nm); v >= 0) {
        kept.push_back(nm);
        d.watch_vars.push_back(v);
      }
    d.watch_names = kept;
  }
  auto watch_at = [&](const Eigen::VectorXd& z) {
    std::vector<double> w;
    for (int v : d.watch_vars) w.push_back(z[v] * s[v]);
    return w;
  };

  // The stages' work equations.
  const auto& eqn = m.equation_names();
  const double p4 = m.spec().turbine.exit_pressure_Pa;
  for (const std::string& st : stage_names) {
    Diagnosis::Stage S;
    S.name = st;
    for (int i = 0; i < n; ++i)
      if (eqn[i].rfind(st + ":", 0) == 0 && eqn[i].find("adiabatic work") != std::string::npos) S.work_eq = i;
    if (S.work_eq < 0) continue;
    S.p_var = st == "turbine.starter" ? m.find_unknown("starter.p_Pa") : -1;
    S.width = 1e3 * m.spec().smoothing_scale;
    d.stages.push_back(S);
  }
  // The first gas generator's stage (the reference engine has one; none without a turbine).
  const auto& ggs = m.spec().turbine.gas_generators;
  const std::string gg = ggs.empty() ? std::string() : ggs.front();
  const int gk = m.find_unknown(gg + ".gamma"), gR = m.find_unknown(gg + ".R_J_kgK"), gT = m.find_unknown(gg + ".T_K");
  const int gp = m.find_state(gg + ".p_Pa");
  auto stage_at = [&](const Eigen::VectorXd& z, const Eigen::MatrixXd& J, int slot) {
    for (auto& S : d.stages) {
      if (S.p_var >= 0) {
        const auto& st = m.spec().starter;
        S.arg[slot] = work_argument(st.gamma, st.R_J_kgK, st.T_K, z[S.p_var] * s[S.p_var], p4);
        S.dwork_dp[slot] = J(S.work_eq, S.p_var);
      } else if (gk >= 0 && gR >= 0 && gT >= 0 && gp >= 0) {
        S.arg[slot] = work_argument(z[gk] * s[gk], z[gR] * s[gR], z[gT] * s[gT], d.y[gp], p4);
        S.dwork_dp[slot] = -1;
      }
    }
  };

  // The instrumented Newton iteration, full steps.
  Eigen::VectorXd z = z0;
  // Iterations 0 and 1: start, direction, factorisation, merit (for the merit lines).
  Eigen::VectorXd zs[2], ds[2];
  Eigen::PartialPivLU<Eigen::MatrixXd> lus[2];
  double fs[2] = {0, 0};
  int lines = 0;
  for (int it = 0;; ++it) {
    DiagnoseIteration R;
    R.it = it;
    const Eigen::VectorXd r = residual(z);
    R.r_max = max_abs(r, &R.r_max_eq);
    R.r_2 = r.norm();
    R.merit = 0.5 * r.squaredNorm();
    std::vector<int> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    std::partial_sort(idx.begin(), idx.begin() + std::min(3, n), idx.end(),
                      [&](int a, int b) { return std::abs(r[a]) > std::abs(r[b]); });
    for (int q = 0; q < std::min(3, n); ++q) {
      R.top_eq[q] = idx[q];
      R.top_r[q] = r[idx[q]];
    }
    R.dist_root = max_abs(z - zroot, &R.dist_root_var);
    R.watch = watch_at(z);
    const bool done = std::isfinite(R.r_max) && R.r_max <= o.tolerance;
    const bool give_up = !std::isfinite(R.r_max) || it >= o.max_iterations;
    if (done || give_up) {
      d.newton_converged = done;
      d.newton_iterations = it;
      d.newton_dist_root = R.dist_root;
      d.iterations.push_back(R);
      if (it == 1) stage_at(z, jacobian(z), 1);
      break;
    }
    const Eigen::MatrixXd J = jacobian(z);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();
    R.sigma_max = sv[0];
    R.sigma_min = sv[n - 1];
    R.cond = R.sigma_min > 0 ? R.sigma_max / R.sigma_min : INFINITY;
    R.smin_right_comp = svd.matrixV().col(n - 1).cwiseAbs().maxCoeff(&idx[0]);
    R.smin_right_var = idx[0];
    R.smin_left_comp = svd.matrixU().col(n - 1).cwiseAbs().maxCoeff(&idx[1]);
    R.smin_left_eq = idx[1];
    for (int q = 0; q < std::min(3, n); ++q) {
      DiagnoseIteration::Triplet t;
      t.sigma = sv[n - 1 - q];
      auto top3 = [&](const Eigen::VectorXd& v, std::vector<std::pair<int, double>>& out) {
        std::vector<int> ix(n);
        std::iota(ix.begin(), ix.end(), 0);
        std::partial_sort(ix.begin(), ix.begin() + 3, ix.end(), [&](int a, int b) { return std::abs(v[a]) > std::abs(v[b]); });
        for (int h = 0; h < 3; ++h) out.push_back({ix[h], v[ix[h]]});
      };
      top3(svd.matrixV().col(n - 1 - q), t.right);
      top3(svd.matrixU().col(n - 1 - q), t.left);
      R.smallest.push_back(t);
    }
    Eigen::PartialPivLU<Eigen::MatrixXd> lu(J);
    const Eigen::VectorXd dz = -lu.solve(r);
    R.has_step = true;
    R.dz_max = max_abs(dz, &R.dz_max_var);
    if (it < 2) {
      zs[it] = z;
      ds[it] = dz;
      lus[it] = lu;
      fs[it] = R.merit;
      lines = it + 1;
      stage_at(z, J, it);
    }
    d.iterations.push_back(R);
    z += dz;
  }
  if (d.iterations.size() > 1) d.first_step_growth = d.iterations[1].merit / d.iterations[0].merit;
  stage_at(zroot, jacobian(zroot), 2);

  // What a backtracking search sees along the first two Newton directions.
  for (int it = 0; it < lines; ++it) {
    const Eigen::VectorXd& d0 = ds[it];
    const double nd = d0.norm();
    for (int j = 0; j <= 20; ++j) {
      MeritPoint p;
      p.it = it;
      p.lambda = std::ldexp(1.0, -j);
      const Eigen::VectorXd rt = residual(zs[it] + p.lambda * d0);
      p.merit = 0.5 * rt.squaredNorm();
      p.r_max = max_abs(rt, &p.r_max_eq);
      p.armijo_ok = p.merit <= (1.0 - 2.0 * kArmijo * p.lambda) * fs[it];
      const Eigen::VectorXd dbar = -lus[it].solve(rt);
      p.theta = dbar.norm() / nd;
      p.natural_ok = p.theta <= 1.0 - 0.25 * p.lambda;
      p.mu = std::min(1.0, 0.5 * nd * p.lambda * p.lambda / (dbar - (1.0 - p.lambda) * d0).norm());
      d.merit_line.push_back(p);
    }
  }

  // The guess's worst unknowns.
  {
    std::vector<int> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    const Eigen::VectorXd dz = z0 - zroot;
    std::partial_sort(idx.begin(), idx.begin() + std::min(5, n), idx.end(),
                      [&](int a, int b) { return std::abs(dz[a]) > std::abs(dz[b]); });
    for (int q = 0; q < std::min(5, n); ++q) d.worst_guess.push_back({idx[q], dz[idx[q]], d.x_guess[idx[q]], d.x_root[idx[q]]});
  }

  // The back ends from the same guess, on the same system.
  for (const std::string& spec : o.backends) {
    BackendTrial T;
    T.spec = spec;
    const auto sp1 = spec.find(' ');
    const std::string name = spec.substr(0, sp1);
    solvers::OptionMap opts;
    if (sp1 != std::string::npos) {
      std::stringstream ss(spec.substr(sp1 + 1));
      std::string kv;
      while (std::getline(ss, kv, ',')) {
        const auto eq = kv.find('=');
        if (eq != std::string::npos) opts.set(kv.substr(0, eq), kv.substr(eq + 1));
      }
    }
    if (!opts.values().count("max_iterations")) opts.set("max_iterations", std::to_string(o.max_iterations));
    const solvers::BackendInfo* info = solvers::find_backend(name);
    if (!info || info->kind != solvers::BackendKind::Algebraic) {
      T.reason = "not an algebraic back end";
      d.backends.push_back(T);
      continue;
    }
    try {
      opts.check_known(name, info->options);
      auto solver = info->make(opts);
      std::vector<double> x = d.x_guess;
      const solvers::SolveReport rep = solver->solve(sys, x.data());
      std::vector<double> r(n);
      sys.residual(x.data(), r.data());
      T.converged = rep.converged;
      T.iterations = rep.iterations;
      T.reason = rep.reason;
      T.r_max = max_abs(Eigen::Map<Eigen::VectorXd>(r.data(), n), nullptr);
      T.dist_root = max_abs(to_z(x) - zroot, nullptr);
      T.watch = watch_at(to_z(x));
    } catch (const std::exception& e) {
      T.reason = std::string("error: ") + e.what();
    }
    d.backends.push_back(T);
  }

  // How newton's globalisations move in their first iterations (each capped run from the guess).
  if (o.trace)
    for (const char* ls : {"natural", "armijo"})
      for (int cap = 1; cap <= 8; ++cap) {
        TracePoint P;
        P.spec = std::string("newton line_search=") + ls;
        P.iterations = cap;
        solvers::OptionMap opts;
        opts.set("line_search", ls);
        opts.set("max_iterations", std::to_string(cap));
        auto solver = solvers::find_backend("newton")->make(opts);
        std::vector<double> x = d.x_guess, r(n);
        solver->solve(sys, x.data());
        sys.residual(x.data(), r.data());
        P.r_max = max_abs(Eigen::Map<Eigen::VectorXd>(r.data(), n), nullptr);
        P.dist_root = max_abs(to_z(x) - zroot, nullptr);
        P.watch = watch_at(to_z(x));
        d.trace.push_back(P);
      }
  return d;
}

void write_diagnosis(const model::EngineModel& m, const Diagnosis& d, const std::string& dir, const std::string& command) {
  std::filesystem::create_directories(dir);
  const auto& U = m.unknowns();
  const auto& E = m.equation_names();
  auto un = [&](int v) { return v >= 0 ? U[v].name : std::string("-"); };
  auto en = [&](int i) { return i >= 0 ? E[i] : std::string("-"); };

  {
    std::ostringstream o;
    o << "it,r_max,r_max_eq,r_2,merit,dist_root_max,dist_root_unknown,dz_max,dz_max_unknown,eq1,r_eq1,eq2,r_eq2,eq3,r_eq3,"
         "cond,sigma_max,sigma_min,sigma_min_right_unknown,sigma_min_right_component,sigma_min_left_equation,"
         "sigma_min_left_component";
    for (auto& w : d.watch_names) o << "," << w;
    o << "\n";
    for (auto& R : d.iterations) {
      o << R.it << "," << g(R.r_max, 17) << "," << study_rows::csv(en(R.r_max_eq)) << "," << g(R.r_2, 17) << "," << g(R.merit, 17)
        << "," << g(R.dist_root, 17) << "," << study_rows::csv(un(R.dist_root_var));
      if (R.has_step) o << "," << g(R.dz_max, 17) << "," << study_rows::csv(un(R.dz_max_var));
      else o << ",,";
      for (int q = 0; q < 3; ++q) o << "," << study_rows::csv(en(R.top_eq[q])) << "," << g(R.top_r[q], 17);
      if (R.has_step)
        o << "," << g(R.cond, 17) << "," << g(R.sigma_max, 17) << "," << g(R.sigma_min, 17) << ","
          << study_rows::csv(un(R.smin_right_var)) << "," << g(R.smin_right_comp, 6) << "," << study_rows::csv(en(R.smin_left_eq)) << ","
          << g(R.smin_left_comp, 6);
      else o << ",,,,,,,";
      for (double w : R.watch) o << "," << g(w, 17);
      o << "\n";
    }
    write_file_atomically(dir + "/iterations.csv", o.str());
  }
  {
    std::ostringstream o;
    o << "it,lambda,merit,merit_over_merit_it,r_max,r_max_eq,armijo_ok,theta,natural_ok,natural_mu\n";
    for (auto& p : d.merit_line) {
      const double f0 = d.iterations[p.it].merit;
      o << p.it << "," << g(p.lambda, 17) << "," << g(p.merit, 17) << "," << g(p.merit / f0, 17) << "," << g(p.r_max, 17)
        << "," << study_rows::csv(en(p.r_max_eq)) << "," << (p.armijo_ok ? 1 : 0) << "," << g(p.theta, 17) << ","
        << (p.natural_ok ? 1 : 0) << "," << g(p.mu, 17) << "\n";
    }
    write_file_atomically(dir + "/merit_line.csv", o.str());
  }
  {
    std::ostringstream o;
    o << "backend,max_iterations,r_max,dist_root_max";
    for (auto& w : d.watch_names) o << "," << w;
    o << "\n";
    for (auto& P : d.trace) {
      o << study_rows::csv(P.spec) << "," << P.iterations << "," << g(P.r_max, 17) << "," << g(P.dist_root, 17);
      for (double w : P.watch) o << "," << g(w, 17);
      o << "\n";
    }
    write_file_atomically(dir + "/trace.csv", o.str());
  }
  {
    std::ostringstream o;
    o << "backend,converged,iterations,r_max,dist_root_max,reason";
    for (auto& w : d.watch_names) o << "," << w;
    o << "\n";
    for (auto& T : d.backends) {
      o << study_rows::csv(T.spec) << "," << (T.converged ? 1 : 0) << "," << T.iterations << "," << g(T.r_max, 17) << ","
        << g(T.dist_root, 17) << "," << study_rows::csv(T.reason);
      for (double w : T.watch) o << "," << g(w, 17);
      o << "\n";
    }
    write_file_atomically(dir + "/backends.csv", o.str());
  }

  std::ostringstream md;
  md << "# Diagnosis of step " << d.step << " (t = " << g(d.t_s) << " s, dt = " << g(d.dt_s) << " s)\n\n"
     << "Engine: " << m.spec().source_path << " (smoothing_scale = " << g(m.spec().smoothing_scale)
     << ", scaling = " << m.spec().scaling << "); " << m.n_unknowns() << " unknowns.\n\n"
     << "Produced by: `" << command << "`\n\n"
     << "- Guess: " << d.guess_rule << ".\n"
     << "- Root x*: nested's solution of this step in the Euler loop, |r(x*)|max = " << g(d.root_r_max, 3) << ".\n";
  if (d.guess_check_dz >= 0)
    md << "- Check: the same guess formed from `newton`'s (natural) own solutions of steps k-1, k-2 differs from this one "
          "by max |dz| = "
       << g(d.guess_check_dz, 3) << " (scaled unknowns).\n";
  md << "- Instrumented Newton (full steps, dense LU, z = x / variable_scales): "
     << (d.newton_converged ? "converged" : "did not converge") << " to |r|max <= tolerance in " << d.newton_iterations
     << " iterations; |z - z*|max at the end = " << g(d.newton_dist_root, 3) << ".\n";
  if (d.iterations.size() > 1)
    md << "- First full step: 0.5|r|^2 " << g(d.iterations[0].merit, 4) << " -> " << g(d.iterations[1].merit, 4)
       << " (factor " << g(d.first_step_growth, 4) << "); |r|max " << g(d.iterations[0].r_max, 4) << " -> "
       << g(d.iterations[1].r_max, 4) << ".\n";
  md << "\n## Iterations (full Newton steps)\n\n"
     << "| it | \\|r\\|max | largest residual | 0.5\\|r\\|^2 | \\|z-z*\\|max | \\|dz\\|max (unknown) | cond(J) | sigma_min: right vector's largest (unknown) / left's (equation) |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (auto& R : d.iterations) {
    md << "| " << R.it << " | " << g(R.r_max, 3) << " | " << en(R.r_max_eq) << " | " << g(R.merit, 3) << " | "
       << g(R.dist_root, 3) << " (" << un(R.dist_root_var) << ") | ";
    if (R.has_step)
      md << g(R.dz_max, 3) << " (" << un(R.dz_max_var) << ") | " << g(R.cond, 3) << " | " << un(R.smin_right_var) << " ("
         << g(R.smin_right_comp, 2) << ") / " << en(R.smin_left_eq) << " (" << g(R.smin_left_comp, 2) << ") |\n";
    else
      md << "- | - | - |\n";
  }
  md << "\nThe three largest residuals per iteration are in iterations.csv.\n";
  if (!d.iterations.empty() && !d.iterations[0].smallest.empty()) {
    md << "\nThe three smallest singular values of J(z_0), with their vectors' largest components:\n\n"
       << "| sigma | right singular vector (unknowns) | left singular vector (equations) |\n|---|---|---|\n";
    for (auto& t : d.iterations[0].smallest) {
      md << "| " << g(t.sigma, 3) << " | ";
      for (auto& [i, c] : t.right) md << un(i) << " (" << g(c, 2) << "); ";
      md << " | ";
      for (auto& [i, c] : t.left) md << en(i) << " (" << g(c, 2) << "); ";
      md << " |\n";
    }
  }

  md << "\n## Merit along the first two Newton directions\n\n"
     << "From z_it (it = 0: the guess; 1: after the first full step) along its full Newton step dz: f(z_it + lambda dz) "
        "with f = 0.5|r|^2; Armijo: f <= (1 - 2e-4 lambda) f(z_it); natural monotonicity: theta = |J(z_it)^-1 "
        "r(z_it + lambda dz)| / |dz| <= 1 - lambda/4, and mu, the natural search's next lambda after a rejected "
        "trial (min(lambda/2, mu)), 0.5 |dz| lambda^2 / |dzbar - (1 - lambda) dz|. Full table in merit_line.csv.\n\n"
     << "| it | lambda | f / f(z_it) | \\|r\\|max | largest residual | Armijo | theta | natural | mu |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  for (auto& p : d.merit_line) {
    const int j = static_cast<int>(std::lround(-std::log2(p.lambda)));
    if (j > 4 && j % 4 != 0) continue;
    md << "| " << p.it << " | " << g(p.lambda, 4) << " | " << g(p.merit / d.iterations[p.it].merit, 4) << " | "
       << g(p.r_max, 3) << " | " << en(p.r_max_eq) << " | " << (p.armijo_ok ? "yes" : "no") << " | " << g(p.theta, 4)
       << " | " << (p.natural_ok ? "yes" : "no") << " | " << g(p.mu, 3) << " |\n";
  }
  for (int it = 0; it < 2; ++it) {
    double armijo = 0;
    for (auto& p : d.merit_line)
      if (p.it == it && p.armijo_ok && armijo == 0) armijo = p.lambda;
    bool any = false;
    for (auto& p : d.merit_line) any = any || p.it == it;
    if (any)
      md << "\nFrom z_" << it << ": the largest lambda = 2^-j passing Armijo is " << (armijo > 0 ? g(armijo, 4) : "none >= 2^-20")
         << ".";
  }
  md << "\n";

  md << "\n## Turbine stages\n\n| unknown | guess z_0 | z_1 (one full step) | z_2 (two) | z_3 (three) | root x* |\n"
     << "|---|---|---|---|---|---|\n";
  for (size_t w = 0; w < d.watch_names.size(); ++w) {
    md << "| " << d.watch_names[w];
    for (size_t it = 0; it < 4; ++it)
      md << " | " << (d.iterations.size() > it ? g(d.iterations[it].watch[w], 6) : std::string("-"));
    md << " | " << g(d.x_root[d.watch_vars[w]], 6) << " |\n";
  }
  md << "\nThe work's smooth_max (gas::adiabatic_work) is max(a, 0) blended over |a| < w, a = k/(k-1) R T (1 - (p4/p)^((k-1)/k)):\n\n"
     << "| stage | w (J/kg) | a at the guess | a after step 1 | a at x* | d r_work / d z_p at the guess | after step 1 | at x* |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (auto& S : d.stages) {
    md << "| " << S.name << " | " << g(S.width) << " | " << g(S.arg[0]) << " | " << g(S.arg[1]) << " | " << g(S.arg[2])
       << " | ";
    if (S.p_var >= 0) md << g(S.dwork_dp[0], 4) << " | " << g(S.dwork_dp[1], 4) << " | " << g(S.dwork_dp[2], 4) << " |\n";
    else md << "(p is a state) | | |\n";
  }

  md << "\n## The guess's distance from x* (5 worst, scaled)\n\n| unknown | (guess - x*)/scale | guess | x* |\n|---|---|---|---|\n";
  for (auto& w : d.worst_guess)
    md << "| " << un(w.var) << " | " << g(w.dz, 4) << " | " << g(w.guess, 8) << " | " << g(w.root, 8) << " |\n";

  md << "\n## Back ends from the same guess on the same system\n\n| back end | converged | iterations | \\|r\\|max | \\|z-z*\\|max | reason |\n|---|---|---|---|---|---|\n";
  for (auto& T : d.backends)
    md << "| " << T.spec << " | " << (T.converged ? "yes" : "no") << " | " << T.iterations << " | " << g(T.r_max, 3)
       << " | " << g(T.dist_root, 3) << " | " << T.reason << " |\n";
  md << "\nTheir returned points' turbine values are in backends.csv.\n";
  if (!d.trace.empty()) {
    md << "\n## newton's first iterations (runs capped at 1, 2, ... iterations from the guess)\n\n"
       << "| back end | iterations | \\|r\\|max | \\|z-z*\\|max";
    std::vector<size_t> cols;
    for (size_t w = 0; w < d.watch_names.size(); ++w)
      if (d.watch_names[w] == "starter.p_Pa" || d.watch_names[w] == "turbine.starter.work_J_kg" ||
          d.watch_names[w] == "turbine.starter.spouting_velocity_m_s" || d.watch_names[w] == "turbine.starter.eta")
        cols.push_back(w);
    for (size_t w : cols) md << " | " << d.watch_names[w];
    md << " |\n|---|---|---|---|";
    for (size_t w = 0; w < cols.size(); ++w) md << "---|";
    md << "\n";
    for (auto& P : d.trace) {
      md << "| " << P.spec << " | " << P.iterations << " | " << g(P.r_max, 3) << " | " << g(P.dist_root, 3);
      for (size_t w : cols) md << " | " << g(P.watch[w], 6);
      md << " |\n";
    }
  }
  write_file_atomically(dir + "/diagnosis.md", md.str());
}

int diagnose_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  const char* usage =
      "usage: lpesim diagnose ENGINE_FILE --t S [--dt S] [--guess extrapolate|previous] --out DIR\n";
  DiagnoseOptions o;
  std::string engine, dir;
  std::string command = "lpesim diagnose";
  for (auto& a : args) command += " " + a;
  try {
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
        return args[++i];
      };
      auto number = [&](const std::string& v, bool positive) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0' || !std::isfinite(x) || (positive ? !(x > 0) : !(x >= 0)))
          throw std::invalid_argument(a + " needs a " + (positive ? "positive" : "non-negative") + " number of seconds, got '" + v + "'");
        return x;
      };
      if (a == "--t") o.t_s = number(value(), false);
      else if (a == "--dt") o.dt_s = number(value(), true);
      else if (a == "--guess") {
        o.guess = value();
        if (o.guess != "extrapolate" && o.guess != "previous")
          throw std::invalid_argument("--guess must be extrapolate or previous, got '" + o.guess + "'");
      } else if (a == "--out") dir = value();
      else if (!a.empty() && a[0] == '-') throw std::invalid_argument("unknown option '" + a + "'");
      else if (engine.empty()) engine = a;
      else throw std::invalid_argument("unexpected argument '" + a + "'");
    }
    if (engine.empty()) throw std::invalid_argument("diagnose needs an ENGINE_FILE");
    if (o.t_s < 0) throw std::invalid_argument("diagnose needs --t S");
    if (dir.empty()) throw std::invalid_argument("diagnose needs --out DIR");
  } catch (const std::exception& e) {
    err << "lpesim diagnose: " << e.what() << "\n" << usage;
    return 2;
  }
  std::unique_ptr<model::EngineModel> m;
  try {
    m = model::load_engine(engine);
  } catch (const InputError& e) {
    err << "lpesim diagnose: bad input: " << e.what() << "\n";
    return 2;
  }
  Diagnosis d;
  try {
    d = diagnose_step(*m, o);
  } catch (const InputError& e) {
    err << "lpesim diagnose: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << "lpesim diagnose: " << e.what() << "\n";
    return 1;
  }
  try {
    write_diagnosis(*m, d, dir, command);
  } catch (const std::exception& e) {
    err << "lpesim diagnose: cannot write " << dir << ": " << e.what() << "\n";
    return 2;
  }
  out << "lpesim diagnose: step " << d.step << " (t = " << d.t_s << " s): full-step Newton "
      << (d.newton_converged ? "converged" : "did not converge") << " in " << d.newton_iterations
      << " iterations; first full step multiplies 0.5|r|^2 by " << d.first_step_growth << "; results in " << dir << "\n";
  return 0;
}

}  // namespace lpesim::experiments
