#include "experiments/linearize.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "experiments/engine_system.hpp"
#include "experiments/euler_run.hpp"
#include "experiments/history.hpp"
#include "model/engine_input.hpp"
#include "model/engine_loader.hpp"

namespace lpesim::experiments {

namespace {

void to_dense(const solvers::SparsityPattern& p, const std::vector<double>& v, Eigen::MatrixXd& out) {
  out = Eigen::MatrixXd::Zero(p.rows, p.cols);
  for (int i = 0; i < p.rows; ++i)
    for (int k = p.row_ptr[i]; k < p.row_ptr[i + 1]; ++k) out(i, p.col[k]) += v[k];
}

std::string csv(const Eigen::MatrixXd& M) {
  std::ostringstream o;
  char b[32];
  for (int i = 0; i < M.rows(); ++i) {
    for (int j = 0; j < M.cols(); ++j) {
      std::snprintf(b, sizeof b, "%.17g", M(i, j));
      o << (j ? "," : "") << b;
    }
    o << "\n";
  }
  return o.str();
}


}  // namespace

EngineLinearization linearize_engine(const model::EngineModel& m, const std::vector<double>& y,
                                     const std::vector<double>& x, const model::Mode& mode, double t,
                                     const std::vector<std::string>& inputs, const std::vector<std::string>& outputs) {
  EngineStepSystem sys(m);
  // Delayed values held at their present value (linearize.hpp).
  std::vector<double> delayed;
  for (const auto& d : m.delay_sources()) delayed.push_back(x[d.var]);
  sys.set_step(y.data(), t, &mode, delayed.data());
  solvers::DaeJacobians j;
  std::vector<double> vx(sys.sparsity().nnz()), vy(sys.state_sparsity().nnz());
  sys.jacobian(x.data(), vx.data());
  sys.state_jacobian(x.data(), vy.data());
  to_dense(sys.sparsity(), vx, j.Gx);
  to_dense(sys.state_sparsity(), vy, j.Gy);
  j.rate_var = m.state_rate_var();
  for (auto& s : m.states()) j.state_scale.push_back(s.scale);
  for (auto& v : m.unknowns()) j.var_scale.push_back(v.scale);

  std::vector<int> in;
  for (auto& name : inputs) {
    const int v = m.find_unknown(name);
    if (v < 0) throw std::invalid_argument("--inputs: no unknown named '" + name + "' (a valve's command is NAME.opening)");
    in.push_back(v);
  }
  std::vector<solvers::LinearOutput> out;
  const auto cols = m.history_columns();
  for (auto& name : outputs) {
    auto it = std::find_if(cols.begin(), cols.end(), [&](auto& c) { return c.name == name; });
    if (it == cols.end()) throw std::invalid_argument("--outputs: no history column named '" + name + "'");
    out.push_back({it->var, it->state});
  }
  EngineLinearization e;
  try {
    e.lm = solvers::linearize_dae(j, in, out);
  } catch (const std::invalid_argument& ex) {
    std::string msg = ex.what();
    for (size_t p; (p = msg.find("{unknown ")) != std::string::npos;) {  // indices to names
      const size_t q = msg.find('}', p);
      msg.replace(p, q - p + 1, m.unknowns()[std::stoi(msg.substr(p + 9, q - p - 9))].name);
    }
    for (size_t k = 0; k < in.size(); ++k)  // name the unknown instead of its index
      if (auto p = msg.find("unknown " + std::to_string(in[k]) + " "); p != std::string::npos)
        msg.replace(p, 8 + std::to_string(in[k]).size(), "'" + inputs[k] + "'");
    throw std::invalid_argument(msg);
  }
  for (int k : e.lm.states) e.states.push_back(m.states()[k].name);
  for (int k : e.lm.frozen) e.frozen.push_back(m.states()[k].name);
  e.inputs = inputs;
  e.outputs = outputs;
  e.t_s = t;
  return e;
}

void write_linearization(const EngineLinearization& e, const std::string& dir) {
  std::filesystem::create_directories(dir);
  write_file_atomically(dir + "/A.csv", csv(e.lm.A));
  write_file_atomically(dir + "/B.csv", csv(e.lm.B));
  write_file_atomically(dir + "/C.csv", csv(e.lm.C));
  write_file_atomically(dir + "/D.csv", csv(e.lm.D));
  // nlohmann_json: every double written with the digits that read back to it (a pole or a gain
  // of the file is the computed one), NaN or infinity as null.
  nlohmann::ordered_json j;
  j["t_s"] = e.t_s;
  j["states"] = e.states;
  j["frozen_states"] = e.frozen;
  j["inputs"] = e.inputs;
  j["outputs"] = e.outputs;
  nlohmann::ordered_json poles = nlohmann::ordered_json::array();
  for (auto p : e.lm.poles) poles.push_back({p.real(), p.imag()});
  j["poles_re_im"] = std::move(poles);
  nlohmann::ordered_json dc = nlohmann::ordered_json::array();
  for (int o = 0; o < e.lm.dc_gain.rows(); ++o) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (int i = 0; i < e.lm.dc_gain.cols(); ++i) row.push_back(e.lm.dc_gain(o, i));
    dc.push_back(std::move(row));
  }
  j["dc_gain"] = std::move(dc);  // rows: outputs, columns: inputs; empty if A is singular
  write_file_atomically(dir + "/linearization.json",
                        j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n");
}

int linearize_command(const LinearizeRequest& req, std::ostream& out, std::ostream& err) {
  try {
    if (req.inputs.empty() || req.outputs.empty()) throw std::invalid_argument("linearize needs --inputs and --outputs");
    auto m = model::load_engine(req.engine_file);
    std::vector<double> y, x;
    model::Mode mode;
    double t = 0;
    if (req.steady && req.dt_s > 0)
      throw std::invalid_argument("--dt is the step of the start-up to --at-time; --steady linearizes at the design point, with none");
    if (req.steady) {
      t = m->design_time();
      y = m->design_states();
      x = m->design_unknowns_at(t);
      m->update_mode(y.data(), mode);
    } else {
      RunConfig cfg;
      cfg.dt_s = req.dt_s > 0 ? req.dt_s : m->spec().simulation.dt_s;
      cfg.t_end_s = req.at_time_s;
      cfg.output_interval_s = req.at_time_s > 0 ? req.at_time_s : cfg.dt_s;
      bool got = false;
      cfg.observer = [&](long, double tk, const double* yk, const double* xk, const model::Mode& mk) {
        if (tk < req.at_time_s - 0.5 * cfg.dt_s) return true;
        y.assign(yk, yk + m->n_states());
        x.assign(xk, xk + m->n_unknowns());
        mode = mk;
        t = tk;
        got = true;
        return false;
      };
      History h;
      RunSummary s = run_euler(*m, cfg, h);
      if (!got) {
        err << "lpesim linearize: the start-up did not reach t = " << req.at_time_s << " s"
            << (s.failed ? ": " + s.failure_reason : std::string()) << "\n";
        return 1;
      }
    }
    EngineLinearization e = linearize_engine(*m, y, x, mode, t, req.inputs, req.outputs);
    write_linearization(e, req.out_dir);
    out << "lpesim: linearized about t = " << t << " s: " << e.states.size() << " states (" << e.frozen.size()
        << " frozen left out), " << e.inputs.size() << " inputs, " << e.outputs.size() << " outputs; largest pole real part "
        << (e.lm.poles.empty() ? 0.0 : e.lm.poles.front().real()) << " 1/s; results in " << req.out_dir << "\n";
  } catch (const model::InputError& ex) {
    err << "lpesim linearize: bad input: " << ex.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& ex) {
    err << "lpesim linearize: " << ex.what() << "\n";
    return 2;
  } catch (const std::runtime_error& ex) {
    err << "lpesim linearize: " << ex.what() << "\n";
    return 2;
  }
  if (req.plot) run_plot_script(std::string(LPESIM_SOURCE_DIR) + "/experiments/plot_bode.py", req.out_dir, "lpesim linearize", err);
  return 0;
}

}  // namespace lpesim::experiments
