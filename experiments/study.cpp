#include "experiments/study.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "experiments/history.hpp"
#include "experiments/scenario.hpp"
#include "experiments/study_fingerprint.hpp"
#include "experiments/study_metrics.hpp"
#include "experiments/study_mpi.hpp"
#include "experiments/study_population.hpp"
#include "experiments/study_process.hpp"
#include "experiments/study_paths.hpp"
#include "experiments/study_rows.hpp"
#include "experiments/study_sweep.hpp"
#include "model/engine_input.hpp"
#include "solvers/registry.hpp"

namespace fs = std::filesystem;

namespace lpesim::experiments {

namespace {

using namespace study_rows;

constexpr double kErrorGoal = 0.01;   // "1 % error" of the ranking
constexpr double kEventWindow = 0.01; // +-10 ms around ignitions excluded from the *_outside maxima

// ---- rows on disk ---------------------------------------------------------------------------
void write_row(const std::string& path, const Row& r) {
  std::string t;
  for (auto& [k, v] : r) {
    std::string vv = v;
    std::replace(vv.begin(), vv.end(), '\n', ' ');
    std::replace(vv.begin(), vv.end(), '\t', ' ');
    t += k + "\t" + vv + "\n";
  }
  write_file_atomically(path, t);
}
bool read_row(const std::string& path, Row& r) {
  std::ifstream in(path);
  if (!in) return false;
  for (std::string line; std::getline(in, line);) {
    auto tab = line.find('\t');
    if (tab != std::string::npos) r[line.substr(0, tab)] = line.substr(tab + 1);
  }
  return !r.empty();
}

// ---- summary.json of `lpesim run` (history.cpp writes and reads it with nlohmann_json) ---------
// A row holds one line per field (row.tsv): a reason's tabs and newlines become spaces.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\t' || c == '\r') c = ' ';
  return s;
}

void read_summary(const std::string& path, Row& r) {
  if (!std::filesystem::exists(path)) return;  // the run died before its summary: no "summary" field
  std::map<std::string, std::string> f;
  try {
    f = read_summary_fields(path);
  } catch (const std::runtime_error& e) {
    // Not a result (summaries are written atomically, so this is a foreign file): said, not read.
    r["converged"] = "false";
    r["failure_reason"] = one_line(e.what());
    return;
  }
  r["summary"] = "yes";
  auto get = [&](const std::string& k) {
    auto it = f.find(k);
    return it == f.end() ? std::string() : it->second;
  };
  for (const char* k : {"converged", "t_end_s", "steps", "nonlinear_iterations", "residual_evaluations",
                        "jacobian_evaluations", "linear_solves", "failed_steps", "max_scaled_residual", "wall_time_s",
                        "max_step_iterations", "max_step_iterations_t_s", "mode_changes"})
    r[k == std::string("t_end_s") ? "t_reached_s" : k] = get(k);
  if (f.count("failure.t_s")) {
    r["failure_t_s"] = get("failure.t_s");
    r["failure_step"] = get("failure.step");
    r["failure_reason"] = one_line(get("failure.reason"));
  }
}

// ---- cases ------------------------------------------------------------------------------------
struct Case {
  std::string stage;  // reference | sweep | scenario
  const Scenario* sc = nullptr;
  int engine_index = -1;  // Monte Carlo engine, else -1
  StudyConfig cfg;
  std::string setting;  // "", "dt=...", "rtol=...", "engine=..."
  std::string role;     // stage 2: shipped, best or shipped+best (stage 1: found from the sweep)
  std::string id;
  std::string dir;
};

std::string sanitize(std::string s) {
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '=' || c == '_')) c = '_';
  return s;
}

std::string make_id(const Case& c) {
  std::string id = c.stage == "reference" ? "reference" : c.cfg.solver + "__" + c.cfg.label();
  id = c.sc->name + "__" + id;
  if (!c.setting.empty()) id += "__" + c.setting;
  return sanitize(id);
}

std::string rel(const std::string& path, const std::string& base) {
  std::error_code ec;
  fs::path r = fs::relative(fs::absolute(path), fs::absolute(base), ec);
  if (ec || r.empty() || r.string().rfind("..", 0) == 0) return path;
  return r.string();
}


std::vector<std::string> run_args(const Case& c, const StudyPaths& p, const std::string& out, double max_wall) {
  std::vector<std::string> a{"run", p.engine, "--scenario", c.sc->path};
  if (c.engine_index >= 0) a.insert(a.end(), {"--engine-index", std::to_string(c.engine_index)});
  for (auto& x : c.cfg.args()) a.push_back(x);
  a.insert(a.end(), {"--out", out, "--quiet", "--max-wall", num(max_wall)});
  return a;
}

std::string command_text(const Case& c, const StudyPaths& p) {
  std::string s = "build/lpesim";
  StudyPaths q = p;
  q.engine = rel(p.engine, p.source);
  Case cc = c;
  Scenario copy = *c.sc;
  copy.path = rel(c.sc->path, p.source);
  cc.sc = &copy;
  for (auto& a : run_args(cc, q, "OUT", 0)) {
    if (a == "--max-wall") break;
    s += " " + shell_quote(a);
  }
  return s;
}

