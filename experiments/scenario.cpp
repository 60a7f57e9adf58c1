#include "experiments/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

#include "experiments/euler_run.hpp"
#include "model/engine_input.hpp"
#include "model/engine_loader.hpp"
#include "model/sizing.hpp"
#include "model/toml_reader.hpp"

namespace lpesim::experiments {

using model::InputError;

namespace {

std::vector<std::pair<double, double>> read_points(const model::TomlReader& rd, const toml::table& t,
                                                   const std::string& p, const char* key, double lo, double hi) {
  std::vector<std::pair<double, double>> pts;
  const toml::node* n = t.get(key);
  if (!n) rd.fail(&t, p + "." + key, "required array [[t_s, value], ...] is missing");
  const toml::array* a = n->as_array();
  if (!a || a->empty()) rd.fail(n, p + "." + key, "expected a non-empty array of [t_s, value] pairs");
  for (auto& e : *a) {
    const toml::array* pr = e.as_array();
    if (!pr || pr->size() != 2 || !pr->get(0)->value<double>() || !pr->get(1)->value<double>())
      rd.fail(&e, p + "." + key, "each point must be [t_s, value] (two numbers)");
    double tt = *pr->get(0)->value<double>(), v = *pr->get(1)->value<double>();
    if (!std::isfinite(tt) || tt < 0) rd.fail(&e, p + "." + key, "times must be finite and >= 0");
    if (!pts.empty() && tt < pts.back().first) rd.fail(&e, p + "." + key, "times must not decrease");
    if (!(v >= lo && v <= hi)) {
      std::ostringstream m;
      m << "value " << v << " is outside [" << lo << ", " << hi << "]";
      rd.fail(&e, p + "." + key, m.str());
    }
    pts.push_back({tt, v});
  }
  return pts;
}

// The study's random numbers, identical on every platform: std::mt19937_64 is specified to the
// bit, the standard's distributions are not.
class Scatter {
 public:
  explicit Scatter(std::uint64_t seed) : g_(seed) {}
  // 1 + s z, z standard normal truncated at 3 (Box-Muller, rejection outside |z| <= 3).
  double factor(double s) {
    for (;;) {
      double u1 = uniform(), u2 = uniform();
      double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
      if (std::abs(z) <= 3.0) return 1.0 + s * z;
    }
  }

