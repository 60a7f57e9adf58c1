// lpesim: the command-line program.
//   lpesim run ENGINE_FILE [--solver NAME] [--dt S] [--t-end S] [--output-interval S] [--out DIR]
//                          [--solver-option KEY=VALUE]... [--guess auto|previous|extrapolate|quadratic|cold]
//                          [--events locate|step] [--max-wall S] [--scenario FILE [--engine-index I]] [--quiet]
//                          [--integrator euler|adaptive [--rtol R] [--atol A] [--rk-pair bs32|dp54|ros23]]
//   lpesim study ... | nls-suite ... | diagnose ... (see usage())
//   lpesim solvers
// Exit codes: 0 done; 1 the simulation failed (summary.json says when and why); 2 bad input.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "experiments/study.hpp"
#include "experiments/study_mpi.hpp"
#include "experiments/diagnose.hpp"
#include "experiments/linearize.hpp"
#include "experiments/nls_suite.hpp"
#include "experiments/run.hpp"
#include "model/engine_input.hpp"
#include "solvers/registry.hpp"

using namespace lpesim;

namespace {

int usage(const std::string& msg) {
  std::cerr << "lpesim: " << msg << "\n"
            << "usage: lpesim run ENGINE_FILE [--solver NAME] [--dt S] [--t-end S] [--output-interval S]\n"
            << "                  [--out DIR] [--solver-option KEY=VALUE]... [--guess auto|previous|extrapolate|quadratic|cold]\n"
            << "                  [--events locate|step] [--max-wall S] [--scenario FILE [--engine-index I]] [--quiet]\n"
            << "                  [--integrator euler|adaptive [--rtol R] [--atol A] [--rk-pair bs32|dp54|ros23]]\n"
            << "       lpesim solvers\n"
            << "       lpesim linearize ENGINE_FILE (--steady | --at-time S) --inputs NAME[,NAME...] --outputs COL[,COL...]\n"
            << "                        [--dt S] [--no-plot] --out DIR\n"
            << "       lpesim diagnose ENGINE_FILE --t S [--dt S] [--guess extrapolate|previous] --out DIR\n"
            << "       lpesim study [--quick] [--scenarios a,b,...] [--solvers x,y,...] [--jobs N] [--keep-histories]\n"
            << "                    [--no-plots] [--engine FILE] [--scenario-dir DIR] [--sweep FILE] --out DIR\n"
            << "       lpesim study --engines N [--scenarios monte_carlo] [--solvers METHOD,...] [--dt S | --rtol R]\n"
            << "                    [--output-interval S] [--cases threads|processes] [--jobs N] [--mpi] --out DIR\n"
            << "                    (a Monte Carlo at scale; under mpirun the engines are split across ranks)\n"
            << "       lpesim nls-suite [--solvers a,b,...] [--problems p,q,...] [--scales 1,10,100] --out FILE.csv  (more: nls_suite.hpp)\n";
  return 2;
}

// A whole number in [lo, hi]; `range` says the range in the message.
int parse_whole(const std::string& flag, const std::string& v, long lo, long hi, const std::string& range) {
  char* end = nullptr;
  long n = std::strtol(v.c_str(), &end, 10);
  if (end == v.c_str() || *end != '\0' || n < lo || n > hi)
    throw std::invalid_argument(flag + " needs a whole number " + range + ", got '" + v + "'");
  return static_cast<int>(n);
}

double parse_positive(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  double d = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !(d > 0) || !std::isfinite(d))
    throw std::invalid_argument(flag + " needs a positive, finite number of seconds, got '" + v + "'");
  return d;
}

// A tolerance in (0, 1).
double parse_tolerance(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  double d = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !(d > 0 && d < 1))
    throw std::invalid_argument(flag + " needs a tolerance between 0 and 1, got '" + v + "'");
  return d;
}

std::vector<std::string> split_list(const std::string& v) {
  std::vector<std::string> out;
  std::string item;
  for (char c : v + ",") {
    if (c == ',') {
      if (!item.empty()) out.push_back(item);
      item.clear();
    } else {
      item += c;
    }
  }
  return out;
}

int linearize_main(int argc, char** argv) {
  experiments::LinearizeRequest req;
  bool steady = false, at = false;
  try {
    for (int i = 2; i < argc; ++i) {
      std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "--steady") steady = true;
      else if (a == "--at-time") {
        at = true;
        req.at_time_s = parse_positive(a, value());
      } else if (a == "--inputs") req.inputs = split_list(value());
      else if (a == "--outputs") req.outputs = split_list(value());
      else if (a == "--dt") req.dt_s = parse_positive(a, value());
      else if (a == "--no-plot") req.plot = false;
      else if (a == "--out") req.out_dir = value();
      else if (!a.empty() && a[0] == '-') throw std::invalid_argument("unknown option '" + a + "'");
      else if (req.engine_file.empty()) req.engine_file = a;
      else throw std::invalid_argument("unexpected argument '" + a + "'");
    }
    if (req.engine_file.empty()) throw std::invalid_argument("linearize needs an ENGINE_FILE");
    if (steady == at) throw std::invalid_argument("linearize needs exactly one of --steady and --at-time S");
    if (req.out_dir.empty()) throw std::invalid_argument("linearize needs --out DIR");
    if (req.inputs.empty() || req.outputs.empty()) throw std::invalid_argument("linearize needs --inputs and --outputs");
  } catch (const std::exception& e) {
    return usage(e.what());
  }
  req.steady = steady;
  return experiments::linearize_command(req, std::cout, std::cerr);
}