// ---- the study --------------------------------------------------------------------------------
class Study {
 public:
  Study(const StudyRequest& req, StudyPaths p, SweepFile sweep, std::vector<Scenario> scs, std::ostream& out, std::ostream& err)
      : req_(req), p_(std::move(p)), sweep_(std::move(sweep)), scs_(std::move(scs)), out_(out), err_(err) {}

  int run();

 private:
  void execute(std::vector<Case>& cases, const std::string& what);
  void finish_case(const Case& c, const ProcessResult& pr);
  void add_metrics(const Case& c, Row& r);
  const History* reference_history(const Scenario& sc, int engine);
  StudyConfig best_of(const std::string& solver, const StudyConfig& shipped);
  void write_outputs();
  using Rows = std::vector<std::map<std::string, std::string>>;
  void write_tables(const Rows& runs, const Rows& conv, const Rows& best, const std::string& head);
  double max_wall() const { return req_.quick ? sweep_.quick_max_wall_s : sweep_.max_wall_s; }
  // The `lpesim run` process of case c writing into out (its log there too); killed if it
  // outlives its own --max-wall by far (a hang the run cannot notice).
  ProcessJob job(const Case& c, const std::string& out) const {
    ProcessJob j;
    j.argv = {p_.exe};
    for (auto& a : run_args(c, p_, out, max_wall())) j.argv.push_back(a);
    j.log_path = out + "/log.txt";
    j.kill_after_s = 2.0 * max_wall() + 60.0;
    return j;
  }
  bool is_dae(const std::string& solver) const {
    const solvers::BackendInfo* b = solvers::find_backend(solver);
    return b && b->kind == solvers::BackendKind::Dae;
  }

  const StudyRequest& req_;
  StudyPaths p_;
  SweepFile sweep_;
  std::vector<Scenario> scs_;
  std::ostream& out_;
  std::ostream& err_;
  std::vector<Case> all_;            // every case in study order
  std::map<std::string, Row> rows_;  // by case id
  std::map<std::string, History> ref_hist_;
  std::map<std::string, std::pair<double, double>> design_;  // scenario/engine -> (p_cc, omega) design values
  std::map<std::string, StudyConfig> shipped_, best_;
  int unrunnable_ = 0;
};

void Study::execute(std::vector<Case>& cases, const std::string& what) {
  std::vector<ProcessJob> jobs;
  std::vector<size_t> which;
  for (size_t i = 0; i < cases.size(); ++i) {
    Case& c = cases[i];
    c.id = make_id(c);
    c.dir = req_.out_dir + "/runs/" + c.id;
    all_.push_back(c);
    Row r;
    if (read_row(c.dir + "/row.tsv", r)) {  // finished in an earlier, stopped study
      rows_[c.id] = r;
      continue;
    }
    if (rows_.count(c.id)) continue;  // the same case twice in this study (shipped = best)
    fs::create_directories(c.dir);
    jobs.push_back(job(c, c.dir));
    which.push_back(i);
    rows_[c.id] = Row{};  // reserved
  }
  const bool show = req_.progress && isatty(STDERR_FILENO);
  size_t finished = 0;
  if (show && !jobs.empty()) std::fprintf(stderr, "lpesim study: %s: %zu runs\n", what.c_str(), jobs.size());
  run_processes(jobs, req_.jobs, [&](size_t k, const ProcessResult& pr) {
    finish_case(cases[which[k]], pr);
    ++finished;
    if (show)
      std::fprintf(stderr, "\r  [%zu/%zu] %-70.70s", finished, jobs.size(), cases[which[k]].id.c_str());
  });
  if (show && !jobs.empty()) std::fprintf(stderr, "\r%90s\r", "");
}

void Study::finish_case(const Case& c, const ProcessResult& pr) {
  Row r;
  r["stage"] = c.stage;
  r["solver"] = c.cfg.solver;
  r["config"] = c.stage == "reference" ? "reference " + c.cfg.label() : c.cfg.label();
  r["scenario"] = c.sc->name;
  r["setting"] = c.setting;
  r["engine_index"] = c.engine_index >= 0 ? std::to_string(c.engine_index) : "";
  r["exit_code"] = std::to_string(pr.exit_code);
  r["command"] = command_text(c, p_);
  read_summary(c.dir + "/summary.json", r);
  if (pr.exit_code != 0 && pr.exit_code != 1) {
    // Not a simulation that failed: the run itself did not happen (bad option, crash, kill).
    ++unrunnable_;
    std::ifstream log(c.dir + "/log.txt");
    std::string last, line;
    while (std::getline(log, line))
      if (!line.empty()) last = line;
    r["converged"] = "false";
    r["failure_reason"] = pr.what.empty() ? "run did not complete (exit " + std::to_string(pr.exit_code) + "): " + last
                                          : pr.what;
  }
  r["wall_time_runs"] = get(r, "wall_time_s");
  rows_[c.id] = r;
  write_row(c.dir + "/row.tsv", r);
}