 private:
  double uniform() { return (static_cast<double>(g_() >> 11) + 0.5) * 0x1.0p-53; }  // in (0, 1)
  std::mt19937_64 g_;
};

}  // namespace

std::vector<std::string> scenario_files(const std::string& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().extension() == ".toml") files.push_back(e.path().string());
  if (ec) throw model::InputError(dir + ": cannot list scenarios: " + ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

Scenario read_scenario(const std::string& path) {
  toml::table root = model::parse_toml_file(path);
  model::TomlReader rd(path);
  Scenario s;
  s.path = path;
  rd.only(root, "", {"name", "description", "start", "duration_s", "dt_s", "dt_sweep_s", "guess", "quick", "valve",
                     "area_step", "monte_carlo", "solver_options", "engine"});
  s.name = rd.str(root, "", "name");
  if (s.name.empty() || s.name.find_first_of(" ,/\\\"'") != std::string::npos)
    rd.fail(root.get("name"), "name", "must be a non-empty word without spaces, commas, quotes or slashes");
  const std::string empty;
  s.description = rd.str(root, "", "description", &empty);
  const std::string rest = "rest";
  std::string start = rd.str(root, "", "start", &rest);
  if (start != "rest" && start != "steady") rd.fail(root.get("start"), "start", "must be 'rest' or 'steady', not '" + start + "'");
  s.steady_start = start == "steady";
  s.duration_s = rd.num(root, "", "duration_s", 5.0, 1e-6, 1e5);
  s.dt_s = rd.num(root, "", "dt_s", 0.0, 0.0, 1.0);
  if (s.dt_s > 0 && s.dt_s < 1e-8) rd.fail(root.get("dt_s"), "dt_s", "must be 0 (the engine's) or >= 1e-8");
  if (const toml::node* n = root.get("dt_sweep_s")) {
    const toml::array* a = n->as_array();
    if (!a || a->empty()) rd.fail(n, "dt_sweep_s", "expected a non-empty array of step sizes in seconds");
    for (auto& e : *a) {
      std::optional<double> v = e.value<double>();
      if (!v || !(*v >= 1e-8 && *v <= 1.0)) rd.fail(&e, "dt_sweep_s", "each step must be a number in [1e-8, 1] s");
      s.dt_sweep_s.push_back(*v);
    }
  }
  s.guess = rd.str(root, "", "guess", &empty);
  if (!s.guess.empty() && s.guess != "auto" && s.guess != "previous" && s.guess != "extrapolate" &&
      s.guess != "quadratic" && s.guess != "cold")
    rd.fail(root.get("guess"), "guess", "must be auto, previous, extrapolate, quadratic or cold, not '" + s.guess + "'");
  s.quick = rd.boolean(root, "", "quick", false);

  auto tables = [&](const char* key) {
    std::vector<const toml::table*> out;
    const toml::node* n = root.get(key);
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) rd.fail(n, key, "expected [[" + std::string(key) + "]] entries");
    for (auto& e : *a) {
      if (!e.is_table()) rd.fail(&e, key, "expected a table");
      out.push_back(e.as_table());
    }
    return out;
  };
  for (const toml::table* t : tables("valve")) {
    rd.only(*t, "valve", {"element", "opening"});
    s.valves.push_back({rd.str(*t, "valve", "element"), read_points(rd, *t, "valve", "opening", 0.0, 1.0)});
  }
  for (const toml::table* t : tables("area_step")) {
    rd.only(*t, "area_step", {"element", "t_s", "factor", "ramp_s"});
    Scenario::AreaStep a;
    a.element = rd.str(*t, "area_step", "element");
    a.t_s = rd.req(*t, "area_step", "t_s", 0.0, 1e5);
    a.factor = rd.req(*t, "area_step", "factor", 0.01, 100.0);
    a.ramp_s = rd.num(*t, "area_step", "ramp_s", 0.005, 1e-6, 10.0);
    s.area_steps.push_back(a);
  }
  if (const toml::node* n = root.get("monte_carlo")) {
    if (!n->is_table()) rd.fail(n, "monte_carlo", "expected a table");
    const toml::table& mc = *n->as_table();
    rd.only(mc, "monte_carlo", {"engines", "quick_engines", "seed", "scatter_percent"});
    s.mc_engines = static_cast<int>(rd.req(mc, "monte_carlo", "engines", 1, 1e6));
    s.mc_quick_engines = static_cast<int>(rd.num(mc, "monte_carlo", "quick_engines", std::min(4, s.mc_engines), 1, 1e6));
    s.mc_seed = static_cast<std::uint64_t>(rd.num(mc, "monte_carlo", "seed", 1, 0, 9.0e15));
    s.mc_scatter_percent = rd.req(mc, "monte_carlo", "scatter_percent", 0.0, 30.0);
  }
  if (const toml::node* n = root.get("solver_options")) {
    if (!n->is_table()) rd.fail(n, "solver_options", "expected a table of [solver_options.NAME] tables");
    for (auto& [solver, v] : *n->as_table()) {
      const std::string p = "solver_options." + std::string(solver.str());
      if (!v.is_table()) rd.fail(&v, p, "expected a table of KEY = \"VALUE\"");
      for (auto& [k, val] : *v.as_table()) {
        std::string text;
        if (val.is_string()) text = *val.value<std::string>();
        else if (val.is_boolean()) text = *val.value<bool>() ? "true" : "false";
        else if (val.is_integer()) text = std::to_string(*val.value<int64_t>());
        else if (val.is_floating_point()) {
          std::ostringstream o;
          o.precision(17);
          o << *val.value<double>();
          text = o.str();
        } else {
          rd.fail(&val, p + "." + std::string(k.str()), "expected a string, number or boolean");
        }
        s.solver_options[std::string(solver.str())][std::string(k.str())] = text;
      }
    }
  }
  if (const toml::node* n = root.get("engine")) {  // the engine file's [engine] options, as it checks them
    if (!n->is_table()) rd.fail(n, "engine", "expected a table");
    const toml::table& en = *n->as_table();
    rd.only(en, "engine", {"smoothing_scale", "scaling"});
    if (en.get("smoothing_scale")) s.smoothing_scale = rd.req(en, "engine", "smoothing_scale", 1e-3, 1e3);
    if (en.get("scaling")) {
      s.scaling = rd.str(en, "engine", "scaling");
      if (s.scaling != "design" && s.scaling != "startup")
        rd.fail(en.get("scaling"), "engine.scaling", "must be 'design' or 'startup', not '" + s.scaling + "'");
    }
  }
  if (s.steady_start && s.mc_engines > 0)
    rd.fail(root.get("monte_carlo"), "monte_carlo", "a Monte Carlo scenario starts from rest (its engines have no sized design point)");
  if (!s.steady_start && !s.area_steps.empty())
    rd.fail(root.get("area_step"), "area_step", "area steps are applied at steady state: set start = \"steady\"");
  return s;
}

namespace {

model::ElementSpec& valve_of(model::EngineSpec& spec, const Scenario& s, const std::string& name, const char* what) {
  for (auto& e : spec.elements)
    if (e.name == name) {
      if (e.type != model::ElementType::Valve)
        throw InputError(s.path + ": " + what + " element '" + name + "' is not a valve of " + spec.source_path);
      return e;
    }
  throw InputError(s.path + ": " + what + " element '" + name + "' is not an element of " + spec.source_path);
}

void scatter_engine(model::EngineSpec& spec, const Scenario& s, int engine_index) {
  // One stream per engine, so that engine i is the same whatever else the study runs.
  Scatter rng(s.mc_seed * 1000003ULL + static_cast<std::uint64_t>(engine_index));
  const double sd = s.mc_scatter_percent / 100.0;
  for (auto& e : spec.elements) {
    if (e.type == model::ElementType::Pump) {
      e.pump.A *= rng.factor(sd);
      e.pump.B *= rng.factor(sd);
      e.pump.C *= rng.factor(sd);
    } else if (e.type == model::ElementType::Orifice || e.type == model::ElementType::Valve) {
      e.a_m2 *= rng.factor(sd);
    }
  }
  spec.shaft.inertia_kg_m2 *= rng.factor(sd);
  for (auto& c : spec.chambers) c.Lstar_m *= rng.factor(sd);
}

}  // namespace

namespace {
// prepare_scenario_run's body: build(patch) makes the model with the scenario's patch applied
// after sizing; design_time() is the unmodified engine's design time.
template <class Build, class DesignTime>
ScenarioRun prepare_run(const Scenario& s, int engine_index, const Build& build, const DesignTime& design_time) {
  ScenarioRun run;
  // [monte_carlo] engines is how many a study runs by default; any index names one engine
  // (its own random stream), so that `lpesim study --engines N` can go beyond it.
  if (s.mc_engines > 0 && engine_index < 0)
    throw InputError(s.path + ": engine index " + std::to_string(engine_index) + " is negative");
  // The start of a steady scenario: the design time of the engine as its file describes it
  // (the patched schedules below come after it and would move it).
  double t0 = 0.0;
  if (s.steady_start) t0 = design_time();
  auto patch = [&](model::EngineSpec& spec) {
    for (const auto& v : s.valves) {
      model::ElementSpec& e = valve_of(spec, s, v.element, "[[valve]]");
      e.opening.points.clear();
      for (auto [t, o] : v.opening) e.opening.points.push_back({t0 + t, o});
    }
    for (const auto& a : s.area_steps) {
      model::ElementSpec& e = valve_of(spec, s, a.element, "[[area_step]]");
      const double ts = t0 + a.t_s;
      const double v = e.opening.at(ts);
      for (auto& p : e.opening.points)
        if (p.first > ts && std::abs(p.second - v) > 0)
          throw InputError(s.path + ": [[area_step]] of '" + a.element +
                           "': its opening schedule changes after the step; an area step needs a constant opening there");
      // The opening may not exceed 1: the area is enlarged by a headroom and every opening
      // divided by it, so that the same effective area flows until the step.
      const double headroom = std::max(1.0, a.factor * v);
      e.a_m2 *= headroom;
      std::vector<std::pair<double, double>> pts;
      for (auto& p : e.opening.points)
        if (p.first < ts) pts.push_back({p.first, p.second / headroom});
      pts.push_back({ts, v / headroom});
      pts.push_back({ts + a.ramp_s, v * a.factor / headroom});
      e.opening.points = pts;
    }
    if (s.mc_engines > 0) scatter_engine(spec, s, engine_index);
    if (s.smoothing_scale > 0) spec.smoothing_scale = s.smoothing_scale;
    if (!s.scaling.empty()) spec.scaling = s.scaling;
  };
  run.model = build(patch);
  if (s.steady_start) {
    run.t_start_s = t0;
    run.y0 = run.model->design_states();
    run.x0 = run.model->design_unknowns_at(t0);
  }
  run.t_end_s = run.t_start_s + s.duration_s;
  return run;
}
}  // namespace

void ScenarioRun::start(RunConfig& cfg) const& {
  cfg.t_start_s = t_start_s;
  cfg.t_end_s = t_end_s;
  cfg.y0 = y0;
  cfg.x0 = x0;
}

void ScenarioRun::start(RunConfig& cfg) && {
  cfg.t_start_s = t_start_s;
  cfg.t_end_s = t_end_s;
  cfg.y0 = std::move(y0);
  cfg.x0 = std::move(x0);
}

ScenarioRun prepare_scenario_run(const std::string& engine_file, const Scenario& s, int engine_index) {
  return prepare_run(
      s, engine_index, [&](const auto& patch) { return model::load_engine(engine_file, patch); },
      [&] { return model::load_engine(engine_file)->design_time(); });
}

SizedEngine read_sized_engine(const std::string& engine_file) {
  // model::load_engine's steps (engine_loader.cpp), stopped before its after-sizing patch.
  SizedEngine e;
  e.path = engine_file;
  e.spec = model::read_engine_file(engine_file);
  try {
    e.table = model::CombustionTable::load(e.spec.table_path);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& x) {
    throw InputError(std::string(x.what()) + " (engine.combustion_table of " + engine_file + ")");
  }
  model::size_engine(e.spec, e.table);
  return e;
}

ScenarioRun prepare_scenario_run(const SizedEngine& engine, const Scenario& s, int engine_index) {
  auto build = [&](const auto& patch) {
    model::EngineSpec spec = engine.spec;
    patch(spec);
    return std::make_unique<model::EngineModel>(std::move(spec), engine.table);
  };
  return prepare_run(s, engine_index, build, [&] {
    return model::EngineModel(model::EngineSpec(engine.spec), engine.table).design_time();
  });
}

}  // namespace lpesim::experiments