int study_main(int argc, char** argv) {
  experiments::StudyRequest req;
  try {
    for (int i = 2; i < argc; ++i) {
      std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "--quick") req.quick = true;
      else if (a == "--scenarios") req.scenarios = split_list(value());
      else if (a == "--solvers") req.solvers = split_list(value());
      else if (a == "--jobs") req.jobs = parse_whole(a, value(), 1, 256, "from 1 to 256");
      else if (a == "--out") req.out_dir = value();
      else if (a == "--engine") req.engine_file = value();
      else if (a == "--scenario-dir") req.scenario_dir = value();
      else if (a == "--sweep") req.sweep_file = value();
      else if (a == "--keep-histories") req.keep_histories = true;
      else if (a == "--no-plots") req.plots = false;
      else if (a == "--quiet") req.progress = false;
      else if (a == "--engines") req.engines = parse_whole(a, value(), 1, 100000000, "from 1 to 100000000");
      else if (a == "--cases") req.cases = value();
      else if (a == "--dt") req.dt_s = parse_positive(a, value());
      else if (a == "--rtol") {
        req.rtol = value();
        parse_tolerance(a, req.rtol);
      } else if (a == "--output-interval") req.output_interval_s = parse_positive(a, value());
      else if (a == "--mpi") req.mpi = true;
      else throw std::invalid_argument("study: unknown argument '" + a + "'");
    }
    if (req.out_dir.empty()) throw std::invalid_argument("study needs --out DIR");
  } catch (const std::exception& e) {
    return usage(e.what());
  }
  std::error_code ec;
  req.lpesim_exe = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  if (ec || req.lpesim_exe.empty()) req.lpesim_exe = argv[0];
  return experiments::study_command(req, std::cout, std::cerr);
}

int list_solvers() {
  for (auto& b : solvers::backends()) {
    const char* kind = b.kind == solvers::BackendKind::Dae ? "dae" : b.kind == solvers::BackendKind::Nested ? "nested" : "algebraic";
    std::printf("%-18s %-9s %s\n", b.name.c_str(), kind, b.summary.c_str());
    // From each option's one declaration (solvers/options.hpp): key, default, what is allowed, meaning.
    for (auto& o : b.options) {
      const std::string allowed = o.type == solvers::OptionType::Text ? "" : " [" + o.allowed() + "]";
      std::printf("%-18s   --solver-option %s=%s%s  %s\n", "", o.key.c_str(), o.default_value.c_str(), allowed.c_str(),
                  o.help.c_str());
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
#ifdef LPESIM_HAVE_MPI
  // `mpirun -n N lpesim study --engines ...`: liblpesim_mpi.so, loaded when a study asks for MPI.
  experiments::mpi::install(experiments::mpi::module_transport());
#endif
  if (argc < 2) return usage("no command");
  std::string cmd = argv[1];
  if (cmd == "solvers") return list_solvers();
  if (cmd == "diagnose") return experiments::diagnose_command({argv + 2, argv + argc}, std::cout, std::cerr);
  if (cmd == "study") return study_main(argc, argv);
  if (cmd == "nls-suite") return experiments::nls_suite_command({argv + 2, argv + argc}, std::cout, std::cerr);
  if (cmd == "linearize") return linearize_main(argc, argv);
  if (cmd != "run") return usage("unknown command '" + cmd + "'");
  experiments::RunRequest req;
  try {
    for (int i = 2; i < argc; ++i) {
      std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "--solver") req.solver = value();
      else if (a == "--dt") req.dt_s = parse_positive(a, value());
      else if (a == "--t-end") req.t_end_s = parse_positive(a, value());
      else if (a == "--output-interval") req.output_interval_s = parse_positive(a, value());
      else if (a == "--out") req.out_dir = value();
      else if (a == "--quiet") req.progress = false;
      else if (a == "--max-wall") req.max_wall_s = parse_positive(a, value());
      else if (a == "--guess") req.guess = value();
      else if (a == "--events") req.events = value();
      else if (a == "--integrator") req.integrator = value();
      else if (a == "--rk-pair") req.rk_pair = value();
      else if (a == "--rtol") req.rtol = parse_tolerance(a, value());
      else if (a == "--atol") req.atol = parse_tolerance(a, value());
      else if (a == "--scenario") req.scenario_file = value();
      else if (a == "--engine-index") req.engine_index = parse_whole(a, value(), 0, 1000000, ">= 0");
      else if (a == "--solver-option") {
        std::string kv = value();
        auto eq = kv.find('=');
        if (eq == std::string::npos || eq == 0) throw std::invalid_argument("--solver-option needs KEY=VALUE, got '" + kv + "'");
        req.cli_options[kv.substr(0, eq)] = kv.substr(eq + 1);
      } else if (!a.empty() && a[0] == '-') throw std::invalid_argument("unknown option '" + a + "'");
      else if (req.engine_file.empty()) req.engine_file = a;
      else throw std::invalid_argument("unexpected argument '" + a + "'");
    }
    if (req.engine_file.empty()) throw std::invalid_argument("run needs an ENGINE_FILE");
  } catch (const std::exception& e) {
    return usage(e.what());
  }
  return experiments::run_command(req, std::cout, std::cerr);
}
