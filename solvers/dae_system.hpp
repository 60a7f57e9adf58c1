#pragma once
// The interface a DAE integrator (IDA) sees: a semi-explicit index-1 DAE with discrete modes,
//   y' = x[rate_index]          (states y; their rates are algebraic unknowns of the model)
//   0  = g(t, y, x)             (scaled algebraic residuals)
// written as one implicit system F(t, w, w') = 0 over w = [y; x].
// Discrete events (an element filled, a chamber lit) are root functions; at a root the
// integrator calls on_event() and re-initialises. Time breakpoints mark kinks of inputs
// (valve schedules, starter profile) where it should stop and restart.
#include <vector>

#include "solvers/algebraic_system.hpp"

namespace lpesim::solvers {

class DaeSystem {
 public:
  virtual ~DaeSystem() = default;
  virtual int n_states() const = 0;
  virtual int n_algebraic() const = 0;
  int size() const { return n_states() + n_algebraic(); }
  // F over w = [y; x]: first n_states rows are yp - x[rate], then g.
  virtual void residual(double t, const double* w, const double* wp, double* F) = 0;
  // Pattern of dF/dw over all modes (the yp-diagonal of the state rows is included).
  virtual const SparsityPattern& jacobian_pattern() const = 0;
  // dF/dw + cj * dF/dwp, in the order of jacobian_pattern().col.
  virtual void jacobian(double t, const double* w, double cj, double* values) = 0;
  // Typical scale of each component of w, for tolerances.
  virtual const std::vector<double>& scales() const = 0;
  // Root functions whose sign change is a discrete event.
  virtual int n_events() const = 0;
  virtual void events(double t, const double* w, double* g) = 0;
  // Called at a located root (or breakpoint): updates the discrete mode and may clamp w.
  virtual void on_event(double t, double* w) = 0;
  virtual std::vector<double> breakpoints() const = 0;
  // Called by the integrator at accepted output times: the harness records a history row.
  virtual void on_output(double t, const double* w) = 0;
  // At a consistent point (t, w) with the states' rates in wp[0, n_states): the algebraic
  // components' rates, as seen from the right of t (after a restart at an input's corner or an
  // event), into wp[n_states, size()). False (wp untouched) if the system cannot tell. A
  // restart otherwise starts from the rates before it, which after a corner are wrong by the
  // jump and can fail the first error test at tight tolerances.
  virtual bool algebraic_rates(double /*t*/, const double* /*w*/, double* /*wp*/) { return false; }
};

}  // namespace lpesim::solvers