const History* Study::reference_history(const Scenario& sc, int engine) {
  const std::string key = sc.name + "#" + std::to_string(engine);
  auto it = ref_hist_.find(key);
  if (it != ref_hist_.end()) return &it->second;
  Case c;
  c.stage = "reference";
  c.sc = &sc;
  c.engine_index = engine;
  c.cfg = sweep_.reference;
  c.setting = engine >= 0 ? "engine=" + std::to_string(engine) : "";
  const std::string path = req_.out_dir + "/runs/" + make_id(c) + "/history.csv";
  try {
    ref_hist_[key] = read_history_csv(path);
  } catch (const std::exception&) {
    return nullptr;
  }
  return &ref_hist_[key];
}

void Study::add_metrics(const Case& c, Row& r) {
  if (c.stage == "reference" || r.count("err_pcc_max") || get(r, "summary") != "yes") return;
  if (get(r, "converged") != "true") return;
  const History* ref = reference_history(*c.sc, c.engine_index);
  const std::string key = c.sc->name + "#" + std::to_string(c.engine_index);
  if (!design_.count(key)) {
    ScenarioRun sr = prepare_scenario_run(p_.engine, *c.sc, std::max(0, c.engine_index));
    const model::EngineModel& m = *sr.model;
    std::vector<double> ys = m.design_states(), xs = m.design_unknowns();
    double pcc = 0, om = 0;
    for (auto& hc : m.history_columns()) {
      double v = hc.state >= 0 ? ys[hc.state] : xs[hc.var];
      if (hc.name == "p_cc_Pa") pcc = v;
      if (hc.name == "omega_rad_s") om = v;
    }
    design_[key] = {pcc, om};
  }
  History run;
  try {
    run = read_history_csv(c.dir + "/history.csv");
  } catch (const std::exception& e) {
    r["metrics_error"] = e.what();
    return;
  }
  if (!ref) {
    r["metrics_error"] = "no reference history for " + key;
    return;
  }
  const auto [pcc, om] = design_[key];
  const double p_amb = 101325.0;
  Accuracy a = compare_runs(run, *ref, pcc, om, p_amb, kEventWindow, "p_cc_Pa", "omega_rad_s", {"p_cc_Pa", "p_gg_Pa"});
  r["err_pcc_max"] = num(a.pcc_max);
  r["err_omega_max"] = num(a.omega_max);
  r["err_pcc_max_outside_events"] = num(a.pcc_max_outside);
  r["err_omega_max_outside_events"] = num(a.omega_max_outside);
  r["err_pcc_l2"] = num(a.pcc_rms);
  r["err_omega_l2"] = num(a.omega_rms);
  r["err_pcc_end"] = num(a.pcc_end);
  r["err_omega_end"] = num(a.omega_end);
  r["event_dt_max_s"] = num(a.event_dt_max_s);
  r["events_missing"] = std::to_string(a.events_missing);
  write_row(c.dir + "/row.tsv", r);
  if (!req_.keep_histories) fs::remove(c.dir + "/history.csv");
}

// The furthest; among complete runs those within the error goal first, then the fewest
// residual evaluations, then the shipped order.
StudyConfig Study::best_of(const std::string& solver, const StudyConfig& shipped) {
  const Row* best = nullptr;
  const Case* best_case = nullptr;
  auto better = [](const Row& a, const Row& b) {
    double ta = as_num(a, "t_reached_s"), tb = as_num(b, "t_reached_s");
    bool ca = get(a, "converged") == "true", cb = get(b, "converged") == "true";
    if (ca != cb) return ca;
    if (!ca) return ta > tb + 1e-12;
    auto ok = [](const Row& r) {
      return as_num(r, "err_pcc_max_outside_events") <= kErrorGoal && as_num(r, "err_omega_max_outside_events") <= kErrorGoal;
    };
    if (ok(a) != ok(b)) return ok(a);
    return as_num(a, "residual_evaluations") < as_num(b, "residual_evaluations");
  };
  for (const Case& c : all_) {
    if (c.stage != "sweep" || c.cfg.solver != solver) continue;
    const Row& r = rows_[c.id];
    if (get(r, "summary") != "yes") continue;
    if (!best || better(r, *best)) best = &r, best_case = &c;
  }
  return best_case ? best_case->cfg : shipped;
}

