#include "experiments/history.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <variant>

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
  // std::to_chars writes what "%.9g" writes (in the C locale, whatever the process's), several
  // times faster than snprintf: the main job's history has some 200 000 numbers.
  const size_t nc = columns.size();
  text.reserve(text.size() + data.size() * 16);
  char buf[40];
  for (size_t i = 0; i < data.size(); ++i) {
    const auto res = std::to_chars(buf, buf + sizeof buf, data[i], std::chars_format::general, 9);
    text.append(buf, res.ptr);
    text.push_back((i + 1) % nc ? ',' : '\n');
  }
  write_file_atomically(path, text);
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (c == '\n') { o += "\\n"; continue; }
    o += c;
  }
  return o;
}

namespace {
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}
}  // namespace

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

std::string details_json(const solvers::Details& d) {
  std::ostringstream o;
  for (size_t i = 0; i < d.size(); ++i) {
    o << (i ? ", " : "") << "\"" << json_escape(d[i].key) << "\": ";
    std::visit(
        [&](const auto& v) {
          using V = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<V, std::string>) o << "\"" << json_escape(v) << "\"";
          else if constexpr (std::is_same_v<V, bool>) o << (v ? "true" : "false");
          else if constexpr (std::is_same_v<V, double>) o << num(v);
          else if constexpr (std::is_same_v<V, long>) o << v;
          else {
            o << "[";
            for (size_t k = 0; k < v.size(); ++k) o << (k ? ", " : "") << "{" << details_json(v[k]) << "}";
            o << "]";
          }
        },
        d[i].value);
  }
  return o.str();
}

std::string RunSummary::limited_json() const {
  std::ostringstream o;
  for (size_t i = 0; i < limited_states.size(); ++i)
    o << (i ? ", " : "") << "\"" << json_escape(limited_states[i].first) << "\": " << limited_states[i].second;
  return o.str();
}

std::string RunSummary::to_json() const {
  std::ostringstream o;
  o << "{\n"
    << "  \"solver\": \"" << json_escape(solver) << "\",\n"
    << "  \"integrator\": \"" << json_escape(integrator) << "\",\n"
    << "  \"converged\": " << (converged ? "true" : "false") << ",\n"
    << "  \"t_end_s\": " << num(t_end_s) << ",\n"
    << "  \"steps\": " << steps << ",\n"
    << "  \"nonlinear_iterations\": " << nonlinear_iterations << ",\n"
    << "  \"residual_evaluations\": " << residual_evaluations << ",\n"
    << "  \"jacobian_evaluations\": " << jacobian_evaluations << ",\n"
    << "  \"linear_solves\": " << linear_solves << ",\n"
    << "  \"failed_steps\": " << failed_steps << ",\n"
    << "  \"max_scaled_residual\": " << num(max_scaled_residual) << ",\n"
    << "  \"wall_time_s\": " << num(wall_time_s) << ",\n"
    << "  \"n_unknowns\": " << n_unknowns << ",\n"
    << "  \"n_states\": " << n_states << ",\n"
    << "  \"mode_changes\": " << mode_changes << ",\n"
    << "  \"limited_states\": {" << limited_json() << "},\n"
    << "  \"max_step_iterations\": " << max_step_iterations << ",\n"
    << "  \"max_step_iterations_t_s\": " << num(max_step_iterations_t_s) << ",\n";
  if (integrator.rfind("adaptive", 0) == 0)
    o << "  \"steps_rejected\": " << steps_rejected << ",\n"
      << "  \"stage_solve_failures\": " << stage_solve_failures << ",\n"
      << "  \"stiffness_rejections\": " << stiffness_rejections << ",\n"
      << "  \"limit_rejections\": " << limit_rejections << ",\n"
      << "  \"events\": " << events << ",\n"
      << "  \"algebraic_solves\": " << algebraic_solves << ",\n";
  if (!extra_json.empty()) o << "  \"backend\": {" << extra_json << "},\n";
  if (failed)
    o << "  \"failure\": {\"t_s\": " << num(failure_t_s) << ", \"step\": " << failure_step << ", \"reason\": \""
      << json_escape(failure_reason) << "\", \"termination\": \"" << failure_termination
      << "\", \"max_scaled_residual\": " << num(failure_residual) << "}\n";
  else
    o << "  \"failure\": null\n";
  o << "}\n";
  return o.str();
}

}  // namespace lpesim::experiments
