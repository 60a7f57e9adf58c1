#include "experiments/nls_suite.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cerrno>
#include <cstring>

#include "experiments/engine_system.hpp"
#include "experiments/nls/mgh_problems.hpp"
#include "model/engine_loader.hpp"
#include "solvers/registry.hpp"

namespace lpesim::experiments {
namespace {

using Clock = std::chrono::steady_clock;

bool documented(const solvers::BackendInfo& b, const std::string& key) {
  for (auto& o : b.options)
    if (o.key == key) return true;
  return false;
}

// The suite's iteration cap of each back end: the least-squares minimisers count objective
// evaluations (NLopt maxeval), the rest nonlinear iterations.
std::string iteration_cap(const std::string& name) {
  if (name == "nlopt-lbfgs") return "3000";
  if (name == "nlopt-slsqp") return "500";  // a dense QP of n = 180 per step on the engine: ~8 ms each
  if (name == "nlopt-sbplx") return "20000";
  if (name == "minpack-hybrj") return "1000";  // and maxfev 100 (n + 1), hybrj1's cap
  return "200";
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string scale_label(double s) { return fmt("%g", s); }

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> v;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      v.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  v.push_back(cur);
  return v;
}

std::string csv_field(const std::string& s) {
  std::string t;
  for (char c : s) t += (c == '\n' || c == '\r') ? ' ' : c;
  if (t.find_first_of(",\"") == std::string::npos) return t;
  std::string q = "\"";
  for (char c : t) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::vector<std::string> parse_csv_line(const std::string& line) {
  std::vector<std::string> f;
  std::string cur;
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cur += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      f.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}

double norm2(const std::vector<double>& r) {
  double s = 0;
  for (double v : r) s += v * v;
  return std::sqrt(s);
}

SuiteRow run_case(solvers::AlgebraicSystem& sys, const std::vector<double>& x0, const SuiteSolver& s,
                  double tol) {
  SuiteRow row;
  row.n = sys.size();
  row.solver = s.solver;
  row.config = s.config;
  row.x = x0;
  const solvers::BackendInfo* info = solvers::find_backend(s.solver);
  bool threw = false;
  const auto t0 = Clock::now();
  try {
    auto solver = info->make(solvers::OptionMap(s.options));
    solvers::SolveReport r = solver->solve(sys, row.x.data());
    row.backend_converged = r.converged;
    row.iterations = r.iterations;
    row.residual_evaluations = r.residual_evaluations;
    row.jacobian_evaluations = r.jacobian_evaluations;
    row.reason = r.reason;
  } catch (const std::exception& e) {
    threw = true;
    row.reason = std::string("exception: ") + e.what();
  } catch (...) {
    threw = true;
    row.reason = "exception of unknown type";
  }
  row.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  // The suite's verdict, at the point the back end left in x.
  std::vector<double> r(row.n);
  try {
    sys.residual(row.x.data(), r.data());
    row.residual_norm = norm2(r);
  } catch (...) {
    row.residual_norm = std::nan("");
  }
  row.converged = !threw && std::isfinite(row.residual_norm) && row.residual_norm < tol;
  return row;
}

// One case in a child process (fork), so that a back end that crashes (a signal) or does not
// return within limit_s seconds costs one row, not the suite. The row comes back through a pipe.
class Wire {
 public:
  void put(const std::string& s) {
    put(static_cast<uint64_t>(s.size()));
    b_ += s;
  }
  void put(uint64_t v) { b_.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void put(double v) { b_.append(reinterpret_cast<const char*>(&v), sizeof v); }
  const std::string& bytes() const { return b_; }

 private:
  std::string b_;
};
class Unwire {
 public:
  explicit Unwire(const std::string& b) : b_(b) {}
  bool get(uint64_t& v) { return raw(&v, sizeof v); }
  bool get(double& v) { return raw(&v, sizeof v); }
  bool get(std::string& s) {
    uint64_t n = 0;
    if (!get(n) || n > b_.size() - p_) return false;
    s.assign(b_, p_, n);
    p_ += n;
    return true;
  }

 private:
  bool raw(void* v, size_t n) {
    if (b_.size() - p_ < n) return false;
    std::memcpy(v, b_.data() + p_, n);
    p_ += n;
    return true;
  }
  const std::string& b_;
  size_t p_ = 0;
};

std::string serialize(const SuiteRow& r) {
  Wire w;
  w.put(static_cast<uint64_t>(r.converged));
  w.put(static_cast<uint64_t>(r.backend_converged));
  w.put(static_cast<uint64_t>(r.iterations));
  w.put(static_cast<uint64_t>(r.residual_evaluations));
  w.put(static_cast<uint64_t>(r.jacobian_evaluations));
  w.put(r.residual_norm);
  w.put(r.wall_time_s);
  w.put(r.reason);
  w.put(static_cast<uint64_t>(r.x.size()));
  for (double v : r.x) w.put(v);
  return w.bytes();
}

bool deserialize(const std::string& b, SuiteRow& r) {
  Unwire u(b);
  uint64_t c = 0, bc = 0, it = 0, re = 0, je = 0, nx = 0;
  if (!u.get(c) || !u.get(bc) || !u.get(it) || !u.get(re) || !u.get(je) || !u.get(r.residual_norm) ||
      !u.get(r.wall_time_s) || !u.get(r.reason) || !u.get(nx))
    return false;
  r.converged = c;
  r.backend_converged = bc;
  r.iterations = static_cast<int>(it);
  r.residual_evaluations = static_cast<int>(re);
  r.jacobian_evaluations = static_cast<int>(je);
  r.x.resize(nx);
  for (auto& v : r.x)
    if (!u.get(v)) return false;
  return true;
}

SuiteRow run_case_isolated(solvers::AlgebraicSystem& sys, const std::vector<double>& x0, const SuiteSolver& s,
                           double tol, double limit_s) {
  SuiteRow row;
  row.n = sys.size();
  row.solver = s.solver;
  row.config = s.config;
  row.residual_norm = std::nan("");
  int fd[2];
  if (pipe(fd) != 0) return run_case(sys, x0, s, tol);  // no isolation to be had: run it here
  std::fflush(stdout);
  std::fflush(stderr);
  const auto t0 = Clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    close(fd[0]);
    close(fd[1]);
    return run_case(sys, x0, s, tol);
  }
  if (pid == 0) {  // the child: one case, its row down the pipe, and out without any clean-up
    close(fd[0]);
    const std::string b = serialize(run_case(sys, x0, s, tol));
    size_t off = 0;
    while (off < b.size()) {
      const ssize_t w = write(fd[1], b.data() + off, b.size() - off);
      if (w <= 0) _exit(3);
      off += static_cast<size_t>(w);
    }
    _exit(0);
  }
  close(fd[1]);
  std::string buf;
  bool timed_out = false;
  char chunk[65536];
  for (;;) {
    const double left = limit_s - std::chrono::duration<double>(Clock::now() - t0).count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fd[0], POLLIN, 0};
    const int ready = poll(&p, 1, static_cast<int>(std::min(left * 1000.0 + 1.0, 1e9)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;  // the deadline is checked above
    const ssize_t got = read(fd[0], chunk, sizeof chunk);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) break;  // end of the row (or a broken pipe)
    buf.append(chunk, static_cast<size_t>(got));
  }
  close(fd[0]);
  if (timed_out) kill(pid, SIGKILL);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  if (timed_out) {
    row.wall_time_s = wall;
    row.reason = "did not return within the suite's limit of " + fmt("%g", limit_s) + " s per case (killed)";
    return row;
  }
  if (WIFSIGNALED(status)) {
    row.wall_time_s = wall;
    row.reason = std::string("crashed: signal ") + std::to_string(WTERMSIG(status)) + " (" +
                 strsignal(WTERMSIG(status)) + ")";
    return row;
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !deserialize(buf, row)) {
    row.wall_time_s = wall;
    row.reason = "the case's process ended without a result (exit status " +
                 std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + ")";
    return row;
  }
  return row;
}

}  // namespace

std::vector<SuiteSolver> default_suite_solvers(std::vector<std::string>* notes) {
  std::vector<SuiteSolver> v;
  for (const auto& b : solvers::backends()) {
    if (b.kind == solvers::BackendKind::Dae) continue;
    if (!b.make) {
      if (notes)
        notes->push_back(b.name + ": left out: its registry entry makes no solver for an arbitrary AlgebraicSystem" +
                         std::string(b.kind == solvers::BackendKind::Nested
                                         ? " (the nested back end is built by the Euler loop from the engine's flow graph)"
                                         : ""));
      continue;
    }
    SuiteSolver s{b.name, "default", {}};
    if (documented(b, "tolerance")) s.options["tolerance"] = "1e-10";
    // nested's max_iterations caps each of its loops, nested inside one another: raising it
    // multiplies the work of a deep plan; it keeps its default.
    if (documented(b, "max_iterations") && b.kind != solvers::BackendKind::Nested)
      s.options["max_iterations"] = iteration_cap(b.name);
    v.push_back(s);
    if (b.name == "minpack-hybrj") {
      SuiteSolver h = s;
      h.config = "hybrj1";
      if (documented(b, "mode")) h.options["mode"] = "1";
      if (documented(b, "xtol")) h.options["xtol"] = "1.4901161193847656e-08";
      v.push_back(h);
    }
  }
  return v;
}

SuiteResult run_nls_suite(const SuiteOptions& o) {
  const auto wall0 = Clock::now();
  SuiteResult res;
  std::vector<std::string> notes;
  std::vector<SuiteSolver> solvers = o.solvers.empty() ? default_suite_solvers(&notes) : o.solvers;
  if (solvers.empty()) throw std::invalid_argument("no back ends to run");
  for (const auto& s : solvers) {
    const solvers::BackendInfo* b = solvers::find_backend(s.solver);
    if (!b) throw std::invalid_argument("no back end named '" + s.solver + "'");
    if (!b->make) throw std::invalid_argument("back end '" + s.solver + "' makes no solver for an AlgebraicSystem");
    try {
      auto made = b->make(solvers::OptionMap(s.options));
      if (!made) throw std::invalid_argument("back end '" + s.solver + "' made no solver");
    } catch (const solvers::OptionError& e) {
      throw std::invalid_argument(s.solver + " (" + s.config + "): " + e.what());
    }
  }
  for (double f : o.scales)
    if (!(f > 0) || !std::isfinite(f)) throw std::invalid_argument("start scales must be positive numbers");

  // Which problems.
  const auto& mgh = nls::mgh_problem_names();
  auto asked = [&](const std::string& name, const std::string& group) {
    if (o.problems.empty()) return true;
    for (auto& p : o.problems)
      if (p == name || p == group) return true;
    return false;
  };
  bool engine_asked = o.problems.empty();
  for (auto& p : o.problems) {
    const bool is_engine = p == "engine" || p.rfind("engine-", 0) == 0;
    engine_asked = engine_asked || is_engine;
    if (!is_engine && p != "mgh" && std::find(mgh.begin(), mgh.end(), p) == mgh.end()) {
      std::string names;
      for (auto& n : mgh) names += " " + n;
      throw std::invalid_argument("no test problem named '" + p + "'; the test problems are" + names +
                                  " (group: mgh); engine steps are named engine-... (group: engine)");
    }
    if (is_engine && o.engine_file.empty())
      throw std::invalid_argument("problem '" + p + "' is an engine step, but no engine file is given");
  }
  std::unique_ptr<model::EngineModel> engine;
  if (engine_asked && !o.engine_file.empty()) {
    try {
      engine = model::load_engine(o.engine_file);
    } catch (const std::exception& e) {
      throw std::invalid_argument("cannot load the engine " + o.engine_file + ": " + e.what());
    }
    res.engine_steps = nls::capture_engine_steps(*engine, o.capture);
    for (auto& p : o.problems) {
      if (p.rfind("engine-", 0) != 0) continue;
      bool found = false;
      for (auto& s : res.engine_steps) found = found || s.name == p;
      if (!found) throw std::invalid_argument("no engine step named '" + p + "' among the captured ones");
    }
  }

  // The header.
  auto& h = res.header;
  h.push_back(" lpesim nls-suite" + (o.command_line.empty() ? std::string() : ": " + o.command_line));
  h.push_back(" A case is solved (converged = 1) iff ||F(x)||_2 < " + fmt("%g", o.root_tolerance) +
              " at the point x the back end returned, evaluated by the suite itself, whatever the back end says");
  h.push_back(" (backend_converged is the back end's own verdict; residual_norm is the suite's ||F||_2; a back end that"
              " throws is a row with converged = 0 and the message as reason).");
  h.push_back(" Test problems: the 23 of NonlinearProblemLibrary.jl / Burkardt's test_nonlin (1-14 = MINPACK-1's hybrj"
              " set) at the sizes below, unit variable scales, no bounds, exact Jacobians (ceres::Jet).");
  h.push_back(" start_scale f: x = f x0 (MINPACK initpt); where x0 = 0 in every component (watson) x_j = f for f != 1.");
  h.push_back(" Engine problems: the step systems of the nested start-up (dt = " + fmt("%g", o.capture.dt_s) +
              " s), reproduced exactly (states, time, mode, delayed values);");
  h.push_back(" start_scale warm = the previous step's nested solution, cold = the model's rest guess"
              " (initial_unknowns: ambient pressures, no flow).");
  if (!res.engine_steps.empty()) {
    std::string tags;
    for (auto& t : o.capture.mode_change_tags) tags += (tags.empty() ? "" : ", ") + t;
    h.push_back(" Engine steps: step(s) by index, the first step of the new modes " +
                (tags.empty() ? std::string("(all of them)") : "tagged " + tags) + ", and the steady times.");
  }
  h.push_back(o.case_time_limit_s > 0
                  ? " Each case runs in a child process, killed after " + fmt("%g", o.case_time_limit_s) +
                        " s (a row that did not converge; residual_norm nan: no point came back)."
                  : " Every case runs in the suite's process, without a time limit.");
  for (const auto& s : solvers) {
    std::string line = " solver " + s.solver + " config " + s.config + ":";
    for (auto& [k, v] : s.options) line += " " + k + "=" + v;
    h.push_back(line + " (every other option at the registry's default)");
  }
  for (auto& n : notes) h.push_back(" " + n);
  for (auto& name : mgh) {
    if (!asked(name, "mgh")) continue;
    auto p = nls::make_mgh_problem(name);
    h.push_back(" problem " + name + ": " + p->title() + ", n = " + std::to_string(p->size()) + "; " + p->source());
  }
  for (auto& s : res.engine_steps) {
    if (!asked(s.name, "engine")) continue;
    h.push_back(" problem " + s.name + ": step " + std::to_string(s.step) + ", t = " + fmt("%.4f", s.t) + " s, n = " +
                std::to_string(s.solution.size()) + "; " + s.event + "; |r|max of the nested solution " +
                fmt("%.3e", s.solution_residual));
  }

  // The cases.
  auto one_case = [&](solvers::AlgebraicSystem& sys, const std::vector<double>& x0, const SuiteSolver& s) {
    return o.case_time_limit_s > 0 ? run_case_isolated(sys, x0, s, o.root_tolerance, o.case_time_limit_s)
                                   : run_case(sys, x0, s, o.root_tolerance);
  };
  for (auto& name : mgh) {
    if (!asked(name, "mgh")) continue;
    auto p = nls::make_mgh_problem(name);
    const auto c0 = Clock::now();
    int solved = 0, cases = 0;
    for (double f : o.scales) {
      const std::vector<double> x0 = p->start(f);
      for (const auto& s : solvers) {
        SuiteRow row = one_case(*p, x0, s);
        row.problem = name;
        row.start_scale = scale_label(f);
        solved += row.converged;
        ++cases;
        res.rows.push_back(std::move(row));
      }
    }
    if (o.progress)
      *o.progress << name << ": " << solved << " of " << cases << " solved, "
                  << fmt("%.2f", std::chrono::duration<double>(Clock::now() - c0).count()) << " s\n";
  }
  if (engine) {
    const std::vector<double> cold = engine->initial_unknowns();
    for (auto& st : res.engine_steps) {
      if (!asked(st.name, "engine")) continue;
      EngineStepSystem sys(*engine);
      nls::set_up(sys, st);
      const auto c0 = Clock::now();
      int solved = 0, cases = 0;
      for (const char* start : {"warm", "cold"}) {
        const std::vector<double>& x0 = std::string(start) == "warm" ? st.warm : cold;
        for (const auto& s : solvers) {
          SuiteRow row = one_case(sys, x0, s);
          row.problem = st.name;
          row.start_scale = start;
          solved += row.converged;
          ++cases;
          res.rows.push_back(std::move(row));
        }
      }
      if (o.progress)
        *o.progress << st.name << ": " << solved << " of " << cases << " solved, "
                    << fmt("%.2f", std::chrono::duration<double>(Clock::now() - c0).count()) << " s\n";
    }
  }

  // Cases solved per back end, in the header too.
  Baseline b = make_baseline(res.rows);
  h.push_back(" cases solved per back end (test problems / engine / all):");
  for (const auto& s : solvers) {
    int mgh_s = 0, mgh_n = 0, eng_s = 0, eng_n = 0;
    double t = 0;
    for (auto& r : res.rows) {
      if (r.solver != s.solver || r.config != s.config) continue;
      const bool is_engine = r.problem.rfind("engine-", 0) == 0;
      (is_engine ? eng_s : mgh_s) += r.converged;
      ++(is_engine ? eng_n : mgh_n);
      t += r.wall_time_s;
    }
    char line[256];
    std::snprintf(line, sizeof line, "   %-16s %-8s %3d/%-3d  %3d/%-3d  %3d/%-3d  %.2f s", s.solver.c_str(),
                  s.config.c_str(), mgh_s, mgh_n, eng_s, eng_n, mgh_s + eng_s, mgh_n + eng_n, t);
    h.push_back(line);
  }
  res.wall_time_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  h.push_back(" suite wall time " + fmt("%.1f", res.wall_time_s) + " s");
  return res;
}

void write_suite_csv(const SuiteResult& r, std::ostream& out) {
  for (auto& l : r.header) out << "#" << l << "\n";
  out << "problem,n,start_scale,solver,config,converged,iterations,residual_evaluations,jacobian_evaluations,"
         "residual_norm,wall_time_s,reason,backend_converged\n";
  for (auto& w : r.rows) {
    out << csv_field(w.problem) << "," << w.n << "," << csv_field(w.start_scale) << "," << csv_field(w.solver) << ","
        << csv_field(w.config) << "," << (w.converged ? 1 : 0) << "," << w.iterations << "," << w.residual_evaluations
        << "," << w.jacobian_evaluations << "," << fmt("%.6e", w.residual_norm) << "," << fmt("%.6f", w.wall_time_s)
        << "," << csv_field(w.reason) << "," << (w.backend_converged ? 1 : 0) << "\n";
  }
}

std::vector<SuiteRow> read_suite_csv(std::istream& in) {
  std::vector<SuiteRow> rows;
  std::string line;
  bool header = false;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    auto f = parse_csv_line(line);
    if (!header) {
      if (f.size() < 12 || f[0] != "problem") throw std::runtime_error("suite CSV: no column line");
      header = true;
      continue;
    }
    if (f.size() < 12) throw std::runtime_error("suite CSV line " + std::to_string(lineno) + ": too few fields");
    SuiteRow r;
    r.problem = f[0];
    r.n = std::atoi(f[1].c_str());
    r.start_scale = f[2];
    r.solver = f[3];
    r.config = f[4];
    r.converged = f[5] == "1";
    r.iterations = std::atoi(f[6].c_str());
    r.residual_evaluations = std::atoi(f[7].c_str());
    r.jacobian_evaluations = std::atoi(f[8].c_str());
    r.residual_norm = std::strtod(f[9].c_str(), nullptr);
    r.wall_time_s = std::strtod(f[10].c_str(), nullptr);
    r.reason = f[11];
    r.backend_converged = f.size() > 12 && f[12] == "1";
    rows.push_back(std::move(r));
  }
  if (!header) throw std::runtime_error("suite CSV: no column line");
  return rows;
}

Baseline make_baseline(const std::vector<SuiteRow>& rows) {
  Baseline b;
  for (auto& r : rows) {
    b.solved[{r.solver, r.config, r.problem, r.start_scale}] = r.converged;
    auto& t = b.totals[{r.solver, r.config}];
    t.first += r.converged;
    ++t.second;
  }
  return b;
}

void write_baseline_csv(const Baseline& b, const std::vector<std::string>& header, std::ostream& out) {
  for (auto& l : header) out << "#" << l << "\n";
  out << "record,solver,config,problem,start_scale,solved,cases\n";
  for (auto& [k, t] : b.totals)
    out << "total," << csv_field(k.first) << "," << csv_field(k.second) << ",,," << t.first << "," << t.second << "\n";
  for (auto& [k, s] : b.solved)
    out << "case," << csv_field(k[0]) << "," << csv_field(k[1]) << "," << csv_field(k[2]) << "," << csv_field(k[3])
        << "," << (s ? 1 : 0) << ",\n";
}

Baseline read_baseline_csv(std::istream& in) {
  Baseline b;
  std::string line;
  bool header = false;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    auto f = parse_csv_line(line);
    const std::string where = "baseline line " + std::to_string(lineno);
    if (!header) {
      if (f.size() < 7 || f[0] != "record") throw std::runtime_error(where + ": expected the column line");
      header = true;
      continue;
    }
    if (f.size() < 7) throw std::runtime_error(where + ": too few fields");
    if (f[0] == "total") {
      b.totals[{f[1], f[2]}] = {std::atoi(f[5].c_str()), std::atoi(f[6].c_str())};
    } else if (f[0] == "case") {
      if (f[5] != "0" && f[5] != "1") throw std::runtime_error(where + ": solved must be 0 or 1");
      b.solved[{f[1], f[2], f[3], f[4]}] = f[5] == "1";
    } else {
      throw std::runtime_error(where + ": unknown record '" + f[0] + "'");
    }
  }
  if (!header) throw std::runtime_error("baseline: no column line");
  // The totals must be those of the flags (a hand-edited file is caught here).
  std::map<std::pair<std::string, std::string>, std::pair<int, int>> t;
  for (auto& [k, s] : b.solved) {
    auto& e = t[{k[0], k[1]}];
    e.first += s;
    ++e.second;
  }
  if (t != b.totals) throw std::runtime_error("baseline: the totals are not those of the per-case flags");
  return b;
}