int Study::run() {
  const bool quick = req_.quick;
  const Scenario* nominal = nullptr;
  for (auto& s : scs_)
    if (s.name == "nominal") nominal = &s;
  if (!nominal) {
    err_ << "lpesim study: the sweep needs the scenario 'nominal' (" << p_.scenarios << "/nominal.toml)\n";
    return 2;
  }
  std::vector<const SolverSweep*> solvers;
  for (auto& s : sweep_.solvers) {
    if (!req_.solvers.empty()) {
      if (std::find(req_.solvers.begin(), req_.solvers.end(), s.name) == req_.solvers.end()) continue;
    } else if (quick && !s.quick) {
      continue;
    }
    solvers.push_back(&s);
  }
  auto engines_of = [&](const Scenario& s) {
    std::vector<int> e;
    if (s.mc_engines <= 0) return std::vector<int>{-1};
    const int n = quick ? std::min(s.mc_engines, s.mc_quick_engines) : s.mc_engines;
    for (int i = 0; i < n; ++i) e.push_back(i);
    return e;
  };

  // Stage 0.
  std::vector<Case> refs;
  for (auto& s : scs_)
    for (int e : engines_of(s)) {
      Case c;
      c.stage = "reference";
      c.sc = &s;
      c.engine_index = e;
      c.cfg = sweep_.reference;
      c.setting = e >= 0 ? "engine=" + std::to_string(e) : "";
      refs.push_back(c);
    }
  execute(refs, "references (" + sweep_.reference.label() + ")");

  // Stage 1.
  std::vector<Case> sweep;
  for (const SolverSweep* s : solvers)
    for (const StudyConfig& cfg : s->configs(quick)) {
      Case c;
      c.stage = "sweep";
      c.sc = nominal;
      c.cfg = cfg;
      sweep.push_back(c);
    }
  execute(sweep, "sweep on the nominal start-up");
  for (const Case& c : all_)
    if (c.stage == "sweep") add_metrics(c, rows_[c.id]);
  for (const SolverSweep* s : solvers) {
    std::vector<StudyConfig> cs = s->configs(quick);
    shipped_[s->name] = cs.front();
    best_[s->name] = best_of(s->name, cs.front());
  }

  // Stage 2.
  std::vector<Case> rest;
  for (auto& sc : scs_) {
    if (&sc == nominal) continue;
    for (const SolverSweep* s : solvers) {
      const bool dae = is_dae(s->name);
      if (dae && sc.guess == "cold") continue;  // a DAE integrator has no per-step guess
      std::vector<std::pair<StudyConfig, std::string>> cfgs;
      if (best_[s->name] == shipped_[s->name]) {
        cfgs.push_back({shipped_[s->name], "shipped+best"});
      } else {
        cfgs.push_back({shipped_[s->name], "shipped"});
        cfgs.push_back({best_[s->name], "best"});
      }
      for (const auto& [base, base_role] : cfgs) {
        std::vector<std::pair<StudyConfig, std::string>> settings;
        const bool adaptive = s->integrator == "adaptive";  // its work-precision setting is its rtol
        if (!sc.dt_sweep_s.empty() && !dae && !adaptive) {
          for (double dt : sc.dt_sweep_s) {
            StudyConfig c = base;
            c.dt_s = dt;
            settings.push_back({c, "dt=" + short_number(dt)});
          }
        } else if (!sc.dt_sweep_s.empty() && (dae || adaptive) && !s->rtol_sweep.empty()) {
          for (const std::string& rt : s->rtol_sweep) {
            StudyConfig c = base;
            if (adaptive) c.rtol = rt;
            else c.options["rtol"] = rt;
            settings.push_back({c, "rtol=" + rt});
          }
        } else {
          settings.push_back({base, ""});
        }
        for (auto& [cfg0, setting] : settings)
          for (int e : engines_of(sc)) {
            StudyConfig cfg = cfg0;
            if (!sc.guess.empty()) cfg.guess = "auto";  // the scenario's guess (cold) is the point of it
            Case c;
            c.stage = "scenario";
            c.sc = &sc;
            c.engine_index = e;
            c.cfg = cfg;
            c.role = base_role;
            c.setting = e >= 0 ? (setting.empty() ? "" : setting + "_") + "engine=" + std::to_string(e) : setting;
            rest.push_back(c);
          }
      }
    }
  }
  execute(rest, "shipped and best configurations on the other scenarios");
  for (const Case& c : all_) add_metrics(c, rows_[c.id]);

  // Timing repetitions of every converged run: the medians of the tables.
  const int repeats = quick ? 1 : sweep_.repeats;
  if (repeats > 1) {
    std::vector<ProcessJob> jobs;
    std::vector<std::string> ids;
    std::set<std::string> seen;
    for (const Case& c : all_) {
      Row& r = rows_[c.id];
      if (c.stage == "reference" || get(r, "converged") != "true" || !seen.insert(c.id).second) continue;
      int have = 1;
      for (char ch : get(r, "wall_time_runs")) have += ch == ' ';
      for (int k = have; k < repeats; ++k) {
        const std::string dir = c.dir + "/repeat" + std::to_string(k);
        fs::create_directories(dir);
        jobs.push_back(job(c, dir));
        ids.push_back(c.id);
      }
    }
    const bool show = req_.progress && isatty(STDERR_FILENO);
    if (show && !jobs.empty()) std::fprintf(stderr, "lpesim study: timing repetitions: %zu runs\n", jobs.size());
    size_t n = 0;
    run_processes(jobs, req_.jobs, [&](size_t k, const ProcessResult&) {
      Row rep;
      const std::string dir = req_.out_dir + "/runs/" + ids[k];
      // Which repeat this was: the job's --out is the last "repeatN" folder made for it.
      const std::string out = jobs[k].argv[std::find(jobs[k].argv.begin(), jobs[k].argv.end(), "--out") - jobs[k].argv.begin() + 1];
      read_summary(out + "/summary.json", rep);
      Row& r = rows_[ids[k]];
      if (get(rep, "converged") == "true") r["wall_time_runs"] += " " + get(rep, "wall_time_s");
      fs::remove_all(out);
      write_row(dir + "/row.tsv", r);
      if (show) std::fprintf(stderr, "\r  [%zu/%zu]", ++n, jobs.size());
    });
    if (show && !jobs.empty()) std::fprintf(stderr, "\r%40s\r", "");
  }
  write_outputs();
  out_ << "lpesim study: " << rows_.size() << " runs; results in " << req_.out_dir << "\n";
  return unrunnable_ ? 1 : 0;
}

