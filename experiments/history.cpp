#include "experiments/history.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiments/number_text.hpp"

namespace lpesim::experiments {

double History::at(int row, const std::string& col) const {
  for (size_t c = 0; c < columns.size(); ++c)
    if (columns[c] == col) return data[row * columns.size() + c];
  throw std::out_of_range("history has no column '" + col + "'");
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string part = path + ".part";
  {
    std::ofstream out(part, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(part + ": cannot write");
    out << text;
    out.flush();
    if (!out) throw std::runtime_error(part + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(part, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot rename from " + part + ": " + ec.message());
}

void History::write_csv(const std::string& path) const {
  std::string text;
  for (size_t c = 0; c < columns.size(); ++c) (text += c ? "," : "") += columns[c];
  text += "\n";
  // "%.9g" in the C locale, whatever the process's (write_g9: std::to_chars's characters, faster):
  // the main job's history has some 200 000 numbers.
  // A row at a time into a buffer, one append per row (an append per number was about a third
  // of the writing's instructions); each number has write_g9's 32 characters of room.
  const size_t nc = columns.size();
  text.reserve(text.size() + data.size() * 16);
  std::vector<char> row(nc * 33 + 32);
  for (size_t i = 0; i < data.size();) {
    char* p = row.data();
    for (size_t c = 0; c < nc && i < data.size(); ++c, ++i) {
      p = write_g9(p, p + 32, data[i]);
      *p++ = (i + 1) % nc ? ',' : '\n';
    }
    text.append(row.data(), static_cast<size_t>(p - row.data()));
  }
  write_file_atomically(path, text);
}

std::string shell_quote(const std::string& a) {
  if (a.find_first_of(" \t'\"$") == std::string::npos) return a;
  return "'" + a + "'";
}

void run_plot_script(const std::string& script, const std::string& dir, const std::string& who, std::ostream& err) {
  const std::string py = "/usr/bin/python3";
  if (!std::filesystem::exists(py)) {
    err << who << ": no " << py << ": plots not drawn\n";
    return;
  }
  const std::string cmd = py + " " + shell_quote(script) + " " + shell_quote(dir);
  if (std::system(cmd.c_str()) != 0) err << who << ": the plots failed (" << cmd << ")\n";
}

namespace {

using Json = nlohmann::ordered_json;  // keys in the order written, as README documents them

// A non-finite number is written as null (JSON has no NaN); nlohmann_json does that itself, and
// writes every finite double with the shortest digits that read back to the same bits.
Json details_value(const solvers::Details& d) {
  Json o = Json::object();
  for (const solvers::Detail& e : d)
    std::visit(
        [&](const auto& v) {
          using V = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<V, std::vector<solvers::Details>>) {
            Json a = Json::array();
            for (const solvers::Details& rec : v) a.push_back(details_value(rec));
            o[e.key] = std::move(a);
          } else {
            o[e.key] = v;
          }
        },
        e.value);
  return o;
}

}  // namespace

std::string RunSummary::to_json() const {
  Json j;
  j["solver"] = solver;
  j["integrator"] = integrator;
  j["converged"] = converged;
  j["t_end_s"] = t_end_s;
  j["steps"] = steps;
  j["nonlinear_iterations"] = nonlinear_iterations;
  j["residual_evaluations"] = residual_evaluations;
  j["jacobian_evaluations"] = jacobian_evaluations;
  j["linear_solves"] = linear_solves;
  j["failed_steps"] = failed_steps;
  j["max_scaled_residual"] = max_scaled_residual;
  j["wall_time_s"] = wall_time_s;
  j["n_unknowns"] = n_unknowns;
  j["n_states"] = n_states;
  j["mode_changes"] = mode_changes;
  Json limited = Json::object();
  for (const auto& [name, count] : limited_states) limited[name] = count;
  j["limited_states"] = std::move(limited);
  j["max_step_iterations"] = max_step_iterations;
  j["max_step_iterations_t_s"] = max_step_iterations_t_s;
  if (!backend.empty()) j["backend"] = details_value(backend);
  if (integrator.rfind("adaptive", 0) == 0) {
    j["steps_rejected"] = steps_rejected;
    j["stage_solve_failures"] = stage_solve_failures;
    j["stiffness_rejections"] = stiffness_rejections;
    j["limit_rejections"] = limit_rejections;
    if (integrator == "adaptive-ros23") j["jacobian_estimates"] = jacobian_estimates;
    j["events"] = events;
    j["algebraic_solves"] = algebraic_solves;
  }
  if (failed)
    j["failure"] = Json{{"t_s", failure_t_s},
                        {"step", failure_step},
                        {"reason", failure_reason},
                        {"termination", failure_termination},
                        {"max_scaled_residual", failure_residual}};
  else
    j["failure"] = nullptr;  // README: "failure: null" when the run did not fail
  // error_handler::replace: a reason quoting bytes that are not UTF-8 (a library's message)
  // is written with U+FFFD instead of making the summary unwritable.
  return j.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

namespace {
std::string field_text(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  return v.dump();  // numbers with every digit they were written with; true / false
}
}  // namespace

std::map<std::string, std::string> read_summary_fields(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  Json j;
  try {
    j = Json::parse(in);
  } catch (const Json::parse_error& e) {
    throw std::runtime_error(path + ": not a summary (" + e.what() + ")");
  }
  if (!j.is_object()) throw std::runtime_error(path + ": not a summary (not a JSON object)");
  std::map<std::string, std::string> f;
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!it->is_structured()) f[it.key()] = field_text(*it);
  if (auto fl = j.find("failure"); fl != j.end() && fl->is_object())
    for (auto it = fl->begin(); it != fl->end(); ++it) f["failure." + it.key()] = field_text(*it);
  return f;
}

}  // namespace lpesim::experiments
