#include "experiments/study_population.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "experiments/adaptive_run.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/history.hpp"
#include "experiments/ida_run.hpp"
#include "experiments/number_text.hpp"
#include "experiments/scenario.hpp"
#include "experiments/study_metrics.hpp"  // read_history_csv
#include "experiments/study_mpi.hpp"
#include "experiments/study_process.hpp"
#include "experiments/study_paths.hpp"
#include "experiments/study_rows.hpp"
#include "experiments/study_sweep.hpp"
#include "experiments/time_grid.hpp"
#include "model/engine_input.hpp"
#include "solvers/registry.hpp"

namespace fs = std::filesystem;

namespace lpesim::experiments {

namespace {

using namespace study_rows;
using Clock = std::chrono::steady_clock;

constexpr double kAmbient_Pa = 101325.0;  // the ignition criterion's ambient (study.cpp's)

// The design-point columns whose values at the end of the run are measured (those the engine's
// history has).
const std::vector<std::string> kEndColumns = {"p_cc_Pa",  "omega_rad_s", "p_gg_Pa",        "thrust_N",
                                              "of_cc",    "T_cc_K",      "of_gg",          "T_gg_K",
                                              "mdot_ox_pump_kg_s", "mdot_fu_pump_kg_s", "power_turbine_W"};
const std::vector<std::string> kIgnitionColumns = {"p_cc_Pa", "p_gg_Pa"};

std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\t' || c == '\r') c = ' ';
  return s;
}
std::string rel(const std::string& path, const std::string& base) {
  std::error_code ec;
  fs::path r = fs::relative(fs::absolute(path), fs::absolute(base), ec);
  if (ec || r.empty() || r.string().rfind("..", 0) == 0) return path;
  return r.string();
}
// An event name as a column: "ignition:p_cc_Pa" -> "t_ignition_p_cc_Pa".
std::string event_column(const std::string& name) {
  std::string s = "t_" + name;
  for (char& c : s)
    if (c == ':' || c == '.') c = '_';
  return s;
}

struct Case {
  const Scenario* sc = nullptr;
  StudyConfig cfg;
  int engine = 0;
  std::string id;
};


// `lpesim run` of a case (the child's arguments, and with relative paths the command column).
std::vector<std::string> run_args(const Case& c, const std::string& engine, const std::string& scenario,
                                  double output_interval_s) {
  std::vector<std::string> a{"run", engine, "--scenario", scenario, "--engine-index", std::to_string(c.engine)};
  for (auto& x : c.cfg.args()) a.push_back(x);
  if (output_interval_s > 0) a.insert(a.end(), {"--output-interval", short_number(output_interval_s)});
  return a;
}

// The RunConfig `lpesim run` builds for these arguments (run.cpp, run_command): the scenario's
// start and end, the step (--dt, else the scenario's, else the engine file's), the engine's
// output interval, the guess (the scenario's when "auto"), the solver options of the engine
// file, then the scenario's, then the configuration's. Numbers go through the text the child
// would parse, so that both paths integrate with the same doubles.
RunConfig run_config(ScenarioRun& sr, const Scenario& sc, const StudyConfig& c, double output_interval_s,
                     double max_wall_s) {
  RunConfig cfg;
  const model::EngineModel& m = *sr.model;
  const auto& sim = m.spec().simulation;
  std::move(sr).start(cfg);
  cfg.solver = c.backend();
  const double dt = c.dt_s > 0 ? std::strtod(short_number(c.dt_s).c_str(), nullptr) : 0.0;
  cfg.dt_s = dt > 0 ? dt : sc.dt_s > 0 ? sc.dt_s : sim.dt_s;
  cfg.output_interval_s =
      output_interval_s > 0 ? std::strtod(short_number(output_interval_s).c_str(), nullptr) : sim.output_interval_s;
  cfg.progress = false;
  cfg.max_wall_s = max_wall_s;
  cfg.guess = c.guess == "auto" && !sc.guess.empty() ? sc.guess : c.guess;
  if (auto fo = m.spec().solver_options.find(cfg.solver); fo != m.spec().solver_options.end())
    for (auto& [k, v] : fo->second) cfg.options.set(k, v);
  if (auto so = sc.solver_options.find(cfg.solver); so != sc.solver_options.end())
    for (auto& [k, v] : so->second) cfg.options.set(k, v);
  for (auto& [k, v] : c.options) cfg.options.set(k, v);
  return cfg;
}

// A number as history.csv holds it (write_g9, as History::write_csv writes it) read back: what
// the process path measures. Idempotent, so the process path's numbers pass through unchanged.
double as_written(double v) {
  char buf[40];
  *write_g9(buf, buf + sizeof buf - 1, v) = '\0';
  return std::strtod(buf, nullptr);
}

// The values at the end (of a run that got there) and the event times.
void measure(const History& h, bool converged, Row& r, std::vector<std::string>& events) {
  const int n = h.rows();
  const size_t nc = h.columns.size();
  // Only the numbers measured are rounded (a whole history would cost as much as a tenth of an
  // adaptive run).
  auto val = [&](int row, size_t c) { return as_written(h.data[static_cast<size_t>(row) * nc + c]); };
  for (const std::string& col : kEndColumns) {
    auto it = std::find(h.columns.begin(), h.columns.end(), col);
    if (it == h.columns.end()) continue;
    const size_t c = static_cast<size_t>(it - h.columns.begin());
    r["end_" + col] = converged && n > 0 ? num(val(n - 1, c)) : "";
  }
  // The events of the comparison study (study_metrics.hpp: a chamber ignites at 3 x ambient,
  // an element fills at fraction 1), timed here by the linear interpolation of the crossing
  // between the two output rows around it, not by the first row past it: a Monte Carlo at a
  // coarse output interval (cheaper for the adaptive integrator, which solves the algebraic
  // system at every output row) keeps ignition times finer than its rows. A fill fraction is
  // clamped at 1, so a fill is timed at the first full row all the same.
  events.clear();
  auto crossing = [&](size_t c, double threshold) {
    if (n == 0 || val(0, c) >= threshold) return std::nan("");  // started past it: no event in this run
    for (int k = 1; k < n; ++k) {
      const double v1 = val(k, c);
      if (v1 < threshold) continue;
      const double v0 = val(k - 1, c), t0 = val(k - 1, 0), t1 = val(k, 0);
      return t0 + (t1 - t0) * (threshold - v0) / (v1 - v0);
    }
    return std::nan("");
  };
  for (const std::string& pc : kIgnitionColumns) {
    auto it = std::find(h.columns.begin(), h.columns.end(), pc);
    if (it == h.columns.end()) continue;
    events.push_back(event_column("ignition:" + pc));
    r[events.back()] = num(crossing(static_cast<size_t>(it - h.columns.begin()), 3.0 * kAmbient_Pa));
  }
  for (size_t c = 0; c < nc; ++c) {
    const std::string& name = h.columns[c];
    if (name.size() < 5 || name.compare(name.size() - 5, 5, ".fill") != 0) continue;
    events.push_back(event_column("fill:" + name));
    r[events.back()] = num(crossing(c, 1.0 - 1e-12));
  }
}

// A summary's fields (summary.json read back, or the in-process RunSummary written the same
// way) into the row.
void summary_fields(const std::map<std::string, std::string>& f, Row& r) {
  auto g = [&](const std::string& k) {
    auto it = f.find(k);
    return it == f.end() ? std::string() : it->second;
  };
  auto d = [&](const std::string& k) {
    const std::string v = g(k);
    return v.empty() ? std::string() : num(std::strtod(v.c_str(), nullptr));
  };
  r["converged"] = g("converged");
  r["t_reached_s"] = d("t_end_s");
  for (const char* k : {"steps", "failed_steps", "nonlinear_iterations", "residual_evaluations", "jacobian_evaluations",
                        "steps_rejected", "algebraic_solves"})
    r[k] = g(k);
  r["max_scaled_residual"] = d("max_scaled_residual");
  r["wall_time_s"] = d("wall_time_s");
  r["failure_t_s"] = d("failure.t_s");
  r["failure_reason"] = one_line(g("failure.reason"));
}

std::map<std::string, std::string> fields_of(const RunSummary& s) {
  // The fields summary.json has (RunSummary::to_json), as read_summary_fields returns them.
  auto d = [](double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return std::string(b);
  };
  std::map<std::string, std::string> f;
  f["converged"] = s.converged ? "true" : "false";
  f["t_end_s"] = d(s.t_end_s);
  f["steps"] = std::to_string(s.steps);
  f["failed_steps"] = std::to_string(s.failed_steps);
  f["nonlinear_iterations"] = std::to_string(s.nonlinear_iterations);
  f["residual_evaluations"] = std::to_string(s.residual_evaluations);
  f["jacobian_evaluations"] = std::to_string(s.jacobian_evaluations);
  if (s.integrator.rfind("adaptive", 0) == 0) {
    f["steps_rejected"] = std::to_string(s.steps_rejected);
    f["algebraic_solves"] = std::to_string(s.algebraic_solves);
  }
  f["max_scaled_residual"] = std::isfinite(s.max_scaled_residual) ? d(s.max_scaled_residual) : "";
  f["wall_time_s"] = d(s.wall_time_s);
  if (s.failed) {
    f["failure.t_s"] = d(s.failure_t_s);
    f["failure.reason"] = s.failure_reason;
  }
  return f;
}

struct Result {
  Row row;
  std::vector<std::string> events;  // the event columns, in the history's order
  bool unrunnable = false;
};

// ---- MPI: results as text ------------------------------------------------------------------
std::string pack(const std::vector<std::pair<size_t, Result>>& rs) {
  std::string t;
  for (auto& [k, r] : rs) {
    t += "@case\t" + std::to_string(k) + "\t" + (r.unrunnable ? "1" : "0") + "\n";
    std::string ev;
    for (auto& e : r.events) ev += (ev.empty() ? "" : " ") + e;
    t += "@events\t" + ev + "\n";
    for (auto& [key, v] : r.row) t += key + "\t" + v + "\n";
  }
  return t;
}
void unpack(const std::string& t, std::vector<Result>& out) {
  std::istringstream in(t);
  Result* cur = nullptr;
  for (std::string line; std::getline(in, line);) {
    const auto tab = line.find('\t');
    if (tab == std::string::npos) continue;
    const std::string k = line.substr(0, tab), v = line.substr(tab + 1);
    if (k == "@case") {
      const auto t2 = v.find('\t');
      cur = &out.at(std::stoul(v.substr(0, t2)));
      cur->unrunnable = v.substr(t2 + 1) == "1";
    } else if (!cur) {
      continue;
    } else if (k == "@events") {
      std::istringstream es(v);
      for (std::string e; es >> e;) cur->events.push_back(e);
    } else {
      cur->row[k] = v;
    }
  }
}

// ---- statistics --------------------------------------------------------------------------------
// Percentile p of sorted v by linear interpolation between order statistics (R's type 7).
double percentile(const std::vector<double>& v, double p) {
  if (v.empty()) return std::nan("");
  const double pos = p * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (v[i + 1] - v[i]) * (pos - static_cast<double>(i));
}

class Population {
 public:
  Population(const StudyRequest& req, StudyPaths p, SweepFile sweep, std::vector<Scenario> scs, std::vector<StudyConfig> cfgs,
             mpi::World w, std::ostream& out, std::ostream& err)
      : req_(req), p_(std::move(p)), sweep_(std::move(sweep)), scs_(std::move(scs)), cfgs_(std::move(cfgs)), w_(w),
        out_(out), err_(err) {}
  int run();
  void set_sized_engine(std::unique_ptr<SizedEngine> e) { sized_ = std::move(e); }