// ---- outputs ----------------------------------------------------------------------------------
double median_of(const std::string& list) {
  std::vector<double> v;
  std::stringstream ss(list);
  for (double x; ss >> x;) v.push_back(x);
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}


void Study::write_outputs() {
  // The role of a configuration in the tables.
  auto role = [&](const Case& c) {
    if (c.stage == "reference") return std::string("reference");
    if (!c.role.empty()) return c.role;
    const bool sh = shipped_.count(c.cfg.solver) && c.cfg == shipped_[c.cfg.solver];
    const bool be = best_.count(c.cfg.solver) && c.cfg == best_[c.cfg.solver];
    return sh && be ? std::string("shipped+best") : sh ? "shipped" : be ? "best" : "sweep";
  };
  std::vector<Row> runs;
  std::set<std::string> seen;
  std::map<std::string, double> nested_wall;  // scenario/setting -> nested shipped median
  std::map<std::string, double> t_end;
  for (const Case& c : all_) {
    if (!seen.insert(c.id).second) continue;
    Row r = rows_[c.id];
    r["role"] = role(c);
    r["wall_time_s"] = num(median_of(get(r, "wall_time_runs")));
    if (!t_end.count(c.sc->name)) t_end[c.sc->name] = prepare_scenario_run(p_.engine, *c.sc, 0).t_end_s;
    r["t_end_s"] = num(t_end[c.sc->name]);
    runs.push_back(r);
    if (c.cfg.solver == "nested" && (r["role"] == "shipped" || r["role"] == "shipped+best") && get(r, "converged") == "true")
      nested_wall[c.sc->name + "|" + c.setting] = as_num(r, "wall_time_s");
  }
  // A reference that did not complete measures nothing: no errors against it.
  std::set<std::string> bad_ref;
  for (const Row& r : runs)
    if (get(r, "stage") == "reference" && get(r, "converged") != "true")
      bad_ref.insert(get(r, "scenario") + "|" + get(r, "engine_index"));
  for (Row& r : runs)
    if (get(r, "stage") != "reference" && bad_ref.count(get(r, "scenario") + "|" + get(r, "engine_index"))) {
      for (const char* k : {"err_pcc_max", "err_omega_max", "err_pcc_max_outside_events", "err_omega_max_outside_events",
                            "err_pcc_l2", "err_omega_l2", "err_pcc_end", "err_omega_end", "event_dt_max_s", "events_missing"})
        r.erase(k);
      r["metrics_error"] = "the reference run of this scenario did not complete";
    }
  for (Row& r : runs) {
    auto it = nested_wall.find(get(r, "scenario") + "|" + get(r, "setting"));
    if (it != nested_wall.end() && get(r, "converged") == "true")
      r["wall_ratio_to_nested"] = num(as_num(r, "wall_time_s") / it->second);
  }
  const std::string head = "# lpesim study" + std::string(req_.quick ? " --quick" : "") + "; sweep " +
                           rel(sweep_.path, p_.source) + "; engine " + rel(p_.engine, p_.source) +
                           "; reference " + sweep_.reference.solver + " " + sweep_.reference.label() + "\n";
  const std::vector<std::string> err_cols = {"err_pcc_max", "err_omega_max", "err_pcc_max_outside_events",
                                             "err_omega_max_outside_events", "err_pcc_l2", "err_omega_l2",
                                             "err_pcc_end", "err_omega_end", "event_dt_max_s", "events_missing"};
  std::vector<std::string> run_cols = {"stage", "role", "solver", "config", "scenario", "setting", "engine_index",
                                       "converged", "t_end_s", "t_reached_s", "steps", "failed_steps",
                                       "nonlinear_iterations", "residual_evaluations", "jacobian_evaluations",
                                       "linear_solves", "max_step_iterations", "max_step_iterations_t_s",
                                       "max_scaled_residual", "wall_time_s", "wall_time_runs", "wall_ratio_to_nested",
                                       "exit_code", "failure_t_s", "failure_step", "failure_reason"};
  run_cols.insert(run_cols.end(), err_cols.begin(), err_cols.end());
  run_cols.push_back("metrics_error");
  run_cols.push_back("command");
  write_csv(req_.out_dir + "/runs.csv", run_cols, runs, head);

  // convergence.csv: one row per solver x config x scenario.
  std::vector<Row> conv;
  std::map<std::string, size_t> at;
  for (const Row& r : runs) {
    if (get(r, "stage") == "reference") continue;
    std::string cfg = get(r, "config");
    const std::string setting = get(r, "setting");
    const std::string key = get(r, "solver") + "|" + cfg + "|" + get(r, "scenario");
    // Settings of a dt or rtol sweep are rows of work_precision.csv; here they are one config.
    if (!at.count(key)) {
      at[key] = conv.size();
      Row c;
      for (const char* k : {"solver", "config", "scenario", "role"}) c[k] = get(r, k);
      c["runs"] = "0";
      c["converged_runs"] = "0";
      conv.push_back(c);
    }
    Row& c = conv[at[key]];
    auto add = [&](const char* k) { c[k] = num((c.count(k) ? as_num(c, k) : 0.0) + (std::isfinite(as_num(r, k)) ? as_num(r, k) : 0.0)); };
    c["runs"] = std::to_string(std::stoi(c["runs"]) + 1);
    if (get(r, "converged") == "true") c["converged_runs"] = std::to_string(std::stoi(c["converged_runs"]) + 1);
    for (const char* k : {"steps", "failed_steps", "nonlinear_iterations", "residual_evaluations", "jacobian_evaluations",
                          "linear_solves", "wall_time_s"})
      add(k);
    const double tr = as_num(r, "t_reached_s");
    if (!c.count("t_reached_s") || tr < as_num(c, "t_reached_s")) c["t_reached_s"] = num(tr);
    c["t_end_s"] = get(r, "t_end_s");
    if (get(r, "converged") != "true" && !c.count("first_failure"))
      c["first_failure"] = "t = " + get(r, "failure_t_s") + " s (" + setting + "): " + get(r, "failure_reason");
  }
  write_csv(req_.out_dir + "/convergence.csv",
            {"solver", "config", "role", "scenario", "runs", "converged_runs", "t_end_s", "t_reached_s", "steps",
             "failed_steps", "nonlinear_iterations", "residual_evaluations", "jacobian_evaluations", "linear_solves",
             "wall_time_s", "first_failure"},
            conv, head);

  std::vector<Row> wp;
  for (const Row& r : runs)
    if (get(r, "stage") != "reference" && get(r, "converged") == "true" && r.count("err_pcc_max")) wp.push_back(r);
  std::vector<std::string> wp_cols = {"solver", "config", "role", "scenario", "setting", "engine_index"};
  wp_cols.insert(wp_cols.end(), err_cols.begin(), err_cols.end());
  for (const char* k : {"steps", "residual_evaluations", "jacobian_evaluations", "wall_time_s", "wall_ratio_to_nested"})
    wp_cols.push_back(k);
  write_csv(req_.out_dir + "/work_precision.csv", wp_cols, wp, head);

  std::vector<Row> sw;
  for (const Row& r : runs)
    if (get(r, "stage") == "sweep") sw.push_back(r);
  write_csv(req_.out_dir + "/sweep.csv",
            {"solver", "config", "role", "converged", "t_reached_s", "steps", "nonlinear_iterations",
             "residual_evaluations", "jacobian_evaluations", "max_step_iterations", "max_step_iterations_t_s",
             "wall_time_s", "err_pcc_max_outside_events", "err_omega_max_outside_events", "failure_reason", "command"},
            sw, head);
  std::vector<Row> best;
  for (auto& [s, cfg] : shipped_) {
    Row b;
    b["solver"] = s;
    b["shipped"] = cfg.label();
    b["best"] = best_[s].label();
    for (const Row& r : sw)
      if (get(r, "solver") == s && get(r, "config") == cfg.label()) b["shipped_t_reached_s"] = get(r, "t_reached_s");
    for (const Row& r : sw)
      if (get(r, "solver") == s && get(r, "config") == best_[s].label()) {
        b["best_t_reached_s"] = get(r, "t_reached_s");
        b["best_converged"] = get(r, "converged");
        b["best_failure_reason"] = get(r, "failure_reason");
      }
    best.push_back(b);
  }
  write_csv(req_.out_dir + "/best.csv",
            {"solver", "shipped", "shipped_t_reached_s", "best", "best_t_reached_s", "best_converged", "best_failure_reason"},
            best, head);
  write_tables(runs, conv, best, head);
}

