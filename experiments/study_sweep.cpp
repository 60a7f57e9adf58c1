#include "experiments/study_sweep.hpp"

#include <cstdio>
#include <sstream>

#include "model/toml_reader.hpp"

namespace lpesim::experiments {

std::vector<std::string> StudyConfig::args() const {
  std::vector<std::string> a{"--solver", backend()};
  if (integrator != "euler") a.insert(a.end(), {"--integrator", integrator});
  if (!rtol.empty()) a.insert(a.end(), {"--rtol", rtol});
  if (integrator == "adaptive" && pair != "bs32") a.insert(a.end(), {"--rk-pair", pair});
  for (auto& [k, v] : options) a.insert(a.end(), {"--solver-option", k + "=" + v});
  if (guess != "auto") a.insert(a.end(), {"--guess", guess});
  if (dt_s > 0) a.insert(a.end(), {"--dt", short_number(dt_s)});
  return a;
}

std::string StudyConfig::label() const {
  std::string s;
  for (auto& [k, v] : options) s += (s.empty() ? "" : " ") + k + "=" + v;
  if (guess != "auto") s += (s.empty() ? "" : " ") + std::string("guess=") + guess;
  if (dt_s > 0) s += (s.empty() ? "" : " ") + std::string("dt=") + short_number(dt_s);
  if (!rtol.empty()) s += (s.empty() ? "" : " ") + std::string("rtol=") + rtol;
  return s.empty() ? "shipped" : s;
}

std::vector<StudyConfig> SolverSweep::configs(bool quick_mode) const {
  std::vector<StudyConfig> out;
  const size_t no = quick_mode ? std::min<size_t>(options.size(), quick_options) : options.size();
  const size_t ng = quick_mode ? std::min<size_t>(guesses.size(), quick_guesses) : guesses.size();
  const size_t nd = quick_mode ? std::min<size_t>(dts.size(), 1) : dts.size();
  // Step and guess vary slowest, so that the first configurations are the option sets at the
  // shipped step and guess.
  for (size_t d = 0; d < std::max<size_t>(nd, 1); ++d)
    for (size_t g = 0; g < std::max<size_t>(ng, 1); ++g)
      for (size_t o = 0; o < std::max<size_t>(no, 1); ++o) {
        StudyConfig c;
        c.solver = name;
        c.integrator = integrator;
        c.pair = pair;
        if (o < options.size()) c.options = options[o];
        if (g < guesses.size()) c.guess = guesses[g];
        // The shipped step is the engine's: only other steps are named.
        if (d < dts.size() && d > 0) c.dt_s = dts[d];
        out.push_back(c);
      }
  return out;
}

namespace {

std::map<std::string, std::string> string_table(const model::TomlReader& rd, const toml::node& n, const std::string& p) {
  std::map<std::string, std::string> m;
  if (!n.is_table()) rd.fail(&n, p, "expected a table { KEY = \"VALUE\", ... }");
  for (auto& [k, v] : *n.as_table()) {
    if (!v.is_string()) rd.fail(&v, p + "." + std::string(k.str()), "option values are strings, as on the command line");
    m[std::string(k.str())] = *v.value<std::string>();
  }
  return m;
}

}  // namespace

SweepFile read_sweep(const std::string& path) {
  toml::table root = model::parse_toml_file(path);
  model::TomlReader rd(path);
  SweepFile f;
  f.path = path;
  rd.only(root, "", {"max_wall_s", "quick_max_wall_s", "repeats", "reference", "solver"});
  f.max_wall_s = rd.num(root, "", "max_wall_s", 60.0, 0.1, 86400.0);
  f.quick_max_wall_s = rd.num(root, "", "quick_max_wall_s", 15.0, 0.1, 86400.0);
  f.repeats = static_cast<int>(rd.num(root, "", "repeats", 3, 1, 100));
  const toml::table& ref = rd.table(root, "", "reference", true);
  rd.only(ref, "reference", {"solver", "options"});
  f.reference.solver = rd.str(ref, "reference", "solver");
  if (const toml::node* o = ref.get("options")) f.reference.options = string_table(rd, *o, "reference.options");
  const toml::node* sn = root.get("solver");
  if (!sn || !sn->is_array()) rd.fail(sn ? sn : &root, "solver", "required array of tables [[solver]] is missing");
  for (auto& e : *sn->as_array()) {
    if (!e.is_table()) rd.fail(&e, "solver", "expected a table");
    const toml::table& t = *e.as_table();
    rd.only(t, "solver", {"name", "quick", "options", "guesses", "dts", "quick_options", "quick_guesses", "rtol_sweep",
                        "integrator", "pair"});
    SolverSweep s;
    s.name = rd.str(t, "solver", "name");
    const std::string p = "solver." + s.name;
    s.quick = rd.boolean(t, p, "quick", false);
    if (t.get("integrator")) {
      s.integrator = rd.str(t, p, "integrator");
      if (s.integrator != "euler" && s.integrator != "adaptive")
        rd.fail(t.get("integrator"), p + ".integrator", "is 'euler' or 'adaptive'");
      if (t.get("pair")) {
        s.pair = rd.str(t, p, "pair");
        if (s.pair != "bs32" && s.pair != "dp54" && s.pair != "ros23")
          rd.fail(t.get("pair"), p + ".pair", "is 'bs32', 'dp54' or 'ros23' (lpesim run --rk-pair)");
      }
      const std::string suffix = s.name.find('+') == std::string::npos ? "" : s.name.substr(s.name.find('+'));
      if (s.integrator == "adaptive" && suffix != "+adaptive" && suffix != "+" + s.pair)
        rd.fail(t.get("name"), p, "an adaptive method is named BACKEND+adaptive or BACKEND+PAIR, e.g. \"nested+adaptive\", \"nested+ros23\"");
    }
    if (t.get("pair") && s.integrator != "adaptive") rd.fail(t.get("pair"), p + ".pair", "is the adaptive integrator's (integrator = \"adaptive\")");
    if (const toml::node* o = t.get("options")) {
      if (!o->is_array()) rd.fail(o, p + ".options", "expected an array of option tables");
      for (auto& oe : *o->as_array()) s.options.push_back(string_table(rd, oe, p + ".options"));
    }
    if (const toml::node* g = t.get("guesses")) {
      if (!g->is_array()) rd.fail(g, p + ".guesses", "expected an array of guesses");
      for (auto& ge : *g->as_array()) {
        std::optional<std::string> v = ge.value<std::string>();
        if (!v || (*v != "auto" && *v != "previous" && *v != "extrapolate" && *v != "quadratic"))
          rd.fail(&ge, p + ".guesses", "each guess is auto, previous, extrapolate or quadratic");
        s.guesses.push_back(*v);
      }
    }
    if (const toml::node* d = t.get("dts")) {
      if (!d->is_array()) rd.fail(d, p + ".dts", "expected an array of step sizes");
      for (auto& de : *d->as_array()) {
        std::optional<double> v = de.value<double>();
        if (!v || !(*v >= 1e-8 && *v <= 1.0)) rd.fail(&de, p + ".dts", "each step is a number in [1e-8, 1] s");
        s.dts.push_back(*v);
      }
    }
    if (const toml::node* r = t.get("rtol_sweep")) {
      if (!r->is_array()) rd.fail(r, p + ".rtol_sweep", "expected an array of tolerances (strings)");
      for (auto& re : *r->as_array()) {
        if (!re.is_string()) rd.fail(&re, p + ".rtol_sweep", "tolerances are strings, as on the command line");
        s.rtol_sweep.push_back(*re.value<std::string>());
      }
    }
    s.quick_options = static_cast<int>(rd.num(t, p, "quick_options", 1, 1, 1000));
    s.quick_guesses = static_cast<int>(rd.num(t, p, "quick_guesses", 1, 1, 1000));
    f.solvers.push_back(std::move(s));
  }
  return f;
}

}  // namespace lpesim::experiments