 private:
  Result run_in_process(const Case& c) const;
  Result finish_process(const Case& c, const std::string& dir, const ProcessResult& pr) const;
  Row base_row(const Case& c) const;
  void write_outputs(const std::vector<Result>& results, double wall_s);

  const StudyRequest& req_;
  StudyPaths p_;
  SweepFile sweep_;
  std::vector<Scenario> scs_;
  std::vector<StudyConfig> cfgs_;
  mpi::World w_;
  std::ostream& out_;
  std::ostream& err_;
  std::vector<Case> cases_;
  std::unique_ptr<SizedEngine> sized_;  // read by every worker, written by none
};

Row Population::base_row(const Case& c) const {
  Row r;
  r["scenario"] = c.sc->name;
  r["solver"] = c.cfg.solver;
  r["config"] = c.cfg.label();
  r["engine_index"] = std::to_string(c.engine);
  std::string cmd = "build/lpesim";
  for (auto& a : run_args(c, rel(p_.engine, p_.source), rel(c.sc->path, p_.source), req_.output_interval_s))
    cmd += " " + shell_quote(a);
  r["command"] = cmd;
  return r;
}

Result Population::run_in_process(const Case& c) const {
  Result res;
  res.row = base_row(c);
  Row& r = res.row;
  try {
    // The engine file read and sized once for the study; each case patches and scatters a copy.
    ScenarioRun sr = prepare_scenario_run(*sized_, *c.sc, c.engine);
    RunConfig cfg = run_config(sr, *c.sc, c.cfg, req_.output_interval_s, sweep_.max_wall_s);
    const solvers::BackendInfo* info = solvers::find_backend(cfg.solver);
    solvers::check_options(*info, cfg.options);
    History h;
    RunSummary s;
    if (info->kind == solvers::BackendKind::Dae) {
      s = run_ida(*sr.model, cfg, h);
    } else if (c.cfg.integrator == "adaptive") {
      AdaptiveOptions ao;
      if (!c.cfg.rtol.empty()) ao.rtol = std::strtod(c.cfg.rtol.c_str(), nullptr);
      ao.pair = c.cfg.pair;
      s = run_adaptive(*sr.model, cfg, ao, h);
    } else {
      s = run_euler(*sr.model, cfg, h);
    }
    r["exit_code"] = s.failed ? "1" : "0";
    summary_fields(fields_of(s), r);
    if (req_.keep_histories) {
      const std::string dir = req_.out_dir + "/runs/" + c.id;
      fs::create_directories(dir);
      h.write_csv(dir + "/history.csv");
    }
    measure(h, r["converged"] == "true", r, res.events);
  } catch (const std::exception& e) {
    // What `lpesim run` would have refused with exit code 2.
    res.unrunnable = true;
    r["exit_code"] = "2";
    r["converged"] = "false";
    r["failure_reason"] = one_line(std::string("run did not complete: ") + e.what());
  }
  return res;
}

Result Population::finish_process(const Case& c, const std::string& dir, const ProcessResult& pr) const {
  Result res;
  res.row = base_row(c);
  Row& r = res.row;
  r["exit_code"] = std::to_string(pr.exit_code);
  if (pr.exit_code == 0 || pr.exit_code == 1) {
    try {
      summary_fields(read_summary_fields(dir + "/summary.json"), r);
      History h = read_history_csv(dir + "/history.csv");
      measure(h, r["converged"] == "true", r, res.events);
      if (!req_.keep_histories) fs::remove(dir + "/history.csv");
      return res;
    } catch (const std::exception& e) {
      r["failure_reason"] = one_line(e.what());
    }
  }
  res.unrunnable = true;
  r["converged"] = "false";
  std::ifstream log(dir + "/log.txt");
  std::string last, line;
  while (std::getline(log, line))
    if (!line.empty()) last = line;
  if (get(r, "failure_reason").empty())
    r["failure_reason"] = one_line(pr.what.empty() ? "run did not complete (exit " + std::to_string(pr.exit_code) + "): " + last
                                                   : pr.what);
  return res;
}

int Population::run() {
  const auto t0 = Clock::now();
  for (const Scenario& sc : scs_)
    for (const StudyConfig& cfg : cfgs_)
      for (int e = 0; e < req_.engines; ++e) {
        Case c;
        c.sc = &sc;
        c.cfg = cfg;
        c.engine = e;
        std::string id = sc.name + "__" + cfg.solver + "__" + cfg.label() + "__engine=" + std::to_string(e);
        for (char& ch : id)
          if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' || ch == '=' || ch == '_')) ch = '_';
        c.id = id;
        cases_.push_back(c);
      }
  // This rank's share: every size-th case (neighbouring engines cost alike, so dealing them in
  // turn balances the ranks).
  std::vector<size_t> mine;
  for (size_t k = static_cast<size_t>(w_.rank); k < cases_.size(); k += static_cast<size_t>(w_.size)) mine.push_back(k);

  std::vector<std::pair<size_t, Result>> done(mine.size());
  std::atomic<size_t> finished{0};
  const bool show = req_.progress && w_.rank == 0 && isatty(STDERR_FILENO);
  auto progress = [&](bool last) {
    if (!show) return;
    const double el = std::chrono::duration<double>(Clock::now() - t0).count();
    std::fprintf(stderr, "\r  [%zu/%zu on rank 0] %.0f s", finished.load(), mine.size(), el);
    if (last) std::fprintf(stderr, "\r%60s\r", "");
  };
  if (show)
    std::fprintf(stderr, "lpesim study: %zu engine runs (%s, %d worker%s%s)\n", cases_.size(), req_.cases.c_str(), req_.jobs,
                 req_.jobs == 1 ? "" : "s", w_.size > 1 ? (", " + std::to_string(w_.size) + " MPI ranks").c_str() : "");
  if (req_.cases == "threads") {
    std::atomic<size_t> next{0};
    auto worker = [&]() {
      for (size_t i; (i = next.fetch_add(1)) < mine.size();) {
        done[i] = {mine[i], run_in_process(cases_[mine[i]])};
        ++finished;
      }
    };
    std::vector<std::thread> pool;
    const int n = std::min<int>(req_.jobs, static_cast<int>(std::max<size_t>(mine.size(), 1)));
    for (int t = 1; t < n; ++t) pool.emplace_back(worker);
    // The calling thread works too; the progress line is drawn between its cases.
    std::thread ticker;
    std::atomic<bool> stop{false};
    if (show)
      ticker = std::thread([&]() {
        while (!stop) {
          progress(false);
          std::this_thread::sleep_for(std::chrono::milliseconds(500));
        }
      });
    worker();
    for (auto& t : pool) t.join();
    stop = true;
    if (ticker.joinable()) ticker.join();
  } else {
    std::vector<ProcessJob> jobs;
    std::vector<std::string> dirs;
    for (size_t k : mine) {
      const Case& c = cases_[k];
      const std::string dir = req_.out_dir + "/runs/" + c.id;
      fs::create_directories(dir);
      ProcessJob j;
      j.argv = {p_.exe};
      for (auto& a : run_args(c, p_.engine, c.sc->path, req_.output_interval_s)) j.argv.push_back(a);
      j.argv.insert(j.argv.end(), {"--out", dir, "--quiet", "--max-wall", num(sweep_.max_wall_s)});
      j.log_path = dir + "/log.txt";
      j.kill_after_s = 2.0 * sweep_.max_wall_s + 60.0;
      jobs.push_back(j);
      dirs.push_back(dir);
    }
    run_processes(jobs, req_.jobs, [&](size_t i, const ProcessResult& pr) {
      done[i] = {mine[i], finish_process(cases_[mine[i]], dirs[i], pr)};
      ++finished;
      progress(false);
    });
  }
  progress(true);

  std::vector<Result> results(cases_.size());
  if (w_.size > 1) {
    std::vector<std::string> texts = mpi::gather(pack(done));
    for (auto& t : texts) unpack(t, results);
  } else {
    for (auto& [k, r] : done) results[k] = std::move(r);
  }
  int unrunnable = 0;
  for (auto& r : results) unrunnable += r.unrunnable;
  if (w_.rank == 0) {
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    write_outputs(results, wall);
    int conv = 0;
    for (auto& r : results) conv += get(r.row, "converged") == "true";
    out_ << "lpesim study: " << results.size() << " engine runs, " << conv << " converged, " << unrunnable
         << " could not run; " << num(wall) << " s wall; results in " << req_.out_dir << "\n";
  }
  return unrunnable ? 1 : 0;
}

void Population::write_outputs(const std::vector<Result>& results, double wall_s) {
  std::string methods;
  for (auto& c : cfgs_) methods += (methods.empty() ? "" : ", ") + c.solver + " " + c.label();
  std::string scen;
  for (auto& s : scs_) scen += (scen.empty() ? "" : ", ") + s.name + " (" + rel(s.path, p_.source) + ")";
  std::string head = "# lpesim study --engines " + std::to_string(req_.engines) + "; scenario " + scen + "; method " +
                     methods + "; engine " + rel(p_.engine, p_.source);
  if (req_.output_interval_s > 0) head += "; output interval " + short_number(req_.output_interval_s) + " s";
  head += "\n";

  // The columns: the run's, the end values the history has, the events in the history's order.
  std::vector<std::string> ends, events;
  for (const Result& r : results) {
    for (const std::string& c : kEndColumns)
      if (r.row.count("end_" + c) && std::find(ends.begin(), ends.end(), "end_" + c) == ends.end()) ends.push_back("end_" + c);
    for (const std::string& e : r.events)
      if (std::find(events.begin(), events.end(), e) == events.end()) events.push_back(e);
  }
  std::vector<std::string> cols = {"scenario", "solver", "config", "engine_index", "converged", "exit_code",
                                   "t_reached_s", "steps", "failed_steps", "steps_rejected", "algebraic_solves",
                                   "nonlinear_iterations", "residual_evaluations", "jacobian_evaluations",
                                   "max_scaled_residual", "wall_time_s", "failure_t_s", "failure_reason"};
  cols.insert(cols.end(), ends.begin(), ends.end());
  cols.insert(cols.end(), events.begin(), events.end());
  cols.push_back("command");
  std::vector<Row> rows;
  for (auto& r : results) rows.push_back(r.row);
  write_csv(req_.out_dir + "/runs.csv", cols, rows, head);

  // aggregate.csv: per scenario and method, each quantity's distribution over the engines that
  // have it (the end values: converged engines; an event: the engines in which it happened).
  std::vector<std::string> qs = ends;
  qs.insert(qs.end(), events.begin(), events.end());
  for (const char* k : {"t_reached_s", "steps", "residual_evaluations", "wall_time_s"}) qs.push_back(k);
  std::vector<Row> agg;
  std::vector<std::string> groups;
  for (const Row& r : rows) {
    const std::string g = get(r, "scenario") + "\t" + get(r, "solver") + "\t" + get(r, "config");
    if (std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
  }
  for (const std::string& g : groups) {
    std::vector<const Row*> in;
    for (const Row& r : rows)
      if (get(r, "scenario") + "\t" + get(r, "solver") + "\t" + get(r, "config") == g) in.push_back(&r);
    int conv = 0;
    for (const Row* r : in) conv += get(*r, "converged") == "true";
    for (const std::string& q : qs) {
      std::vector<double> v;
      double sum = 0;
      for (const Row* r : in) {
        const double x = as_num(*r, q);
        if (std::isfinite(x)) v.push_back(x), sum += x;
      }
      Row a;
      a["scenario"] = in.front()->at("scenario");
      a["solver"] = in.front()->at("solver");
      a["config"] = in.front()->at("config");
      a["quantity"] = q;
      a["engines"] = std::to_string(in.size());
      a["converged"] = std::to_string(conv);
      a["n"] = std::to_string(v.size());
      if (!v.empty()) {
        const double mean = sum / static_cast<double>(v.size());
        double ss = 0;
        for (double x : v) ss += (x - mean) * (x - mean);
        std::sort(v.begin(), v.end());
        a["mean"] = num(mean);
        a["sd"] = v.size() > 1 ? num(std::sqrt(ss / static_cast<double>(v.size() - 1))) : "";
        a["min"] = num(v.front());
        a["max"] = num(v.back());
        for (auto [name, p] : std::vector<std::pair<const char*, double>>{
                 {"p01", 0.01}, {"p05", 0.05}, {"p50", 0.5}, {"p95", 0.95}, {"p99", 0.99}})
          a[name] = num(percentile(v, p));
      }
      agg.push_back(a);
    }
  }
  const std::vector<std::string> agg_cols = {"scenario", "solver", "config", "quantity", "engines", "converged", "n",
                                             "mean", "sd", "min", "p01", "p05", "p50", "p95", "p99", "max"};
  write_csv(req_.out_dir + "/aggregate.csv", agg_cols, agg, head);

  // tables.md: what the README quotes, with the study's wall and CPU time (not in the CSVs,
  // which are the same however the study ran).
  rusage self{}, kids{};
  getrusage(RUSAGE_SELF, &self);
  getrusage(RUSAGE_CHILDREN, &kids);
  auto secs = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  const double cpu = secs(self.ru_utime) + secs(self.ru_stime) + secs(kids.ru_utime) + secs(kids.ru_stime);
  std::ostringstream o;
  o << "<!-- " << head.substr(2, head.size() - 3) << " -->\n\n";
  o << "Ran " << results.size() << " engine runs (" << req_.cases << ", --jobs " << req_.jobs;
  if (w_.size > 1) o << ", " << w_.size << " MPI ranks";
  o << ") in " << num(wall_s) << " s wall";
  if (w_.size == 1) o << ", " << num(cpu) << " s CPU";
  o << ".\n\n";
  for (const std::string& g : groups) {
    std::vector<const Row*> in;
    for (const Row& r : rows)
      if (get(r, "scenario") + "\t" + get(r, "solver") + "\t" + get(r, "config") == g) in.push_back(&r);
    const Row& f = *in.front();
    int conv = 0;
    std::map<std::string, std::vector<std::string>> why;
    for (const Row* r : in) {
      if (get(*r, "converged") == "true") ++conv;
      else {
        std::string w = get(*r, "failure_reason");
        // Group by the reason without its numbers' tail: the first 80 characters.
        why[w.substr(0, 80)].push_back(get(*r, "engine_index"));
      }
    }
    o << "### " << get(f, "scenario") << ", " << get(f, "solver") << " `" << get(f, "config") << "`: " << conv << " of "
      << in.size() << " engines reach the end\n\n";
    if (!why.empty()) {
      o << "| failures | engines | reason |\n|---|---|---|\n";
      for (auto& [w, es] : why) {
        std::string list;
        for (size_t i = 0; i < es.size() && i < 10; ++i) list += (i ? " " : "") + es[i];
        if (es.size() > 10) list += " ...";
        std::string ww = w;
        std::replace(ww.begin(), ww.end(), '|', '/');
        o << "| " << es.size() << " | " << list << " | " << ww << " |\n";
      }
      o << "\n";
    }
    o << "| quantity | n | mean | sd | min | p01 | p50 | p99 | max |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const Row& a : agg) {
      if (get(a, "scenario") != get(f, "scenario") || get(a, "solver") != get(f, "solver") ||
          get(a, "config") != get(f, "config"))
        continue;
      const std::string q = get(a, "quantity");
      if (q.rfind("t_fill", 0) == 0) continue;  // in aggregate.csv; the tables keep the ignitions
      o << "| " << q << " | " << get(a, "n") << " | " << get(a, "mean") << " | " << get(a, "sd") << " | " << get(a, "min")
        << " | " << get(a, "p01") << " | " << get(a, "p50") << " | " << get(a, "p99") << " | " << get(a, "max") << " |\n";
    }
    o << "\n";
  }
  write_file_atomically(req_.out_dir + "/tables.md", o.str());
}

}  // namespace