// tables.md: the study's answers in the form the README quotes them.
void Study::write_tables(const std::vector<Row>& runs, const std::vector<Row>& conv, const std::vector<Row>& best,
                         const std::string& head) {
  std::ostringstream o;
  o << "<!-- " << head.substr(2, head.size() - 3) << " -->\n\n";
  std::vector<std::string> solvers, scenarios;
  for (const Row& r : conv) {
    if (std::find(solvers.begin(), solvers.end(), get(r, "solver")) == solvers.end()) solvers.push_back(get(r, "solver"));
    if (std::find(scenarios.begin(), scenarios.end(), get(r, "scenario")) == scenarios.end())
      scenarios.push_back(get(r, "scenario"));
  }
  o << "### Runs completed per back end and scenario (as shipped / in the best configuration of the sweep)\n\n| back end |";
  for (auto& sc : scenarios) o << " " << sc << " |";
  o << "\n|---|";
  for (size_t i = 0; i < scenarios.size(); ++i) o << "---|";
  o << "\n";
  for (auto& sv : solvers) {
    o << "| " << sv << " |";
    for (auto& sc : scenarios) {
      // Summed over a scenario's settings (the steps of a dt sweep, the engines of a Monte Carlo).
      int sh_n = 0, sh_c = 0, be_n = 0, be_c = 0;
      for (const Row& r : conv) {
        if (get(r, "solver") != sv || get(r, "scenario") != sc || get(r, "role") == "sweep") continue;
        const int n = std::stoi(get(r, "runs")), c = std::stoi(get(r, "converged_runs"));
        if (get(r, "role").find("shipped") != std::string::npos) sh_n += n, sh_c += c;
        if (get(r, "role").find("best") != std::string::npos) be_n += n, be_c += c;
      }
      auto cell = [](int c, int n) { return n ? std::to_string(c) + "/" + std::to_string(n) : std::string("-"); };
      o << " " << cell(sh_c, sh_n) << " / " << cell(be_c, be_n) << " |";
    }
    o << "\n";
  }
  o << "\n### The sweep on the nominal start-up: as shipped and at its best\n\n"
    << "| back end | shipped reaches (s) | best configuration | best reaches (s) | why the best stops |\n|---|---|---|---|---|\n";
  for (const Row& b : best) {
    std::string why = get(b, "best_failure_reason");
    if (why.size() > 160) why = why.substr(0, 157) + "...";
    std::replace(why.begin(), why.end(), '|', '/');
    o << "| " << get(b, "solver") << " | " << get(b, "shipped_t_reached_s") << " | `" << get(b, "best") << "` | "
      << get(b, "best_t_reached_s") << " | " << (get(b, "best_converged") == "true" ? "completes" : why) << " |\n";
  }
  o << "\n### Cost of the nominal start-up, as shipped and at best (converged runs; wall time: median of the repeats, one run per core)\n\n"
    << "| back end | configuration | role | wall (s) | per simulated s (s) | x nested | residual evaluations | Jacobians | err p_cc / omega outside ignitions |\n"
    << "|---|---|---|---|---|---|---|---|---|\n";
  std::vector<const Row*> nom;
  for (const Row& r : runs)
    if (get(r, "scenario") == "nominal" && get(r, "stage") == "sweep" && get(r, "converged") == "true" &&
        get(r, "role") != "sweep")
      nom.push_back(&r);
  std::sort(nom.begin(), nom.end(), [](const Row* a, const Row* b) { return as_num(*a, "wall_time_s") < as_num(*b, "wall_time_s"); });
  auto pct = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2g %%", 100 * v);
    return std::string(std::isfinite(v) ? b : "-");
  };
  for (const Row* r : nom)
    o << "| " << get(*r, "solver") << " | `" << get(*r, "config") << "` | " << get(*r, "role") << " | "
      << num(as_num(*r, "wall_time_s")) << " | " << num(as_num(*r, "wall_time_s") / as_num(*r, "t_end_s")) << " | "
      << get(*r, "wall_ratio_to_nested") << " | " << get(*r, "residual_evaluations") << " | "
      << get(*r, "jacobian_evaluations") << " | " << pct(as_num(*r, "err_pcc_max_outside_events")) << " / "
      << pct(as_num(*r, "err_omega_max_outside_events")) << " |\n";
  o << "\n### Ranking at 1 % error (p_cc and omega, outside +-10 ms of the ignitions; nominal and dt-sweep runs)\n\n"
    << "| rank | back end | configuration | setting | wall (s) | err p_cc | err omega | largest event-time error (s) |\n"
    << "|---|---|---|---|---|---|---|---|\n";
  std::vector<const Row*> ok;
  for (const Row& r : runs)
    if ((get(r, "scenario") == "nominal" || get(r, "scenario") == "dt_sweep") && get(r, "stage") != "reference" &&
        get(r, "converged") == "true" && as_num(r, "err_pcc_max_outside_events") <= kErrorGoal &&
        as_num(r, "err_omega_max_outside_events") <= kErrorGoal)
      ok.push_back(&r);
  std::sort(ok.begin(), ok.end(), [](const Row* a, const Row* b) { return as_num(*a, "wall_time_s") < as_num(*b, "wall_time_s"); });
  int rank = 0;
  for (const Row* r : ok) {
    if (++rank > 15) break;
    o << "| " << rank << " | " << get(*r, "solver") << " | `" << get(*r, "config") << "` | " << get(*r, "setting") << " | "
      << num(as_num(*r, "wall_time_s")) << " | " << pct(as_num(*r, "err_pcc_max_outside_events")) << " | "
      << pct(as_num(*r, "err_omega_max_outside_events")) << " | " << get(*r, "event_dt_max_s") << " |\n";
  }
  o << "\n### Converged, but not on the reference's trajectory (error outside the ignitions > 10 %: another root of the step equations)\n\n"
    << "| back end | configuration | role | scenario | setting | err p_cc | err omega |\n|---|---|---|---|---|---|---|\n";
  int wrong = 0;
  for (const Row& r : runs)
    if (get(r, "stage") != "reference" && get(r, "converged") == "true" &&
        (as_num(r, "err_pcc_max_outside_events") > 0.1 || as_num(r, "err_omega_max_outside_events") > 0.1)) {
      ++wrong;
      o << "| " << get(r, "solver") << " | `" << get(r, "config") << "` | " << get(r, "role") << " | " << get(r, "scenario")
        << " | " << get(r, "setting") << " | " << pct(as_num(r, "err_pcc_max_outside_events")) << " | "
        << pct(as_num(r, "err_omega_max_outside_events")) << " |\n";
    }
  if (!wrong) o << "| (none) | | | | | | |\n";
  write_file_atomically(req_.out_dir + "/tables.md", o.str());
}

}  // namespace