std::vector<std::string> compare_to_baseline(const std::vector<SuiteRow>& rows, const Baseline& b,
                                             double root_tolerance, std::vector<std::string>* notes) {
  std::vector<std::string> reg;
  struct Acc {
    int now = 0, base = 0, cases = 0;
    std::vector<std::string> lost, gained;
  };
  std::map<std::pair<std::string, std::string>, Acc> acc;
  std::vector<std::pair<std::string, std::string>> order;
  for (auto& r : rows) {
    const std::string label = r.problem + " from " + r.start_scale;
    if (r.converged && !(r.residual_norm < root_tolerance))
      reg.push_back(r.solver + " (" + r.config + "): " + label + " is counted as solved but ||F||_2 = " +
                    fmt("%.3e", r.residual_norm) + " is not below " + fmt("%g", root_tolerance));
    auto it = b.solved.find({r.solver, r.config, r.problem, r.start_scale});
    if (it == b.solved.end()) {
      if (notes) notes->push_back(r.solver + " (" + r.config + "): " + label + " is not in the baseline");
      continue;
    }
    const std::pair<std::string, std::string> key{r.solver, r.config};
    if (!acc.count(key)) order.push_back(key);
    Acc& a = acc[key];
    ++a.cases;
    a.now += r.converged;
    a.base += it->second;
    if (it->second && !r.converged) a.lost.push_back(label);
    if (!it->second && r.converged) a.gained.push_back(label);
  }
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
    return s;
  };
  for (auto& key : order) {
    const Acc& a = acc[key];
    const std::string who = key.first + " (" + key.second + ")";
    std::string changes;
    if (!a.lost.empty()) changes += "; lost: " + list(a.lost);
    if (!a.gained.empty()) changes += "; gained: " + list(a.gained);
    if (a.now < a.base)
      reg.push_back(who + " solves " + std::to_string(a.now) + " of " + std::to_string(a.cases) +
                    " cases, the baseline solved " + std::to_string(a.base) + " of them" + changes);
    else if (notes && !changes.empty())
      notes->push_back(who + " solves " + std::to_string(a.now) + " of " + std::to_string(a.cases) +
                       " cases (baseline " + std::to_string(a.base) + ")" + changes);
  }
  if (notes)
    for (auto& [k, t] : b.totals)
      if (!acc.count(k)) notes->push_back(k.first + " (" + k.second + ") is in the baseline but was not run");
  return reg;
}