int population_study(const StudyRequest& req, std::ostream& out, std::ostream& err_in) {
  const int launched = mpi::launched_size();
  if ((req.mpi || launched > 1) && !mpi::built_with_mpi()) {
    err_in << "lpesim study: " << (req.mpi ? "--mpi" : "started by mpirun with " + std::to_string(launched) + " ranks")
           << ", but this lpesim was built without MPI (configure with -DLPESIM_MPI=ON and Debian's libopenmpi-dev)"
           << (req.mpi ? "" : "; every rank would run the whole study") << "\n";
    return 2;
  }
  mpi::World w;
  if (req.mpi || launched > 0) {
    if (const std::string why = mpi::load_error(); !why.empty()) {
      err_in << "lpesim study: " << (req.mpi ? "--mpi" : "started by mpirun") << ": " << why << "\n";
      return 2;
    }
    w = mpi::init();
  }
  // Only rank 0 speaks: every rank reads the same inputs and meets the same errors. A rank's
  // own error (a file it cannot read) is said when rank 0 had none.
  std::ostringstream quiet, rank_err;
  std::ostream& err = w.rank == 0 ? err_in : rank_err;
  std::ostream& o = w.rank == 0 ? out : quiet;
  auto done = [&](int rc) {
    if (w.active) rc = mpi::max_over_ranks(rc);
    mpi::finalize();
    return rc;
  };
  const StudyPaths p = study_paths(req);
  SweepFile sweep;
  std::vector<Scenario> scs;
  std::vector<StudyConfig> cfgs;
  std::unique_ptr<SizedEngine> sized;
  int input_rc = 0;
  try {
    if (req.out_dir.empty()) throw model::InputError("--out DIR is required");
    if (req.jobs < 1) throw model::InputError("--jobs must be at least 1");
    if (req.cases != "threads" && req.cases != "processes")
      throw model::InputError("--cases must be 'threads' or 'processes', got '" + req.cases + "'");
    if (req.cases == "processes" && p.exe.empty()) throw model::InputError("--cases processes needs the lpesim program");
    sweep = read_sweep(p.sweep);
    const std::vector<std::string> names = req.solvers.empty() ? std::vector<std::string>{"nested"} : req.solvers;
    for (const std::string& n : names) {
      auto it = std::find_if(sweep.solvers.begin(), sweep.solvers.end(), [&](const SolverSweep& s) { return s.name == n; });
      if (it == sweep.solvers.end()) throw model::InputError("--solvers: '" + n + "' has no [[solver]] entry in " + p.sweep);
      const solvers::BackendInfo* b = solvers::find_backend(it->backend());
      if (!b) throw model::InputError(p.sweep + ": [[solver]] '" + n + "' is not a back end");
      StudyConfig c = it->configs(false).front();  // as shipped
      const bool dae = b->kind == solvers::BackendKind::Dae;
      if (req.dt_s > 0) {
        if (dae || c.integrator != "euler")
          throw model::InputError("--dt is the Euler step; '" + n + "' chooses its own steps (its setting is --rtol)");
        c.dt_s = req.dt_s;
      }
      if (!req.rtol.empty()) {
        if (dae) c.options["rtol"] = req.rtol;
        else if (c.integrator == "adaptive") c.rtol = req.rtol;
        else throw model::InputError("--rtol is an adaptive method's or a DAE back end's; '" + n + "' is fixed-step Euler (its setting is --dt)");
      }
      solvers::OptionMap m(c.options);
      try {
        solvers::check_options(*b, m);
      } catch (const solvers::OptionError& e) {
        throw model::InputError(p.sweep + ": [[solver]] '" + n + "': " + e.what());
      }
      cfgs.push_back(c);
    }
    const std::vector<std::string> files = scenario_files(p.scenarios);
    std::set<std::string> found;
    for (auto& f : files) {
      Scenario s = read_scenario(f);
      found.insert(s.name);
      const bool named = std::find(req.scenarios.begin(), req.scenarios.end(), s.name) != req.scenarios.end();
      if (named && s.mc_engines <= 0)
        throw model::InputError("--engines: scenario '" + s.name + "' (" + f + ") is not a Monte Carlo scenario (no [monte_carlo])");
      if (s.mc_engines <= 0 || (!req.scenarios.empty() && !named)) continue;
      // Its elements exist in this engine (prepare_scenario_run), and every engine of it runs
      // on the same time grid: one no run can take is a bad input of the study, not a failure
      // of each of its runs.
      for (const StudyConfig& c : cfgs) {
        ScenarioRun sr = prepare_scenario_run(p.engine, s, 0);
        const bool euler = c.integrator == "euler" && solvers::find_backend(c.backend())->kind != solvers::BackendKind::Dae;
        try {
          check_time_grid(run_config(sr, s, c, req.output_interval_s, 0), euler);
        } catch (const std::invalid_argument& e) {
          throw model::InputError("scenario '" + s.name + "', " + c.solver + ": " + e.what());
        }
      }
      scs.push_back(std::move(s));
    }
    for (const auto& n : req.scenarios)
      if (!found.count(n)) throw model::InputError("--scenarios: no scenario named '" + n + "' in " + p.scenarios);
    if (scs.empty()) throw model::InputError("--engines: no Monte Carlo scenario in " + p.scenarios);
    if (req.cases == "threads") sized = std::make_unique<SizedEngine>(read_sized_engine(p.engine));
  } catch (const model::InputError& e) {
    err << "lpesim study: bad input: " << e.what() << "\n";
    input_rc = 2;
  } catch (const std::runtime_error& e) {
    err << "lpesim study: bad input: " << e.what() << "\n";
    input_rc = 2;
  }
  if (input_rc == 0) try {
      fs::create_directories(req.out_dir + "/runs");
    } catch (const fs::filesystem_error& e) {
      err << "lpesim study: cannot create the output folder: " << e.what() << "\n";
      input_rc = 2;
    }
  // Every rank runs, or none: the ranks meet in the same collective calls.
  if (w.active) {
    const int any = mpi::max_over_ranks(input_rc), rank0 = mpi::max_over_ranks(w.rank == 0 ? input_rc : 0);
    if (w.rank > 0 && input_rc != 0 && rank0 == 0) err_in << "lpesim study (MPI rank " << w.rank << "): " << rank_err.str();
    if (any != 0) input_rc = 2;
  }
  if (input_rc != 0) {
    mpi::finalize();
    return input_rc;
  }
  Population pop(req, p, std::move(sweep), std::move(scs), std::move(cfgs), w, o, err);
  pop.set_sized_engine(std::move(sized));
  int rc = pop.run();
  if (w.rank == 0 && !req.keep_histories && req.cases == "threads") {
    std::error_code ec;
    fs::remove(req.out_dir + "/runs", ec);  // empty: nothing was written per engine
  }
  return done(rc);
}

}  // namespace lpesim::experiments