int study_command(const StudyRequest& req, std::ostream& out, std::ostream& err) {
  if (req.engines > 0) return population_study(req, out, err);
  if (req.mpi && !mpi::built_with_mpi()) {
    err << "lpesim study: --mpi: this lpesim was built without MPI (configure with -DLPESIM_MPI=ON and Debian's "
           "libopenmpi-dev)\n";
    return 2;
  }
  if (req.mpi || mpi::launched_size() > 1) {
    // Its stages depend on each other's results and its cases on files in DIR/runs: only the
    // Monte Carlo at scale is dealt to ranks.
    err << "lpesim study: under MPI only the Monte Carlo at scale runs (--engines N); run the comparison study without "
           "mpirun (--jobs N)\n";
    return 2;
  }
  if (req.cases != "threads" || req.dt_s > 0 || !req.rtol.empty() || req.output_interval_s > 0) {
    err << "lpesim study: --cases, --dt, --rtol and --output-interval belong to the Monte Carlo at scale (--engines N)\n";
    return 2;
  }
  const StudyPaths p = study_paths(req);
  if (req.out_dir.empty()) {
    err << "lpesim study: --out DIR is required\n";
    return 2;
  }
  if (req.jobs < 1) {
    err << "lpesim study: --jobs must be at least 1\n";
    return 2;
  }
  SweepFile sweep;
  std::vector<Scenario> scs;
  std::vector<FingerprintInput> inputs;
  std::string table_path;  // the engine's combustion table, as the engine file names it
  try {
    sweep = read_sweep(p.sweep);
    if (!solvers::find_backend(sweep.reference.solver))
      throw model::InputError(p.sweep + ": reference solver '" + sweep.reference.solver + "' is not a back end");
    // Every configuration is checked before anything runs: a typo in the sweep file must not
    // turn into a column of failed runs.
    for (auto& s : sweep.solvers) {
      const solvers::BackendInfo* b = solvers::find_backend(s.backend());
      if (!b) {
        std::string names;
        for (auto& x : solvers::backends()) names += " " + x.name;
        throw model::InputError(p.sweep + ": [[solver]] '" + s.name + "' is not a back end (known:" + names + ")");
      }
      for (auto& o : s.options) {
        solvers::OptionMap m(o);
        try {
          solvers::check_options(*b, m);  // as `lpesim run` will: keys, declared values, the back end's own checks
        } catch (const solvers::OptionError& e) {
          throw model::InputError(p.sweep + ": [[solver]] '" + s.name + "': " + e.what());
        }
      }
    }
    for (const auto& n : req.solvers)
      if (std::none_of(sweep.solvers.begin(), sweep.solvers.end(), [&](const SolverSweep& s) { return s.name == n; }))
        throw model::InputError("--solvers: '" + n + "' has no [[solver]] entry in " + p.sweep);
    const std::vector<std::string> files = scenario_files(p.scenarios);
    std::set<std::string> names;
    for (auto& f : files) {
      Scenario s = read_scenario(f);
      if (!names.insert(s.name).second) throw model::InputError(f + ": scenario name '" + s.name + "' is used twice");
      const bool wanted = req.scenarios.empty() ? (!req.quick || s.quick)
                                                : std::find(req.scenarios.begin(), req.scenarios.end(), s.name) != req.scenarios.end();
      if (wanted || s.name == "nominal") {
        const ScenarioRun run = prepare_scenario_run(p.engine, s, 0);  // its elements exist in this engine
        if (table_path.empty()) table_path = run.model->spec().table_path;
        scs.push_back(std::move(s));
      }
    }
    for (const auto& n : req.scenarios)
      if (!names.count(n)) throw model::InputError("--scenarios: no scenario named '" + n + "' in " + p.scenarios);
    inputs = {{"program", p.exe}, {"engine", p.engine}, {"combustion_table", table_path}, {"sweep", p.sweep}};
    for (auto& f : files) inputs.push_back({"scenario", f});
  } catch (const model::InputError& e) {
    err << "lpesim study: bad input: " << e.what() << "\n";
    return 2;
  }
  try {
    const std::string why = claim_study_dir(req.out_dir, study_fingerprint(inputs, req.quick));
    if (!why.empty()) {
      err << "lpesim study: " << why << "\n";
      return 2;
    }
  } catch (const std::runtime_error& e) {
    err << "lpesim study: " << e.what() << "\n";
    return 2;
  }
  fs::create_directories(req.out_dir + "/runs");
  Study st(req, p, std::move(sweep), std::move(scs), out, err);
  int rc = st.run();
  if (req.plots) run_plot_script(p.source + "/experiments/plot_study.py", req.out_dir, "lpesim study", err);
  return rc;
}

}  // namespace lpesim::experiments