std::string nls_suite_usage() {
  return "usage: lpesim nls-suite [--solvers a,b,...] [--problems p,q,...] [--scales 1,10,100]\n"
         "                        [--engine FILE | --no-engine] [--all-engine-events] [--solver-option SOLVER:KEY=VALUE]...\n"
         "                        [--case-time-limit S] [--baseline FILE] [--write-baseline FILE] [--quiet]\n"
         "                        --out FILE.csv\n";
}

namespace {

void write_text(const std::string& path, const std::string& text) {
  const std::string part = path + ".part";
  {
    std::ofstream f(part, std::ios::binary);
    if (!f) throw std::runtime_error("cannot write " + part);
    f << text;
    if (!f.flush()) throw std::runtime_error("cannot write " + part);
  }
  std::error_code ec;
  std::filesystem::rename(part, path, ec);
  if (ec) throw std::runtime_error("cannot rename " + part + " to " + path + ": " + ec.message());
}

}  // namespace

int nls_suite_command(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  SuiteOptions o;
  o.engine_file = "model/engines/re400.toml";
  std::string out_path, baseline_path, write_baseline_path;
  std::vector<std::string> solver_names;
  std::vector<std::pair<std::string, std::pair<std::string, std::string>>> overrides;
  bool quiet = false, engine_given = false, no_engine = false;
  std::string cmdline = "lpesim nls-suite";
  for (auto& a : args) cmdline += " " + a;
  auto bad = [&](const std::string& msg) {
    err << "lpesim nls-suite: " << msg << "\n" << nls_suite_usage();
    return 2;
  };
  try {
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
        return args[++i];
      };
      auto list = [&]() {
        std::vector<std::string> v = split(value(), ',');
        for (auto& s : v)
          if (s.empty()) throw std::invalid_argument(a + " has an empty entry");
        return v;
      };
      if (a == "--solvers") solver_names = list();
      else if (a == "--problems") o.problems = list();
      else if (a == "--scales") {
        o.scales.clear();
        for (auto& s : list()) {
          char* end = nullptr;
          const double d = std::strtod(s.c_str(), &end);
          if (end == s.c_str() || *end != '\0' || !(d > 0) || !std::isfinite(d))
            throw std::invalid_argument("--scales needs positive numbers, got '" + s + "'");
          o.scales.push_back(d);
        }
      } else if (a == "--engine") {
        o.engine_file = value();
        engine_given = true;
      } else if (a == "--no-engine") no_engine = true;
      else if (a == "--all-engine-events") o.capture.mode_change_tags.clear();
      else if (a == "--solver-option") {
        const std::string v = value();
        const auto colon = v.find(':'), eq = v.find('=');
        if (colon == std::string::npos || colon == 0 || eq == std::string::npos || eq < colon + 2)
          throw std::invalid_argument("--solver-option needs SOLVER:KEY=VALUE, got '" + v + "'");
        overrides.push_back({v.substr(0, colon), {v.substr(colon + 1, eq - colon - 1), v.substr(eq + 1)}});
      } else if (a == "--baseline") baseline_path = value();
      else if (a == "--write-baseline") write_baseline_path = value();
      else if (a == "--out") out_path = value();
      else if (a == "--quiet") quiet = true;
      else if (a == "--case-time-limit") {
        const std::string v = value();
        char* end = nullptr;
        const double d = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0' || !(d >= 0) || !std::isfinite(d))
          throw std::invalid_argument("--case-time-limit needs seconds >= 0, got '" + v + "'");
        o.case_time_limit_s = d;
      }
      else throw std::invalid_argument("unknown argument '" + a + "'");
    }
    if (out_path.empty()) throw std::invalid_argument("--out FILE.csv is required");
    if (no_engine && engine_given) throw std::invalid_argument("--engine and --no-engine together");
    if (no_engine) o.engine_file.clear();
    if (!o.engine_file.empty() && !std::filesystem::exists(o.engine_file)) {
      bool wants = o.problems.empty();
      for (auto& p : o.problems) wants = wants || p == "engine" || p.rfind("engine-", 0) == 0;
      if (wants)
        throw std::invalid_argument("engine file " + o.engine_file +
                                    " not found (run from the source tree, or give --engine FILE or --no-engine)");
    }
    // Back ends: every default configuration of the named ones ("name" or "name:config").
    std::vector<std::string> notes;
    const std::vector<SuiteSolver> all = default_suite_solvers(&notes);
    if (solver_names.empty()) {
      o.solvers = all;
    } else {
      for (auto& n : solver_names) {
        const auto colon = n.find(':');
        const std::string name = n.substr(0, colon), config = colon == std::string::npos ? "" : n.substr(colon + 1);
        bool found = false;
        for (auto& s : all)
          if (s.solver == name && (config.empty() || s.config == config)) {
            o.solvers.push_back(s);
            found = true;
          }
        if (!found) {
          std::string names;
          for (auto& s : all) names += " " + s.solver + (s.config == "default" ? "" : ":" + s.config);
          throw std::invalid_argument("no algebraic back end (configuration) '" + n + "'; the suite knows:" + names);
        }
      }
    }
    for (auto& [name, kv] : overrides) {
      bool found = false;
      for (auto& s : o.solvers)
        if (s.solver == name) {
          s.options[kv.first] = kv.second;
          found = true;
        }
      if (!found) throw std::invalid_argument("--solver-option for '" + name + "', which is not run");
    }
    // Where the suite ends is checked before it runs: a folder that is not there, or a baseline
    // that cannot be read, fails now, not after the suite's minute of work.
    for (const std::string* p : {&out_path, &write_baseline_path}) {
      const std::filesystem::path dir = std::filesystem::path(*p).parent_path();
      if (!p->empty() && !dir.empty() && !std::filesystem::is_directory(dir))
        throw std::invalid_argument("no folder " + dir.string() + " to write " + *p + " in");
      if (!p->empty() && std::filesystem::is_directory(*p))
        throw std::invalid_argument(*p + " is a folder; name the CSV file to write");
    }
    Baseline baseline;
    if (!baseline_path.empty()) {
      std::ifstream f(baseline_path);
      if (!f) throw std::invalid_argument("cannot read the baseline " + baseline_path);
      baseline = read_baseline_csv(f);
    }
    o.command_line = cmdline;
    if (!quiet) o.progress = &err;
    SuiteResult r = run_nls_suite(o);
    std::ostringstream csv;
    write_suite_csv(r, csv);
    write_text(out_path, csv.str());
    for (size_t i = r.header.size(); i-- > 0;)
      if (r.header[i].rfind(" cases solved per back end", 0) == 0) {
        for (size_t j = i; j < r.header.size(); ++j) out << r.header[j].substr(1) << "\n";
        break;
      }
    out << "wrote " << out_path << "\n";
    if (!write_baseline_path.empty()) {
      std::ostringstream b;
      write_baseline_csv(make_baseline(r.rows), {" baseline of: " + cmdline}, b);
      write_text(write_baseline_path, b.str());
      out << "wrote " << write_baseline_path << "\n";
    }
    if (!baseline_path.empty()) {
      std::vector<std::string> notes2;
      auto reg = compare_to_baseline(r.rows, baseline, o.root_tolerance, &notes2);
      for (auto& n : notes2) out << "note: " << n << "\n";
      for (auto& g : reg) out << "REGRESSION: " << g << "\n";
      if (!reg.empty()) return 1;
      out << "no regressions against " << baseline_path << "\n";
    }
  } catch (const std::invalid_argument& e) {
    return bad(e.what());
  } catch (const std::exception& e) {
    err << "lpesim nls-suite: " << e.what() << "\n";
    return 2;
  }
  return 0;
}

}  // namespace lpesim::experiments
