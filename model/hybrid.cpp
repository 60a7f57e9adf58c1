#include "model/hybrid.hpp"

#include <cmath>
#include <limits>

#include "model/controller.hpp"

namespace lpesim::model {

Hybrid::Hybrid(const EngineModel& m) : m_(m) {
  const auto& els = m.spec().elements;
  for (size_t e = 0; e < els.size(); ++e) {
    const std::string& n = els[e].name;
    if (int st = m.find_state(n + ".fill"); st >= 0) fills_.push_back({static_cast<int>(e), st});
    if (els[e].type == ElementType::Stabilizer)
      stops_.push_back({static_cast<int>(e), m.find_state(n + ".x_m"), m.find_state(n + ".v_m_s"),
                        m.find_unknown(n + ".force_spring_N"), m.find_unknown(n + ".force_pressure_N"),
                        m.find_unknown(n + ".force_damping_N"), els[e].stabilizer.stroke_m});
    if (els[e].type == ElementType::Regulator)  // its piston's stops, as a diaphragm's
      stops_.push_back({static_cast<int>(e), m.find_state(n + ".x_m"), m.find_state(n + ".v_m_s"),
                        m.find_unknown(n + ".force_spring_N"), m.find_unknown(n + ".force_pressure_N"),
                        m.find_unknown(n + ".force_damping_N"), els[e].regulator.stroke_m});
  }
  shaft_.w = m.find_state("turbopump.omega_rad_s");
  shaft_.tq = m.find_unknown("shaft.torque_net_N_m");
  if (shaft_.w >= 0 && shaft_.tq >= 0) {
    shaft_.w_scale = m.states()[shaft_.w].scale;
    shaft_.tq_scale = m.unknowns()[shaft_.tq].scale;
  } else {
    shaft_.w = shaft_.tq = -1;
  }
  const ControllerSpec& c = m.spec().controller;
  if (c.enabled) {
    ctl_.p_meas = m.find_state(c.name + ".p_meas_Pa");
    ctl_.integral = m.find_state(c.name + ".integral");
    ctl_.command = m.find_state(c.name + ".command");
    ctl_.setpoint = m.find_state(c.name + ".setpoint_Pa");
    ctl_.t_sample = m.find_state(c.name + ".t_sample_s");
    ctl_.spec = &c;
    for (auto& e : els) if (e.name == c.element) ctl_.open_loop = &e.opening;
  }
}

double Hybrid::next_sample(const double* y) const {
  if (!ctl_.spec) return std::numeric_limits<double>::infinity();
  const double last = y[ctl_.t_sample];
  return last < -1e29 ? -std::numeric_limits<double>::infinity() : last + ctl_.spec->sample_s;
}

bool Hybrid::sample(double t, double* y) const {
  const double next = next_sample(y);
  if (!(t >= next - kSampleTol)) return false;
  const ControllerSpec& c = *ctl_.spec;
  // On the grid t_0 + k Ts (the first sample sets t_0): no drift from where a step landed. The
  // inputs are read just after the nominal instant, so that a setpoint step (or start_s) placed
  // on a sample instant is taken at it by every integrator, whichever side of it rounding put
  // the time it stopped at.
  const double tk = std::isfinite(next) ? next : t, tr = tk + kSampleTol;
  const double r = c.setpoint.at(tr);
  const PiSample s = pi_sample(c, tr, y[ctl_.p_meas], r, y[ctl_.integral], ctl_.open_loop->at(tr));
  y[ctl_.integral] = s.integral;
  y[ctl_.command] = s.command;
  y[ctl_.setpoint] = r;
  y[ctl_.t_sample] = tk;
  return true;
}

std::vector<double> Hybrid::sample_times(const double* y, double t0, double t1) const {
  std::vector<double> ts;
  if (!ctl_.spec) return ts;
  double last = y[ctl_.t_sample] < -1e29 ? t0 : y[ctl_.t_sample];
  for (double t = last + ctl_.spec->sample_s; t < t1; t = last + ctl_.spec->sample_s) {
    if (t > t0) ts.push_back(t);
    last = t;
  }
  return ts;
}

double Hybrid::push(const DiaphragmStop& d, const double* x, int s, bool at_rest) {
  const double damping = at_rest ? 0.0 : x[d.Fd];
  return s * (x[d.Fs] - x[d.Fp] - damping) / (std::abs(x[d.Fp]) + 1.0);
}

void Hybrid::guards(const double* y, const double* x, const Mode& m, double* g) const {
  size_t j = 0;
  for (const FillGuard& f : fills_) g[j++] = m.filled[f.elem] ? 1.0 : 1.0 - y[f.state];
  for (const DiaphragmStop& d : stops_) {
    const int8_t s = m.stop[d.elem];
    g[j++] = s ? 1.0 : y[d.x_state] / d.stroke;               // reaches the closed stop
    g[j++] = s ? 1.0 : (d.stroke - y[d.x_state]) / d.stroke;  // reaches the open stop
    g[j++] = s ? push(d, x, s) - kRelease : 1.0;              // held: the force stops pushing into it
  }
  if (shaft_.w >= 0) {
    g[j++] = m.shaft_held ? 1.0 : y[shaft_.w] / shaft_.w_scale;   // comes to rest
    g[j++] = m.shaft_held ? -x[shaft_.tq] / shaft_.tq_scale : 1.0;  // held: the torque turns it forwards
  }
}

bool Hybrid::reset(double* y, const double* x, Mode& m) const {
  bool changed = false, moved = false;
  for (const FillGuard& f : fills_)
    if (!m.filled[f.elem] && y[f.state] >= 1.0 - 1e-9 && y[f.state] != 1.0) {
      y[f.state] = 1.0;  // a located root lands within its tolerance of full
      moved = true;
    }
  for (const DiaphragmStop& d : stops_) {
    int8_t& s = m.stop[d.elem];
    if (s) {
      if (push(d, x, s) <= kRelease) {
        s = 0;
        changed = true;
      }
      continue;
    }
    double &pos = y[d.x_state], &vel = y[d.v_state];
    int side = 0;
    if (pos <= 1e-12 * d.stroke && vel <= 0) side = -1;
    else if (pos >= d.stroke * (1 - 1e-12) && vel >= 0) side = +1;
    if (!side) continue;
    // Inelastic impact: it stops on the stop, and stays there while the force (now without
    // damping: it is at rest) pushes into it by more than the release threshold.
    const double stop_pos = side < 0 ? 0.0 : d.stroke;
    if (pos != stop_pos || vel != 0) moved = true;
    pos = stop_pos;
    vel = 0;
    if (push(d, x, side, true) > kRelease) {
      s = static_cast<int8_t>(side);
      changed = true;
    }
  }
  if (shaft_.w >= 0) {
    double& w = y[shaft_.w];
    if (m.shaft_held) {
      if (x[shaft_.tq] > 0.0) {
        m.shaft_held = 0;
        changed = true;
      }
    } else if (w <= 1e-12 * shaft_.w_scale) {
      // At rest (a located root lands within its tolerance of 0; a fixed step may overshoot):
      // on the stop, and held there while the net torque pushes it backwards.
      if (w != 0.0) changed = true;
      w = 0.0;
      if (x[shaft_.tq] < 0.0) {
        m.shaft_held = 1;
        changed = true;
      }
    }
  }
  // The rest of the mode follows from the states (update_mode): only moved states can move it.
  if (moved) m_.update_mode(y, m);
  return changed || moved;
}

void Hybrid::initial_stops(const double* y, Mode& m) const {
  for (const DiaphragmStop& d : stops_)
    if (y[d.x_state] >= d.stroke) m.stop[d.elem] = +1;
}

}  // namespace lpesim::model
